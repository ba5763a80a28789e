"""The DWA's numba kernel: dynamic window, rollouts, admissibility and critic scoring for a batch.

:class:`lad.control.dwa.DWAController` validates its inputs and calls :func:`dwa_batch`, which runs the
controller's lifecycle for one wheelchair at a time, each step a function inlined into it: :func:`prepare`
(the local path and the poses in the grid frame), :func:`choose_mode` (follow the path, or turn on the spot
and which way round), :func:`score_window` (roll out every sample of the dynamic window, reject the
inadmissible ones, sum the critics of :mod:`lad.control.critics` over the others, keep the cheapest) and
:func:`debrief` (the critics skipped while scoring, for the chosen sample).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import literal_unroll

from lad.control.critics import (
    CRITICS,
    OSCILLATION_ANGULAR_DEADBAND,
    Rollout,
    field_at,
    footprint_clearance_at,
    footprint_clearance_cost,
    forward_point_weighted,
    local_path_segments,
    nearest_on_local_path,
    point_at_arc,
    prepare_local_path,
    score_critics,
    score_forward_critics,
)
from lad.control.failures import ControlStatus
from lad.control.goal_checker import goal_reached_one
from lad.core.kinematics import approach, diff_drive_step_one, limit_command, ramp_mean, wrap_angle

#: Where the mode step reads whether a turn on the spot gets closer to its target: the rotate_to_goal critic's
#: score, among the critics of the table (the built-in ones come first, in :data:`~lad.control.critics.CRITICS`).
ROTATE_TO_GOAL = CRITICS.index("rotate_to_goal")

#: The record the kernel reads its parameters from (see :func:`pack_params`): the ``DWAConfig`` fields of these
#: names, the rollout's step count and the local path's size derived from them, and the ``GoalChecker``'s
#: tolerances.
DWA_PARAMS = np.dtype([
    ("control_period", np.float64),  # [s]
    ("sim_dt", np.float64),  # [s] rollout step after the first control period
    ("n_steps", np.int64),  # rollout steps after the first control period
    ("linear_samples", np.int64),
    ("angular_samples", np.int64),
    ("clearance_margin", np.float64),  # [m]
    ("clearance_influence", np.float64),  # [m]
    ("forward_point_distance", np.float64),  # [m]
    ("path_lookahead", np.float64),  # [m]
    ("path_resolution", np.float64),  # [m]
    ("rotate_to_goal_distance", np.float64),  # [m]
    ("approach_deceleration", np.float64),  # fraction of max_linear_acceleration
    ("path_angle_lookahead", np.float64),  # [m]
    ("extension", np.float64),  # [m] of local path past the goal
    ("n_local", np.int64),  # rows of the local-path buffers
    ("corner_angular_speed", np.float64),  # [rad/s]
    ("rotate_to_path_angle", np.float64),  # [rad]
    ("xy_tolerance", np.float64),  # [m] GoalChecker
    ("yaw_tolerance", np.float64),  # [rad] GoalChecker
    ("stopped_speed", np.float64),  # [m/s] GoalChecker
    ("stopped_angular_speed", np.float64),  # [rad/s] GoalChecker
], align=True)
_GOAL_CHECKER_FIELDS = ("xy_tolerance", "yaw_tolerance", "stopped_speed", "stopped_angular_speed")
_OK = int(ControlStatus.OK)
_ARRIVED = int(ControlStatus.ARRIVED)
_NO_VALID_CONTROL = int(ControlStatus.NO_VALID_CONTROL)

_AT_REST = 1e-3  # [m/s or rad/s] below this a velocity is zero (the dynamics reach zero exactly)
_MAX_BRAKING_STEPS = 1000  # a turn on the spot brakes to a stop in far fewer steps (inputs are finite)
_SWING_STEP = 0.02  # [m] of the footprint's farthest point between two checked headings of a whole turn
_KEEP_TURNING = 0.5  # [rad] a turn under way goes on the long way round when that is at most this much longer

#: ``DWAResult.mode`` codes: what the controller was doing. ``MODE_TURN_BLOCKED``: turning on the spot (to the
#: path or to the goal's heading) where the footprint's swing meets a wall whichever way round it turns, so the
#: turn, greedy, will stop part-way: a maneuver (back up, turn, go again) is the way out.
MODE_FOLLOW, MODE_TURN_TO_PATH, MODE_TURN_TO_GOAL, MODE_STOPPED, MODE_TURN_BLOCKED = 0, 1, 2, 3, 4


def pack_params(config, goal_checker, max_speed: float) -> np.ndarray:
    """The ``(1,)`` :data:`DWA_PARAMS` record array of a ``DWAConfig``, a ``GoalChecker`` and the largest speed
    [m/s] (forward or reverse), with the derived rollout step count and local-path buffer size."""
    values = {name: getattr(config, name) for name in DWA_PARAMS.names if hasattr(config, name)}
    values.update({name: getattr(goal_checker, name) for name in _GOAL_CHECKER_FIELDS})
    values["n_steps"] = math.ceil((config.sim_time - config.control_period) / config.sim_dt - 1e-9)
    # Past the goal the local path extends as far as any rollout's look-ahead points can reach.
    values["extension"] = max_speed * config.sim_time + max(config.forward_point_distance,
                                                            config.path_angle_lookahead)
    values["n_local"] = (math.ceil(config.path_lookahead / config.path_resolution)
                         + math.ceil(values["extension"] / config.path_resolution) + 3)
    params = np.zeros(1, dtype=DWA_PARAMS)
    params[0] = tuple(values[name] for name in DWA_PARAMS.names)
    return params


@nb.njit(cache=True, inline="always")
def dynamic_window(v_now, w_now, limits, period):
    """``(v_lo, v_hi, w_lo, w_hi)``: velocities reachable within ``period`` [s], inside the speed limits.

    A measured velocity already beyond a limit gives the limit itself (the dynamics clip commands there).
    """
    v_lo = max(v_now - limits[3] * period, -limits[1])
    v_hi = min(v_now + limits[3] * period, limits[0])
    if v_lo > v_hi:
        v_lo = v_hi = min(max(v_now, -limits[1]), limits[0])
    w_lo = max(w_now - limits[4] * period, -limits[2])
    w_hi = min(w_now + limits[4] * period, limits[2])
    if w_lo > w_hi:
        w_lo = w_hi = min(max(w_now, -limits[2]), limits[2])
    return v_lo, v_hi, w_lo, w_hi


@nb.njit(cache=True)
def path_speed_limit(local_xy, local_s, n, goal_arc, to_go, stop_before, max_speed, deceleration,
                     corner_angular_speed):
    """[m/s] the highest speed from which braking at ``deceleration`` [m/s²] still meets every speed limit
    of the local path ahead: stopping ``stop_before`` [m] short of the goal, ``to_go`` [m] away, and taking
    each bend before ``goal_arc`` slowly enough to turn at ``corner_angular_speed`` [rad/s].

    A bend's curvature is its heading change over two resampled segments divided by their length, so a sharp
    polyline corner asks for a near stop and a turn on the spot, which a long wheelchair driven from its rear
    axle needs to clear a door frame; constant-velocity rollouts cannot foresee that on their own.
    """
    cap = min(max_speed, math.sqrt(2.0 * deceleration * max(to_go - stop_before, 0.0)))
    last = -1.0
    previous = 0.0
    for k in range(n - 1):
        # local_s only grows, so once braking from the cap meets vertex k's limit with no bend at all, no bend
        # from here on can lower the cap (each limit is at least that): the atan2s beyond are skipped.
        if local_s[k] >= goal_arc or math.sqrt(2.0 * deceleration * local_s[k]) >= cap:
            break
        dx, dy = local_xy[k + 1, 0] - local_xy[k, 0], local_xy[k + 1, 1] - local_xy[k, 1]
        if dx * dx + dy * dy < 1e-12:
            continue
        heading = math.atan2(dy, dx)
        if last >= 0.0:
            turn = abs(wrap_angle(heading - previous))
            bend = turn + last  # over the two segments around vertex k
            length = local_s[k + 1] - local_s[k - 1] if k >= 1 else local_s[k + 1] - local_s[k]
            if bend > 1e-3 and length > 0.0:
                v_bend = corner_angular_speed * length / bend
                cap = min(cap, math.sqrt(v_bend * v_bend + 2.0 * deceleration * local_s[k]))
            last = turn
        else:
            last = 0.0
        previous = heading
    return cap


@nb.njit(cache=True, inline="always")
def sample(lo, hi, i, n):
    """The ``i``-th of ``n`` evenly spaced values from ``lo`` to ``hi`` (the middle one when ``n == 1``)."""
    if n == 1:
        return 0.5 * (lo + hi)
    return lo + (hi - lo) * i / (n - 1)


@nb.njit(cache=True)
def arc_rollout(start, step, period, sim_dt, n_steps, field, inv_res, offset, circles, moves, margin, influence,
                threshold, between, bound):
    """Check the footprint along an arc that starts at ``start = (x, y, c, s)``, ``(x, y)`` heading ``(c, s)``
    (the pose after the first control period), and moves, every ``sim_dt``, by ``step = (dx, dy, cd, sd)``:
    the body-frame increment ``(dx, dy)`` while turning by the rotation ``(cd, sd)``.

    A covering circle's clearance drops by at most its motion ``moves[i]`` [m] per step, so only circles no
    longer proven ``far`` (``margin + influence``, where the clearance costs nothing) are looked up again, and
    a pose counts as in contact when a circle comes within ``threshold`` plus ``between`` (0.5, or 0 when
    only getting closer is forbidden) times its step's motion: the poses between steps are within half a
    step of a checked one.

    Returns ``(hit_time [s], clearance_cost, x, y, cos, sin, x_mid, y_mid)``: when the footprint first came
    too close (inf if never), the mean ``footprint_clearance`` cost of the poses before that (exact: a skipped
    circle costs 0), and the last and middle poses before it.
    """
    x, y, c, s = start
    dx, dy, cd, sd = step
    for i in range(circles.shape[0]):
        bound[i] = -np.inf  # unknown: every circle is looked up at the first pose
    xf, yf, cf, sf = x, y, c, s
    xm, ym = x, y
    far = margin + influence
    total_cost = 0.0
    for k in range(n_steps + 1):
        d = np.inf
        contact = False
        for i in range(circles.shape[0]):
            if bound[i] < far:
                cx = x + c * circles[i, 0] - s * circles[i, 1]
                cy = y + s * circles[i, 0] + c * circles[i, 1]
                bound[i] = field_at(field, cx, cy, inv_res) - offset - circles[i, 2]
                if bound[i] - between * moves[i] < threshold:
                    contact = True
            d = min(d, bound[i])
            bound[i] -= moves[i]
        if contact:
            return period + k * sim_dt, total_cost / max(k, 1), xf, yf, cf, sf, xm, ym
        if d < far:
            total_cost += footprint_clearance_cost(d, margin, influence)
        xf, yf, cf, sf = x, y, c, s
        if k == n_steps // 2:
            xm, ym = x, y
        x, y = x + c * dx - s * dy, y + s * dx + c * dy
        c, s = c * cd - s * sd, s * cd + c * sd
    return np.inf, total_cost / (n_steps + 1), xf, yf, cf, sf, xm, ym


@nb.njit(cache=True)
def rotation_rollout(x0, y0, yaw0, v_now, w_now, v, w, limits, period, sim_dt, field, inv_res, offset, circles,
                     threshold):
    """Turn on the spot: ramp to ``(v, w)`` for one control period, then brake to a stop at the limits.

    Checking the whole braking turn makes every admissible rotation one the wheelchair can stop; the heading
    where it stops is what ``rotate_to_goal`` scores, so turning accelerates while the stopping heading falls
    short of the target and brakes as it would pass it.

    Returns ``(admissible, stop_yaw [rad])``.
    """
    x, y, yaw = diff_drive_step_one(x0, y0, yaw0, ramp_mean(v_now, v, limits[3], period),
                                    ramp_mean(w_now, w, limits[4], period), period)
    v_k, w_k = v, w
    for _ in range(_MAX_BRAKING_STEPS):
        if footprint_clearance_at(field, inv_res, offset, circles, x, y, math.cos(yaw), math.sin(yaw)) < threshold:
            return False, yaw
        if v_k == 0.0 and w_k == 0.0:
            return True, yaw
        # Braking steps of sim_dt integrate the step's midpoint velocity, a little farther than the dynamics'
        # ramp (lad.core.kinematics.ramp) in the last step, where the velocity reaches zero part-way: a margin.
        v_next = approach(v_k, 0.0, limits[3] * sim_dt)
        w_next = approach(w_k, 0.0, limits[4] * sim_dt)
        x, y, yaw = diff_drive_step_one(x, y, yaw, 0.5 * (v_k + v_next), 0.5 * (w_k + w_next), sim_dt)
        v_k, w_k = v_next, w_next
    return False, yaw


@nb.njit(cache=True)
def first_non_finite(*arrays):
    """Index of the first row holding a non-finite value in any of the ``(B, k)`` arrays, or -1."""
    for b in range(arrays[0].shape[0]):
        for a in arrays:
            for j in range(a.shape[1]):
                if not np.isfinite(a[b, j]):
                    return b
    return -1


@nb.njit(cache=True)
def straight_line_clearance(poses, distance, step, field, frame, grid_params, circles):
    """``(B,)`` [m]: the footprint's smallest clearance over the poses of a straight move of ``distance`` [m]
    (negative: backwards) from each of ``poses (B, 3)``, checked every ``step`` [m] after the start."""
    ox, oy, oc, os_, oyaw = frame[0], frame[1], frame[2], frame[3], frame[4]
    n = max(1, int(math.ceil(abs(distance) / step)))
    out = np.empty(poses.shape[0])
    for b in range(poses.shape[0]):
        rx, ry = poses[b, 0] - ox, poses[b, 1] - oy
        x, y, yaw = oc * rx + os_ * ry, -os_ * rx + oc * ry, poses[b, 2] - oyaw
        c, s = math.cos(yaw), math.sin(yaw)
        best = np.inf
        for k in range(1, n + 1):
            d = distance * k / n
            best = min(best, footprint_clearance_at(field, grid_params[0], grid_params[1], circles, x + d * c,
                                                    y + d * s, c, s))
        out[b] = best
    return out


@nb.njit(cache=True)
def back_up_clear(poses, distance, step, margin, field, frame, grid_params, circles):
    """``(B,)`` bool: backing each of ``poses (B, 3)`` up straight by ``distance`` [m] (checked every ``step``
    [m]) keeps the footprint ``margin`` [m] clear, or no closer than it is now when it already is closer."""
    along = straight_line_clearance(poses, -abs(distance), step, field, frame, grid_params, circles)
    now = straight_line_clearance(poses, 0.0, 1.0, field, frame, grid_params, circles)
    clear = np.empty(poses.shape[0], dtype=np.bool_)
    for b in range(poses.shape[0]):
        clear[b] = along[b] >= min(margin, now[b])
    return clear


@nb.njit(cache=True, inline="always")
def forward_point(local_xy, local_s, segments, n_path, xf, yf, cf, sf, travelled, arc, forward, arc_slack,
                  angle_lookahead):
    """``(arc [m], lateral [m], ahead_x [m], ahead_y [m])``: where the point ``forward`` [m] ahead of a rollout's
    last pose ``(xf, yf)`` heading ``(cf, sf)`` projects on the local path (claiming at most ``travelled +
    forward`` of progress), and the path's point ``angle_lookahead`` [m] past the pose's own projection
    ``arc``: what the forward-point critics read. Always finite."""
    farc, flateral = nearest_on_local_path(local_xy, local_s, segments, n_path, xf + forward * cf,
                                           yf + forward * sf, travelled + forward + arc_slack)
    tx, ty = point_at_arc(local_xy, local_s, n_path, arc + angle_lookahead)
    return farc, flateral, tx, ty


@nb.njit(cache=True, inline="always")
def _brake(v_now, w_now, limits, period, commands):
    commands[0], commands[1] = limit_command(approach(v_now, 0.0, limits[3] * period),
                                                   approach(w_now, 0.0, limits[4] * period), limits, limits[5],
                                                   limits[6])


@nb.njit(cache=True)
def swing_clear(x, y, yaw0, delta, field, inv_res, offset, circles, reach, threshold):
    """Whether the footprint, turning on the spot at grid-frame ``(x, y)`` from ``yaw0`` through ``delta``
    [rad] (signed), keeps ``threshold`` [m] of clearance at every heading on the way (checked every
    ``_SWING_STEP`` of the farthest covering circle's swing, ``reach`` [m] from base_link's origin)."""
    n = int(math.ceil(abs(delta) * reach / _SWING_STEP))
    for i in range(1, n + 1):
        yaw = yaw0 + delta * (i / n)
        if footprint_clearance_at(field, inv_res, offset, circles, x, y, math.cos(yaw), math.sin(yaw)) < threshold:
            return False
    return True


@nb.njit(cache=True)
def choose_turn(x, y, yaw0, w_now, target_yaw, field, inv_res, offset, circles, reach, threshold):
    """The signed turn on the spot [rad] from ``yaw0`` to ``target_yaw`` at grid-frame ``(x, y)``: the way of
    the current turn (``w_now`` [rad/s] beyond the oscillation deadband) when it is at most ``_KEEP_TURNING``
    longer than the short way, else the short way, else the long way round, the first whose whole swing
    keeps ``threshold`` [m] of clearance (:func:`swing_clear`); 0.0 when none does."""
    short_way = wrap_angle(target_yaw - yaw0)
    long_way = short_way - math.copysign(2.0 * math.pi, short_way)
    keep_turning = (abs(w_now) > OSCILLATION_ANGULAR_DEADBAND and w_now * short_way < 0.0
                    and abs(long_way) <= abs(short_way) + _KEEP_TURNING)
    long_clear = keep_turning and swing_clear(x, y, yaw0, long_way, field, inv_res, offset, circles, reach,
                                              threshold)
    if long_clear:
        return long_way
    if swing_clear(x, y, yaw0, short_way, field, inv_res, offset, circles, reach, threshold):
        return short_way
    # (The long way's swing was checked above only when the chair was already turning that way.)
    if not keep_turning and swing_clear(x, y, yaw0, long_way, field, inv_res, offset, circles, reach, threshold):
        return long_way
    return 0.0


@nb.njit(cache=True, inline="always")
def prepare(b, poses, path_xy, path_start, goals, frame, p, local_xy, local_s, segments):
    """1. prepare: the local path of wheelchair ``b`` (written to ``local_xy``, ``local_s``, ``segments``), and
    its pose and goal, all in the grid frame: ``(n_path, goal_arc, to_go, x0, y0, yaw0, gx, gy, gyaw)``."""
    ox, oy, oc, os_, oyaw = frame[0], frame[1], frame[2], frame[3], frame[4]
    n_path, goal_arc, to_go = prepare_local_path(path_xy, path_start[b], path_start[b + 1], poses[b, 0],
                                                 poses[b, 1], p.path_lookahead, p.path_resolution,
                                                 p.extension, local_xy, local_s)
    for k in range(n_path):
        px, py = local_xy[k, 0] - ox, local_xy[k, 1] - oy
        local_xy[k, 0], local_xy[k, 1] = oc * px + os_ * py, -os_ * px + oc * py
    local_path_segments(local_xy, n_path, segments)
    rx, ry = poses[b, 0] - ox, poses[b, 1] - oy
    x0, y0, yaw0 = oc * rx + os_ * ry, -os_ * rx + oc * ry, poses[b, 2] - oyaw
    rx, ry = goals[b, 0] - ox, goals[b, 1] - oy
    gx, gy, gyaw = oc * rx + os_ * ry, -os_ * rx + oc * ry, goals[b, 2] - oyaw
    return n_path, goal_arc, to_go, x0, y0, yaw0, gx, gy, gyaw


@nb.njit(cache=True, inline="always")
def choose_mode(x0, y0, yaw0, v_now, w_now, gx, gy, gyaw, to_go, goal_arc, local_xy, local_s, n_path, p,
                obstacle, threshold):
    """2. mode: at the goal's position turn to its heading; facing too far from the path ahead, turn on the spot
    towards it first (Navigation2's RotationShim); otherwise follow the path. (Stopped anywhere within the goal
    checker's tolerance, only the heading is left to fix.)

    Returns ``(rotate, mode, target_yaw, turn, blocked, heading_error)``: ``turn`` [rad] is the signed turn on
    the spot the rotation critic measures what is left of (0: greedy, when no way round is clear, ``blocked``),
    ``heading_error`` [rad] how far the heading is from the target (the turn's length once one is chosen).
    """
    field, inv_res, offset, circles, reach = obstacle
    rotate_distance, angle_lookahead, rotate_to_path_angle = (p.rotate_to_goal_distance, p.path_angle_lookahead,
                                                              p.rotate_to_path_angle)
    goal_distance = math.hypot(x0 - gx, y0 - gy)
    rotate = goal_distance < rotate_distance or (goal_distance < p.xy_tolerance and abs(v_now) <= p.stopped_speed)
    mode = MODE_TURN_TO_GOAL if rotate else MODE_FOLLOW
    target_yaw = gyaw
    if not rotate and to_go > angle_lookahead:  # close to the goal, the path ahead is no guide
        tx, ty = point_at_arc(local_xy, local_s, n_path, min(angle_lookahead, goal_arc))
        toward = math.atan2(ty - y0, tx - x0)
        error = wrap_angle(toward - yaw0)
        # Once turning towards it, keep turning until nearly facing it (the measured angular velocity is
        # the hysteresis), so the turn is not cut short into a diagonal approach.
        settling = (w_now * error > 0.0 and abs(w_now) > OSCILLATION_ANGULAR_DEADBAND
                    and abs(error) > 0.25 * rotate_to_path_angle)
        if (tx - x0) ** 2 + (ty - y0) ** 2 > 1e-4 and (abs(error) > rotate_to_path_angle or settling):
            rotate = True
            mode = MODE_TURN_TO_PATH
            target_yaw = toward
    # Which way to turn: the way the wheelchair is already turning, when that is not much longer than the
    # short way; else the short way; else the long way round: the first whose whole swing to the target
    # heading keeps the footprint clear (turning greedily, the wheelchair would stop against a wall part-way,
    # or swap directions where the target lies nearly behind it, and have to undo the turn).
    heading_error = abs(wrap_angle(yaw0 - target_yaw))
    turn = 0.0
    blocked = False
    if rotate and heading_error > p.yaw_tolerance:
        turn = choose_turn(x0, y0, yaw0, w_now, target_yaw, field, inv_res, offset, circles, reach, threshold)
        if turn != 0.0:
            heading_error = abs(turn)
        blocked = turn == 0.0
    return rotate, mode, target_yaw, turn, blocked, heading_error


@nb.njit(cache=True, inline="always")
def score_window(rotate, now, target_yaw, turn, limits, p, path, obstacle, scoring, scratch, commands,
                 critic_costs):
    """3. score every sample of the dynamic window (one wheelchair, one mode), keeping the cheapest in
    ``commands (2,)`` and its critics' scores in ``critic_costs (C,)`` (the wheelchair's row of the result).

    ``now = (x0, y0, yaw0, v_now, w_now, threshold, between)``; ``p``: the :data:`DWA_PARAMS` record;
    ``path = (local_xy, local_s, segments, n_path, goal_arc, to_go)``; ``obstacle = (field, inv_res, offset,
    circles, reach)``; ``scoring = (critics, forward_critics)``, the critic table and whether a forward-point
    critic is weighted; ``scratch = (bound, moves, raw, circle_reach)``.

    Returns ``(best, admissible, chosen)``: the cheapest total cost (inf: none admissible), how many samples
    were admissible, and the chosen sample's :class:`Rollout` (following the path; else a placeholder).
    """
    x0, y0, yaw0, v_now, w_now, threshold, between = now
    local_xy, local_s, segments, n_path, goal_arc, to_go = path
    field, inv_res, offset, circles, reach = obstacle
    critics, forward_critics = scoring
    bound, moves, raw, circle_reach = scratch
    period, sim_dt, n_steps = p.control_period, p.sim_dt, p.n_steps
    n_v, n_w = p.linear_samples, p.angular_samples
    margin, influence, forward = p.clearance_margin, p.clearance_influence, p.forward_point_distance
    angle_lookahead, rotate_distance = p.path_angle_lookahead, p.rotate_to_goal_distance
    arc_slack = p.path_resolution  # [m] how much farther along the path than travelled a pose may match
    deceleration = limits[3] * p.approach_deceleration  # [m/s²] planned for bends and the goal
    wheel_speed, half_track = limits[5], limits[6]  # the wheels' shared speed limit (0: none)
    chosen = Rollout(0.0, 0.0, v_now, w_now, rotate, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, goal_arc, 0.0, False,
                      0.0, 0.0, 0.0, 0.0, 0.0, yaw0, 0.0, target_yaw, turn)
    v_lo, v_hi, w_lo, w_hi = dynamic_window(v_now, w_now, limits, period)
    n_v_b = n_v
    if rotate:  # brake the linear velocity, turn on the spot
        v_lo = v_hi = min(max(approach(v_now, 0.0, limits[3] * period), -limits[1]), limits[0])
        n_v_b = 1
    else:  # slow down in time for the bends ahead and the goal
        v_cap = path_speed_limit(local_xy, local_s, n_path, goal_arc, to_go, 0.5 * rotate_distance, limits[0],
                                 deceleration, p.corner_angular_speed)
        v_hi = max(min(v_hi, v_cap), v_lo)
        v_lo = min(max(v_lo, -v_cap), v_hi)
    # An arc's displacement is linear in v for a given w, so the trigonometry is done once per angular sample,
    # for a unit linear velocity.
    best = np.inf
    admissible = 0
    for iw in range(n_w):
        w = sample(w_lo, w_hi, iw, n_w)
        w_mean = ramp_mean(w_now, w, limits[4], period)
        ux, uy, yaw_ramp = diff_drive_step_one(0.0, 0.0, yaw0, 1.0, w_mean, period)
        c_ramp, s_ramp = math.cos(yaw_ramp), math.sin(yaw_ramp)
        ix, iy, dyaw = diff_drive_step_one(0.0, 0.0, 0.0, 1.0, w, sim_dt)
        cd, sd = math.cos(dyaw), math.sin(dyaw)
        v_lo_w, v_hi_w = v_lo, v_hi
        if wheel_speed > 0.0:  # the wheels share one speed limit: what turning at w leaves for v
            room = wheel_speed - abs(w) * half_track
            v_lo_w, v_hi_w = max(v_lo, -room), min(v_hi, room)
            if v_lo_w > v_hi_w:
                continue
        for iv in range(n_v_b):
            v = sample(v_lo_w, v_hi_w, iv, n_v_b)
            if rotate:
                ok, stop_yaw = rotation_rollout(x0, y0, yaw0, v_now, w_now, v, w, limits, period, sim_dt, field,
                                                inv_res, offset, circles, threshold)
                if not ok:
                    continue
                rollout = Rollout(v, w, v_now, w_now, True, x0, y0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, goal_arc, 0.0,
                                   False, 0.0, 0.0, 0.0, 0.0, 0.0, yaw0, stop_yaw, target_yaw, turn)
            else:
                v_mean = ramp_mean(v_now, v, limits[3], period)
                step_length = abs(v) * math.hypot(ix, iy)
                for i in range(circles.shape[0]):
                    moves[i] = step_length + abs(dyaw) * circle_reach[i]
                hit_time, clearance_cost, xf, yf, cf, sf, xm, ym = arc_rollout(
                    (x0 + v_mean * ux, y0 + v_mean * uy, c_ramp, s_ramp), (v * ix, v * iy, cd, sd), period, sim_dt,
                    n_steps, field, inv_res, offset, circles, moves, margin, influence, threshold, between, bound)
                # Admissible when the wheelchair could still stop before the first contact (Fox et al.): the
                # constant-velocity arc up to one period plus the braking time covers the braking path.
                if hit_time <= period + max(abs(v) / limits[3], abs(w) / limits[4]):
                    continue
                # Score the last pose before any contact, each pose against the path it could have driven by
                # then (a little slack for the lateral offset).
                last_time = period + n_steps * sim_dt if hit_time == np.inf else hit_time - sim_dt
                travelled = abs(v_mean) * period + abs(v) * (last_time - period)
                mid_steps = n_steps // 2 if last_time - period >= (n_steps // 2) * sim_dt - 1e-9 else 0
                mid_travelled = abs(v_mean) * period + abs(v) * sim_dt * mid_steps
                arc, lateral = nearest_on_local_path(local_xy, local_s, segments, n_path, xf, yf,
                                                     travelled + arc_slack)
                _, mid_lateral = nearest_on_local_path(local_xy, local_s, segments, n_path, xm, ym,
                                                       mid_travelled + arc_slack)
                farc, flateral, tx, ty = 0.0, 0.0, 0.0, 0.0
                if forward_critics:  # else scored for the chosen sample only, in the debrief
                    farc, flateral, tx, ty = forward_point(local_xy, local_s, segments, n_path, xf, yf, cf, sf,
                                                           travelled, arc, forward, arc_slack, angle_lookahead)
                rollout = Rollout(v, w, v_now, w_now, False, xf, yf, cf, sf, lateral, mid_lateral, arc, travelled,
                                   goal_arc, clearance_cost, forward_critics, farc, flateral, travelled + forward,
                                   tx, ty, yaw0, 0.0, target_yaw, turn)
            admissible += 1
            total = score_critics(critics, rollout, raw)
            if total < best:
                best = total
                commands[0], commands[1] = v, w
                critic_costs[:] = raw
                chosen = rollout
    return best, admissible, chosen


@nb.njit(cache=True, inline="always")
def debrief(chosen, path, p, critics, costs):
    """4. debrief: the chosen rollout with its forward point, and the forward-point critics' scores of it in
    ``costs (C,)``, when the scoring skipped them (no such critic weighted: they cannot have changed the
    choice)."""
    local_xy, local_s, segments, n_path, goal_arc, to_go = path
    forward = p.forward_point_distance
    farc, flateral, tx, ty = forward_point(local_xy, local_s, segments, n_path, chosen.x, chosen.y, chosen.cos,
                                           chosen.sin, chosen.travelled, chosen.arc, forward, p.path_resolution,
                                           p.path_angle_lookahead)
    full = Rollout(chosen.v, chosen.w, chosen.v_now, chosen.w_now, False, chosen.x, chosen.y, chosen.cos,
                   chosen.sin, chosen.lateral, chosen.mid_lateral, chosen.arc, chosen.travelled, chosen.goal_arc,
                   chosen.clearance_cost, True, farc, flateral, chosen.travelled + forward, tx, ty, chosen.yaw0,
                   chosen.stop_yaw, chosen.target_yaw, chosen.turn)
    score_forward_critics(critics, full, costs)
    return full


@nb.njit(cache=True)
def store_rollout(rollout, row):
    """Write ``rollout``'s fields, in order, to the float row ``row (R,)`` (booleans as 0 or 1)."""
    k = 0
    for value in literal_unroll(rollout):
        row[k] = value
        k += 1


@nb.njit(cache=True)
def dwa_batch(poses, velocities, path_xy, path_start, goals, grid, limits, params, critics, out):
    """Every wheelchair of the batch through prepare, mode, score and debrief (see ``DWAController.compute``).

    Args:
        poses, velocities, goals: ``(B, 3)``, ``(B, 2)``, ``(B, 3)`` map frame.
        path_xy, path_start: the paths stacked, ``(sum K, 2)`` [m], and their ``(B + 1,)`` row offsets.
        grid: ``(field (H, W) [m], frame (5,), grid_params (2,), circles (n, 3))``: the obstacle model (see
            ``DWAController.obstacle_model``).
        limits: ``(7,)`` :meth:`~lad.control.dwa.DriveLimits.as_array`.
        params: ``(1,)`` :data:`DWA_PARAMS` record array (:func:`pack_params`).
        critics: ``(1,)`` critic table (:func:`lad.control.critics.critic_table`), ``C`` critics.

    Fills ``out (B,)``, the :func:`lad.control.dwa.result_dtype` records of ``DWAResult.table`` (fields
    ``commands (2,)``, ``status``, ``cost``, ``critic_costs (C,)``, ``clearance``, ``distance_to_goal``,
    ``admissible``, ``mode`` and ``rollouts (R,)``, the chosen :class:`Rollout`, nan when none), and returns
    -1, or (writing no output) the first row of ``poses``, ``velocities`` or ``goals`` holding a non-finite
    value (:func:`first_non_finite`, here to spare the caller a kernel call every tick).
    """
    bad = first_non_finite(poses, velocities, goals)
    if bad >= 0 or poses.shape[0] == 0:
        return bad
    field, frame, grid_params, circles = grid
    p = params[0]
    period, margin = p.control_period, p.clearance_margin
    inv_res, offset = grid_params[0], grid_params[1]
    circle_reach = np.sqrt(circles[:, 0] ** 2 + circles[:, 1] ** 2)  # (n,) [m] from base_link's origin
    reach = np.max(circle_reach + circles[:, 2])  # [m] of the footprint's farthest point
    obstacle = (field, inv_res, offset, circles, reach)
    bound = np.empty(circles.shape[0])  # (n,) [m] lower bound on each circle's clearance at the current step
    moves = np.empty(circles.shape[0])  # (n,) [m] bound on each circle's motion per step
    raw = np.empty_like(out[0].critic_costs)  # (C,) each critic's score of the sample at hand
    scratch = (bound, moves, raw, circle_reach)
    local_xy = np.empty((p.n_local, 2))
    local_s = np.empty(p.n_local)
    segments = np.zeros((p.n_local, 3))  # (N, 3) [dx, dy, 1 / length²] of the local path
    # The forward-point critics cost a tenth of the kernel; switched off (the default), a rollout's score
    # cannot depend on them, so they are computed for the chosen rollout only.
    forward_critics = forward_point_weighted(critics)
    scoring = (critics, forward_critics)
    for b in range(poses.shape[0]):
        row = out[b]
        commands, critic_costs = row.commands, row.critic_costs  # (2,), (C,) views of the row
        v_now, w_now = velocities[b, 0], velocities[b, 1]
        n_path, goal_arc, to_go, x0, y0, yaw0, gx, gy, gyaw = prepare(b, poses, path_xy, path_start, goals, frame, p,
                                                                      local_xy, local_s, segments)
        path = (local_xy, local_s, segments, n_path, goal_arc, to_go)
        row.distance_to_goal = to_go
        clearance_now = footprint_clearance_at(field, inv_res, offset, circles, x0, y0, math.cos(yaw0),
                                               math.sin(yaw0))
        row.clearance = clearance_now
        row.cost = np.inf
        critic_costs[:] = np.nan
        row.rollouts[:] = np.nan
        row.admissible = 0
        if goal_reached_one(x0, y0, yaw0, v_now, w_now, gx, gy, gyaw, p.xy_tolerance, p.yaw_tolerance,
                            p.stopped_speed, p.stopped_angular_speed):
            row.status = _ARRIVED
            row.mode = MODE_STOPPED
            _brake(v_now, w_now, limits, period, commands)
            continue
        # Starting closer than the margin, a rollout may move but must not get any closer (a recovery's cue).
        threshold = min(margin, clearance_now)
        between = 0.5 if clearance_now >= margin else 0.0
        rotate, mode_b, target_yaw, turn, blocked, heading_error = choose_mode(
            x0, y0, yaw0, v_now, w_now, gx, gy, gyaw, to_go, goal_arc, local_xy, local_s, n_path, p, obstacle,
            threshold)
        row.mode = mode_b
        now = (x0, y0, yaw0, v_now, w_now, threshold, between)
        # When no admissible turn on the spot gets closer to the target heading (its back against a wall, say),
        # drive instead.
        best, count, chosen = score_window(rotate, now, target_yaw, turn, limits, p, path, obstacle, scoring,
                                           scratch, commands, critic_costs)
        if rotate and not (best < np.inf and critic_costs[ROTATE_TO_GOAL] < heading_error - 1e-3):
            # At the goal's position already facing within the tolerance: settle (driving on to the goal's
            # exact point, centimetres to one side, would only spin the wheelchair round).
            if not (best < np.inf and row.mode == MODE_TURN_TO_GOAL and heading_error <= p.yaw_tolerance):
                rotate = False  # no turn on the spot gets closer to the target heading
                row.mode = MODE_FOLLOW
                best, count, chosen = score_window(rotate, now, target_yaw, turn, limits, p, path, obstacle,
                                                   scoring, scratch, commands, critic_costs)
        row.admissible = count
        if best < np.inf:
            row.status = _OK
            row.cost = best
            if not (rotate or forward_critics):
                chosen = debrief(chosen, path, p, critics, critic_costs)
            store_rollout(chosen, row.rollouts)
            # At rest and choosing to stay so, short of the goal: a dead end unless the path changes (a new
            # plan often finds a way out), so it is flagged, not failed.
            if max(abs(v_now), abs(w_now), abs(commands[0]), abs(commands[1])) <= _AT_REST:
                row.mode = MODE_STOPPED
            elif rotate and blocked:  # turning, greedily, where no way round is clear: the caller's cue
                row.mode = MODE_TURN_BLOCKED
        else:
            row.status = _NO_VALID_CONTROL
            row.mode = MODE_STOPPED
            critic_costs[:] = np.nan  # (a turn on the spot tried first may have left its scores)
            _brake(v_now, w_now, limits, period, commands)
    return -1
