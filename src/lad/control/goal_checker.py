"""Arrival and progress: when a wheelchair is at its goal, and when it has stopped getting closer.

:class:`GoalChecker` is pure (Navigation2's StoppedGoalChecker: position and heading within tolerance, and
stopped). :class:`ProgressChecker` keeps per-wheelchair state over ticks (SimpleProgressChecker, measured as
distance to go along the path rather than displacement, so driving in circles is no progress).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from lad.core.errors import ConfigError
from lad.core.kinematics import wrap_angle
from lad.core.records import config_record, state_records


def _check(owner: str, name: str, value, expected: str = "a finite number > 0") -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not (
            math.isfinite(value) and value > 0):
        raise ConfigError(owner, name, value, expected)


@nb.njit(cache=True, inline="always")
def goal_reached_one(x, y, yaw, v, w, gx, gy, gyaw, xy_tolerance, yaw_tolerance, stopped_speed,
                     stopped_angular_speed) -> bool:
    """One wheelchair's arrival test (the kernel of :meth:`GoalChecker.reached`, shared with the DWA)."""
    if (x - gx) ** 2 + (y - gy) ** 2 > xy_tolerance * xy_tolerance:
        return False
    if abs(wrap_angle(yaw - gyaw)) > yaw_tolerance:
        return False
    return abs(v) <= stopped_speed and abs(w) <= stopped_angular_speed


@nb.njit(cache=True)
def _reached(poses, velocities, goals, xy_tolerance, yaw_tolerance, stopped_speed, stopped_angular_speed):
    out = np.empty(poses.shape[0], dtype=np.bool_)
    for b in range(poses.shape[0]):
        out[b] = goal_reached_one(poses[b, 0], poses[b, 1], poses[b, 2], velocities[b, 0], velocities[b, 1],
                                  goals[b, 0], goals[b, 1], goals[b, 2], xy_tolerance, yaw_tolerance,
                                  stopped_speed, stopped_angular_speed)
    return out


@dataclass(frozen=True, kw_only=True)
class GoalChecker:
    """Arrival: within ``xy_tolerance`` of the goal's position and ``yaw_tolerance`` of its heading, stopped.

    Example:
        >>> import numpy as np
        >>> GoalChecker().reached(np.array([[0.1, 0.0, 0.2]]), np.zeros((1, 2)), np.zeros((1, 3))).tolist()
        [True]
    """

    xy_tolerance: float = 0.25  # [m]
    yaw_tolerance: float = 0.35  # [rad]
    stopped_speed: float = 0.05  # [m/s] |v| at or below this is stopped
    stopped_angular_speed: float = 0.1  # [rad/s] |ω| at or below this is stopped

    def __post_init__(self) -> None:
        for name in ("xy_tolerance", "stopped_speed", "stopped_angular_speed"):
            _check("GoalChecker", name, getattr(self, name))
        _check("GoalChecker", "yaw_tolerance", self.yaw_tolerance, "a number in (0, pi] [rad]")
        if self.yaw_tolerance > math.pi:
            raise ConfigError("GoalChecker", "yaw_tolerance", self.yaw_tolerance, "a number in (0, pi] [rad]")

    def reached(self, poses, velocities, goals) -> np.ndarray:
        """``(B,)`` bool: which of ``poses (B, 3)`` moving at ``velocities (B, 2)`` have reached ``goals (B, 3)``."""
        poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
        velocities = np.ascontiguousarray(velocities, dtype=np.float64).reshape(-1, 2)
        goals = np.ascontiguousarray(goals, dtype=np.float64).reshape(-1, 3)
        return _reached(poses, velocities, goals, float(self.xy_tolerance), float(self.yaw_tolerance),
                        float(self.stopped_speed), float(self.stopped_angular_speed))


@dataclass(frozen=True, kw_only=True)
class ProgressConfig:
    """What counts as progress for :class:`ProgressChecker`."""

    min_progress: float = 0.3  # [m] the distance to go must shrink by this ...
    min_turn: float = 0.5  # [rad] ... or the error to the goal's heading by this ...
    time_allowance: float = 5.0  # [s] ... within this long

    def __post_init__(self) -> None:
        _check("ProgressConfig", "min_progress", self.min_progress)
        _check("ProgressConfig", "min_turn", self.min_turn)
        _check("ProgressConfig", "time_allowance", self.time_allowance)

    def as_record(self) -> np.ndarray:
        """The ``(1,)`` :data:`PROGRESS_PARAMS` record array for the kernels (:func:`progress_step`)."""
        return config_record(PROGRESS_PARAMS, self)


