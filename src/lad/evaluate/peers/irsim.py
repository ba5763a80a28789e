"""IR-SIM (PyPI ``ir-sim``, module ``irsim``) stepped in this process, in our scene, for ``lad bench sim``.

IR-SIM builds a scene from a YAML world file; :func:`irsim_world_config` turns our wall segments into that
configuration and :func:`make_irsim_env` writes it to a temporary directory and loads it with
``irsim.make(path, headless=True)`` (no figure, no window, no keyboard, nothing written to the working
directory). The scene is the one our simulator steps:

- the robot: ``kinematics: diff``, a circle of radius ``robot_radius``, started at ``start_pose``;
- one ``lidar2d`` sensor at the robot's centre: ``number`` beams, ``range_min`` 0, ``range_max``;
- the walls: our ``(N, 4)`` oriented segments, joined back into their polylines. A closed counter-clockwise
  ring (a solid obstacle) that encloses no other ring becomes a ``polygon`` obstacle with exactly those
  vertices; any other chain (a clockwise ring around free space, the outer ring of a wall with holes, an open
  wall) becomes a ``linestring`` obstacle through the same vertices. Either way IR-SIM's lidar intersects
  exactly our segments (it casts rays analytically against the obstacles' boundary segments).

Beam layout. IR-SIM places ``number`` beams with ``numpy.linspace(-angle_range / 2, angle_range / 2)``, so a
literal ``angle_range: 2 pi`` casts the backward beam twice (at -pi and +pi) and spaces the beams
``2 pi / (number - 1)`` apart. With ``beam_layout="lad"`` (the default) the sensor is configured with
``angle_range = 2 pi (number - 1) / number`` and, for an even ``number``, a mounting yaw of half a beam, so
its beams point exactly where a full-circle :class:`lad.sim.scanner.ScannerSpec` points them
(``k * 2 pi / number`` in the robot frame), with the same number of rays cast. ``beam_layout="irsim"`` gives
the literal ``angle_range: 2 pi`` configuration.

The module imports without IR-SIM installed; ``irsim`` is imported inside the functions that need it.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import math
import os
import sys
import tempfile
import time
from typing import Any

import numpy as np

from lad.core.geometry import points_in_polygon, polygon_area, rectangle, solid_outline
from lad.evaluate.wander import CRUISE_SPEED, TURN_RATE, wander_twist

__all__ = [
    "irsim_available",
    "irsim_beam_angles",
    "irsim_world_config",
    "make_irsim_env",
    "measure_irsim_steps_per_second",
    "quick_indoor_scene",
    "segment_chains",
]

ROBOT_RADIUS = 0.3  # [m]
N_BEAMS = 720
RANGE_MAX = 10.0  # [m]
STEP_TIME = 0.1  # [s], one control tick


def irsim_available() -> bool:
    """True when the ``irsim`` package (PyPI ``ir-sim``) can be imported."""
    try:
        return importlib.util.find_spec("irsim") is not None
    except (ImportError, ValueError):
        return False


# -- our geometry -> IR-SIM obstacles -----------------------------------------------------------------------


def segment_chains(segments: np.ndarray, decimals: int = 9) -> list[tuple[np.ndarray, bool]]:
    """Join oriented segments ``(N, 4)`` end-to-start into polylines.

    Returns ``(vertices (M, 2), closed)`` per chain; a closed chain lists each vertex once (no closing
    repeat), an open one lists its ``M = segments + 1`` vertices. Endpoints are matched after rounding to
    ``decimals``. Every segment lands in exactly one chain, in its own direction.
    """
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    n = len(segments)
    starts = [tuple(p) for p in np.round(segments[:, 0:2], decimals)]
    ends = [tuple(p) for p in np.round(segments[:, 2:4], decimals)]
    outgoing: dict[tuple, list[int]] = {}
    for i, key in enumerate(starts):
        outgoing.setdefault(key, []).append(i)
    has_predecessor = set(ends)
    used = np.zeros(n, dtype=bool)

    def walk(first: int) -> tuple[np.ndarray, bool]:
        order = [first]
        used[first] = True
        while ends[order[-1]] != starts[first]:
            nxt = [j for j in outgoing.get(ends[order[-1]], []) if not used[j]]
            if not nxt:
                break
            # where several segments leave a vertex, follow the one listed next after the current one
            j = min(nxt, key=lambda k: (k - order[-1] - 1) % n)
            used[j] = True
            order.append(j)
        closed = ends[order[-1]] == starts[order[0]]
        vertices = segments[order, 0:2]
        if not closed:
            vertices = np.vstack([vertices, segments[order[-1], 2:4]])
        return vertices, closed

    chains = [walk(i) for i in range(n) if not used[i] and starts[i] not in has_predecessor]  # open chains
    chains += [walk(i) for i in range(n) if not used[i]]  # what is left are rings
    return chains


def _obstacle_entries(segments: np.ndarray) -> list[dict[str, Any]]:
    """IR-SIM ``obstacle:`` entries reproducing ``segments`` exactly (see the module docstring)."""
    chains = segment_chains(segments)
    entries = []
    for c, (vertices, closed) in enumerate(chains):
        solid = closed and len(vertices) >= 3 and polygon_area(vertices) > 0
        if solid:
            inner = [v.mean(axis=0) for k, (v, _) in enumerate(chains) if k != c]  # touching is not nesting
            if inner and points_in_polygon(np.array(inner), vertices).any():
                solid = False  # it has holes (or nested obstacles); IR-SIM polygons have no holes
        if solid and not _valid_polygon(vertices):
            solid = False  # IR-SIM would replace an invalid polygon by its envelope
        if solid:
            shape = {"name": "polygon", "vertices": vertices.tolist()}
        else:
            line = np.vstack([vertices, vertices[:1]]) if closed else vertices
            shape = {"name": "linestring", "vertices": line.tolist()}
        entries.append({"shape": shape, "state": [0.0, 0.0, 0.0], "name": f"wall_{c}"})
    return entries


def _valid_polygon(vertices: np.ndarray) -> bool:
    try:
        import shapely  # an IR-SIM dependency, present whenever IR-SIM is
    except ImportError:
        return True
    return bool(shapely.is_valid(shapely.Polygon(vertices)))


def _lidar_layout(number: int, beam_layout: str) -> tuple[float, float]:
    """``(angle_range, mounting_yaw)`` [rad] of the IR-SIM ``lidar2d`` for ``beam_layout``."""
    if beam_layout == "lad":
        if number == 1:
            return 0.0, 0.0
        return 2 * math.pi * (number - 1) / number, (math.pi / number if number % 2 == 0 else 0.0)
    if beam_layout == "irsim":
        return 2 * math.pi, 0.0
    raise ValueError(f"beam_layout = {beam_layout!r}: expected 'lad' or 'irsim'")


def irsim_beam_angles(number: int = N_BEAMS, beam_layout: str = "lad") -> np.ndarray:
    """Directions [rad] in the robot frame of the IR-SIM scan's beams, in the order of its ``ranges``."""
    angle_range, yaw = _lidar_layout(number, beam_layout)
    return np.linspace(-angle_range / 2, angle_range / 2, num=number) + yaw


