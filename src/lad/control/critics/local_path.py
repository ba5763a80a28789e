"""The critics' *prepare* step: the stretch of the global plan ahead of the wheelchair, resampled, that the path
and goal critics measure a rollout against.

All geometry is in the occupancy grid's frame (the map frame shifted and rotated by the grid's origin), so a
distance-field lookup is one multiply per axis; distances and yaw differences are the same in any frame.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def project_on_path(path, start, stop, px, py):
    """Nearest point on the polyline ``path[start:stop]`` to ``(px, py)``.

    Returns ``(segment, fraction, arc_length [m], lateral [m], total_length [m])``: the segment index
    (relative to ``start``) and fraction along it of the nearest point, its arc length from the first vertex,
    the distance to it, and the polyline's length. Ties go to the earliest point. A one-point path is its
    only vertex.
    """
    best_d2, best_k, best_t, best_s = np.inf, 0, 0.0, 0.0
    s = 0.0
    n = stop - start
    if n == 1:
        return 0, 0.0, 0.0, math.hypot(px - path[start, 0], py - path[start, 1]), 0.0
    for k in range(n - 1):
        ax, ay = path[start + k, 0], path[start + k, 1]
        dx, dy = path[start + k + 1, 0] - ax, path[start + k + 1, 1] - ay
        seg2 = dx * dx + dy * dy
        t = 0.0
        if seg2 > 0.0:
            t = min(max(((px - ax) * dx + (py - ay) * dy) / seg2, 0.0), 1.0)
        ex, ey = ax + t * dx - px, ay + t * dy - py
        d2 = ex * ex + ey * ey
        seg = math.sqrt(seg2)
        if d2 < best_d2:
            best_d2, best_k, best_t, best_s = d2, k, t, s + t * seg
        s += seg
    return best_k, best_t, best_s, math.sqrt(best_d2), s


@nb.njit(cache=True)
def prepare_local_path(path, start, stop, px, py, lookahead, spacing, extension, out_xy, out_s):
    """Resample the stretch of ``path[start:stop]`` ahead of ``(px, py)`` into ``out_xy (N, 2)``, ``out_s (N,)``.

    The stretch starts at the pose's projection on the path and runs ``lookahead`` [m] along it, resampled
    every ``spacing`` [m] (so the critics' cost does not grow with the planner's waypoint density). When the
    path's end (the goal) falls inside the stretch, the last segment's direction is extended by
    ``extension`` [m] past it, so a point beyond the goal still has a path to be measured against.

    Returns ``(n_points, goal_arc [m], remaining [m])``: how many rows of the outputs are filled, the arc length
    of the goal (or of the stretch's end, the "carrot", when the goal lies farther) along the local path, and
    the distance to go from the pose: its distance to the path plus the path length from its projection on.
    """
    k, t, s0, lateral, total = project_on_path(path, start, stop, px, py)
    remaining_path = total - s0
    if stop - start == 1:
        out_xy[0, 0], out_xy[0, 1], out_s[0] = path[start, 0], path[start, 1], 0.0
        return 1, 0.0, lateral
    n_cap = out_s.shape[0]
    reach = min(lookahead, remaining_path)
    # A cursor walks the segments from the projection; `base` is the arc length, relative to the projection,
    # at which the current segment starts, so the first segment starts behind the projection.
    seg = start + k
    seg_len = math.hypot(path[seg + 1, 0] - path[seg, 0], path[seg + 1, 1] - path[seg, 1])
    base = -t * seg_len
    dx, dy = 0.0, 0.0  # direction of the last segment with a length
    n, target = 0, 0.0
    while n < n_cap:
        while target - base > seg_len and seg + 2 < stop:
            base += seg_len
            seg += 1
            seg_len = math.hypot(path[seg + 1, 0] - path[seg, 0], path[seg + 1, 1] - path[seg, 1])
        if seg_len > 0.0:
            dx = (path[seg + 1, 0] - path[seg, 0]) / seg_len
            dy = (path[seg + 1, 1] - path[seg, 1]) / seg_len
        f = min(max(target - base, 0.0), seg_len)
        out_xy[n, 0] = path[seg, 0] + f * dx
        out_xy[n, 1] = path[seg, 1] + f * dy
        out_s[n] = target
        n += 1
        if target >= reach:
            break
        target = min(target + spacing, reach)
    goal_arc = out_s[n - 1]
    if remaining_path <= lookahead and extension > 0.0:
        # Keep the direction of the path's last segment with a length, for the extension past the goal.
        while seg + 2 < stop:
            seg += 1
            length = math.hypot(path[seg + 1, 0] - path[seg, 0], path[seg + 1, 1] - path[seg, 1])
            if length > 0.0:
                dx = (path[seg + 1, 0] - path[seg, 0]) / length
                dy = (path[seg + 1, 1] - path[seg, 1]) / length
        if dx != 0.0 or dy != 0.0:
            ex, ey = out_xy[n - 1, 0], out_xy[n - 1, 1]
            step = 1
            while n < n_cap:
                d = min(step * spacing, extension)
                out_xy[n, 0] = ex + d * dx
                out_xy[n, 1] = ey + d * dy
                out_s[n] = goal_arc + d
                n += 1
                step += 1
                if d >= extension:
                    break
    return n, goal_arc, lateral + remaining_path


@nb.njit(cache=True)
def local_path_segments(local_xy, n, out):
    """Fill ``out (N, 3)`` with each segment's ``[dx, dy, 1 / length²]`` (0 for an empty segment), so the
    nearest-point search needs no division."""
    for k in range(n - 1):
        dx, dy = local_xy[k + 1, 0] - local_xy[k, 0], local_xy[k + 1, 1] - local_xy[k, 1]
        length2 = dx * dx + dy * dy
        out[k, 0], out[k, 1] = dx, dy
        out[k, 2] = 1.0 / length2 if length2 > 0.0 else 0.0


@nb.njit(cache=True, inline="always")
def nearest_on_local_path(local_xy, local_s, segments, n, px, py, max_arc):
    """``(arc_length [m], lateral [m])`` of the point nearest ``(px, py)`` on the local path ``local_xy[:n]``
    up to arc length ``max_arc`` [m]; ``segments`` from :func:`local_path_segments`.

    Bounding the arc by how far a rollout has travelled makes a pose that cut a corner be measured against
    the stretch of path it should have driven, not the one it shortcut to.
    """
    if n == 1:
        return local_s[0], math.hypot(px - local_xy[0, 0], py - local_xy[0, 1])
    best_d2, best_k, best_t = np.inf, 0, 0.0
    for k in range(n - 1):
        if local_s[k] > max_arc:
            break
        span = local_s[k + 1] - local_s[k]
        t_max = min((max_arc - local_s[k]) / span, 1.0) if span > 0.0 else 1.0
        ax, ay = local_xy[k, 0], local_xy[k, 1]
        dx, dy = segments[k, 0], segments[k, 1]
        t = min(max(((px - ax) * dx + (py - ay) * dy) * segments[k, 2], 0.0), t_max)
        ex, ey = ax + t * dx - px, ay + t * dy - py
        d2 = ex * ex + ey * ey
        if d2 < best_d2:
            best_d2, best_k, best_t = d2, k, t
    return local_s[best_k] + best_t * (local_s[best_k + 1] - local_s[best_k]), math.sqrt(best_d2)


@nb.njit(cache=True, inline="always")
def point_at_arc(local_xy, local_s, n, arc):
    """The point ``(x, y)`` of the local path ``local_xy[:n]`` at arc length ``arc`` [m] (clamped to its ends)."""
    if arc <= local_s[0] or n == 1:
        return local_xy[0, 0], local_xy[0, 1]
    for k in range(n - 1):
        if arc <= local_s[k + 1]:
            span = local_s[k + 1] - local_s[k]
            t = (arc - local_s[k]) / span if span > 0.0 else 1.0
            return (local_xy[k, 0] + t * (local_xy[k + 1, 0] - local_xy[k, 0]),
                    local_xy[k, 1] + t * (local_xy[k + 1, 1] - local_xy[k, 1]))
    return local_xy[n - 1, 0], local_xy[n - 1, 1]