#: The per-wheelchair state of :class:`ProgressChecker`, one element per wheelchair (a field of a larger
#: record where a driver keeps it with its own).
PROGRESS_STATE = np.dtype([
    ("best", np.float64),  # [m] smallest distance to go since the last progress
    ("best_heading", np.float64),  # [rad] smallest heading error since then
    ("waited", np.float64),  # [s] since the last progress
], align=True)

#: :class:`ProgressConfig` as the kernels read it (:meth:`ProgressConfig.as_record`).
PROGRESS_PARAMS = np.dtype([("min_progress", np.float64), ("min_turn", np.float64), ("time_allowance", np.float64)],
                           align=True)


class ProgressChecker:
    """Flags wheelchairs that stopped getting closer to their goal, in position or in heading.

    State per wheelchair: the best distance to go (``DWAResult.distance_to_goal``) and the best error to the
    goal's heading since the last progress, and the time since either last improved, by ``min_progress`` or
    ``min_turn``. Turning on the spot towards the goal's heading is progress; a turn held back by an obstacle,
    or wiggling to and fro, is not. Call :meth:`restart` for the wheelchairs given a new goal.

    (Judging progress by the pose alone — moved ``min_progress`` from the last spot — was tried: on the
    built-in courses it flagged more legitimate turns on the spot and the optimal driver needed the instructor
    more often, 11 times over the ten tracks against 6.)

    Args:
        batch_size: B.
        config: thresholds; defaults to :class:`ProgressConfig`'s.
        state: a ``(B,)`` :data:`PROGRESS_STATE` record array to keep the state in (a driver's field, say);
            reset to no history. Omitted: the checker's own.
    """

    def __init__(self, batch_size: int, config: ProgressConfig | None = None, *, state: np.ndarray | None = None):
        self.config = config or ProgressConfig()
        self.state = state_records(PROGRESS_STATE, batch_size, state, "ProgressChecker")
        # Views of the state's fields, changed in place only.
        self.best = self.state["best"]  # (B,) [m] smallest distance to go since the last progress
        self.best_heading = self.state["best_heading"]  # (B,) [rad] smallest heading error since then
        self.waited = self.state["waited"]  # (B,) [s] since the last progress
        self.restart()

    def restart(self, mask=None) -> None:
        """Forget the history of the wheelchairs in ``mask (B,)`` (all when omitted)."""
        mask = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.best[mask] = np.inf
        self.best_heading[mask] = np.inf
        self.waited[mask] = 0.0

    def update(self, distance_to_goal, dt: float, heading_error=None) -> np.ndarray:
        """Account ``dt`` [s] more with the current ``distance_to_goal (B,)`` [m] and ``heading_error (B,)``
        [rad] to the goal's heading (None: distance only); ``(B,)`` True where stalled."""
        d = np.ascontiguousarray(distance_to_goal, dtype=np.float64).reshape(-1)
        use_heading = heading_error is not None
        h = np.ascontiguousarray(heading_error if use_heading else d, dtype=np.float64).reshape(-1)
        stalled = np.empty(len(d), dtype=bool)
        _progress_batch(d, h, use_heading, float(dt), self.config.as_record(), self.state, stalled)
        return stalled


@nb.njit(cache=True, inline="always")
def progress_step(state, distance, heading_error, use_heading, dt, params) -> bool:
    """One wheelchair's :meth:`ProgressChecker.update` on its :data:`PROGRESS_STATE` record ``state`` in place:
    whether it is stalled. ``params``: the :data:`PROGRESS_PARAMS` record."""
    improved = distance <= state.best - params.min_progress
    h = abs(heading_error)
    if use_heading:
        improved = improved or h <= state.best_heading - params.min_turn
    if improved or not math.isfinite(state.best):
        state.best = distance
        if use_heading:
            state.best_heading = h
        state.waited = 0.0
    else:
        state.waited = state.waited + dt
    return state.waited >= params.time_allowance - 1e-9


@nb.njit(cache=True)
def _progress_batch(distance, heading_error, use_heading, dt, params, state, stalled):
    for b in range(distance.shape[0]):
        stalled[b] = progress_step(state[b], distance[b], heading_error[b], use_heading, dt, params[0])


