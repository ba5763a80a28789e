"""The DWA's critics: small numba functions, each scoring one aspect of a rollout.

Named after Navigation2's DWB critics and weighted by the :class:`lad.control.dwa.DWAConfig` field of the
same name. Every score is a cost (lower is better) in the unit its docstring states; the controller adds
``weight * cost`` over the critics. The helpers the critics share sit beside them: the local path that the
path and goal critics measure against (*prepare*), and the footprint's covering circles and distance-field
lookup that :func:`footprint_clearance_cost` reads (built once per controller).

All geometry here is in the occupancy grid's frame (the map frame shifted and rotated by the grid's origin),
so a distance-field lookup is one multiply per axis; distances and yaw differences are the same in any frame.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from lad.core.kinematics import wrap_angle

#: Critic names, in the order of ``DWAResult.critic_costs``'s last axis.
CRITICS = ("path_align", "path_dist", "goal_dist", "goal_align", "path_angle", "footprint_clearance",
           "oscillation", "prefer_forward", "rotate_to_goal")
(PATH_ALIGN, PATH_DIST, GOAL_DIST, GOAL_ALIGN, PATH_ANGLE, FOOTPRINT_CLEARANCE, OSCILLATION, PREFER_FORWARD,
 ROTATE_TO_GOAL) = range(len(CRITICS))

#: Below these speeds a velocity has no direction the oscillation critic could see flip.
OSCILLATION_LINEAR_DEADBAND = 0.02  # [m/s]
OSCILLATION_ANGULAR_DEADBAND = 0.05  # [rad/s]


# -- footprint_clearance: covering circles and the distance field ------------------------------------------
def cover_footprint(footprint: np.ndarray, max_excess: float = 0.02, rows: int = 2) -> np.ndarray:
    """Circles ``(n, 3)`` rows ``[x, y, radius]`` [m] in base_link whose union contains the footprint.

    The footprint's bounding box is cut into ``rows`` strips along its long axis and each strip into equal
    slices, one circle per slice (its radius the slice's half-diagonal), so the union contains the box and
    hence the polygon. The slice count is the smallest whose circles overhang the box's long sides by at most
    ``max_excess`` [m] (the footprint looks that much wider). Two rows keep the circles small, so they also
    overhang the box's ends by less (ARTA: 0.10 m instead of 0.25 m with one row), which matters when turning
    on the spot beside a wall: one row makes the front reach 1.05 m from the axle instead of 0.87 m.
    """
    footprint = np.asarray(footprint, dtype=np.float64).reshape(-1, 2)
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    size = hi - lo
    axis = 0 if size[0] >= size[1] else 1
    length, strip = size[axis], size[1 - axis] / rows
    n = 1
    while math.hypot(0.5 * length / n, 0.5 * strip) - 0.5 * strip > max_excess and n < 64:
        n += 1
    radius = math.hypot(0.5 * length / n, 0.5 * strip)
    along = lo[axis] + (np.arange(n) + 0.5) * length / n
    across = lo[1 - axis] + (np.arange(rows) + 0.5) * strip
    circles = np.empty((n * rows, 3))
    circles[:, axis] = np.repeat(along, rows)
    circles[:, 1 - axis] = np.tile(across, n)
    circles[:, 2] = radius
    return circles


@nb.njit(cache=True, inline="always")
def field_at(field: np.ndarray, gx: float, gy: float, inv_resolution: float) -> float:
    """Bilinear distance-field value [m] at grid-frame point ``(gx, gy)`` [m]; 0 off the grid (an obstacle).

    The field is sampled at cell centres; within one cell-centre spacing of the border the point counts as
    off the grid (the border cells' neighbours beyond it are obstacles anyway).
    """
    u = gx * inv_resolution - 0.5  # cell-centre coordinates
    v = gy * inv_resolution - 0.5
    if not (u >= 0.0 and v >= 0.0):  # also catches nan
        return 0.0
    i, j = int(v), int(u)
    if i >= field.shape[0] - 1 or j >= field.shape[1] - 1:
        return 0.0
    fu, fv = u - j, v - i
    low = field[i, j] + fu * (field[i, j + 1] - field[i, j])
    high = field[i + 1, j] + fu * (field[i + 1, j + 1] - field[i + 1, j])
    return low + fv * (high - low)


@nb.njit(cache=True, inline="always")
def footprint_clearance_at(field, inv_resolution, boundary_offset, circles, x, y, c, s):
    """Clearance [m] of the footprint at grid-frame pose ``(x, y)`` with heading ``(cos, sin) = (c, s)``.

    The smallest ``field - boundary_offset - radius`` over the covering circles: the obstacle's boundary lies
    up to ``boundary_offset`` [m] before the centre of its nearest occupied cell. Negative means touching.
    """
    best = np.inf
    for i in range(circles.shape[0]):
        cx = x + c * circles[i, 0] - s * circles[i, 1]
        cy = y + s * circles[i, 0] + c * circles[i, 1]
        d = field_at(field, cx, cy, inv_resolution) - boundary_offset - circles[i, 2]
        if d < best:
            best = d
    return best


@nb.njit(cache=True, inline="always")
def footprint_clearance_cost(clearance: float, margin: float, influence: float) -> float:
    """``footprint_clearance`` of one pose in [0, 1]: 1 at the margin, falling linearly to 0 at
    ``margin + influence`` [m] of the footprint's ``clearance``.

    The critic is the mean over the rollout's poses (DWB takes the worst pose, which cannot tell a rollout
    moving away from a wall from one staying beside it, so it never draws the wheelchair away from one). A
    rollout whose clearance falls below the margin never reaches the critics: it is inadmissible.
    """
    excess = clearance - margin
    if excess >= influence:
        return 0.0
    return 1.0 - max(excess, 0.0) / influence


# -- prepare: the local path ---------------------------------------------------------------------------------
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


# -- score: the path and goal critics --------------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def path_dist_cost(mid_lateral: float, lateral: float) -> float:
    """``path_dist`` [m]: how far the rollout is from the path: the mean over its middle and last poses.

    DWB scores the last pose only, which lets an arc cut a corner as long as it ends on the path; for a
    wheelchair driven from its rear axle, whose front swings wide, the middle pose keeps the arc close.
    """
    return 0.5 * (mid_lateral + lateral)


@nb.njit(cache=True, inline="always")
def path_align_cost(forward_lateral: float) -> float:
    """``path_align`` [m]: how far a point ``forward_point_distance`` ahead of the last pose is from the path.

    With ``path_dist`` it penalises ending on the path but heading away from it.
    """
    return forward_lateral


@nb.njit(cache=True, inline="always")
def goal_dist_cost(arc_length: float, lateral: float, travelled: float, goal_arc: float) -> float:
    """``goal_dist`` [m]: distance still to go from the last pose, to the path then along it to the goal.

    The progress a rollout may claim is at most the distance it ``travelled`` [m]: cutting a corner reaches
    farther along the path than driving the same distance along it, and for a wheelchair steered from its
    rear axle a cut corner is where its front meets the door frame. The goal is the path's end when it lies
    within the lookahead, else the lookahead's end (the carrot). Past the goal (along the path's extension)
    the cost goes negative: a constant-velocity rollout overshooting the goal is a fiction of its horizon,
    since the dynamic window caps the speed at what can still stop at the goal; so the wheelchair keeps its
    speed until it must brake, instead of slowing down as soon as its horizon reaches the goal.
    """
    return goal_arc - min(arc_length, travelled) + lateral


@nb.njit(cache=True, inline="always")
def goal_align_cost(forward_arc_length: float, forward_lateral: float, travelled: float, goal_arc: float) -> float:
    """``goal_align`` [m]: ``goal_dist`` of the point ``forward_point_distance`` ahead of the last pose (whose
    claim is the rollout's ``travelled`` distance plus the forward distance).

    It rewards ending *facing* along the path towards the goal.
    """
    return goal_arc - min(forward_arc_length, travelled) + forward_lateral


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


@nb.njit(cache=True, inline="always")
def path_angle_cost(x, y, c, s, target_x, target_y) -> float:
    """``path_angle`` [rad]: angle between the last pose's heading ``(c, s)`` and the direction to a point of
    the path ``path_angle_lookahead`` ahead of the pose's projection.

    The forward-point critics see a heading error only through ``forward_point_distance * angle``, too weak
    to turn a long wheelchair on the spot at a corner against the clearance cost of doing so; this one gives
    the rollouts that face the path ahead a gradient in radians (MPPI's PathAngle critic, without a
    threshold).
    """
    dx, dy = target_x - x, target_y - y
    if dx * dx + dy * dy < 1e-4:
        return 0.0
    return abs(math.atan2(c * dy - s * dx, c * dx + s * dy))


# -- score: the velocity critics -------------------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def oscillation_cost(v: float, w: float, v_now: float, w_now: float) -> float:
    """``oscillation`` in {0, 1, 2}: one for each axis whose direction the sample reverses from the current one.

    DWB's Oscillation critic keeps a history; this one is pure, comparing with the measured velocity only.
    """
    cost = 0.0
    if (v * v_now < 0.0 and abs(v) > OSCILLATION_LINEAR_DEADBAND
            and abs(v_now) > OSCILLATION_LINEAR_DEADBAND):
        cost += 1.0
    if (w * w_now < 0.0 and abs(w) > OSCILLATION_ANGULAR_DEADBAND
            and abs(w_now) > OSCILLATION_ANGULAR_DEADBAND):
        cost += 1.0
    return cost


@nb.njit(cache=True, inline="always")
def prefer_forward_cost(v: float, max_reverse_speed: float) -> float:
    """``prefer_forward`` in [0, 1]: the reverse speed as a fraction of the largest one (0 going forward)."""
    if v >= 0.0 or max_reverse_speed <= 0.0:
        return 0.0
    return -v / max_reverse_speed


@nb.njit(cache=True, inline="always")
def rotate_to_goal_cost(stop_yaw: float, target_yaw: float) -> float:
    """``rotate_to_goal`` [rad]: heading error where a turn on the spot would stop.

    Scored only while turning on the spot: within ``rotate_to_goal_distance`` of the goal's position (the
    target is the goal's heading) or facing more than ``rotate_to_path_angle`` away from the path ahead (the
    target is the direction to it). Aiming the *stopping* heading at the target turns as fast as the
    acceleration limit allows without overshooting.
    """
    return abs(wrap_angle(stop_yaw - target_yaw))
