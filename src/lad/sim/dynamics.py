"""Batched differential-drive dynamics with acceleration limits and exact, non-penetrating contact.

One control tick of ``dt`` [s] is split into fixed substeps of about ``substep`` [s]. In each substep:

1. the actual velocity moves towards the (speed-limited) command by at most ``acceleration * h``;
2. the pose integrates along the circular arc of the substep's *mean* velocity, which is exact for the
   linear velocity ramps that step 1 produces in straight-line driving;
3. the arc is checked for contact *along its whole length*, not only at its end: a piece of the path whose
   end poses are farther from every segment (in sum) than any footprint point can move over the piece is
   certainly free; other pieces are halved until certified or found in contact. At contact, a bisection
   finds the last free fraction of the substep to within ``tolerance`` [m] of motion; the wheelchair stops
   there (velocities zero), stays stopped for the rest of the tick, and its contact flag is raised.

Every pose the dynamics return is collision-free by the exact test of :mod:`lad.sim.collision`. A
wheelchair placed overlapping an obstacle (the dynamics never put it there) is in contact: it may only make
moves that end free, or that back its centre away from everything it overlaps without touching anything
new; any other move is refused.

Broad phases keep free space cheap: per tick, only segments within the circumscribed radius plus the
tick's longest possible travel are kept (a bounding-box test per segment of the index's cells around the
wheelchair, :func:`lad.core.segment_index.segments_near`); per substep, the exact checks
run only when one of those is within the radius plus the substep's travel of the centre.

:func:`step_dynamics` is the checked, allocating entry point; the simulator's hot loop can call
:func:`step_dynamics_into` directly with ``spec.footprint`` and ``spec.limits`` and its own output buffers.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from lad.core.errors import InputError
from lad.core.kinematics import diff_drive_step_one, limit_command, ramp, wrap_angle
from lad.core.segment_index import SegmentIndex, build_segment_index, count_near, segments_near
from lad.sim.collision import (
    BROAD_PHASE_MARGIN,
    circumscribed_radius_of,
    distance_placed,
    hits_placed,
    place_footprint,
    point_segment_distance_one,
    segment_hits_placed,
)

#: Default substep [s] and contact tolerance [m].
SUBSTEP = 0.02
CONTACT_TOLERANCE = 1e-3
_MAX_BISECTIONS = 60
_STACK = 128  # intervals pending certification in one substep (depth ~ log2(motion / tolerance))
PARALLEL_MIN_BATCH = 64  # below this, thread start-up costs more than the work it shares


def dynamics_limits(spec) -> np.ndarray:
    """A spec's limits as the ``(5,)`` array the kernels take.

    ``[max_linear_speed [m/s], max_reverse_speed [m/s], max_angular_speed [rad/s],
    max_linear_acceleration [m/s²], max_angular_acceleration [rad/s²]]``.
    """
    return spec.limits


@nb.njit(cache=True)
def _distance_at(footprint, x, y, yaw, v, w, t, segments, index, count, fx, fy):
    """[m] footprint-to-segments distance after moving for ``t`` [s] at (v, w) from (x, y, yaw); 0 if hit."""
    px, py, pyaw = diff_drive_step_one(x, y, yaw, v, w, t)
    place_footprint(footprint, px, py, pyaw, fx, fy)
    return distance_placed(fx, fy, segments, index, count)


@nb.njit(cache=True)
def _hits_at(footprint, x, y, yaw, v, w, t, segments, index, count, fx, fy) -> bool:
    px, py, pyaw = diff_drive_step_one(x, y, yaw, v, w, t)
    place_footprint(footprint, px, py, pyaw, fx, fy)
    return hits_placed(fx, fy, segments, index, count)


@nb.njit(cache=True)
def _last_free(footprint, x, y, yaw, v, w, h, motion, lo, hi, segments, index, count, tolerance, fx, fy):
    """Bisect the substep fraction between a free ``lo`` and a hitting ``hi`` to ``tolerance`` of motion."""
    for _ in range(_MAX_BISECTIONS):
        if (hi - lo) * motion <= tolerance:
            break
        mid = 0.5 * (lo + hi)
        if _hits_at(footprint, x, y, yaw, v, w, mid * h, segments, index, count, fx, fy):
            hi = mid
        else:
            lo = mid
    return lo


@nb.njit(cache=True)
def _free_fraction(footprint, x, y, yaw, v, w, h, motion, d_start, segments, index, count, tolerance, fx, fy):
    """How much of a substep is free of contact: ``(fraction, contact, distance at the end)``.

    ``motion`` [m] bounds how far any footprint point moves over the whole substep. A piece of the path
    whose end distances sum to more than its share of ``motion`` cannot touch anything in between (no
    point can reach an obstacle from both ends); other pieces are halved, left first, until they are
    certified, shorter than ``tolerance`` of motion, or found in contact, then cut by bisection.
    """
    d_end = _distance_at(footprint, x, y, yaw, v, w, h, segments, index, count, fx, fy)
    if d_end == 0.0:
        return _last_free(footprint, x, y, yaw, v, w, h, motion, 0.0, 1.0, segments, index, count,
                          tolerance, fx, fy), True, 0.0
    if d_start + d_end > motion:
        return 1.0, False, d_end
    stack = np.empty((_STACK, 4))  # rows [a, b, distance at a, distance at b], fractions of the substep
    stack[0, 0] = 0.0
    stack[0, 1] = 1.0
    stack[0, 2] = d_start
    stack[0, 3] = d_end
    top = 1
    while top > 0:
        top -= 1
        a, b, da, db = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3]
        if da + db > motion * (b - a) or motion * (b - a) <= tolerance or top + 2 > _STACK:
            continue
        m = 0.5 * (a + b)
        dm = _distance_at(footprint, x, y, yaw, v, w, m * h, segments, index, count, fx, fy)
        if dm == 0.0:
            return _last_free(footprint, x, y, yaw, v, w, h, motion, a, m, segments, index, count,
                              tolerance, fx, fy), True, 0.0
        stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3] = m, b, dm, db
        stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2], stack[top + 1, 3] = a, m, da, dm
        top += 2
    return 1.0, False, d_end


@nb.njit(cache=True)
def _escapes(footprint, x0, y0, yaw0, x1, y1, yaw1, segments, index, count, fx, fy, gx, gy) -> bool:
    """For a wheelchair already overlapping obstacles: does the move touch only segments it already
    overlapped, each with its centre now farther away (it is backing out, not going deeper)?"""
    place_footprint(footprint, x0, y0, yaw0, fx, fy)
    place_footprint(footprint, x1, y1, yaw1, gx, gy)
    for k in range(count):
        n = index[k]
        sx0, sy0, sx1, sy1 = segments[n, 0], segments[n, 1], segments[n, 2], segments[n, 3]
        if not segment_hits_placed(gx, gy, sx0, sy0, sx1, sy1):
            continue
        if not segment_hits_placed(fx, fy, sx0, sy0, sx1, sy1):
            return False
        if point_segment_distance_one(x1, y1, sx0, sy0, sx1, sy1) <= \
                point_segment_distance_one(x0, y0, sx0, sy0, sx1, sy1):
            return False
    return True


@nb.njit(cache=True)
def _step_one(pose, velocity, command, footprint, limits, walls, dt, n_sub, tolerance, out_pose,
              out_velocity) -> bool:
    """Advance one wheelchair by one tick into ``out_pose (3,)``, ``out_velocity (2,)``; returns contact."""
    segments = walls.segments
    x, y, yaw = pose[0], pose[1], pose[2]
    v, w = velocity[0], velocity[1]
    v_cmd, w_cmd = limit_command(command[0], command[1], limits, limits[5], limits[6])
    h = dt / n_sub
    dv = limits[3] * h
    dw = limits[4] * h
    radius = circumscribed_radius_of(footprint)

    # Broad phase for the tick: |v| stays between its start and its command, so the centre travels at
    # most max(|v|, |v_cmd|) * dt along its path; farther segments cannot be reached.
    reach = radius + max(abs(v), abs(v_cmd)) * dt + BROAD_PHASE_MARGIN
    index = np.empty(count_near(walls, x, y, reach), dtype=np.int64)
    count = segments_near(walls, x, y, reach, index)
    near = np.inf
    for k in range(count):
        n = index[k]
        near = min(near, point_segment_distance_one(x, y, segments[n, 0], segments[n, 1], segments[n, 2],
                                                    segments[n, 3]))

    m = footprint.shape[0]
    fx = np.empty(m)
    fy = np.empty(m)
    contact = False
    overlapping = False
    d_now = -1.0  # footprint distance at the current pose when known, else < 0
    if count > 0 and near <= radius + BROAD_PHASE_MARGIN:
        d_now = _distance_at(footprint, x, y, yaw, 0.0, 0.0, 0.0, segments, index, count, fx, fy)
        overlapping = d_now == 0.0
    for _ in range(n_sub):
        v_new, v_mean = ramp(v, v_cmd, dv)
        w_new, w_mean = ramp(w, w_cmd, dw)
        nx, ny, nyaw = diff_drive_step_one(x, y, yaw, v_mean, w_mean, h)
        if count > 0:
            # The footprint stays inside the circle of `radius` around a centre that moves at most
            # |v_mean| * h: with every nearby segment outside that circle, the substep is free.
            near = np.inf
            for k in range(count):
                n = index[k]
                near = min(near, point_segment_distance_one(x, y, segments[n, 0], segments[n, 1],
                                                            segments[n, 2], segments[n, 3]))
            if near <= radius + abs(v_mean) * h + BROAD_PHASE_MARGIN:
                if overlapping:
                    contact = True
                    gx = np.empty(m)
                    gy = np.empty(m)
                    d_now = _distance_at(footprint, nx, ny, nyaw, 0.0, 0.0, 0.0, segments, index, count,
                                         fx, fy)
                    if d_now > 0.0:
                        overlapping = False
                    elif not _escapes(footprint, x, y, yaw, nx, ny, nyaw, segments, index, count, fx, fy,
                                      gx, gy):
                        v = 0.0
                        w = 0.0
                        break
                else:
                    if d_now < 0.0:
                        d_now = _distance_at(footprint, x, y, yaw, 0.0, 0.0, 0.0, segments, index, count,
                                             fx, fy)
                    motion = (abs(v_mean) + abs(w_mean) * radius) * h  # bound on any point's travel
                    fraction, hit, d_now = _free_fraction(footprint, x, y, yaw, v_mean, w_mean, h, motion,
                                                          d_now, segments, index, count, tolerance, fx, fy)
                    if hit:
                        if fraction > 0.0:
                            x, y, yaw = diff_drive_step_one(x, y, yaw, v_mean, w_mean, fraction * h)
                        v = 0.0
                        w = 0.0
                        contact = True
                        break
            else:
                d_now = -1.0
                overlapping = False
        x, y, yaw = nx, ny, nyaw
        v, w = v_new, w_new

    out_pose[0] = x
    out_pose[1] = y
    out_pose[2] = wrap_angle(yaw)
    out_velocity[0] = v
    out_velocity[1] = w
    return contact


@nb.njit(cache=True)
def step_dynamics_into(poses, velocities, commanded, footprint, limits, walls, dt, n_substeps, tolerance,
                       out_poses, out_velocities, out_contact) -> None:
    """The kernel behind :func:`step_dynamics`, writing into preallocated outputs (for the simulator's loop).

    No validation: arrays must be float64 (``out_contact`` bool), inputs finite. The outputs may be the
    input arrays themselves (each row is read before it is written).

    Args:
        poses: ``(B, 3)`` [m, m, rad] map frame.
        velocities: ``(B, 2)`` actual [m/s, rad/s].
        commanded: ``(B, 2)`` commanded [m/s, rad/s].
        footprint: ``(M, 2)`` [m] base_link.
        limits: ``(5,)`` from :func:`dynamics_limits`.
        walls: the :class:`~lad.core.segment_index.SegmentIndex` of the segments ``(N, 4)`` [m], map frame.
        dt: [s] tick length.
        n_substeps: substeps per tick (>= 1).
        tolerance: [m] how close to contact a cut substep stops.
        out_poses: ``(B, 3)`` new poses, yaw wrapped to [-pi, pi).
        out_velocities: ``(B, 2)`` new actual velocities.
        out_contact: ``(B,)`` bool, true where a move was cut at an obstacle.
    """
    for b in range(poses.shape[0]):
        out_contact[b] = _step_one(poses[b], velocities[b], commanded[b], footprint, limits, walls, dt,
                                   n_substeps, tolerance, out_poses[b], out_velocities[b])


@nb.njit(cache=True, parallel=True)
def step_dynamics_into_parallel(poses, velocities, commanded, footprint, limits, walls, dt, n_substeps,
                                tolerance, out_poses, out_velocities, out_contact) -> None:
    """:func:`step_dynamics_into` with the batch shared among threads (worth it for large batches)."""
    for b in nb.prange(poses.shape[0]):
        out_contact[b] = _step_one(poses[b], velocities[b], commanded[b], footprint, limits, walls, dt,
                                   n_substeps, tolerance, out_poses[b], out_velocities[b])


@nb.njit(cache=True)
def _all_finite(a, b, c) -> bool:
    for array in (a, b, c):
        for value in array.flat:
            if not np.isfinite(value):
                return False
    return True


def _batch(name: str, value, width: int) -> np.ndarray:
    array = np.ascontiguousarray(value, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != width:
        raise InputError("step_dynamics", name, array.shape, f"an array of shape (B, {width})")
    return array


def step_dynamics(poses, velocities, commanded, spec, segments, *, dt: float = 0.1, substep: float = SUBSTEP,
                  tolerance: float = CONTACT_TOLERANCE, parallel: bool | None = None):
    """Advance a batch of wheelchairs of one spec by one control tick.

    Pure: the inputs are not modified. Commands beyond the spec's speed limits are clipped to them.

    Args:
        poses: ``(B, 3)`` ``[x, y, yaw]`` in the map frame [m, m, rad].
        velocities: ``(B, 2)`` actual ``[linear, angular]`` [m/s, rad/s].
        commanded: ``(B, 2)`` commanded ``[linear, angular]`` [m/s, rad/s].
        spec: a :class:`lad.sim.spec.WheelchairSpec` (footprint and limits).
        segments: ``(N, 4)`` obstacle segments in the map frame [m], or their
            :class:`~lad.core.segment_index.SegmentIndex` (built here otherwise).
        dt: [s] tick length.
        substep: [s] target substep length; the tick is split into ``round(dt / substep)`` equal substeps.
        tolerance: [m] a move cut at contact stops within this distance of the obstacle, never past it.
        parallel: share the batch among threads; ``None`` does so for batches of 64 or more.

    Returns:
        ``(new_poses (B, 3), new_velocities (B, 2), contact (B,) bool)``; yaw wrapped to [-pi, pi), and
        ``contact`` true where a move was cut at an obstacle during this tick (or the wheelchair started
        the tick overlapping one).

    Raises:
        InputError: an array has the wrong shape or a non-finite value, or a step size is not positive.

    Example:
        >>> from lad.sim.spec import get_spec
        >>> wall = np.array([[2.0, -5.0, 2.0, 5.0]])
        >>> p, v, c = step_dynamics(np.zeros((1, 3)), np.array([[1.0, 0.0]]), np.array([[1.0, 0.0]]),
        ...                         get_spec("arta"), wall)
        >>> round(float(p[0, 0]), 3), bool(c[0])
        (0.1, False)
    """
    poses = _batch("poses", poses, 3)
    velocities = _batch("velocities", velocities, 2)
    commanded = _batch("commanded", commanded, 2)
    if not (velocities.shape[0] == commanded.shape[0] == poses.shape[0]):
        raise InputError("step_dynamics", "velocities/commanded", (velocities.shape, commanded.shape),
                         f"the batch size of poses, {poses.shape[0]}")
    if not _all_finite(poses, velocities, commanded):
        for name, array in (("poses", poses), ("velocities", velocities), ("commanded", commanded)):
            if not np.isfinite(array).all():
                raise InputError("step_dynamics", name, array.tolist(), "finite values")
    walls = segments if isinstance(segments, SegmentIndex) else build_segment_index(segments)
    if not (dt > 0 and substep > 0 and tolerance > 0):
        raise InputError("step_dynamics", "dt/substep/tolerance", (dt, substep, tolerance), "positive values")
    n_substeps = max(1, int(round(dt / substep)))
    b_count = poses.shape[0]
    if parallel is None:
        parallel = b_count >= PARALLEL_MIN_BATCH
    out = (np.empty((b_count, 3)), np.empty((b_count, 2)), np.empty(b_count, dtype=np.bool_))
    kernel = step_dynamics_into_parallel if parallel else step_dynamics_into
    kernel(poses, velocities, commanded, spec.footprint, spec.limits, walls, float(dt), n_substeps,
           float(tolerance), *out)
    return out


def odometry(velocities, rng: np.random.Generator | None = None, *, linear_noise_std: float = 0.0,
             angular_noise_std: float = 0.0) -> np.ndarray:
    """Measured velocities ``(B, 2)`` [m/s, rad/s]: the actual ones plus optional Gaussian noise.

    Args:
        velocities: ``(B, 2)`` actual ``[linear, angular]`` [m/s, rad/s].
        rng: the Generator the noise is drawn from; required when a noise level is non-zero. The same
            seed gives the same measurements.
        linear_noise_std: [m/s] standard deviation of the linear measurement.
        angular_noise_std: [rad/s] standard deviation of the angular measurement.
    """
    velocities = np.array(velocities, dtype=np.float64)
    if velocities.ndim != 2 or velocities.shape[1] != 2:
        raise InputError("odometry", "velocities", velocities.shape, "an array of shape (B, 2)")
    if not (linear_noise_std >= 0 and angular_noise_std >= 0):
        raise InputError("odometry", "noise_std", (linear_noise_std, angular_noise_std), "values >= 0")
    if linear_noise_std == 0 and angular_noise_std == 0:
        return velocities
    if rng is None:
        raise InputError("odometry", "rng", None, "a numpy.random.Generator when noise is requested")
    noise = rng.standard_normal(velocities.shape)
    noise *= np.array([linear_noise_std, angular_noise_std])
    return velocities + noise
