"""Goals for a bare map: N reachable, well-spread poses facing into free space, and two tracks through them.

:func:`place_goals` works on the map's configuration space for the wheelchair's footprint
(:class:`lad.world.reachability.ConfigurationSpace`), so every goal is a pose the footprint occupies without
collision and from which it can drive to every other goal:

1. **Candidates**: cells whose clearance (distance to the nearest non-free cell, unknown included) is at least
   ``clearance`` [m] — by default the footprint's circumscribed radius plus 0.15 m, room to turn on the spot.
   Cells a map's own thresholds count free but that are as grey as map_saver's unknown
   (:func:`lad.world.mapserver.grey_free_cells`, e.g. the outside of a building under nav2's
   ``free_thresh: 0.25``) are left out unless ``unknown_free``.
2. **One component**: the candidates whose pose lies in the configuration space's largest component (by
   candidate count): every goal can reach every other.
3. **Spread**: farthest-point sampling — the first goal at the most open candidate, each next one the candidate
   farthest (straight-line) from the goals so far, at least ``min_spacing`` [m] from all of them.
4. **Heading**: the direction of the longest free ray from the goal (16 directions, up to 6 m): the chair faces
   into the room, the way it will drive off. A heading whose pose collides or leaves the component is skipped.

Track 1 visits every goal in nearest-neighbour order from goal 1 and returns to it; track 2 visits them in a
seeded random order (no goal twice in a row), so the legs differ.

Example:
    >>> course = place_goals(course_from_map("out/slam/map.yaml"), footprint, 8)  # doctest: +SKIP
"""

from __future__ import annotations

import math

import numpy as np

from lad.core.errors import CourseError
from lad.core.types import Pose2D
from lad.world.course import Course
from lad.world.grid import FREE, UNKNOWN, OccupancyGrid
from lad.world.reachability import ConfigurationSpace

N_DIRECTIONS = 16
RAY_REACH = 6.0  # [m] a longer free ray counts as this long
MAX_SPACE_CELLS = 1_000_000  # a larger map's configuration space is built on a coarser grid (conservatively)


def default_clearance(footprint: np.ndarray) -> float:
    """[m] the footprint's circumscribed radius plus 0.15 m: room to turn on the spot at a goal."""
    return float(np.max(np.hypot(footprint[:, 0], footprint[:, 1]))) + 0.15


def _free_ray_lengths(free: np.ndarray, grid: OccupancyGrid, row: int, col: int) -> np.ndarray:
    """[m] ``(N_DIRECTIONS,)`` free run from cell ``(row, col)`` along each direction (grid frame)."""
    h, w = free.shape
    steps = int(RAY_REACH / grid.resolution)
    out = np.empty(N_DIRECTIONS)
    for k in range(N_DIRECTIONS):
        a = 2.0 * math.pi * k / N_DIRECTIONS
        t = np.arange(1, steps + 1)
        rr = np.floor(row + 0.5 + t * math.sin(a)).astype(int)
        cc = np.floor(col + 0.5 + t * math.cos(a)).astype(int)
        inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        ok = inside.copy()
        ok[inside] = free[rr[inside], cc[inside]]
        blocked = np.flatnonzero(~ok)
        out[k] = (blocked[0] if len(blocked) else steps) * grid.resolution
    return out


def _tour(points: np.ndarray) -> list[int]:
    """Indices of ``points`` ``(N, 2)`` in nearest-neighbour order from index 0."""
    left = list(range(1, len(points)))
    order = [0]
    while left:
        last = points[order[-1]]
        nearest = min(left, key=lambda i: float(np.hypot(*(points[i] - last))))
        order.append(nearest)
        left.remove(nearest)
    return order


