"""Can a wheelchair's footprint drive from every goal of a course to every other one?

The wheelchair is a polygon that translates and rotates in place, so its configurations are ``(x, y, yaw)``.
:class:`ConfigurationSpace` samples them on the grid's cells and on ``n_headings`` evenly spaced headings
(``theta_k = k * 2 pi / K``, a multiple of 4 so that the axis directions are exact):

* layer ``2k`` holds the cells where the footprint at heading ``theta_k`` is free;
* layer ``2k + 1`` holds the cells where it is free for *every* heading in ``[theta_k, theta_k+1]``, i.e. where
  it may rotate in place from one heading to the next.

Each layer is the grid's obstacle mask correlated (by FFT) with the footprint rasterised at that heading, so a
cell is marked free only when the footprint placed *anywhere in the cell* misses every obstacle cell: the
rasterised footprint is the Minkowski sum of the (swept) polygon with a square of one cell's half-width on each
side, tested exactly in the L-infinity norm. Moving to a 4-neighbour cell within a layer, and between a heading
layer and its rotation layers (wrapping from the last heading to the first), are then all collision-free
motions, and a union-find over the runs of free cells along each row gives the connected components. A
differential drive that can turn in place reaches every configuration of its component (it is small-time
locally controllable), so goals in one component are mutually reachable. Unknown cells and everything beyond
the grid count as obstacles.

The check is conservative: it may call a passage blocked that a perfect driver could just squeeze through
(by at most about one cell on each side), never the reverse.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numba as nb
import numpy as np
from scipy import fft

from lad.core.errors import ConfigError, UnreachableGoalError
from lad.core.geometry import points_in_polygon, polygon_area
from lad.core.types import Pose2D
from lad.world.grid import FREE, OccupancyGrid

DEFAULT_HEADINGS = 32
_MAX_SWEEP_STEP = math.radians(0.5)  # [rad] between sampled headings of a swept footprint


def linf_distance_to_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """L-infinity (Chebyshev) distance [m] from points ``(N, 2)`` to a filled polygon ``(M, 2)``; 0 inside.

    ``d <= r`` exactly when the axis-aligned square of half-width ``r`` centred on the point meets the polygon.
    """
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    a = polygon  # (M, 2) segment starts
    e = np.roll(polygon, -1, axis=0) - polygon  # (M, 2)
    u = a[None, :, 0] - points[:, 0:1]  # (N, M): start minus point
    v = a[None, :, 1] - points[:, 1:2]
    ex, ey = e[None, :, 0], e[None, :, 1]
    # f(t) = max(|u + t ex|, |v + t ey|) is convex and piecewise linear in t: its minimum over [0, 1] lies at
    # an end or at a breakpoint (one term crosses zero, or the two terms are equal in size).
    with np.errstate(divide="ignore", invalid="ignore"):
        candidates = [np.zeros_like(u), np.ones_like(u), -u / ex, -v / ey, (v - u) / (ex - ey),
                      (-v - u) / (ex + ey)]
    best = np.full(u.shape, np.inf)
    for t in candidates:
        t = np.clip(np.nan_to_num(t, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
        best = np.minimum(best, np.maximum(np.abs(u + t * ex), np.abs(v + t * ey)))
    distance = best.min(axis=1)
    return np.where(points_in_polygon(points, polygon), 0.0, distance)


def _sweep_angles(a0: float, a1: float) -> tuple[np.ndarray, float]:
    """Sampled headings covering ``[a0, a1]`` [rad] and half their spacing [rad]."""
    n = max(1, math.ceil(abs(a1 - a0) / _MAX_SWEEP_STEP))
    return np.linspace(a0, a1, n + 1), 0.5 * abs(a1 - a0) / n


@nb.njit(cache=True)
def _sweep_hits(points: np.ndarray, polygon: np.ndarray, angles: np.ndarray, slack: float) -> np.ndarray:
    """For each point ``(P, 2)``: is it within L-inf ``slack`` of the polygon turned by some sampled angle?"""
    n_points, m = points.shape[0], polygon.shape[0]
    out = np.zeros(n_points, dtype=np.bool_)
    placed = np.empty((m, 2))
    for angle in angles:
        c, s = np.cos(angle), np.sin(angle)
        for i in range(m):
            placed[i, 0] = c * polygon[i, 0] - s * polygon[i, 1]
            placed[i, 1] = s * polygon[i, 0] + c * polygon[i, 1]
        for p in range(n_points):
            if out[p]:
                continue
            px, py = points[p, 0], points[p, 1]
            inside = False
            best = np.inf
            for i in range(m):
                ax, ay = placed[i, 0], placed[i, 1]
                bx, by = placed[(i + 1) % m, 0], placed[(i + 1) % m, 1]
                if (ay > py) != (by > py) and px < ax + (py - ay) * (bx - ax) / (by - ay):
                    inside = not inside
                best = min(best, _linf_point_segment(px, py, ax, ay, bx, by))
            out[p] = inside or best <= slack
    return out


@nb.njit(cache=True, inline="always")
def _linf_point_segment(px, py, ax, ay, bx, by) -> float:
    """L-infinity distance [m] from a point to a segment (see :func:`linf_distance_to_polygon`)."""
    u, v, ex, ey = ax - px, ay - py, bx - ax, by - ay
    best = np.inf
    for k in range(6):
        if k == 0:
            t = 0.0
        elif k == 1:
            t = 1.0
        elif k == 2:
            t = -u / ex if ex != 0.0 else 0.0
        elif k == 3:
            t = -v / ey if ey != 0.0 else 0.0
        elif k == 4:
            t = (v - u) / (ex - ey) if ex != ey else 0.0
        else:
            t = (-v - u) / (ex + ey) if ex != -ey else 0.0
        t = min(max(t, 0.0), 1.0)
        best = min(best, max(abs(u + t * ex), abs(v + t * ey)))
    return best


def footprint_kernel(footprint: np.ndarray, a0: float, a1: float, resolution: float) -> np.ndarray:
    """Cells hit by the footprint swept from heading ``a0`` to ``a1`` [rad], dilated by one cell half-width.

    Returns a boolean ``(2R + 1, 2R + 1)`` array indexed ``[R + d_row, R + d_col]``: offset ``(d_col, d_row)``
    [cells] is set when an obstacle cell at that offset from a cell's centre can touch the footprint placed
    anywhere in that cell with any heading in ``[a0, a1]`` (grid-frame angles). The cells are squares in the
    grid frame, so the footprint is turned, not the offsets.
    """
    reach = float(np.max(np.hypot(footprint[:, 0], footprint[:, 1])))
    radius = int(math.ceil(reach / resolution)) + 2
    offsets = np.arange(-radius, radius + 1) * resolution
    dx, dy = np.meshgrid(offsets, offsets)  # (2R+1, 2R+1), rows are d_row
    points = np.stack([dx.ravel(), dy.ravel()], axis=1)  # (P, 2) [m]
    angles, half_step = _sweep_angles(a0, a1)
    # Between two sampled headings no footprint point moves farther than reach * half_step.
    slack = resolution + reach * half_step + 1e-12
    return _sweep_hits(points, footprint, angles, slack).reshape(dx.shape)


def _correlated_layers(mask: np.ndarray, kernels: list[np.ndarray]):
    """Yield ``out[r, c] = any(kernel[R + i, R + k] and mask[r + i, c + k])`` ``(H, W)`` bool for each kernel in
    turn (beyond the mask is True): one layer in memory at a time."""
    h, w = mask.shape
    radius = kernels[0].shape[0] // 2
    padded = np.pad(mask.astype(np.float64), radius, constant_values=1.0)  # (H + 2R, W + 2R)
    shape = (fft.next_fast_len(h + 4 * radius, real=True), fft.next_fast_len(w + 4 * radius, real=True))
    spectrum = fft.rfft2(padded, shape)
    del padded
    for kernel in kernels:
        # Correlation is convolution with the flipped kernel; the 'valid' part starts at 2R.
        full = fft.irfft2(spectrum * fft.rfft2(kernel[::-1, ::-1].astype(np.float64), shape), shape)
        yield full[2 * radius:2 * radius + h, 2 * radius:2 * radius + w] > 0.5
        del full


@nb.njit(cache=True)
def _row_runs(free: np.ndarray, counts: np.ndarray, begins: np.ndarray, ends: np.ndarray, n: int) -> int:
    """Append the runs of free cells of every row of ``free (H, W)`` to ``begins``/``ends`` from entry ``n``
    (columns ``[begin, end)``), the count of each row to ``counts (H,)``; returns the new ``n``."""
    h, w = free.shape
    for r in range(h):
        first = n
        c = 0
        while c < w:
            if free[r, c]:
                b = c
                while c < w and free[r, c]:
                    c += 1
                begins[n] = b
                ends[n] = c
                n += 1
            else:
                c += 1
        counts[r] = n - first
    return n


@nb.njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@nb.njit(cache=True)
def _join_rows(parent, begins, ends, a0, a1, b0, b1):
    """Join every run of ``a0:a1`` with the runs of ``b0:b1`` (both sorted by column) it shares a column with."""
    j = b0
    for i in range(a0, a1):
        while j < b1 and ends[j] <= begins[i]:
            j += 1
        k = j
        while k < b1 and begins[k] < ends[i]:
            ri, rk = _find(parent, i), _find(parent, k)
            if ri != rk:
                parent[max(ri, rk)] = min(ri, rk)
            k += 1


@nb.njit(cache=True)
def _label_runs(row_starts, begins, ends, n_layers, h):
    """Components of the runs: 4-neighbours within a layer, the same cell in neighbouring layers (the last
    layer's neighbour is the first). Returns each run's component ``(R,)`` (1.., numbered in run order) and
    their count."""
    n = begins.shape[0]
    parent = np.arange(n)
    for layer in range(n_layers):
        for r in range(h):
            row = layer * h + r
            a0, a1 = row_starts[row], row_starts[row + 1]
            if r > 0:
                _join_rows(parent, begins, ends, a0, a1, row_starts[row - 1], row_starts[row])
            if layer > 0:
                _join_rows(parent, begins, ends, a0, a1, row_starts[row - h], row_starts[row - h + 1])
            if layer == n_layers - 1 and n_layers > 1:
                _join_rows(parent, begins, ends, a0, a1, row_starts[r], row_starts[r + 1])
    component = np.zeros(n, dtype=np.int32)
    label = np.zeros(n, dtype=np.int32)
    count = 0
    for i in range(n):
        root = _find(parent, i)
        if label[root] == 0:
            count += 1
            label[root] = count
        component[i] = label[root]
    return component, count


@nb.njit(cache=True)
def _run_component(row_starts, begins, ends, component, row, col) -> int:
    """The component of cell ``col`` of row ``row`` (layer-major) from its runs; 0 when not free."""
    lo, hi = row_starts[row], row_starts[row + 1]
    while lo < hi:  # the first run ending after col
        mid = (lo + hi) // 2
        if ends[mid] <= col:
            lo = mid + 1
        else:
            hi = mid
    if lo < row_starts[row + 1] and begins[lo] <= col:
        return component[lo]
    return 0


@nb.njit(cache=True)
def _run_components(row_starts, begins, ends, component, rows, cols):
    """:func:`_run_component` of every ``(rows[i], cols[i])`` (layer-major rows): ``(N,)`` int64."""
    out = np.empty(rows.shape[0], dtype=np.int64)
    for i in range(rows.shape[0]):
        out[i] = _run_component(row_starts, begins, ends, component, rows[i], cols[i])
    return out


def _coarsen(obstacle: np.ndarray, factor: int) -> np.ndarray:
    """Max-pool a boolean mask by ``factor`` (a coarse cell is an obstacle if any fine cell is)."""
    h, w = obstacle.shape
    hc, wc = -(-h // factor), -(-w // factor)
    padded = np.ones((hc * factor, wc * factor), dtype=bool)
    padded[:h, :w] = obstacle
    return padded.reshape(hc, factor, wc, factor).any(axis=(1, 3))


def _as_footprint(footprint) -> np.ndarray:
    poly = np.asarray(footprint, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3 or not np.isfinite(poly).all():
        raise ConfigError("footprint", "polygon", poly.shape, "an (M, 2) array of M >= 3 finite vertices [m]")
    if abs(polygon_area(poly)) <= 0.0:
        raise ConfigError("footprint", "polygon", poly.tolist(), "a polygon with non-zero area")
    return poly


def _as_pose(pose) -> Pose2D:
    return pose if isinstance(pose, Pose2D) else Pose2D.from_array(pose)


class _Runs(NamedTuple):
    """The free configurations as runs along the rows of every layer, with their components."""

    row_starts: np.ndarray  # (2K * H + 1,) int64: row (layer * H + r) holds runs row_starts[row]:row_starts[row + 1]
    begins: np.ndarray  # (R,) int32 first free column of each run
    ends: np.ndarray  # (R,) int32 one past its last
    component: np.ndarray  # (R,) int32 component 1..n
    n_components: int


@dataclass(frozen=True, eq=False)
class ConfigurationSpace:
    """Free configurations ``(x, y, heading)`` of a footprint on an occupancy grid, with their components.

    Build one with :meth:`build`. The layers (see the module docstring) are computed when first asked for, one
    at a time, and kept as runs of free cells along each row with the component of each run: memory grows
    with the outlines of the free space, not with layers x cells (a 2,000 x 2,000 grid's 64 layers as
    arrays, with their labels, took over a gigabyte). A space only asked whether poses collide (the
    instructor's) never computes them.
    """

    grid: OccupancyGrid  # the (possibly coarsened) grid the layers are sampled on
    footprint: np.ndarray  # (M, 2) [m] in base_link
    n_headings: int

    @cached_property
    def _runs(self) -> _Runs:
        step = 2.0 * math.pi / self.n_headings
        yaw0 = self.grid.origin.yaw  # kernels are built in the grid frame
        kernels = []
        for k in range(self.n_headings):
            a = k * step - yaw0
            kernels.append(footprint_kernel(self.footprint, a, a, self.grid.resolution))
            kernels.append(footprint_kernel(self.footprint, a, a + step, self.grid.resolution))
        h, w = self.grid.shape
        counts = np.zeros(len(kernels) * h, dtype=np.int64)
        capacity = max(1024, h * 8)
        begins, ends, n = np.empty(capacity, np.int32), np.empty(capacity, np.int32), 0
        for j, blocked in enumerate(_correlated_layers(self.grid.occupancy != FREE, kernels)):
            free = ~blocked
            need = n + int(np.count_nonzero(free[:, 0]) + np.count_nonzero(free[:, 1:] & ~free[:, :-1]))
            if need > len(begins):
                capacity = max(need, 2 * len(begins))
                begins, ends = np.resize(begins, capacity), np.resize(ends, capacity)
            n = _row_runs(free, counts[j * h:(j + 1) * h], begins, ends, n)
        begins, ends = begins[:n].copy(), ends[:n].copy()
        row_starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        component, n_components = _label_runs(row_starts, begins, ends, len(kernels), h)
        return _Runs(row_starts, begins, ends, component, int(n_components))

    @property
    def free(self) -> np.ndarray:
        """``(2K, H, W)`` bool, the free configurations of every layer as one array (for small grids: it takes
        2K x H x W bytes)."""
        runs = self._runs
        h, w = self.grid.shape
        out = np.zeros((2 * self.n_headings, h, w), dtype=bool)
        flat = out.reshape(-1, w)
        rows = np.repeat(np.arange(len(runs.row_starts) - 1), np.diff(runs.row_starts))
        for row, b, e in zip(rows.tolist(), runs.begins.tolist(), runs.ends.tolist(), strict=True):
            flat[row, b:e] = True
        return out

    @property
    def n_components(self) -> int:
        """How many components the free configurations form."""
        return self._runs.n_components

    @classmethod
    def build(cls, grid: OccupancyGrid, footprint, *, n_headings: int = DEFAULT_HEADINGS,
              resolution: float | None = None) -> ConfigurationSpace:
        """Compute the free configurations of ``footprint`` ``(M, 2)`` [m] on ``grid``.

        Args:
            grid: the course's occupancy grid; unknown cells count as obstacles.
            footprint: the wheelchair's outline in base_link (x forward, y left) [m].
            n_headings: K, a positive multiple of 4 (16–32 is typical).
            resolution: [m] coarsen the grid to this cell size first (an integer multiple of the grid's,
                conservatively: a coarse cell is an obstacle if any of its cells is). ``None`` keeps the grid's.
        """
        poly = _as_footprint(footprint)
        if int(n_headings) != n_headings or n_headings < 4 or n_headings % 4:
            raise ConfigError("ConfigurationSpace", "n_headings", n_headings, "a positive multiple of 4")
        obstacle = grid.occupancy != FREE
        if resolution is not None and resolution > grid.resolution * (1 + 1e-9):
            factor = round(resolution / grid.resolution)
            if abs(factor * grid.resolution - resolution) > 1e-9 * resolution:
                raise ConfigError("ConfigurationSpace", "resolution", resolution,
                                  f"an integer multiple of the grid's {grid.resolution} m")
            obstacle = _coarsen(obstacle, factor)
            grid = OccupancyGrid(np.where(obstacle, 100, 0).astype(np.int8), factor * grid.resolution,
                                 grid.origin)
        return cls(grid=grid, footprint=poly, n_headings=int(n_headings))

    def component_at(self, layer: int, row: int, col: int) -> int:
        """Component of configuration ``(layer, row, col)``; 0 when it is in collision."""
        runs = self._runs
        return int(_run_component(runs.row_starts, runs.begins, runs.ends, runs.component,
                                  layer * self.grid.shape[0] + row, col))

    def components_at(self, layer: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """:meth:`component_at` of the cells ``rows (N,)``, ``cols (N,)`` of one layer: ``(N,)`` int64."""
        runs = self._runs
        rows = np.asarray(rows, dtype=np.int64) + layer * self.grid.shape[0]
        return _run_components(runs.row_starts, runs.begins, runs.ends, runs.component, rows,
                               np.asarray(cols, dtype=np.int64))

    # -- single poses -----------------------------------------------------------------------------------
    def _obstacle_centres_near(self, x: float, y: float) -> np.ndarray:
        """Map-frame centres ``(N, 2)`` of obstacle cells (and off-grid cells) near ``(x, y)``."""
        g = self.grid
        reach = float(np.max(np.hypot(self.footprint[:, 0], self.footprint[:, 1]))) + 2 * g.resolution
        (col, row), = g.map_to_grid([[x, y]])
        n = int(math.ceil(reach / g.resolution)) + 1
        cols = np.arange(math.floor(col) - n, math.floor(col) + n + 1)
        rows = np.arange(math.floor(row) - n, math.floor(row) + n + 1)
        cc, rr = np.meshgrid(cols, rows)
        h, w = g.shape
        inside = (cc >= 0) & (cc < w) & (rr >= 0) & (rr < h)
        blocked = ~inside
        blocked[inside] = g.occupancy[rr[inside], cc[inside]] != FREE
        centres = np.stack([cc[blocked] + 0.5, rr[blocked] + 0.5], axis=1)
        return g.grid_to_map(centres) if len(centres) else np.zeros((0, 2))

    def sweep_collides(self, x: float, y: float, yaw0: float, yaw1: float) -> bool:
        """True when the footprint at ``(x, y)`` [m] touches an obstacle cell for some yaw in [yaw0, yaw1]."""
        centres = self._obstacle_centres_near(x, y)
        if len(centres) == 0:
            return False
        yaw_grid = self.grid.origin.yaw
        local = self.grid.map_to_grid(centres) - self.grid.map_to_grid([[x, y]])  # (N, 2) [cells]
        local *= self.grid.resolution  # grid-frame offsets [m], where the cells are axis-aligned squares
        reach = float(np.max(np.hypot(self.footprint[:, 0], self.footprint[:, 1])))
        angles, half_step = _sweep_angles(yaw0 - yaw_grid, yaw1 - yaw_grid)
        slack = 0.5 * self.grid.resolution + reach * half_step + 1e-12
        return bool(_sweep_hits(local, self.footprint, angles, slack).any())

    def pose_collides(self, pose) -> bool:
        """True when the footprint at ``pose`` touches (or overlaps) an obstacle cell, or leaves the grid."""
        p = _as_pose(pose)
        return self.sweep_collides(p.x, p.y, p.yaw, p.yaw)

    def component_of(self, pose) -> int:
        """Label of the component ``pose`` connects to, or 0 when it cannot move or turn from there.

        The pose joins a component when the footprint may turn from its yaw to a neighbouring sampled
        heading without collision, and the configuration at that heading is free.
        """
        p = _as_pose(pose)
        rows, cols, inside = self.grid.cell_of([[p.x, p.y]])
        if not inside[0]:
            return 0
        r, c = int(rows[0]), int(cols[0])
        step = 2.0 * math.pi / self.n_headings
        yaw_grid = (p.yaw - self.grid.origin.yaw) % (2.0 * math.pi)  # [rad] in [0, 2 pi)
        k0 = min(int(math.floor(yaw_grid / step)), self.n_headings - 1)
        k1 = (k0 + 1) % self.n_headings
        label = self.component_at(2 * k0 + 1, r, c)
        if label:
            return label
        # The whole rotation layer is too tight; try turning exactly from this yaw to either heading.
        for k, target in ((k0, k0 * step), (k1, (k0 + 1) * step)):
            label = self.component_at(2 * k, r, c)
            if label and not self.sweep_collides(p.x, p.y, yaw_grid + self.grid.origin.yaw,
                                                 target + self.grid.origin.yaw):
                return label
        return 0

    # -- goals ------------------------------------------------------------------------------------------
    def check_goals(self, goals: Mapping[int, Pose2D], source, labels: Mapping[int, str] | None = None
                    ) -> dict[int, int]:
        """Raise :class:`UnreachableGoalError` unless every goal is free and all share one component.

        Args:
            goals: goal id -> pose in the map frame.
            source: the course (file) the goals belong to, quoted in the error.
            labels: optional goal id -> label, quoted in the error.

        Returns:
            goal id -> component label (all equal).
        """
        components = {}
        for gid in sorted(goals):
            pose = _as_pose(goals[gid])
            if self.pose_collides(pose):
                raise UnreachableGoalError(
                    source, _goal_field(gid, labels), _pose_list(pose),
                    "a pose where the whole footprint is on free cells",
                    "in collision: the wheelchair's footprint at this pose overlaps an obstacle or leaves the map")
            label = self.component_of(pose)
            if label == 0:
                raise UnreachableGoalError(
                    source, _goal_field(gid, labels), _pose_list(pose),
                    "a pose with room to move and turn (about one grid cell of clearance)",
                    "the footprint is free here but too close to obstacles to drive away")
            components[gid] = label
        if not components:
            return components
        counts: dict[int, int] = {}
        for label in components.values():
            counts[label] = counts.get(label, 0) + 1
        main = max(counts, key=lambda lab: (counts[lab], -min(g for g, v in components.items() if v == lab)))
        anchor = min(g for g, v in components.items() if v == main)
        for gid in sorted(components):
            if components[gid] != main:
                raise UnreachableGoalError(
                    source, _goal_field(gid, labels), _pose_list(_as_pose(goals[gid])),
                    f"a goal the wheelchair can drive to from goal {anchor}",
                    f"disconnected from goal {anchor}: no collision-free path for the footprint joins them "
                    f"(a doorway or passage on the way is too narrow)")
        return components


def _goal_field(gid: int, labels: Mapping[int, str] | None) -> str:
    label = (labels or {}).get(gid)
    return f"goals[{gid}]" + (f" ({label})" if label else "")


def _pose_list(pose: Pose2D) -> list[float]:
    return [round(pose.x, 4), round(pose.y, 4), round(pose.yaw, 4)]


def check_goals_reachable(course_or_grid, footprint, goals: Mapping[int, Pose2D] | None = None,
                          source=None, *, n_headings: int = DEFAULT_HEADINGS,
                          resolution: float | None = None) -> ConfigurationSpace:
    """Verify that a footprint can drive between all goals of a course (or of a grid).

    Args:
        course_or_grid: a :class:`lad.world.course.Course` (its grid, goals and name are used) or an
            :class:`OccupancyGrid` (then ``goals`` is required).
        footprint: the wheelchair's outline ``(M, 2)`` in base_link [m].
        goals: goal id -> pose [m, rad]; defaults to the course's goals.
        source: quoted in errors; defaults to the course's source file or name.
        n_headings: sampled headings K (a multiple of 4).
        resolution: [m] optional coarser cell size for the search (conservative).

    Returns:
        The configuration space, for further queries.

    Raises:
        UnreachableGoalError: a goal is in collision or cannot be reached from the others; the message names
            the goal, its pose and the reason.

    Example:
        >>> check_goals_reachable(course, spec.footprint)  # doctest: +SKIP
    """
    labels = None
    if isinstance(course_or_grid, OccupancyGrid):
        grid = course_or_grid
        if goals is None:
            raise ConfigError("check_goals_reachable", "goals", None, "goal poses when given a bare grid")
    else:
        grid = course_or_grid.grid
        labels = getattr(course_or_grid, "labels", None)
        goals = course_or_grid.goals if goals is None else goals
        source = source if source is not None else course_or_grid.source_name
    space = ConfigurationSpace.build(grid, footprint, n_headings=n_headings, resolution=resolution)
    space.check_goals(goals, source if source is not None else "course", labels)
    return space
