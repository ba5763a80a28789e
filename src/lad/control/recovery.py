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

import numba as nb
import numpy as np

from lad.control.failures import ControlStatus
from lad.core.errors import ConfigError
from lad.core.records import config_record, state_records

_NO_VALID_CONTROL = int(ControlStatus.NO_VALID_CONTROL)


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

    def as_record(self) -> np.ndarray:
        """The ``(1,)`` :data:`ESCAPE_PARAMS` record array for the kernels (:func:`escape_step`)."""
        return config_record(ESCAPE_PARAMS, self)


#: :class:`EscapeConfig` as the kernels read it (:meth:`EscapeConfig.as_record`).
ESCAPE_PARAMS = np.dtype([("distance", np.float64), ("speed", np.float64), ("timeout", np.float64),
                          ("period", np.float64), ("trigger_clearance", np.float64)], align=True)

#: The per-wheelchair state of :class:`EscapeRecovery`, one element per wheelchair.
ESCAPE_STATE = np.dtype([
    ("active", np.bool_),  # backing up
    ("start_xy", np.float64, (2,)),  # [m] map frame, where the back-up began
    ("elapsed", np.float64),  # [s] since then
    ("done", np.bool_),  # finished during the last command
    ("timed_out", np.bool_),  # of those, gave up at the timeout
    ("blocked_behind", np.bool_),  # of those, stopped by an obstacle behind
], align=True)


@nb.njit(cache=True, inline="always")
def needs_escape_one(contact, status, clearance, trigger_clearance) -> bool:
    """One wheelchair's :func:`needs_escape`."""
    return contact or status == _NO_VALID_CONTROL or clearance < trigger_clearance


@nb.njit(cache=True, inline="always")
def escape_step(state, start, blocked, x, y, params):
    """One wheelchair's :meth:`EscapeRecovery.start` (when ``start``) then :meth:`EscapeRecovery.command`
    (``blocked``: its way back is not clear), on its :data:`ESCAPE_STATE` record ``state`` in place; returns
    the linear command [m/s] (the angular one is 0). ``params``: the :data:`ESCAPE_PARAMS` record."""
    if start and not state.active:
        state.start_xy[0], state.start_xy[1] = x, y
        state.elapsed = 0.0
        state.active = True
    covered = math.hypot(x - state.start_xy[0], y - state.start_xy[1]) >= params.distance - 1e-9
    expired = state.elapsed >= params.timeout - 1e-9
    stopped = blocked and not covered
    done = state.active and (covered or expired or stopped)
    state.done = done
    state.blocked_behind = done and stopped
    state.timed_out = done and not covered and not stopped
    if done:
        state.active = False
    if state.active:
        state.elapsed = state.elapsed + params.period
        return -params.speed
    return 0.0


@nb.njit(cache=True)
def _escape_batch(start, blocked, poses, state, params, out):
    for b in range(poses.shape[0]):
        out[b, 0] = escape_step(state[b], start[b], blocked[b], poses[b, 0], poses[b, 1], params[0])
        out[b, 1] = 0.0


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
        state: a ``(B,)`` :data:`ESCAPE_STATE` record array to keep the state in (a driver's field, say); reset
            to idle. Omitted: the recovery's own.
    """

    def __init__(self, batch_size: int, config: EscapeConfig | None = None, *, state: np.ndarray | None = None):
        self.config = config or EscapeConfig()
        b = int(batch_size)
        state = state_records(ESCAPE_STATE, b, state, "EscapeRecovery")
        state[:] = np.zeros((), ESCAPE_STATE)
        self.state = state
        # Views of the state's fields, changed in place only.
        self.active = state["active"]  # (B,)
        self.start_xy = state["start_xy"]  # (B, 2) [m] map frame
        self.elapsed = state["elapsed"]  # (B,) [s]
        self.done = state["done"]  # (B,) finished during the last command()
        self.timed_out = state["timed_out"]  # (B,) of those, gave up at the timeout
        self.blocked_behind = state["blocked_behind"]  # (B,) of those, stopped by an obstacle behind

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
        poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
        n = len(poses)
        blocked = np.zeros(n, dtype=bool) if blocked is None else np.ascontiguousarray(blocked, dtype=bool)
        commands = np.empty((n, 2))
        _escape_batch(np.zeros(n, dtype=bool), blocked, poses, self.state, self.config.as_record(), commands)
        return commands

    def status(self) -> np.ndarray:
        """``(B,)`` int8: ESCAPING while active, PATIENCE_EXCEEDED where the last call timed out, else OK."""
        out = np.full(len(self.active), ControlStatus.OK, dtype=np.int8)
        out[self.active] = ControlStatus.ESCAPING
        out[self.timed_out] = ControlStatus.PATIENCE_EXCEEDED
        return out
