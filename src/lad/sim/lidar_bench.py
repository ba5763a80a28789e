"""How fast the lidar is: rays-per-second measurement (``lad bench sim`` calls it on the generated
``corridor_rooms`` course) and a hand-built indoor scene for tests.

:func:`corridor_scene` is a 20 x 20 m floor of 216 wall segments — a corridor with side rooms entered through
doorways, built from 0.1 m thick axis-aligned wall rectangles (plus furniture), each a closed
counter-clockwise outline — that the lidar's property tests use because they also need the solids.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np

from lad.core.geometry import points_in_polygon, rectangle, solid_outline
from lad.core.segment_index import build_segment_index
from lad.sim.lidar_sweep import cast_scans

WALL = 0.1  # [m] wall thickness


def corridor_scene() -> tuple[np.ndarray, list[np.ndarray]]:
    """The benchmark floor: ``(segments (216, 4), solids)``, each solid a ``(4, 2)`` rectangle [m].

    A 20 x 20 m floor; a 2 m corridor along y = 9..11 with five 4 m rooms on either side, each entered through
    a 0.9 m doorway; each room holds a table, a cabinet and a short partition.
    """
    t = WALL
    solids = [rectangle(0, 0, 20, t), rectangle(0, 20 - t, 20, 20),  # outer walls
              rectangle(0, 0, t, 20), rectangle(20 - t, 0, 20, 20)]
    for side, (y_wall, y_far) in enumerate(((9.0, 0.0), (11.0, 20.0))):
        door_x = [4 * k + (1.2 if side == 0 else 2.3) for k in range(5)]  # [m] left edge of each doorway
        pieces = [t] + [x for d in door_x for x in (d, d + 0.9)] + [20 - t]
        for x0, x1 in zip(pieces[0::2], pieces[1::2], strict=True):  # corridor wall between doorways
            solids.append(rectangle(x0, y_wall - t / 2, x1, y_wall + t / 2))
        for k in range(1, 5):  # walls between rooms
            solids.append(rectangle(4 * k - t / 2, min(y_wall, y_far), 4 * k + t / 2, max(y_wall, y_far)))
        for k in range(5):  # furniture: the room spans x in [4k, 4k + 4], y between y_wall and y_far
            sign = -1.0 if side == 0 else 1.0
            x, y = 4 * k + 2.0, y_wall + sign * 4.5
            solids.append(rectangle(x - 0.4, y - 0.4, x + 0.4, y + 0.4))  # table
            solids.append(rectangle(4 * k + 0.3, y_wall + sign * 7.0, 4 * k + 0.9, y_wall + sign * 8.2))
            solids.append(rectangle(4 * k + 3.0, y_wall + sign * 2.0, 4 * k + 3.0 + t, y_wall + sign * 3.5))
    segments = np.vstack([solid_outline(s) for s in solids])
    return segments, solids


def free_poses(solids, n: int, rng: np.random.Generator, margin: float = 0.3,
               bounds: tuple[float, float, float, float] = (0.0, 0.0, 20.0, 20.0)) -> np.ndarray:
    """``n`` poses ``(n, 3)`` uniform in ``bounds`` ``(x0, y0, x1, y1)`` [m] and in yaw, at least ``margin``
    [m] from every axis-aligned solid."""
    poses = np.empty((0, 3))
    while poses.shape[0] < n:
        xy = rng.uniform(bounds[:2], bounds[2:], size=(4 * n, 2))
        free = np.ones(len(xy), dtype=bool)
        for s in solids:
            grown = rectangle(*(s.min(axis=0) - margin), *(s.max(axis=0) + margin))
            free &= ~points_in_polygon(xy, grown)
        yaw = rng.uniform(-math.pi, math.pi, size=(int(free.sum()), 1))
        poses = np.vstack([poses, np.hstack([xy[free], yaw])])
    return poses[:n]


@dataclass(frozen=True, kw_only=True)
class LidarBenchResult:
    """Throughput of the caster in one scene."""

    rays_per_second_single_thread: float  # [rays/s] numba.set_num_threads(1)
    rays_per_second_all_threads: float  # [rays/s] batches spread over `threads` threads
    threads: int
    n_beams: int
    n_segments: int
    batch: int  # scans per call

    @property
    def scans_per_second_single_thread(self) -> float:
        """[scans/s] on one thread."""
        return self.rays_per_second_single_thread / self.n_beams


def _best_time(fn, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _single_and_all_threads(run, repeats: int) -> tuple[float, float, int]:
    """Best times [s] of ``run()`` on one thread and on all of numba's threads, and that thread count.

    Each thread count is warmed up first (compilation, thread start-up, waking idle cores of a VM).
    """
    threads = nb.get_num_threads()
    try:
        nb.set_num_threads(1)
        run()
        single = _best_time(run, repeats)
    finally:
        nb.set_num_threads(threads)
    run()
    return single, _best_time(run, repeats), threads


def measure_lidar_rays_per_second(segments, n_scans: int = 4096, *, origins=None, n_beams: int = 720,
                                  range_max: float = 10.0, batch: int = 64, repeats: int = 5,
                                  seed: int = 0, solids=None) -> LidarBenchResult:
    """Rays per second of :func:`cast_scans` (full-circle scans), on one thread and on all of numba's threads.

    Args:
        segments: (N, 4) the scene [m].
        n_scans: scans per timed repeat, cast ``batch`` at a time.
        origins: (n_scans, 3) scanner poses; default: uniform over the segments' bounding box, away from
            ``solids`` when given (as :func:`corridor_scene` returns them).
        n_beams, range_max: the scan [beams, m].
        batch: scans per call (B).
        repeats: the best of this many timed repeats counts.
        seed: for the default origins.
    """
    segments = np.ascontiguousarray(segments, dtype=np.float64)
    if origins is None:
        rng = np.random.default_rng(seed)
        lo = segments.reshape(-1, 2).min(axis=0)
        hi = segments.reshape(-1, 2).max(axis=0)
        origins = free_poses(solids or [], n_scans, rng, bounds=(*lo, *hi))
    origins = np.ascontiguousarray(origins, dtype=np.float64)
    increment = 2.0 * math.pi / n_beams
    chunks = [origins[i:i + batch] for i in range(0, len(origins), batch)]
    index = build_segment_index(segments)  # once, as a simulator does

    def run():
        for chunk in chunks:
            cast_scans(index, chunk, 0.0, increment, n_beams, range_max)

    single, multi, threads = _single_and_all_threads(run, repeats)
    rays = len(origins) * n_beams
    return LidarBenchResult(rays_per_second_single_thread=rays / single,
                            rays_per_second_all_threads=rays / multi, threads=threads, n_beams=n_beams,
                            n_segments=len(segments), batch=batch)
