"""Differential-drive kinematics: the one statement of how a wheelchair's velocity and pose change.

The simulator's dynamics, the safety layer's prediction, the DWA's rollouts and the maneuver search all move a
wheelchair with these functions, so what the controllers predict is what the simulator does:

- :func:`wrap_angle`: an angle [rad] to [-pi, pi);
- :func:`limit_command`: a command clipped to the speed limits (and, on a chair whose wheels share one speed
  limit, scaled into it: ``|v| + |w| * track / 2 <= wheel_speed``);
- :func:`approach` and :func:`ramp`: the velocity after a step of bounded acceleration, and its mean over the
  step (a first-order acceleration limit); :func:`ramp_mean`: that mean over a whole period in closed form;
- :func:`diff_drive_step_one`: the pose after driving a circular arc at constant ``(v, w)``, in the map frame;
- :func:`arc_increment`: the same motion as a body-frame displacement and rotation, to integrate a trajectory
  by composing increments (no trigonometry per step).

All are numba functions inlined into the kernels that call them; from Python they are ordinary functions.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: ``limits`` layout the kernels take (``WheelchairSpec.limits``): ``[max_linear_speed [m/s],
#: max_reverse_speed [m/s], max_angular_speed [rad/s], max_linear_acceleration [m/s²],
#: max_angular_acceleration [rad/s²], max_wheel_speed [m/s] (0: the axes are limited independently),
#: half_track [m] (half the wheel separation)]``.
(MAX_LINEAR, MAX_REVERSE, MAX_ANGULAR, LINEAR_ACCELERATION, ANGULAR_ACCELERATION, WHEEL_SPEED,
 HALF_TRACK) = range(7)
N_LIMITS = 7


def kernel_limits(limits) -> np.ndarray:
    """``limits`` as the ``(7,)`` float64 array of :data:`N_LIMITS` the kernels take; a ``(5,)`` array (no
    shared wheel limit) gets ``max_wheel_speed = 0`` and ``half_track = 0``.

    Example:
        >>> kernel_limits([1.0, 0.5, 1.0, 0.8, 1.5]).tolist()
        [1.0, 0.5, 1.0, 0.8, 1.5, 0.0, 0.0]
    """
    limits = np.asarray(limits, dtype=np.float64).ravel()
    if limits.shape == (N_LIMITS,):
        return limits.copy()
    if limits.shape != (5,):
        raise ValueError(f"limits has shape {limits.shape}; expected (5,) or ({N_LIMITS},) "
                         "[max_linear_speed, max_reverse_speed, max_angular_speed, max_linear_acceleration, "
                         "max_angular_acceleration(, max_wheel_speed, half_track)]")
    return np.concatenate([limits, np.zeros(2)])


@nb.njit(cache=True, inline="always")
def wrap_angle(angle):
    """An angle [rad], or an array of them, wrapped to [-pi, pi).

    Example:
        >>> round(wrap_angle(3.5 * math.pi), 6)
        -1.570796
    """
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


@nb.njit(cache=True, inline="always")
def limit_command(v: float, w: float, limits, wheel_speed: float, half_track: float):
    """``(v, w)`` [m/s, rad/s] clipped to the speed limits ``limits (5,)``, then, when ``wheel_speed`` [m/s] is
    positive, scaled so that neither wheel exceeds it: ``|v| + |w| * half_track <= wheel_speed`` (both axes by
    the same factor, so the arc's curvature is kept, as a chair's motor controller does). ``wheel_speed <= 0``:
    the axes are limited independently.

    Example:
        >>> limits = np.array([1.0, 0.5, 1.0, 1.0, 1.0])
        >>> limit_command(2.0, 0.0, limits, 0.0, 0.3), limit_command(1.0, 1.0, limits, 1.0, 0.25)
        ((1.0, 0.0), (0.8, 0.8))
    """
    v = min(max(v, -limits[MAX_REVERSE]), limits[MAX_LINEAR])
    w = min(max(w, -limits[MAX_ANGULAR]), limits[MAX_ANGULAR])
    if wheel_speed > 0.0:
        wheel = abs(v) + abs(w) * half_track
        if wheel > wheel_speed:
            scale = wheel_speed / wheel
            v, w = v * scale, w * scale
    return v, w


@nb.njit(cache=True, inline="always")
def approach(current: float, target: float, max_delta: float) -> float:
    """Move ``current`` towards ``target`` by at most ``max_delta`` (a first-order acceleration limit)."""
    d = target - current
    if d > max_delta:
        return current + max_delta
    if d < -max_delta:
        return current - max_delta
    return target


@nb.njit(cache=True, inline="always")
def ramp(current: float, target: float, max_delta: float):
    """``(new, mean)``: the velocity after a step in which it moves towards ``target`` by at most
    ``max_delta`` (:func:`approach`), and its mean over the step (a linear ramp, then constant at the target
    for the rest of the step once it is reached).

    Example:
        >>> ramp(0.0, 1.0, 0.5), ramp(0.0, 0.25, 0.5)
        ((0.5, 0.25), (0.25, 0.1875))
    """
    new = approach(current, target, max_delta)
    gap = abs(target - current)
    if gap <= max_delta:
        if max_delta <= 0.0:
            return new, target
        f = gap / max_delta  # fraction of the step spent ramping, then constant
        return new, 0.5 * (current + target) * f + target * (1.0 - f)
    return new, 0.5 * (current + new)


@nb.njit(cache=True, inline="always")
def ramp_mean(current: float, target: float, acceleration: float, period: float) -> float:
    """The mean of :func:`ramp` over a whole ``period`` [s] at ``acceleration``, in closed form: the velocity
    ramps from ``current`` to ``target`` (reached within the period; the DWA's window keeps it so) and holds.
    The same law as ``ramp(current, target, acceleration * period)[1]``, to rounding (``test_one_kinematics``).
    """
    duration = min(abs(target - current) / acceleration, period)
    return target - (target - current) * duration / (2.0 * period)


@nb.njit(cache=True, inline="always")
def diff_drive_step_one(x: float, y: float, yaw: float, v: float, w: float, dt: float):
    """Integrate one pose exactly along a circular arc for ``dt`` [s] at (``v`` [m/s], ``w`` [rad/s]).

    Returns the new ``(x, y, yaw)``; yaw is not wrapped (callers wrap when they store it).
    """
    if abs(w) < 1e-9:
        c = np.cos(yaw + 0.5 * w * dt)
        s = np.sin(yaw + 0.5 * w * dt)
        return x + v * dt * c, y + v * dt * s, yaw + w * dt
    r = v / w
    yaw1 = yaw + w * dt
    return x + r * (np.sin(yaw1) - np.sin(yaw)), y - r * (np.cos(yaw1) - np.cos(yaw)), yaw1


@nb.njit(cache=True, inline="always")
def arc_increment(v: float, w: float, t: float):
    """The motion of :func:`diff_drive_step_one` from the origin, for composing a trajectory step by step:
    ``(dx, dy, cos, sin)``, the displacement [m] in the start's frame and the rotation's cosine and sine.

    For turns under 0.05 rad (every substep of a wheelchair's) the sines are series, exact to ~1e-11 m and
    free of trigonometry. A pose ``(x, y, c, s)`` moves to ``(x + c dx - s dy, y + s dx + c dy)`` and turns
    to ``(c cos - s sin, s cos + c sin)``.
    """
    a = w * t
    if abs(a) < 0.05:
        a2 = a * a
        sinc = 1.0 - a2 / 6.0 + a2 * a2 / 120.0  # sin(a) / a
        cosc = a * (0.5 - a2 / 24.0 + a2 * a2 / 720.0)  # (1 - cos(a)) / a
        s, c = a * sinc, 1.0 - a * cosc
    else:
        s, c = math.sin(a), math.cos(a)
        sinc, cosc = s / a, (1.0 - c) / a
    d = v * t
    return d * sinc, d * cosc, c, s


@nb.njit(cache=True)
def diff_drive_step(poses: np.ndarray, velocities: np.ndarray, dt: float) -> np.ndarray:
    """Integrate a batch of poses ``(B, 3)`` with velocities ``(B, 2)`` [m/s, rad/s] for ``dt`` [s].

    Returns new poses ``(B, 3)`` with yaw wrapped to [-pi, pi); the inputs are not modified.
    """
    out = np.empty_like(poses)
    for b in range(poses.shape[0]):
        x, y, yaw = diff_drive_step_one(poses[b, 0], poses[b, 1], poses[b, 2],
                                        velocities[b, 0], velocities[b, 1], dt)
        out[b, 0] = x
        out[b, 1] = y
        out[b, 2] = wrap_angle(yaw)
    return out
