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

import numba as nb
import numpy as np

from lad.control.path_geometry import cumulative_length

#: [m] the heading of a pose on the plan is that of the chord between the points this far before and after it.
HEADING_BASE = 0.2
#: poses whose clearance :func:`first_conflict` computes at a time past the lookahead.
_CHUNK = 40


def poses_along_path(path: np.ndarray, arcs: np.ndarray, along: np.ndarray | None = None) -> np.ndarray:
    """Poses ``(N, 3)`` [m, m, rad] on the polyline ``path (K, 2)`` at arc lengths ``arcs (N,)`` [m] (clamped to
    its ends), each facing along the path (the chord over ±:data:`HEADING_BASE`). ``along``: the path's
    :func:`~lad.control.path_geometry.cumulative_length`, when the caller has it."""
    path = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    along = cumulative_length(path) if along is None else along
    poses, chords = _poses_and_chords(path, along, np.asarray(arcs, dtype=np.float64), HEADING_BASE)
    # numpy's arctan2, not libm's (they can differ in the last bit), as every other heading here.
    poses[:, 2] = np.arctan2(chords[:, 1], chords[:, 0])
    return poses


@nb.njit(cache=True, inline="always")
def _segment_at(along, s, hint):
    """The largest ``j`` with ``along[j] <= s`` for the non-decreasing ``along (K,)``, ``K >= 2``, and
    ``along[0] <= s < along[-1]``: the segment ``np.interp`` interpolates on (unique, whichever search finds it).

    Tries ``hint`` (the previous answer: the poses come in order along the plan) and the next few segments
    before bisecting."""
    lo, hi = min(max(hint, 0), along.shape[0] - 2), along.shape[0] - 1  # along[lo] <= s < along[hi] below
    if along[lo] <= s:
        for _ in range(4):
            if along[lo + 1] > s:
                return lo
            lo += 1
    else:
        lo, hi = 0, lo
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if along[mid] <= s:
            lo = mid
        else:
            hi = mid
    return lo


@nb.njit(cache=True, inline="always")
def _interp_xy(along, path, s, hint):
    """``(np.interp(s, along, path[:, 0]), np.interp(s, along, path[:, 1]), segment)`` with numpy's arithmetic,
    edge cases included, for a non-decreasing ``along``: one search for both columns (``hint``: see
    :func:`_segment_at`; the segment found is the next one's hint) and no temporary arrays."""
    k = along.shape[0]
    if k == 1:
        return path[0, 0], path[0, 1], hint
    if not along[0] <= s < along[k - 1]:  # (one test on the common path: numba runs three 4x slower)
        if s < along[0]:
            return path[0, 0], path[0, 1], hint
        if s >= along[k - 1]:
            return path[k - 1, 0], path[k - 1, 1], hint
        return s, s, hint  # nan
    j = _segment_at(along, s, hint)
    # (Each value read once into a local: numba indexes again inside every branch.)
    lo, hi = along[j], along[j + 1]
    ax, ay, bx, by = path[j, 0], path[j, 1], path[j + 1, 0], path[j + 1, 1]
    if lo == s:
        return ax, ay, j
    return _interp_on(lo, hi, ax, bx, s), _interp_on(lo, hi, ay, by, s), j


@nb.njit(cache=True, inline="always")
def _interp_on(lo, hi, a, b, s):
    """np.interp at ``s`` between ``(lo, a)`` and ``(hi, b)``, where it falls back to the other end when the
    slope is not finite."""
    slope = (b - a) / (hi - lo)
    value = slope * (s - lo) + a
    if np.isnan(value):
        value = slope * (s - hi) + b
        if np.isnan(value) and a == b:
            value = a
    return value


@nb.njit(cache=True)
def _poses_and_chords(path, along, arcs, base):
    """The points ``(N, 3)`` at ``arcs`` (yaw column left 0) and the chords ``(N, 2)`` over ±``base`` [m] around
    them; np.interp's arithmetic, one point at a time (np.interp itself when ``along`` is not non-decreasing:
    a path with nan in it)."""
    n = arcs.shape[0]
    poses = np.zeros((n, 3))
    chords = np.empty((n, 2))
    end = along[-1]
    ordered = True
    for k in range(along.shape[0] - 1):
        ordered = ordered and along[k] <= along[k + 1]  # (false for nan)
    j_at, j_before, j_after = 0, 0, 0  # each search's last segment
    for i in range(n):
        s = min(max(arcs[i], 0.0), end)
        before, after = max(s - base, 0.0), min(s + base, end)
        if ordered:
            poses[i, 0], poses[i, 1], j_at = _interp_xy(along, path, s, j_at)
            bx, by, j_before = _interp_xy(along, path, before, j_before)
            ax, ay, j_after = _interp_xy(along, path, after, j_after)
        else:
            poses[i, 0], poses[i, 1] = np.interp(s, along, path[:, 0]), np.interp(s, along, path[:, 1])
            bx, by = np.interp(before, along, path[:, 0]), np.interp(before, along, path[:, 1])
            ax, ay = np.interp(after, along, path[:, 0]), np.interp(after, along, path[:, 1])
        chords[i, 0], chords[i, 1] = ax - bx, ay - by
    return poses, chords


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
    along = cumulative_length(path)
    total = float(along[-1])
    if len(path) < 2 or total <= 0.0 or start > total:
        return None
    arcs = np.arange(start, total + 1e-9, spacing)  # the whole rest: a stretch may run on past the lookahead
    # Clearances are computed lazily, a chunk at a time: most plans have no conflict within the lookahead, and
    # the rest of a 30 m plan (hundreds of footprint placements) is needed only to find where a stretch that
    # begins in the lookahead ends. Each pose's clearance depends on that pose alone, so this is the same as
    # computing all of them.
    last_begin = int(arcs.searchsorted(start + length + 1e-9, side="right"))  # stretches begin before this
    clear = np.empty(0)

    def upto(k: int) -> None:  # clearances of at least the first k poses
        nonlocal clear
        if k > len(clear):
            k = min(len(arcs), max(k, len(clear) + _CHUNK))
            fresh = maneuver_planner.clearances(poses_along_path(path, arcs[len(clear):k], along))
            clear = np.concatenate([clear, fresh]) if len(clear) else fresh

    i = 0
    while i < last_begin:
        upto(last_begin)
        in_conflict = clear[i:last_begin] < threshold
        first = int(in_conflict.argmax())  # the first True (argmax of a bool array; 0 when there is none)
        if not in_conflict[first]:
            return None
        first += i
        past = first + 1  # one past the stretch's last pose
        while True:
            if past >= len(clear):
                if len(clear) == len(arcs):
                    break
                upto(past + 1)
            if clear[past] >= threshold:
                break
            past += 1
        if np.min(clear[first:past]) < min(depth, threshold):
            return round(float(arcs[first]), 9), round(float(arcs[past - 1]), 9)
        i = past
    return None
