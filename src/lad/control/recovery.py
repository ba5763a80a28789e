"""Escape recovery: back the wheelchair up in a straight line, as ROS move_base's back-up recovery does.

When a wheelchair is in contact or about to be (its clearance below a threshold, or no admissible rollout),
the driver stops following the path and reverses a fixed distance at a low speed with zero angular velocity,
then hands back to the local controller. :class:`EscapeRecovery` holds this state machine for a batch, one
row per wheelchair; its methods read their inputs and never modify them.

Example:
    >>> import numpy as np
    >>> escape = EscapeRecovery(2, EscapeConfig(distance=0.3, speed=0.15))
    >>> escape.start(np.array([True, False]), np.zeros((2, 3)))
    >>> escape.command(np.zeros((2, 3))).tolist()
    [[-0.15, 0.0], [0.0, 0.0]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.control.failures import ControlStatus
from lad.core.errors import ConfigError


@dataclass(frozen=True, kw_only=True)
class EscapeConfig:
    """How far, how fast and for how long an escape backs up, and what triggers it."""

    distance: float = 0.4  # [m] straight-line distance to back up
    speed: float = 0.15  # [m/s] reverse speed (positive)
    timeout: float = 6.0  # [s] give up (PATIENCE_EXCEEDED) if the distance is not covered by then
    period: float = 0.1  # [s] between two command() calls
    trigger_clearance: float = 0.0  # [m] start when the footprint's clearance is below this

    def __post_init__(self) -> None:
        for name in ("distance", "speed", "timeout", "period"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value > 0):
                raise ConfigError("EscapeConfig", name, value, "a finite number > 0")
        if not (isinstance(self.trigger_clearance, (int, float)) and math.isfinite(self.trigger_clearance)):
            raise ConfigError("EscapeConfig", "trigger_clearance", self.trigger_clearance, "a finite number [m]")
        if self.timeout < self.distance / self.speed:
            raise ConfigError("EscapeConfig", "timeout", self.timeout,
                              f"at least distance / speed = {self.distance / self.speed:g} s")


def needs_escape(contact, status, clearance, trigger_clearance: float = 0.0) -> np.ndarray:
    """``(B,)`` bool: wheelchairs in contact, without an admissible control, or closer than the trigger.

    Args:
        contact: ``(B,)`` bool bumper (the simulator's ``observation.contact``).
        status: ``(B,)`` :class:`ControlStatus` codes from the local controller.
        clearance: ``(B,)`` [m] the footprint's clearance (``DWAResult.clearance``).
        trigger_clearance: [m] the imminent-collision threshold.
    """
    return (np.asarray(contact, dtype=bool) | (np.asarray(status) == ControlStatus.NO_VALID_CONTROL)
            | (np.asarray(clearance) < trigger_clearance))


class EscapeRecovery:
    """Per-wheelchair back-up state machine: idle → active (reversing) → done (distance covered or timeout).

    State, one row per wheelchair: ``active (B,)`` bool, ``start_xy (B, 2)`` [m] where the back-up began,
    ``elapsed (B,)`` [s] since then. After each :meth:`command`, ``done (B,)`` marks the wheelchairs that
    finished during that call, ``blocked_behind (B,)`` those of them stopped by an obstacle behind (when the
    caller passes ``blocked``, e.g. ``~DWAController.can_back_up(poses, 0.05)``) and ``timed_out (B,)`` those
    that gave up; :meth:`status` reports ESCAPING / PATIENCE_EXCEEDED / OK for the driver's status array.

    The back-up itself does not look behind: move_base's did not either, and the simulator stops the
    wheelchair at contact. Passing ``blocked`` makes it stop short instead.

    Args:
        batch_size: B.
        config: distance, speed, timeout; defaults to :class:`EscapeConfig`'s.
    """

    def __init__(self, batch_size: int, config: EscapeConfig | None = None):
        self.config = config or EscapeConfig()
        b = int(batch_size)
        self.active = np.zeros(b, dtype=bool)  # (B,)
        self.start_xy = np.zeros((b, 2))  # (B, 2) [m] map frame
        self.elapsed = np.zeros(b)  # (B,) [s]
        self.done = np.zeros(b, dtype=bool)  # (B,) finished during the last command()
        self.timed_out = np.zeros(b, dtype=bool)  # (B,) of those, gave up at the timeout
        self.blocked_behind = np.zeros(b, dtype=bool)  # (B,) of those, stopped by an obstacle behind

    def start(self, mask, poses) -> None:
        """Begin backing up the wheelchairs in ``mask (B,)`` from ``poses (B, 3)``; active ones carry on."""
        mask = np.asarray(mask, dtype=bool) & ~self.active
        self.start_xy[mask] = np.asarray(poses, dtype=np.float64).reshape(-1, 3)[mask, :2]
        self.elapsed[mask] = 0.0
        self.active |= mask

    def cancel(self, mask=None) -> None:
        """Stop the escapes in ``mask (B,)`` (all when omitted) without reporting them done."""
        mask = np.ones_like(self.active) if mask is None else np.asarray(mask, dtype=bool)
        self.active &= ~mask

    def command(self, poses, blocked=None) -> np.ndarray:
        """Commands ``(B, 2)`` [m/s, rad/s] for one period: ``(-speed, 0)`` while active, zero otherwise.

        A wheelchair whose straight-line distance from its start reaches ``distance``, whose way back is
        ``blocked`` (``(B,)`` bool, e.g. from ``DWAController.can_back_up``), or whose escape has lasted
        ``timeout``, becomes inactive and is marked in ``done`` with a zero command; ``blocked_behind`` and
        ``timed_out`` say which of the latter two ended it.
        """
        cfg = self.config
        xy = np.asarray(poses, dtype=np.float64).reshape(-1, 3)[:, :2]
        covered = np.hypot(*(xy - self.start_xy).T) >= cfg.distance - 1e-9
        expired = self.elapsed >= cfg.timeout - 1e-9
        stopped = np.zeros_like(covered) if blocked is None else np.asarray(blocked, dtype=bool) & ~covered
        self.done = self.active & (covered | expired | stopped)
        self.blocked_behind = self.done & stopped
        self.timed_out = self.done & ~covered & ~stopped
        self.active &= ~self.done
        commands = np.zeros((len(xy), 2))
        commands[self.active, 0] = -cfg.speed
        self.elapsed = np.where(self.active, self.elapsed + cfg.period, self.elapsed)
        return commands

    def status(self) -> np.ndarray:
        """``(B,)`` int8: ESCAPING while active, PATIENCE_EXCEEDED where the last call timed out, else OK."""
        out = np.full(len(self.active), ControlStatus.OK, dtype=np.int8)
        out[self.active] = ControlStatus.ESCAPING
        out[self.timed_out] = ControlStatus.PATIENCE_EXCEEDED
        return out
