"""Where a plan made for base_link's origin does not fit the footprint: the plan's conflicts.

The global planner (:mod:`lad.control.planner`) plans for the axle on a costmap that knows the footprint only
as a disc of the inscribed radius. A 1.10 m long wheelchair whose axle sits at the back and whose front
reaches 0.80 m ahead cannot always follow such a plan: at a bend in a narrow hall, or entering a door just
before a goal, the footprint placed on the plan *and facing along it* overlaps a wall. The DWA follows the plan
closely, so it drives into such a spot and stalls there. :func:`first_conflict` finds these stretches ahead of
the wheelchair, so the driver can plan a footprint-aware maneuver through them (:mod:`lad.control.maneuver`)
before it gets wedged instead of after.

Example:
    >>> from lad.control.maneuver import ManeuverPlanner
    >>> from lad.control.planner import Planner
    >>> from lad.world.catalogue import get_course
    >>> course = get_course("train-apartment")  # its entrance hall: 1.9 m wide, doors offset by a metre
    >>> footprint = [[-0.3, -0.34], [0.8, -0.34], [0.8, 0.34], [-0.3, 0.34]]
    >>> path = Planner(course.grid, footprint).plan(course.goals[2].as_array(), course.goals[7].as_array())
    >>> first_conflict(ManeuverPlanner(course.grid, footprint), path, start=10.0, length=4.0) is not None
    True
"""

from __future__ import annotations

import numpy as np

from lad.control.path_geometry import cumulative_length

#: [m] the heading of a pose on the plan is that of the chord between the points this far before and after it.
HEADING_BASE = 0.2


def poses_along_path(path: np.ndarray, arcs: np.ndarray) -> np.ndarray:
    """Poses ``(N, 3)`` [m, m, rad] on the polyline ``path (K, 2)`` at arc lengths ``arcs (N,)`` [m] (clamped to
    its ends), each facing along the path (the chord over ±:data:`HEADING_BASE`)."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    along = cumulative_length(path)
    arcs = np.clip(np.asarray(arcs, dtype=np.float64), 0.0, along[-1])

    def at(s):
        return np.stack([np.interp(s, along, path[:, 0]), np.interp(s, along, path[:, 1])], axis=-1)

    points = at(arcs)
    before = at(np.maximum(arcs - HEADING_BASE, 0.0))
    after = at(np.minimum(arcs + HEADING_BASE, along[-1]))
    yaw = np.arctan2(after[:, 1] - before[:, 1], after[:, 0] - before[:, 0])
    return np.column_stack([points, yaw])


def first_conflict(maneuver_planner, path: np.ndarray, *, start: float = 0.0, length: float = 3.0,
                   spacing: float = 0.1, threshold: float = 0.0, depth: float = 0.0) -> tuple[float, float] | None:
    """The first stretch of ``path (K, 2)`` where the footprint, on the path and facing along it, has a
    clearance below ``threshold`` [m] and somewhere below ``depth`` [m].

    The local controller never follows a plan exactly: where the footprint on the plan only grazes a wall it
    leans away and gets by, so a stretch counts only where the footprint would overlap the wall by more than
    ``-depth``.

    Args:
        maneuver_planner: a :class:`lad.control.maneuver.ManeuverPlanner` (its footprint and distance field).
        path: the plan, from the wheelchair's position (``path[0]``) to the goal.
        start, length: [m] the stretch of arc length ``[start, start + length]`` searched for the conflict's
            beginning; its end is searched up to the path's end.
        spacing: [m] between checked poses.
        threshold: [m] clearance below which a pose is in conflict (0: the footprint touches a wall).
        depth: [m] the clearance a stretch must fall below somewhere to count (at most ``threshold``).

    Returns:
        ``(begin, end)`` [m] arc lengths of the first and last pose of the stretch, or None.
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    total = float(cumulative_length(path)[-1])
    if len(path) < 2 or total <= 0.0 or start > total:
        return None
    arcs = np.arange(start, total + 1e-9, spacing)  # the whole rest: a stretch may run on past the lookahead
    clear = maneuver_planner.clearances(poses_along_path(path, arcs))  # (N,)
    inside = np.concatenate([[False], clear < threshold, [False]])
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))  # alternately a stretch's first and one-past-last
    for first, past in zip(edges[::2], edges[1::2], strict=True):
        if arcs[first] > start + length + 1e-9:
            break
        if np.min(clear[first:past]) < min(depth, threshold):
            return round(float(arcs[first]), 9), round(float(arcs[past - 1]), 9)
    return None
