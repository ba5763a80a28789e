"""Differential-drive kinematics, shared by the simulator and the local controller's rollouts."""

from __future__ import annotations

import numba as nb
import numpy as np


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
        out[b, 2] = (yaw + np.pi) % (2.0 * np.pi) - np.pi
    return out


@nb.njit(cache=True, inline="always")
def approach(current: float, target: float, max_delta: float) -> float:
    """Move ``current`` towards ``target`` by at most ``max_delta`` (a first-order acceleration limit)."""
    d = target - current
    if d > max_delta:
        return current + max_delta
    if d < -max_delta:
        return current - max_delta
    return target
