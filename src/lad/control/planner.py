"""Global planning: a cost-to-go field per goal, descended and smoothed into a path from any pose.

Goals of a course are fixed, so :class:`Planner` computes one :class:`GoalField` per goal (a Dijkstra
wavefront over the inflated costmap, see :mod:`lad.control.wavefront`) and caches it; a plan from wherever
the wheelchair is then costs a walk down the field plus a shortcutting pass, well under a millisecond. That
is what makes "replan about once per second from where the wheelchair is" (thesis §5.1) cheap; a
:class:`Replanner` keeps that rhythm per wheelchair.

The path is a polyline ``(K, 2)`` [m] in the map frame: ``path[0]`` is the pose's position, ``path[-1]`` is
exactly the goal's position, and consecutive points are at most ``waypoint_spacing`` apart. The plan is for
base_link's origin; the footprint enters through the costmap's inscribed radius and inflation.

Example:
    >>> from lad.world.catalogue import get_course
    >>> course = get_course("test")
    >>> planner = Planner(course.grid, [[-0.3, -0.34], [0.8, -0.34], [0.8, 0.34], [-0.3, 0.34]])
    >>> path = planner.plan(course.goals[1].as_array(), course.goals[2].as_array())
    >>> path.shape[1], bool(np.allclose(path[-1], [course.goals[2].x, course.goals[2].y]))
    (2, True)
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from lad.control.costmap import INSCRIBED, LETHAL, Costmap, CostmapConfig, build_costmap
from lad.control.path_geometry import (
    closest_point_on_path,
    cumulative_length,
    distance_to_path,
    path_length,
    point_along_path,
    resample_kernel,
    resample_path,
)
from lad.control.wavefront import cost_to_go, descend, shortcut
from lad.core.errors import ConfigError, LadError
from lad.core.types import Pose2D
from lad.world.grid import OccupancyGrid, grid_to_map_kernel, map_to_grid_kernel

__all__ = [
    "GoalField", "NoPathError", "Planner", "PlannerConfig", "Replanner", "closest_point_on_path",
    "cumulative_length", "distance_to_path", "path_length", "point_along_path", "resample_path",
]


class NoPathError(LadError):
    """No path exists: the pose is off the map or walled in, or the goal cannot be reached from it.

    Attributes:
        pose: ``(3,)`` the pose planned from (None when only the goal was involved).
        goal: ``(3,)`` the goal.
        reason: one phrase saying why.
    """

    def __init__(self, pose, goal, reason: str):
        self.pose = None if pose is None else np.asarray(pose, dtype=np.float64).copy()
        self.goal = np.asarray(goal, dtype=np.float64).copy()
        self.reason = reason
        start = "" if self.pose is None else f" from ({self.pose[0]:.3f}, {self.pose[1]:.3f})"
        super().__init__(f"no path{start} to the goal ({self.goal[0]:.3f}, {self.goal[1]:.3f}): {reason}")


@dataclass(frozen=True, kw_only=True)
class PlannerConfig:
    """Settings of :class:`Planner`.

    Attributes:
        costmap: obstacle inflation (the inscribed radius makes cells untraversable).
        cost_weight: a cell of cost 252 makes a step ``1 + cost_weight`` times as expensive as in free space;
            higher values keep paths further from obstacles, 0 gives shortest paths.
        waypoint_spacing: [m] largest distance between consecutive path points.
        start_tolerance: [m] when the pose's cell is untraversable (the chair close to a wall), the plan
            starts from the nearest reachable traversable cell centre within this distance.
        shortcut_tolerance: a shortcut may cost this fraction more than the stretch of path it replaces.
        shortcut_patience: [cells] how far past the last acceptable shortcut end the search keeps looking.
        max_cached_fields: goal fields kept (least recently used dropped first); a course has ~10-20 goals.
        max_cached_megabytes: [MB] and no more fields than fit in this (a field is 8 bytes a cell: 32 MB on a
            2,000 x 2,000 map, where the cache then holds 2; 1.3 MB on the 20 m test course: 50).
    """

    costmap: CostmapConfig = field(default_factory=CostmapConfig)
    cost_weight: float = 1.0
    waypoint_spacing: float = 0.1  # [m]
    start_tolerance: float = 0.3  # [m]
    shortcut_tolerance: float = 0.0
    shortcut_patience: int = 10  # [cells]
    max_cached_fields: int = 64
    max_cached_megabytes: float = 64.0  # [MB]

    def __post_init__(self) -> None:
        if not isinstance(self.costmap, CostmapConfig):
            raise ConfigError("PlannerConfig", "costmap", self.costmap, "a CostmapConfig")
        checks = (("cost_weight", self.cost_weight >= 0.0, "a weight >= 0"),
                  ("waypoint_spacing", self.waypoint_spacing > 0.0, "a positive distance in metres"),
                  ("start_tolerance", self.start_tolerance >= 0.0, "a distance >= 0 in metres"),
                  ("shortcut_tolerance", self.shortcut_tolerance >= 0.0, "a fraction >= 0"),
                  ("max_cached_megabytes", self.max_cached_megabytes > 0.0, "a positive size in megabytes"))
        for name, ok, expected in checks:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise ConfigError("PlannerConfig", name, value, expected)
        for name in ("shortcut_patience", "max_cached_fields"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (0 if name[0] == "s" else 1):
                raise ConfigError("PlannerConfig", name, value, "a non-negative integer" if name[0] == "s"
                                  else "a positive integer")


@dataclass(frozen=True, eq=False)
class GoalField:
    """The cost-to-go to one goal cell over a costmap (read-only).

    Attributes:
        values: ``(H, W)`` float64 [m-equivalent] cost-to-go from each cell to the goal cell, inf where the goal
            cannot be reached.
        goal_cell: ``(row, col)`` of the goal.
        costmap: the costmap it was computed on.
        cost_weight: the weight of the cell costs in the step cost.
    """

    values: np.ndarray  # (H, W) float64
    goal_cell: tuple[int, int]
    costmap: Costmap
    cost_weight: float

    def __post_init__(self) -> None:
        self.values.setflags(write=False)

    def cost_to_go(self, points_map: np.ndarray) -> np.ndarray:
        """Cost-to-go [m-equivalent] of the cells under map-frame points ``(N, 2)``, ``(N,)``; inf off the grid."""
        rows, cols, inside = self.costmap.grid.cell_of(points_map)
        return np.where(inside, self.values[rows, cols], np.inf)

    @property
    def reachable(self) -> np.ndarray:
        """Boolean ``(H, W)``: cells from which the goal can be reached."""
        return np.isfinite(self.values)


_FLOAT64 = np.dtype(np.float64)  # a dtype object: numpy converts a type to one on every call


def _xy(pose) -> np.ndarray:
    """The position ``(2,)`` [m] of a pose ``(3,)`` or point ``(2,)`` (a copy), checked finite."""
    a = pose.as_array() if isinstance(pose, Pose2D) else np.asarray(pose, dtype=_FLOAT64).ravel()
    if a.shape[0] not in (2, 3) or not (math.isfinite(a[0]) and math.isfinite(a[1])):
        raise ConfigError("Planner", "pose", a.tolist(), "a finite pose [x, y, yaw] (or point [x, y]) in metres")
    return a[:2].copy()


@nb.njit(cache=True)
def _finish_plan(values, costs, goal_row, goal_col, start_row, start_col, ends_g, ends_xy, resolution, weight,
                 tolerance, patience, frame, spacing):
    """The rest of :meth:`Planner.plan` once the start cell is known, in one kernel: descend the field from
    ``(start_row, start_col)``, the polyline from the pose through the cells' centres to the goal (grid
    coordinates ``ends_g (2, 2)`` of the pose and the goal), shortcut it, back to the map frame (``frame``:
    origin x, y, cos and sin of its yaw), resample at ``spacing`` [m] and put exactly ``ends_xy (2, 2)`` at its
    ends. The same arithmetic as the numpy steps it replaces; an empty array when the descent stops short of
    the goal cell (an inconsistent field: a bug)."""
    cells = descend(values, costs, goal_row, goal_col, start_row, start_col, resolution, weight)  # (K, 2) row, col
    k = cells.shape[0]
    if cells[k - 1, 0] != goal_row or cells[k - 1, 1] != goal_col:
        return np.empty((0, 2))
    raw = np.empty((k + 2, 2))  # (col, row) [cells]
    raw[0, 0], raw[0, 1] = ends_g[0, 0], ends_g[0, 1]
    for i in range(k):
        raw[i + 1, 0] = float(cells[i, 1]) + 0.5
        raw[i + 1, 1] = float(cells[i, 0]) + 0.5
    raw[k + 1, 0], raw[k + 1, 1] = ends_g[1, 0], ends_g[1, 1]
    w = costs.shape[1]
    own = int(math.floor(ends_g[0, 1])) * w + int(math.floor(ends_g[0, 0]))
    kept = shortcut(raw, costs, resolution, weight, own, goal_row * w + goal_col, tolerance, patience)
    points = grid_to_map_kernel(kept, frame[0], frame[1], frame[2], frame[3], resolution)
    path = resample_kernel(points, spacing) if points.shape[0] >= 2 else points.copy()
    n = path.shape[0]
    path[0, 0], path[0, 1] = ends_xy[0, 0], ends_xy[0, 1]
    path[n - 1, 0], path[n - 1, 1] = ends_xy[1, 0], ends_xy[1, 1]
    return path


class Planner:
    """Plans paths on one map for one footprint, caching a cost-to-go field per goal.

    Args:
        grid: the occupancy grid (e.g. ``course.grid``).
        footprint: ``(M, 2)`` [m] the robot's outline in base_link (e.g. ``spec.footprint``).
        config: planner settings.

    Not thread-safe (the cache is a plain dict); give each thread its own planner.
    """

    def __init__(self, grid: OccupancyGrid, footprint, config: PlannerConfig | None = None):
        self.config = config if config is not None else PlannerConfig()
        self.grid = grid
        self.costmap = build_costmap(grid, footprint, self.config.costmap)
        self._costs = np.ascontiguousarray(self.costmap.costs)
        self._fields: OrderedDict[tuple[int, int], GoalField] = OrderedDict()
        self._cell_of_goal: dict[tuple[float, float], tuple[int, int]] = {}  # a course's few goals, looked up once
        origin = grid.origin
        # The frame as grid.map_to_grid and grid_to_map compute it (numpy's cos and sin of the origin's yaw).
        self._frame = np.array([origin.x, origin.y, np.cos(origin.yaw), np.sin(origin.yaw)], dtype=np.float64)

    # -- fields ------------------------------------------------------------------------------------------
    def goal_field(self, goal) -> GoalField:
        """The (cached) cost-to-go field of the goal ``(3,)`` or ``(2,)``, keyed by the goal's cell.

        Raises:
            NoPathError: the goal is off the map or on an obstacle, or has no traversable neighbour.
        """
        return self._goal_field(_xy(goal))

    def _goal_field(self, goal_xy: np.ndarray) -> GoalField:
        """:meth:`goal_field` of a position ``(2,)`` already checked by :func:`_xy`."""
        key = self._cell_of_goal.get((goal_xy[0], goal_xy[1]))
        if key is None:
            rows, cols, inside = self.grid.cell_of(goal_xy[None])
            if not inside[0]:
                raise NoPathError(None, goal_xy, "the goal is outside the map")
            key = (int(rows[0]), int(cols[0]))
            if len(self._cell_of_goal) < 4 * self.config.max_cached_fields:
                self._cell_of_goal[(goal_xy[0], goal_xy[1])] = key
        cached = self._fields.get(key)
        if cached is not None:
            self._fields.move_to_end(key)
            return cached
        if self._costs[key] >= LETHAL:
            raise NoPathError(None, goal_xy, "the goal is on an obstacle (or an unknown cell)")
        values = cost_to_go(self._costs, key[0], key[1], self.grid.resolution, self.config.cost_weight)
        if np.count_nonzero(np.isfinite(values)) <= 1 and self._costs[key] >= INSCRIBED:
            raise NoPathError(None, goal_xy, "the goal is too close to obstacles for the footprint")
        goal_field = GoalField(values, key, self.costmap, self.config.cost_weight)
        self._fields[key] = goal_field
        while len(self._fields) > self.field_capacity:
            self._fields.popitem(last=False)
        return goal_field

    @property
    def field_capacity(self) -> int:
        """How many goal fields the cache keeps: ``max_cached_fields``, fewer where they would take more than
        ``max_cached_megabytes`` (at least one)."""
        per_field = 8.0 * self.grid.shape[0] * self.grid.shape[1] / 1e6  # [MB] float64 values
        return max(1, min(self.config.max_cached_fields, int(self.config.max_cached_megabytes // per_field)))

    def precompute(self, goals) -> None:
        """Compute and cache the fields of goals ``(G, 3)`` (e.g. ``course.goal_array()``) up front, as many as
        the cache keeps (:attr:`field_capacity`; the others are computed when first asked for)."""
        for goal in np.atleast_2d(np.asarray(goals, dtype=np.float64))[:self.field_capacity]:
            self.goal_field(goal)

    # -- plans -------------------------------------------------------------------------------------------
    def plan(self, pose, goal) -> np.ndarray:
        """A path ``(K, 2)`` [m], map frame, from the pose's position to exactly the goal's position.

        Args:
            pose: ``(3,)`` ``[x, y, yaw]`` (or a Pose2D) of base_link in the map frame; yaw is not used.
            goal: ``(3,)`` the goal pose; its yaw is not used either.

        Returns:
            float64 ``(K, 2)``, ``K >= 2``, consecutive points at most ``waypoint_spacing`` apart.

        Raises:
            NoPathError: the pose is off the map, walled in (no reachable traversable cell within
                ``start_tolerance``), or cannot reach the goal.
        """
        start_xy, goal_xy = _xy(pose), _xy(goal)
        goal_field = self._goal_field(goal_xy)
        grid, frame = self.grid, self._frame
        ends_xy = np.empty((2, 2))
        ends_xy[0], ends_xy[1] = start_xy, goal_xy
        # (col, row) of the start and the goal
        ends_g = map_to_grid_kernel(ends_xy, frame[0], frame[1], frame[2], frame[3], float(grid.resolution))
        start_cell = self._start_cell(start_xy, ends_g[0], goal_xy, goal_field)
        gr, gc = goal_field.goal_cell
        path = _finish_plan(goal_field.values, self._costs, gr, gc, start_cell[0], start_cell[1], ends_g, ends_xy,
                            float(grid.resolution), float(self.config.cost_weight),
                            float(self.config.shortcut_tolerance), int(self.config.shortcut_patience), frame,
                            float(self.config.waypoint_spacing))
        if len(path) == 0:  # a bug, not bad input: the field is inconsistent
            raise RuntimeError(f"the descent from cell {start_cell} stopped short of the goal cell "
                               f"{goal_field.goal_cell}")
        return path

    def plan_batch(self, poses, goals) -> list[np.ndarray]:
        """Plans for poses ``(B, 3)`` to goals ``(B, 3)`` (row by row); raises at the first :class:`NoPathError`."""
        poses = np.atleast_2d(np.asarray(poses, dtype=np.float64))
        goals = np.atleast_2d(np.asarray(goals, dtype=np.float64))
        if len(poses) != len(goals):
            raise ConfigError("Planner.plan_batch", "goals", goals.shape, f"one goal per pose, ({len(poses)}, 3)")
        return [self.plan(p, g) for p, g in zip(poses, goals, strict=True)]

    def _start_cell(self, start_xy: np.ndarray, start_g: np.ndarray, goal_xy: np.ndarray,
                    goal_field: GoalField) -> tuple[int, int]:
        """The cell the descent starts from: the pose's own, or the nearest reachable traversable one."""
        values = goal_field.values
        h, w = values.shape
        col, row = int(math.floor(start_g[0])), int(math.floor(start_g[1]))
        if not (0 <= row < h and 0 <= col < w):
            raise NoPathError(start_xy, goal_xy, "the pose is outside the map")
        if self._costs[row, col] < INSCRIBED or goal_field.goal_cell == (row, col):
            if not math.isfinite(values[row, col]):
                raise NoPathError(start_xy, goal_xy, "the goal cannot be reached from the pose")
            return row, col
        reach = int(math.ceil(self.config.start_tolerance / self.grid.resolution)) + 1
        r0, r1, c0, c1 = max(row - reach, 0), min(row + reach + 1, h), max(col - reach, 0), min(col + reach + 1, w)
        rr, cc = np.mgrid[r0:r1, c0:c1]
        gap = np.hypot(cc + 0.5 - start_g[0], rr + 0.5 - start_g[1]) * self.grid.resolution  # [m]
        window = values[r0:r1, c0:c1]
        ok = (self._costs[r0:r1, c0:c1] < INSCRIBED) & np.isfinite(window)
        # Within one cell of the pose's cell counts as a neighbour whatever the tolerance.
        ok &= gap <= max(self.config.start_tolerance, math.sqrt(2.0) * self.grid.resolution) + 1e-9
        if not ok.any():
            blocked = ((self._costs[r0:r1, c0:c1] < INSCRIBED) & (gap <= self.config.start_tolerance)).any()
            reason = ("the goal cannot be reached from the pose" if blocked else
                      f"the pose is walled in: no traversable cell within {self.config.start_tolerance} m")
            raise NoPathError(start_xy, goal_xy, reason)
        order = np.lexsort((window[ok], gap[ok]))
        return int(rr[ok][order[0]]), int(cc[ok][order[0]])