def irsim_world_config(segments: np.ndarray, start_pose, *, robot_radius: float = ROBOT_RADIUS,
                       number: int = N_BEAMS, range_max: float = RANGE_MAX, step_time: float = STEP_TIME,
                       beam_layout: str = "lad", margin: float = 1.0) -> dict[str, Any]:
    """The IR-SIM world configuration (the content of its YAML file) of our scene.

    The world rectangle is the segments' bounding box grown by ``margin`` [m]; it only frames the (unused)
    plot, IR-SIM does not treat its border as a wall. Collisions stop the robot (``collision_mode: stop``).
    """
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    pose = [float(v) for v in np.asarray(start_pose, dtype=np.float64).reshape(3)]
    pts = segments.reshape(-1, 2)
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    angle_range, yaw = _lidar_layout(number, beam_layout)
    lidar = {"name": "lidar2d", "range_min": 0.0, "range_max": float(range_max), "angle_range": angle_range,
             "number": int(number), "noise": False, "offset": [0.0, 0.0, yaw]}
    robot = {"name": "robot", "kinematics": {"name": "diff"},
             "shape": {"name": "circle", "radius": float(robot_radius)},
             "state": pose, "goal": [float(hi[0]) + 100.0, float(hi[1]) + 100.0, 0.0],  # never reached
             "vel_min": [-CRUISE_SPEED, -TURN_RATE], "vel_max": [CRUISE_SPEED, TURN_RATE],
             "sensors": [lidar]}
    world = {"width": float(hi[0] - lo[0]), "height": float(hi[1] - lo[1]),
             "offset": [float(lo[0]), float(lo[1])], "step_time": float(step_time), "control_mode": "auto",
             "collision_mode": "stop"}
    return {"world": world, "robot": [robot], "obstacle": _obstacle_entries(segments)}


