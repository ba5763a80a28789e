"""Numba kernels of the safety layer (:mod:`lad.control.safety` explains the method).

Per wheelchair and tick: readings to points in base_link, the corridor's free distance and the speed caps,
obstacle avoidance's bending, the predicted trajectory (one control period towards the command, then braking,
integrated as the dynamics do) sampled so that no footprint point moves more than ``SAMPLE_SPACING`` between
two samples, and its check: relative to the footprint each reading moves along the chords between samples,
and each chord is clipped exactly against the footprint's convex hull inflated by the margin (plus the
chord's bow, well under a millimetre). Bounding boxes of the footprint over groups of samples keep readings
away from the trajectory out of the exact test.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from lad.control.safety_memory import MIN_SHADOW_STEP, SHADOW_DEPTH, SafetyMemory, recall_one, remember_one
from lad.core.kinematics import arc_increment, kernel_limits, limit_command, ramp

PREDICTION_SUBSTEP = 0.02  # [s] integration step of predicted trajectories (the simulator's default)
SAMPLE_SPACING = 0.02  # [m] the most any footprint point moves between two checked poses
PARALLEL_MIN_BATCH = 64  # below this, thread start-up costs more than the work it shares
_CREEP = 1e-9  # [m] rounding allowance: inside the margin, no move may bring a reading closer
_CHUNK = 8  # checked poses per bounding box
_BISECTIONS = 8
_SEED_STRIDE = 16  # the nearest reading's search starts from the nearest of every 16th channel

# Modes and action flags (SafetyMode / SafetyAction).
_CA, _OA, _OFF = 0, 1, 2
_LINEAR_LIMITED, _ANGULAR_LIMITED, _STOPPED, _BENT, _UNAVOIDABLE, _MEMORY_FULL = 1, 2, 4, 8, 16, 32


class SafetyParams(NamedTuple):
    """The numbers of a safety filter the kernels read (:func:`safety_params` makes them from its config)."""

    stop: float  # [m] stop distance ahead of the footprint
    slow: float  # [m] slow-down distance
    margin: float  # [m] the footprint's margin
    period: float  # [s] control period: how long a command is held before braking
    linear_deceleration: float  # [m/s²] braking assumed by the prediction
    angular_deceleration: float  # [rad/s²]
    gain: float  # obstacle avoidance's bending gain
    rho: float  # [m] the footprint's circumscribed radius
    spacing: float  # [m] SAMPLE_SPACING
    n_substeps: int  # integration steps of the control period
    mode: int  # 0 collision avoidance, 1 obstacle avoidance, 2 off
    n_samples: int  # capacity of a predicted trajectory (see sample_buffer)
    memory: bool  # readings in blind spots are remembered
    memory_radius: float  # [m] how far from base_link the memory keeps readings
    box: np.ndarray  # (4,) [m] the hull's [x_min, x_max, y_min, y_max]
    limits: np.ndarray  # (N_LIMITS,) lad.core.kinematics.kernel_limits of the wheelchair


def safety_params(*, stop, slow, margin, period, lin_dec, ang_dec, gain, rho, mode, box, limits, memory_radius,
                  memory) -> SafetyParams:
    """Everything the kernels need to know about the filter (distances [m], decelerations, the mode code)."""
    n_sub = max(1, int(round(period / PREDICTION_SUBSTEP)))
    box = np.array(box, dtype=np.float64)
    box.flags.writeable = False
    return SafetyParams(float(stop), float(slow), float(margin), float(period), float(lin_dec), float(ang_dec),
                        float(gain), float(rho), SAMPLE_SPACING, n_sub, int(mode),
                        _sample_capacity(limits, lin_dec, ang_dec, period, n_sub, rho), bool(memory),
                        float(memory_radius), box, kernel_limits(limits))


def sample_buffer(params: SafetyParams) -> np.ndarray:
    """Scratch ``(K, 4)`` for :func:`predict_trajectory`, as large as any trajectory of the filter can need."""
    return np.empty((params.n_samples, 4))


def _sample_capacity(limits, lin_dec: float, ang_dec: float, period: float, n_sub: int, rho: float) -> int:
    """Poses a predicted trajectory can need, for velocities up to twice the limits (noisy odometry)."""
    v, w = 2.0 * max(limits[0], limits[1]), 2.0 * limits[2]
    h = period / n_sub
    brake_steps = math.ceil(max(v / (lin_dec * h), w / (ang_dec * h))) + 2
    travel = v * period + v * v / (2 * lin_dec) + (w * period + w * w / (2 * ang_dec)) * rho
    return int(math.ceil(travel / SAMPLE_SPACING)) + n_sub + brake_steps + 4


@nb.njit(cache=True)
def predict_trajectory(v0, w0, vc, wc, limits, params, samples) -> int:
    """Sample the trajectory from pose 0: ramp from ``(v0, w0)`` towards ``(vc, wc)`` at the acceleration
    limits for one period, then brake to rest at the filter's decelerations, integrated as the dynamics do
    (:func:`lad.core.kinematics.ramp` per substep, the arc of the substep's mean velocity).

    Writes ``samples[k] = [x, y, cos(yaw), sin(yaw)]`` and returns their number (-1: the buffer is too small).
    Consecutive samples (and pose 0 and the first) are at most ``spacing`` of footprint motion apart.
    """
    n_sub = params.n_substeps
    h = params.period / n_sub
    spacing, rho = params.spacing, params.rho
    x, y, c, s = 0.0, 0.0, 1.0, 0.0
    v, w = v0, w0
    travelled = 0.0
    k = 0
    for phase in range(2):
        if phase == 0:
            tv, tw, dv, dw, steps = vc, wc, limits[3] * h, limits[4] * h, n_sub
        else:
            tv, tw, dv, dw = 0.0, 0.0, params.linear_deceleration * h, params.angular_deceleration * h
            steps = int(math.ceil(max(abs(v) / dv, abs(w) / dw))) + 1
        for _ in range(steps):
            v, vm = ramp(v, tv, dv)
            w, wm = ramp(w, tw, dw)
            delta = (abs(vm) + abs(wm) * rho) * h  # bound on any footprint point's travel in the step
            if delta == 0.0:
                continue
            pieces = int(math.ceil(delta / spacing))
            # Usually one piece: skip the divisions by 1 (exact, so the same values), on the critical path.
            dp = delta if pieces == 1 else delta / pieces
            dx, dy, dc, ds = arc_increment(vm, wm, h if pieces == 1 else h / pieces)
            for _ in range(pieces):
                if travelled + dp > spacing and travelled > 0.0:  # sample before the spacing is exceeded
                    if k == samples.shape[0]:
                        return -1
                    samples[k, 0], samples[k, 1], samples[k, 2], samples[k, 3] = x, y, c, s
                    k += 1
                    travelled = 0.0
                x, y = x + c * dx - s * dy, y + s * dx + c * dy
                c, s = c * dc - s * ds, s * dc + c * ds
                travelled += dp
    if travelled > 0.0:
        if k == samples.shape[0]:
            return -1
        samples[k, 0], samples[k, 1], samples[k, 2], samples[k, 3] = x, y, c, s
        k += 1
    return k


@nb.njit(cache=True, inline="always")
def _hull_excess(x, y, halfplanes):
    """max over the hull's edges of ``n·p - offset``: <= 0 inside, a lower bound of the distance outside."""
    g = -np.inf
    for j in range(halfplanes.shape[0]):
        g = max(g, halfplanes[j, 0] * x + halfplanes[j, 1] * y - halfplanes[j, 2])
    return g


@nb.njit(cache=True, inline="always")
def _chord_enters(x0, y0, x1, y1, halfplanes, limit) -> bool:
    """Does the segment ``(x0, y0)-(x1, y1)`` meet the hull inflated by ``limit`` (``n·q <= offset + limit``
    for every edge)? Clips the segment's parameter interval edge by edge (Cyrus-Beck)."""
    t_in, t_out = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    for j in range(halfplanes.shape[0]):
        nx, ny = halfplanes[j, 0], halfplanes[j, 1]
        room = halfplanes[j, 2] + limit - (nx * x0 + ny * y0)
        rate = nx * dx + ny * dy
        if rate == 0.0:
            if room < 0.0:
                return False  # parallel to this edge and outside it
        elif rate > 0.0:
            t_out = min(t_out, room / rate)
        else:
            t_in = max(t_in, room / rate)
        if t_in > t_out:
            return False
    return True


@nb.njit(cache=True)
def _violates(px, py, n, samples, k_count, halfplanes, hull, margin, chord_pad, boxes) -> bool:
    """True when a point comes within the margin of the hull somewhere along the sampled trajectory.

    Relative to the footprint, each point moves along the chords between consecutive samples (pose 0 first);
    a chord is tested exactly, and ``chord_pad`` covers how far the true path bows away from it. A point
    already within the margin may not come any closer (sliding past at the same clearance is allowed).
    """
    inflate = margin + chord_pad
    n_chunks = (k_count + _CHUNK - 1) // _CHUNK
    all_lo_x, all_hi_x, all_lo_y, all_hi_y = np.inf, -np.inf, np.inf, -np.inf  # the box of every chunk
    for ch in range(n_chunks):  # box of the footprint over the chords ending at this chunk's samples
        lo_x, hi_x, lo_y, hi_y = np.inf, -np.inf, np.inf, -np.inf
        for k in range(ch * _CHUNK - 1, min(k_count, (ch + 1) * _CHUNK)):
            tx, ty, c, s = (0.0, 0.0, 1.0, 0.0) if k < 0 else (samples[k, 0], samples[k, 1], samples[k, 2],
                                                               samples[k, 3])
            for j in range(hull.shape[0]):
                vx = tx + c * hull[j, 0] - s * hull[j, 1]
                vy = ty + s * hull[j, 0] + c * hull[j, 1]
                lo_x, hi_x, lo_y, hi_y = min(lo_x, vx), max(hi_x, vx), min(lo_y, vy), max(hi_y, vy)
        boxes[ch, 0], boxes[ch, 1] = lo_x - inflate, hi_x + inflate
        boxes[ch, 2], boxes[ch, 3] = lo_y - inflate, hi_y + inflate
        all_lo_x, all_hi_x = min(all_lo_x, boxes[ch, 0]), max(all_hi_x, boxes[ch, 1])
        all_lo_y, all_hi_y = min(all_lo_y, boxes[ch, 2]), max(all_hi_y, boxes[ch, 3])
    for i in range(n):
        x, y = px[i], py[i]
        if x < all_lo_x or x > all_hi_x or y < all_lo_y or y > all_hi_y:
            continue
        limit = np.nan  # the point's threshold, computed once the point is near the trajectory
        for ch in range(n_chunks):
            if x < boxes[ch, 0] or x > boxes[ch, 1] or y < boxes[ch, 2] or y > boxes[ch, 3]:
                continue
            if limit != limit:
                limit = min(inflate, _hull_excess(x, y, halfplanes) - _CREEP)
            k = ch * _CHUNK - 1
            if k < 0:
                qx, qy = x, y
            else:
                dx, dy, c, s = x - samples[k, 0], y - samples[k, 1], samples[k, 2], samples[k, 3]
                qx, qy = c * dx + s * dy, c * dy - s * dx
            for k in range(ch * _CHUNK, min(k_count, (ch + 1) * _CHUNK)):
                dx, dy, c, s = x - samples[k, 0], y - samples[k, 1], samples[k, 2], samples[k, 3]
                rx, ry = c * dx + s * dy, c * dy - s * dx  # the point in the footprint's frame at sample k
                if _chord_enters(qx, qy, rx, ry, halfplanes, limit):
                    return True
                qx, qy = rx, ry
    return False


@nb.njit(cache=True)
def _safe(vc, wc, v0, w0, px, py, n, halfplanes, hull, limits, params, r_max, samples, boxes) -> bool:
    k_count = predict_trajectory(v0, w0, vc, wc, limits, params, samples)
    if k_count < 0:
        return False
    # Between samples the footprint turns by at most spacing / rho, so a point at r_max from the turning
    # centre bows at most r_max * angle² / 8 off its chord (doubled for the ramps).
    angle = params.spacing / params.rho
    return not _violates(px, py, n, samples, k_count, halfplanes, hull, params.margin,
                         0.25 * r_max * angle * angle, boxes)


@nb.njit(cache=True, inline="always")
def _outline_distance(x, y, edges):
    """[m] distance from ``(x, y)`` to the footprint's outline ``edges (M, 4)``."""
    d2 = np.inf
    for j in range(edges.shape[0]):
        ax, ay = edges[j, 0], edges[j, 1]
        ex, ey = edges[j, 2] - ax, edges[j, 3] - ay
        ee = ex * ex + ey * ey
        t = 0.0 if ee <= 0.0 else min(max(((x - ax) * ex + (y - ay) * ey) / ee, 0.0), 1.0)
        dx, dy = x - ax - t * ex, y - ay - t * ey
        d2 = min(d2, dx * dx + dy * dy)
    return math.sqrt(d2)


@nb.njit(cache=True, inline="always")
def _family(s, vc, wc):
    """The degraded commands searched when ``(vc, wc)`` is unsafe: s in (1, 2] scales v, s in [0, 1] then ω."""
    if s > 1.0:
        return (s - 1.0) * vc, wc
    return 0.0, s * wc


@nb.njit(cache=True)
def _filter_one(cmd, scan, vel, extra, n_extra, trig, halfplanes, hull, edges, params, px, py, samples, boxes):
    """One wheelchair: ``(v, w, scale_v, scale_w, nearest, free_distance, action)`` (a tuple: no array to
    allocate)."""
    stop, slow, margin, period = params.stop, params.slow, params.margin, params.period
    lin_dec, ang_dec = params.linear_deceleration, params.angular_deceleration
    rho, pad = params.rho, 0.5 * params.spacing
    mode = params.mode
    box, limits = params.box, params.limits
    v0, w0 = vel[0], vel[1]
    v_u, w_u = limit_command(cmd[0], cmd[1], limits, limits[5], limits[6])
    big_v, big_w = max(abs(v0), abs(v_u)), max(abs(w0), limits[2] if mode == _OA else abs(w_u))
    reach = (big_v * period + big_v * big_v / (2.0 * lin_dec)
             + (big_w * period + big_w * big_w / (2.0 * ang_dec)) * rho + margin + 2.0 * pad)
    r_consider = rho + max(reach, slow + margin)
    r_safe = rho + reach  # points beyond cannot be reached by any trajectory of this tick

    # Readings to points in base_link (nan invalid, +inf free) and the nearest one. Its search starts from the
    # nearest of a few readings, so that the lower bounds below skip most readings from the first one on (the
    # minimum is the same whichever candidate it starts from).
    n = 0
    near = 0  # points that some trajectory of this tick could reach
    n_scan = scan.shape[0]
    r_seed, k_seed = np.inf, -1
    for k in range(0, n_scan, _SEED_STRIDE):
        if scan[k] < r_seed:  # also skips nan
            r_seed, k_seed = scan[k], k
    nearest = np.inf if k_seed < 0 else _outline_distance(r_seed * trig[0, k_seed], r_seed * trig[1, k_seed], edges)
    for k in range(n_scan + n_extra):
        if k < n_scan:
            r = scan[k]
            if not r < r_consider and not r - rho < nearest:  # also skips nan and +inf
                continue
            x, y = r * trig[0, k], r * trig[1, k]
        else:
            x, y = extra[k - n_scan, 0], extra[k - n_scan, 1]
            r = math.sqrt(x * x + y * y)
        if r - rho < nearest and _hull_excess(x, y, halfplanes) < nearest:  # lower bounds first
            nearest = min(nearest, _outline_distance(x, y, edges))
        if r < r_consider:
            px[n], py[n] = x, y
            if r < r_safe:
                near += 1
            n += 1

    # Stage 1: free distance in the corridor along the motion; obstacle avoidance's repulsion per side.
    forward, backward = v_u > 0.0, v_u < 0.0
    free = np.inf
    push_left, push_right = 0.0, 0.0
    for i in range(n):
        x, y = px[i], py[i]
        if box[2] - margin < y < box[3] + margin:
            if forward and x > box[1]:
                free = min(free, x - box[1])
            elif backward and x < box[0]:
                free = min(free, box[0] - x)
        if mode == _OA and ((forward and x > 0.0) or (backward and x < 0.0)):
            g = _hull_excess(x, y, halfplanes)
            if g < slow:
                weight = (1.0 - max(g, 0.0) / slow) ** 2
                if y > 0.0:
                    push_left = max(push_left, weight)
                else:
                    push_right = max(push_right, weight)
    if mode == _OFF:
        return cmd[0], cmd[1], 1.0, 1.0, nearest, free, 0

    action = 0
    v_b, w_b = v_u, w_u
    if mode == _OA and v_u != 0.0:
        w_b = w_u - (1.0 if forward else -1.0) * params.gain * limits[2] * (push_left - push_right)
        w_b = min(max(w_b, -limits[2]), limits[2])
        if limits[5] > 0.0:  # wheels sharing one speed limit: turning harder leaves less speed
            v_b, w_b = limit_command(v_u, w_b, limits, limits[5], limits[6])
        if w_b != w_u:
            action |= _BENT
    v_c = v_b
    if v_u != 0.0 and free < np.inf:
        room = free - stop
        cap = 0.0
        if room > 0.0:
            cap = lin_dec * (-period + math.sqrt(period * period + 2.0 * room / lin_dec))
            cap = min(cap, (limits[0] if forward else limits[1]) * min(1.0, room / (slow - stop)))
        if abs(v_b) > cap:
            v_c = cap if forward else -cap

    # Stage 2: verify the trajectory; degrade along the family when it fails.
    out_v, out_w = v_c, w_b
    if near > 0 and (v_c != 0.0 or w_b != 0.0 or v0 != 0.0 or w0 != 0.0):
        if not _safe(v_c, w_b, v0, w0, px, py, n, halfplanes, hull, limits, params, r_safe, samples, boxes):
            if not _safe(0.0, 0.0, v0, w0, px, py, n, halfplanes, hull, limits, params, r_safe, samples, boxes):
                action |= _UNAVOIDABLE
            lo, hi = 0.0, 2.0
            if v_c != 0.0 or w_b != 0.0:
                for _ in range(_BISECTIONS):
                    mid = 0.5 * (lo + hi)
                    cv, cw = _family(mid, v_c, w_b)
                    if _safe(cv, cw, v0, w0, px, py, n, halfplanes, hull, limits, params, r_safe, samples, boxes):
                        lo = mid
                    else:
                        hi = mid
            out_v, out_w = _family(lo, v_c, w_b)
    if abs(out_v) < abs(v_u):
        action |= _LINEAR_LIMITED
    if abs(out_w) < abs(w_b):
        action |= _ANGULAR_LIMITED
    if out_v == 0.0 and out_w == 0.0 and (cmd[0] != 0.0 or cmd[1] != 0.0):
        action |= _STOPPED
    scale_v = out_v / cmd[0] if cmd[0] != 0.0 else 1.0
    scale_w = out_w / cmd[1] if cmd[1] != 0.0 else 1.0
    return out_v, out_w, scale_v, scale_w, nearest, free, action


class SafetyGeometry(NamedTuple):
    """A safety filter's arrays, as :func:`filter_batch` takes them (its numbers are :class:`SafetyParams`).

    Shapes: trig ``(2, C)`` cos and sin of the channels; halfplanes ``(H, 3)`` the hull's ``[n_x, n_y, offset]``;
    hull ``(H, 2)``; edges ``(M, 4)``; the blind zone (see :class:`lad.control.safety_memory.BlindZone`):
    ``blind, viewer (G, G)``, ``mounts (S, 2)``; ``windows (2, C)`` (see
    :func:`lad.control.safety_memory.channel_windows`).
    """

    trig: np.ndarray
    halfplanes: np.ndarray
    hull: np.ndarray
    edges: np.ndarray
    blind: np.ndarray
    viewer: np.ndarray
    mounts: np.ndarray
    windows: np.ndarray


@nb.njit(cache=True)
def _filter_rows(lo, hi, commands, scans, velocities, geometry, params, memory, new_memory, out, scale, nearest,
                 free, action) -> bool:
    """Wheelchairs ``lo .. hi - 1``: recall the memory, filter, remember (see :func:`filter_batch`).

    Returns False (and stops) at a non-finite command, velocity or pose.
    """
    g, params = SafetyGeometry(*geometry), SafetyParams(*params)
    old, new = SafetyMemory(*memory), SafetyMemory(*new_memory)
    trig, halfplanes, hull, edges = g.trig, g.halfplanes, g.hull, g.edges
    blind, viewer, mounts, windows = g.blind, g.viewer, g.mounts, g.windows
    mem_points, mem_live, mem_counts, mem_poses = old.points, old.live_from, old.counts, old.poses
    new_points, new_live, new_counts, poses = new.points, new.live_from, new.counts, new.poses
    use_memory = params.memory
    radius = params.memory_radius
    room = max(0, new_points.shape[1] - scans.shape[1])  # what the memory keeps beside a scan
    shadow_step = max(1.5 * params.margin, MIN_SHADOW_STEP)
    n_samples = params.n_samples
    samples = np.empty((n_samples, 4))
    boxes = np.empty(((n_samples + _CHUNK - 1) // _CHUNK, 4))
    for b in range(lo, hi):
        finite = (math.isfinite(commands[b, 0]) and math.isfinite(commands[b, 1])
                  and math.isfinite(velocities[b, 0]) and math.isfinite(velocities[b, 1]))
        n_extra = 0
        full = False
        # Scratch sized by what this wheelchair's memory can bring back (each reading of the last tick may
        # come with its shadow), so that a short memory costs little.
        bound = 0
        if use_memory:
            shadowed = (mem_counts[b] - mem_live[b]) * (int(SHADOW_DEPTH / shadow_step) + 1)
            bound = min(room, mem_live[b] + shadowed)
        extra, extra_odom = np.empty((bound, 2)), np.empty((bound, 2))  # remembered: base_link, odometry
        px, py = np.empty(scans.shape[1] + bound), np.empty(scans.shape[1] + bound)
        if use_memory:
            finite = finite and math.isfinite(poses[b, 0]) and math.isfinite(poses[b, 1]) \
                and math.isfinite(poses[b, 2])
            if finite:
                slots = 16
                while slots < 2 * bound + 1:
                    slots *= 2
                keys, stamps = np.empty((slots, 2), np.int32), np.zeros(slots, np.int32)  # hash set of cells
                n_extra, full = recall_one(mem_points[b], mem_live[b], mem_counts[b], mem_poses[b], poses[b],
                                           blind, viewer, mounts, radius, shadow_step, keys, stamps, 1,
                                           extra_odom, extra)
        if not finite:
            return False
        v, w, scale_v, scale_w, near_b, free_b, flags = _filter_one(
            commands[b], scans[b], velocities[b], extra, n_extra, trig, halfplanes, hull, edges, params, px, py,
            samples, boxes)
        if use_memory:
            new_live[b] = n_extra
            new_counts[b] = remember_one(scans[b], trig, windows, extra_odom, n_extra, poses[b], blind, radius,
                                         new_points[b])
        out[b, 0], out[b, 1] = v, w
        scale[b, 0], scale[b, 1] = scale_v, scale_w
        nearest[b], free[b], action[b] = near_b, free_b, flags | (_MEMORY_FULL if full else 0)
    return True


@nb.njit(cache=True, parallel=True)
def _filter_parallel(n_threads, commands, scans, velocities, geometry, params, memory, new_memory, out, scale,
                     nearest, free, action) -> bool:
    per = (commands.shape[0] + n_threads - 1) // n_threads
    ok = np.ones(n_threads, dtype=np.bool_)
    for t in nb.prange(n_threads):
        ok[t] = _filter_rows(t * per, min(commands.shape[0], (t + 1) * per), commands, scans, velocities, geometry,
                             params, memory, new_memory, out, scale, nearest, free, action)
    return ok.all()


def filter_batch(commands, scans, velocities, geometry: tuple, params: tuple, memory: SafetyMemory,
                 new_memory: SafetyMemory, out, scale, nearest, free, action) -> bool:
    """Filter every wheelchair of the batch into the preallocated outputs (threads for large batches).

    Shapes: commands, velocities, out, scale ``(B, 2)``; scans ``(B, C)``; ``geometry`` and ``params`` the
    filter's :class:`SafetyGeometry` and :class:`SafetyParams` as plain tuples (``tuple(record)``, made once per
    filter); ``memory`` last tick's :class:`~lad.control.safety_memory.SafetyMemory`
    (``points (B, E, 2)``, ``live_from, counts (B,)``, ``poses (B, 3)``), ``new_memory`` this tick's, written in
    place but its ``poses`` (``points (B, W, 2)``, ``live_from, counts (B,)``; unused unless the memory flag of
    the parameters is set); nearest, free ``(B,)``; action ``(B,)`` int8. Returns False when a command,
    velocity or pose is not finite (the outputs are then incomplete).
    """
    # The records go to the kernels as plain tuples, named again inside: numba types a NamedTuple argument in
    # Python at every call, a plain tuple as fast as arrays. (A tuple nested in one cannot cross into the threads'
    # loop, hence the geometry and its numbers apart.)
    args = (commands, scans, velocities, geometry, params, tuple(memory), tuple(new_memory), out, scale, nearest,
            free, action)
    if commands.shape[0] >= PARALLEL_MIN_BATCH:
        return _filter_parallel(nb.get_num_threads(), *args)
    return _filter_rows(0, commands.shape[0], *args)