@nb.njit(cache=True, inline="always")
def blocked_step(state, commanded_v, commanded_w, measured_v, measured_w, dt, params) -> bool:
    """One wheelchair's :meth:`BlockedChecker.update` on its :data:`BLOCKED_STATE` record ``state`` in place:
    whether it is held back. ``params``: the :data:`BLOCKED_PARAMS` record."""
    asked = abs(commanded_v) > params.min_command or abs(commanded_w) > params.min_turn_command
    still = abs(measured_v) < params.at_rest and abs(measured_w) < params.at_rest
    state.waited = state.waited + dt if asked and still else 0.0
    return state.waited >= params.time_allowance - 1e-9


@nb.njit(cache=True)
def _blocked_batch(commanded, measured, dt, params, state, stalled):
    for b in range(commanded.shape[0]):
        stalled[b] = blocked_step(state[b], commanded[b, 0], commanded[b, 1], measured[b, 0], measured[b, 1], dt,
                                  params[0])


@dataclass(frozen=True, kw_only=True)
class BlockedConfig:
    """When :class:`BlockedChecker` calls a wheelchair held back."""

    min_command: float = 0.05  # [m/s] a commanded linear speed above this ...
    min_turn_command: float = 0.1  # [rad/s] ... or angular speed, with the wheelchair not driving ...
    at_rest: float = 0.02  # [m/s, rad/s] ... that is measured below this on both axes ...
    time_allowance: float = 1.5  # [s] ... for this long

    def __post_init__(self) -> None:
        for name in ("min_command", "min_turn_command", "at_rest", "time_allowance"):
            _check("BlockedConfig", name, getattr(self, name))

    def as_record(self) -> np.ndarray:
        """The ``(1,)`` :data:`BLOCKED_PARAMS` record array for the kernels (:func:`blocked_step`)."""
        return config_record(BLOCKED_PARAMS, self)


#: The per-wheelchair state of :class:`BlockedChecker`.
BLOCKED_STATE = np.dtype([("waited", np.float64)], align=True)  # [s] commanded but at rest, without a break

#: :class:`BlockedConfig` as the kernels read it (:meth:`BlockedConfig.as_record`).
BLOCKED_PARAMS = np.dtype([("min_command", np.float64), ("min_turn_command", np.float64), ("at_rest", np.float64),
                           ("time_allowance", np.float64)], align=True)


class BlockedChecker:
    """Flags wheelchairs commanded to move that do not: something outside the controller holds them back.

    The DWA keeps its rollouts ``clearance_margin`` from obstacles, but the safety layer downstream also stops
    the wheelchair for a reading within its stop distance ahead; where the two disagree (nose to a door frame,
    say) the controller keeps asking for a motion the wheelchair never makes. That is a cue for a recovery
    long before the distance to go shows any lack of progress.

    Args:
        batch_size: B.
        config: thresholds; defaults to :class:`BlockedConfig`'s.
        state: a ``(B,)`` :data:`BLOCKED_STATE` record array to keep the state in; reset. Omitted: the checker's
            own.
    """

    def __init__(self, batch_size: int, config: BlockedConfig | None = None, *, state: np.ndarray | None = None):
        self.config = config or BlockedConfig()
        self.state = state_records(BLOCKED_STATE, batch_size, state, "BlockedChecker")
        self.waited = self.state["waited"]  # (B,) [s] commanded but at rest, without a break (a view)
        self.restart()

    def restart(self, mask=None) -> None:
        """Forget the wheelchairs in ``mask (B,)`` (all when omitted)."""
        mask = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.waited[mask] = 0.0

    def update(self, commanded, measured, dt: float) -> np.ndarray:
        """Account ``dt`` [s] with last period's ``commanded (B, 2)`` and this period's ``measured (B, 2)``
        velocities [m/s, rad/s]; ``(B,)`` True where held back for the allowance."""
        commanded = np.ascontiguousarray(commanded, dtype=np.float64).reshape(-1, 2)
        measured = np.ascontiguousarray(measured, dtype=np.float64).reshape(-1, 2)
        stalled = np.empty(len(commanded), dtype=bool)
        _blocked_batch(commanded, measured, float(dt), self.config.as_record(), self.state, stalled)
        return stalled