def _import_irsim():
    """Import IR-SIM without its prints and without leaving the process on an interactive backend.

    On its first import IR-SIM switches matplotlib to TkAgg or Qt5Agg when it can (printing each failure)
    and only then to Agg; we put the process back on Agg, so nothing of IR-SIM ever opens a window here.
    """
    if "irsim" in sys.modules:
        return sys.modules["irsim"]
    import matplotlib

    with contextlib.redirect_stdout(io.StringIO()):
        import irsim
    with contextlib.suppress(Exception):
        matplotlib.use("Agg")
    return irsim


def make_irsim_env(segments: np.ndarray, start_pose, workdir: str, *, log_level: str = "ERROR",
                   **config_kwargs: Any):
    """Write our scene as an IR-SIM world file in ``workdir`` and load it headless; returns the ``EnvBase``.

    ``config_kwargs`` go to :func:`irsim_world_config`. Call ``env.end()`` when done (it removes the
    environment's log sinks). Requires IR-SIM.
    """
    import yaml

    config = irsim_world_config(segments, start_pose, **config_kwargs)
    path = os.path.join(workdir, "lad_scene.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(config, f)
    irsim = _import_irsim()
    return irsim.make(path, headless=True, save_ani=False, log_file=None, log_level=log_level)


def _reactive_command(ranges: np.ndarray, angles: np.ndarray, robot_radius: float) -> list[float]:
    """The benchmark's shared wandering rule (:func:`lad.evaluate.wander.wander_twist`) for one IR-SIM scan."""
    return [float(x) for x in wander_twist(ranges[None], angles, robot_radius, RANGE_MAX)[0]]


def measure_irsim_steps_per_second(segments: np.ndarray, start_pose, n_steps: int = 200,
                                   seconds: float = 10.0, *, robot_radius: float = ROBOT_RADIUS,
                                   number: int = N_BEAMS, range_max: float = RANGE_MAX,
                                   beam_layout: str = "lad", warmup_steps: int = 3) -> dict[str, Any]:
    """IR-SIM's simulator steps per second in our scene, single process, plotting off.

    Steps ``env.step([v, w])`` (one 0.1 s tick: kinematics, geometry-tree rebuild, lidar, collision and
    status check) up to ``n_steps`` times or until ``seconds`` of stepping have passed, after
    ``warmup_steps`` untimed steps. The command comes from a reactive rule on the previous scan (steer towards
    the most open direction, drive at 0.5 m/s while nothing is within 0.9 m ahead) so the robot keeps moving
    in free space; only ``env.step`` is timed.

    Returns ``steps_per_second``, ``steps`` (timed), ``irsim_version``, ``n_obstacles`` (IR-SIM obstacle
    objects), plus ``n_segments``, ``n_polygons``, ``n_linestrings``, ``seconds`` (timed total),
    ``collided`` (the robot hit a wall, which stops it in IR-SIM), ``distance`` [m] driven, ``beam_layout``.
    """
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    with tempfile.TemporaryDirectory(prefix="lad-irsim-") as workdir:
        env = make_irsim_env(segments, start_pose, workdir, robot_radius=robot_radius, number=number,
                             range_max=range_max, beam_layout=beam_layout)
        try:
            version = str(_import_irsim().__version__)
            angles = irsim_beam_angles(number, beam_layout)
            shapes = [obj.shape for obj in env.obstacle_list]
            robot = env.robot
            start = np.asarray(robot.state[:2, 0], dtype=float).copy()
            for _ in range(warmup_steps):
                env.step(_reactive_command(np.asarray(env.get_lidar_scan()["ranges"]), angles, robot_radius))
            steps, elapsed = 0, 0.0
            while steps < n_steps and elapsed < seconds:
                command = _reactive_command(np.asarray(env.get_lidar_scan()["ranges"]), angles, robot_radius)
                t0 = time.perf_counter()
                env.step(command)
                elapsed += time.perf_counter() - t0
                steps += 1
            distance = float(np.linalg.norm(np.asarray(robot.state[:2, 0], dtype=float) - start))
            collided = bool(robot.collision)
        finally:
            with contextlib.redirect_stdout(io.StringIO()):
                env.end(ending_time=0.0)
    return {
        "steps_per_second": steps / elapsed if elapsed > 0 else float("nan"),
        "steps": steps,
        "irsim_version": version,
        "n_obstacles": len(shapes),
        "n_segments": len(segments),
        "n_polygons": shapes.count("polygon"),
        "n_linestrings": shapes.count("linestring"),
        "seconds": elapsed,
        "collided": collided,
        "distance": distance,
        "beam_layout": beam_layout,
    }


# -- a stand-in scene for development ------------------------------------------------------------------------


def quick_indoor_scene() -> tuple[np.ndarray, np.ndarray]:
    """A 20 x 20 m room for trying the peer out: ``(segments (200, 4), start_pose (3,))``.

    An outer wall of four 0.1 m thick solid strips (16 segments), seven partition walls and 39 desks or
    pillars on a jittered grid (184 segments), all counter-clockwise :func:`solid_outline` rectangles.
    The start pose is in free space facing +x. A stand-in until the benchmark passes the real course.
    """
    t = 0.1
    boxes = [(0, 0, 20, t), (0, 20 - t, 20, 20), (0, t, t, 20 - t), (20 - t, t, 20, 20 - t)]
    # seven partition walls (thin long boxes) splitting the room into bays, each leaving a doorway
    boxes += [(5.0, t, 5.15, 7.0), (5.0, 9.0, 5.15, 13.0), (10.0, 4.0, 10.15, 16.0),
              (15.0, 7.0, 15.15, 20 - t), (10.15, 12.0, 13.0, 12.15), (t, 15.0, 3.0, 15.15),
              (16.5, 3.2, 19.0, 3.35)]
    # desks / pillars (0.6 x 0.4 m) on a jittered grid, clear of the partitions and the start, up to 50 boxes
    rng = np.random.default_rng(7)
    xs, ys = np.arange(1.5, 19.0, 2.0), np.arange(1.6, 19.0, 3.3)
    for x in xs:
        for y in ys:
            if len(boxes) >= 50:
                break
            x0, y0 = x + rng.uniform(-0.2, 0.2), y + rng.uniform(-0.2, 0.2)
            box = (x0, y0, x0 + 0.6, y0 + 0.4)
            if any(x0 - 0.5 < b[2] and box[2] + 0.5 > b[0] and y0 - 0.5 < b[3] and box[3] + 0.5 > b[1]
                   for b in boxes[4:11]):
                continue
            if abs(x0 - 2.5) < 1.2 and abs(y0 - 10.0) < 1.2:
                continue
            boxes.append(box)
    segments = np.vstack([solid_outline(rectangle(*b)) for b in boxes])
    return segments, np.array([2.5, 10.0, 0.0])