class Replanner:
    """Keeps one wheelchair's plan fresh: replans every ``period`` [s] from where it is, or when the goal changes.

    One instance per wheelchair (it holds that wheelchair's last plan); the :class:`Planner` and its cached
    fields are shared. Typical use inside a 10 Hz loop::

        replanner = Replanner(planner, period=1.0)
        path = replanner.update(time, pose, goal)   # cheap between replans: returns the held path

    When a replan fails (the chair pushed somewhere the planner calls walled in) the previous path to the
    same goal is kept and :attr:`failed_replans` counts the failure; with no previous path the
    :class:`NoPathError` propagates.

    Args:
        planner: the shared planner.
        period: [s] between replans (thesis: about once a second).
    """

    def __init__(self, planner: Planner, period: float = 1.0):
        if not (math.isfinite(period) and period >= 0.0):
            raise ConfigError("Replanner", "period", period, "a time >= 0 in seconds")
        self.planner = planner
        self.period = float(period)
        self.path: np.ndarray | None = None  # (K, 2) [m] the current plan
        self.goal: np.ndarray | None = None  # (2,) [m] the goal it leads to
        self.last_time = -math.inf  # [s] when it was planned
        self.failed_replans = 0

    def due(self, time: float, goal=None) -> bool:
        """Whether a replan is due at ``time`` [s]: the period has passed, there is no plan, or ``goal`` changed."""
        if self.path is None or time - self.last_time >= self.period - 1e-9:
            return True
        if goal is None:
            return False
        # Plain float comparisons: this runs every tick for every wheelchair.
        x, y = self.goal.tolist()
        return abs(float(goal[0]) - x) > 1e-9 or abs(float(goal[1]) - y) > 1e-9

    def update(self, time: float, pose, goal) -> np.ndarray:
        """The current path ``(K, 2)``, replanned from ``pose`` first if :meth:`due`."""
        if not self.due(time, goal):
            return self.path  # type: ignore[return-value]
        goal_xy = _xy(goal)
        # np.allclose(goal_xy, self.goal, atol=1e-9) in plain floats.
        same_goal = False
        if self.goal is not None:
            (x, y), (old_x, old_y) = goal_xy.tolist(), self.goal.tolist()
            same_goal = abs(x - old_x) <= 1e-9 + 1e-5 * abs(old_x) and abs(y - old_y) <= 1e-9 + 1e-5 * abs(old_y)
        try:
            self.path = self.planner.plan(pose, goal_xy)
        except NoPathError:
            if self.path is None or not same_goal:
                raise
            self.failed_replans += 1
        self.goal = goal_xy
        self.last_time = float(time)
        return self.path

    def reset(self) -> None:
        """Forget the plan (e.g. after the instructor moved the wheelchair): the next update replans."""
        self.path, self.goal, self.last_time = None, None, -math.inf
