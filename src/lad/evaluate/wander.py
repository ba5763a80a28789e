"""A reactive wandering rule for benchmarks: keeps robots moving through a course without a planner.

Both sides of a peer comparison drive with this same rule on their own scans, so they do the same work.
"""

from __future__ import annotations

import math

import numpy as np

CRUISE_SPEED = 0.5  # [m/s] forward speed while the way ahead is clear
TURN_RATE = 1.0  # [rad/s] the fastest turn


def wander_twist(ranges: np.ndarray, angles: np.ndarray, robot_radius: float, range_max: float, *,
                 cruise_speed: float = CRUISE_SPEED, turn_rate: float = TURN_RATE) -> np.ndarray:
    """Head for the most open direction (preferring straight on); drive only while the way ahead is clear.

    Args:
        ranges: ``(B, C)`` [m] scans; non-finite readings (no return, invalid) count as ``range_max``.
        angles: ``(C,)`` [rad] beam directions in base_link.
        robot_radius: [m] clearance the rule keeps in front of the robot.
        range_max: [m] the scan's nominal maximum range.

    Returns:
        ``(B, 2)`` commanded ``[linear, angular]`` [m/s, rad/s].
    """
    ranges = np.atleast_2d(ranges)
    r = np.where(np.isfinite(ranges), ranges, range_max)
    bearing = np.angle(np.exp(1j * np.asarray(angles)))  # (C,) in (-pi, pi]
    # Free travel straight ahead for a disc of the robot's radius (plus 5 cm): the nearest reading in its path.
    in_path = (np.abs(bearing) < math.pi / 2) & (r * np.abs(np.sin(bearing)) < robot_radius + 0.05)  # (B, C)
    ahead = np.where(in_path, r * np.cos(bearing), np.inf).min(axis=1)  # (B,) [m]
    left = np.minimum(r[:, (bearing > math.radians(20)) & (bearing < math.radians(90))], 4.0).mean(axis=1)
    right = np.minimum(r[:, (bearing < -math.radians(20)) & (bearing > -math.radians(90))], 4.0).mean(axis=1)
    # Steer to the roomier side, harder the closer the way ahead is blocked; slow down in front of walls.
    # Blocked, always turn left: a stateless rule that picked the roomier side would dither in corners.
    urgency = np.clip(1.5 - (ahead - robot_radius), 0.2, 1.5)
    turn = np.where(ahead - robot_radius < 0.5, turn_rate, urgency * (left - right))
    speed = cruise_speed * np.clip((ahead - robot_radius - 0.3) / 0.8, 0.0, 1.0)
    return np.stack([speed, np.clip(turn, -turn_rate, turn_rate)], axis=1)