def place_goals(course: Course, footprint, count: int, *, clearance: float | None = None,
                min_spacing: float | None = None, unknown_free: bool = False, seed: int = 0,
                n_headings: int = 32, grey_free: np.ndarray | None = None, count_field: str = "--count") -> Course:
    """``course`` with ``count`` goals placed on its map and two tracks through them (its own goals dropped).

    Args:
        course: a course or a bare map (:func:`lad.world.course_yaml.course_from_map`).
        footprint: the wheelchair's outline ``(M, 2)`` [m] in base_link.
        count: goals to place (≥ 2).
        clearance: [m] the least distance from a goal to any non-free cell (default :func:`default_clearance`).
        min_spacing: [m] the least distance between two goals (default: twice the footprint's radius).
        unknown_free: let goals stand on grey cells the map's thresholds count as free.
        seed: track 2's order.
        n_headings: headings of the configuration space (a multiple of 4). A map of more than
            :data:`MAX_SPACE_CELLS` cells gets its configuration space on a coarser grid (an integer multiple of
            its cell, a coarse cell blocked if any of its cells is), which bounds the memory it takes.
        grey_free: ``(H, W)`` the grey-but-free cells (default: read from the course's map_server file).
        count_field: the name the errors give ``count`` (the option of the command that asked).

    Raises:
        CourseError: the footprint fits nowhere with that clearance, or fewer than ``count`` goals fit (the
            message says how many do and what to change).
    """
    footprint = np.asarray(footprint, dtype=np.float64)
    source = course.source_name
    if isinstance(count, bool) or not isinstance(count, int) or count < 2:
        raise CourseError(source, count_field, count, "at least 2 goals")
    radius = float(np.max(np.hypot(footprint[:, 0], footprint[:, 1])))
    clearance = default_clearance(footprint) if clearance is None else float(clearance)
    min_spacing = 2.0 * radius if min_spacing is None else float(min_spacing)
    grid = course.grid
    if grey_free is None and course.map_source.kind == "map_server" and not unknown_free:
        from lad.world.mapserver import grey_free_cells

        grey_free = grey_free_cells(course.map_source.map_server)
    if grey_free is not None and not unknown_free and grey_free.any():
        occupancy = grid.occupancy.copy()
        occupancy[grey_free] = UNKNOWN
        grid = OccupancyGrid(occupancy, grid.resolution, grid.origin)
    distance = grid.distance_field  # (H, W) [m]
    widest = float(distance.max()) if distance.size else 0.0
    candidates = np.argwhere(distance >= clearance)  # (N, 2) rows, cols
    if len(candidates) == 0:
        raise CourseError(source, "--clearance", round(clearance, 3),
                          f"a clearance the map has room for: the wheelchair (radius {radius:.2f} m) fits nowhere; "
                          f"the most open free cell is {widest:.2f} m from the nearest obstacle or unknown cell "
                          "(lower --clearance, check the map's thresholds, or pass --unknown-free)",
                          "the wheelchair fits nowhere on this map")
    factor = max(1, math.ceil(math.sqrt(grid.occupancy.size / MAX_SPACE_CELLS)))
    space = ConfigurationSpace.build(grid, footprint, n_headings=n_headings,
                                     resolution=None if factor == 1 else factor * grid.resolution)
    scale = factor  # fine cells per configuration-space cell
    centres = grid.grid_to_map(candidates[:, ::-1] + 0.5)  # (N, 2) [m]
    layer = 1  # the rotation layer at heading 0: free there = the chair can turn from heading 0
    rows = np.minimum(candidates[:, 0] // scale, space.grid.shape[0] - 1)
    cols = np.minimum(candidates[:, 1] // scale, space.grid.shape[1] - 1)
    labels = space.components_at(layer, rows, cols)
    if not (labels > 0).any():
        raise CourseError(source, "--clearance", round(clearance, 3), "a map where the wheelchair can turn on the "
                          "spot somewhere", "the wheelchair fits nowhere on this map")
    main = int(np.bincount(labels[labels > 0]).argmax())
    keep = labels == main
    candidates, centres = candidates[keep], centres[keep]
    free = grid.occupancy == FREE
    chosen: list[Pose2D] = []
    spread = np.full(len(candidates), np.inf)
    order = np.lexsort((candidates[:, 1], candidates[:, 0], -distance[candidates[:, 0], candidates[:, 1]]))
    pick = int(order[0])  # the most open candidate first (ties: lowest row, then column)
    while len(chosen) < count:
        row, col = candidates[pick]
        pose = _facing_pose(space, main, grid, free, row, col, centres[pick])
        if pose is not None:
            chosen.append(pose)
            spread = np.minimum(spread, np.hypot(*(centres - centres[pick]).T))
        spread[pick] = -np.inf  # never again
        best = int(np.argmax(spread))
        if spread[best] < min_spacing:
            break
        pick = best
    if len(chosen) < count:
        raise CourseError(source, count_field, count, f"at most {len(chosen)} goals, {min_spacing:.2f} m apart with "
                          f"{clearance:.2f} m clearance, on this map (lower {count_field} or --clearance)",
                          f"only {len(chosen)} goals fit")
    points = np.array([[p.x, p.y] for p in chosen])
    tour = _tour(points)
    goals = {i + 1: chosen[k] for i, k in enumerate(tour)}
    ids = list(goals)
    rng = np.random.default_rng(seed)
    shuffled = [int(i) for i in rng.permutation(ids)]
    tracks = {1: (*ids, ids[0]), 2: (*shuffled, shuffled[0])}
    return Course(name=course.name, description=course.description, segments=course.segments, grid=course.grid,
                  goals=goals, labels={}, tracks=tracks, map_source=course.map_source, source=course.source)


def _facing_pose(space: ConfigurationSpace, main: int, grid: OccupancyGrid, free: np.ndarray, row: int, col: int,
                 centre: np.ndarray) -> Pose2D | None:
    """The pose at a candidate cell facing its longest free ray, whose footprint is free and in component
    ``main``; None when no heading is."""
    rays = _free_ray_lengths(free, grid, int(row), int(col))
    for k in np.argsort(-rays, kind="stable"):
        yaw = math.remainder(2.0 * math.pi * int(k) / N_DIRECTIONS + grid.origin.yaw, 2.0 * math.pi)
        pose = Pose2D(float(centre[0]), float(centre[1]), round(yaw, 6))
        if not space.pose_collides(pose) and space.component_of(pose) == main:
            return pose
    return None
