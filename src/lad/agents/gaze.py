"""The driver's gaze: mostly towards where they are heading, with glances at near obstacles (thesis §3.2.5).

The gaze is a yaw [rad] in base_link (0 straight ahead, counter-clockwise positive), as a head-pose estimator
facing the driver would report it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from lad.core.errors import ConfigError
from lad.core.kinematics import wrap_angle


@dataclass(frozen=True, kw_only=True)
class GazeConfig:
    """How the simulated gaze moves."""

    lookahead: float = 1.5  # [m] along the planned path: the point the driver looks at
    glance_distance: float = 1.5  # [m] obstacles nearer than this draw glances
    glance_rate: float = 0.4  # [1/s] expected glances per second while an obstacle is near
    glance_duration: float = 0.5  # [s]
    time_constant: float = 0.15  # [s] how quickly the head turns to its target
    noise_std: float = 0.03  # [rad] estimator noise
    max_yaw: float = 1.6  # [rad] the head turns at most this far from straight ahead

    def __post_init__(self) -> None:
        for name in ("lookahead", "glance_distance", "glance_rate", "glance_duration", "time_constant",
                     "noise_std", "max_yaw"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError("GazeConfig", name, value, "a non-negative number")


class GazeState(NamedTuple):
    """Per-wheelchair gaze state, ``(B,)`` arrays."""

    yaw: np.ndarray  # [rad] current gaze in base_link
    glance_until: np.ndarray  # [s] end of the current glance (past = none)
    glance_yaw: np.ndarray  # [rad] where the current glance looks

    @classmethod
    def initial(cls, batch_size: int) -> GazeState:
        """Looking straight ahead, no glance."""
        z = np.zeros(batch_size)
        return cls(z.copy(), np.full(batch_size, -np.inf), z.copy())


_NO_PATH = np.zeros((0, 2))
_NO_POSES = np.zeros((0, 3))  # (the gaze kernel's targets are already in base_link)
_NO_NOISE = np.zeros(0)
# A dtype object, not the scalar type: numpy converts a type to a dtype on every call (these run every tick).
_FLOAT64 = np.dtype(np.float64)


def lookahead_yaw(poses: np.ndarray, paths, goals: np.ndarray, ahead: int) -> np.ndarray:
    """Yaw ``(B,)`` [rad] in base_link of each wheelchair's lookahead point: ``ahead`` vertices past the vertex of
    its plan nearest to it (plans are sampled at most a waypoint spacing apart, so vertices stand in for
    metres), or its goal when it has no plan of two points or more.

    Args:
        poses: ``(B, 3)`` [m, m, rad] base_link in the map frame.
        paths: B plans ``(K, 2)`` [m] in the map frame, or None.
        goals: ``(B, 2+)`` [m] the goals (their first two columns).
        ahead: vertices past the nearest one (e.g. ``int(lookahead / waypoint_spacing)``).
    """
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    yaw = _lookahead_directions(poses, paths, goals, ahead)
    _make_relative(yaw, poses)
    return yaw


def _lookahead_directions(poses: np.ndarray, paths, goals: np.ndarray, ahead: int) -> np.ndarray:
    """Direction ``(B,)`` [rad] in the map frame from each of ``poses`` (float64, C-contiguous) to its lookahead
    point (see :func:`lookahead_yaw`), a new array."""
    goals = np.ascontiguousarray(goals, _FLOAT64)
    if len(paths) == 1:
        path_xy = _NO_PATH if paths[0] is None else np.ascontiguousarray(paths[0], _FLOAT64)
        path_start = _one_plan_bounds(len(path_xy))
    else:
        arrays = [_NO_PATH if p is None else np.asarray(p, dtype=np.float64) for p in paths]
        path_start = np.zeros(len(arrays) + 1, dtype=np.int64)
        np.cumsum([len(a) for a in arrays], out=path_start[1:])
        path_xy = np.concatenate(arrays)
    # The kernels write into arrays made here: a kernel returning a new array costs more (boxing).
    offsets = np.empty((2, len(poses)))  # (2, B) [m] map frame
    _lookahead_offsets(poses, path_xy, path_start, goals, int(ahead), offsets)
    # numpy's arctan2, not libm's: on this AVX-512 machine they differ in the last bit, and traces stay bit-exact.
    return np.arctan2(offsets[1], offsets[0])


@functools.lru_cache(maxsize=64)
def _one_plan_bounds(length: int) -> np.ndarray:
    """``path_start`` of a single plan of ``length`` vertices, ``[0, length]`` (read-only; cached, as making it
    every tick costs more than the lookup)."""
    bounds = np.array([0, length], dtype=np.int64)
    bounds.flags.writeable = False
    return bounds


@nb.njit(cache=True, inline="always")
def _relative(direction, heading):
    """A map-frame direction [rad] relative to a heading [rad], wrapped to [-pi, pi)."""
    return wrap_angle(direction - heading)


@nb.njit(cache=True)
def _make_relative(directions, poses):
    """Map-frame directions ``(B,)`` [rad] made relative to each pose's heading, wrapped to [-pi, pi), in place."""
    for b in range(directions.shape[0]):
        directions[b] = _relative(directions[b], poses[b, 2])


@nb.njit(cache=True)
def _lookahead_offsets(poses, path_xy, path_start, goals, ahead, offsets):
    """Write into ``offsets`` ``(2, B)`` [m] the way from each pose to its lookahead point (see
    :func:`lookahead_yaw`); the plans are the rows ``path_start[b]:path_start[b + 1]`` of ``path_xy``."""
    for b in range(poses.shape[0]):
        x, y = poses[b, 0], poses[b, 1]
        lo, k = path_start[b], path_start[b + 1] - path_start[b]
        tx, ty = goals[b, 0], goals[b, 1]
        if k > 1:
            best, nearest = np.inf, 0
            for i in range(k):  # the first nearest vertex, as argmin finds it
                dx, dy = path_xy[lo + i, 0] - x, path_xy[lo + i, 1] - y
                d2 = dx * dx + dy * dy
                if d2 < best:
                    best, nearest = d2, i
            target = lo + min(nearest + ahead, k - 1)
            tx, ty = path_xy[target, 0], path_xy[target, 1]
        offsets[0, b] = tx - x
        offsets[1, b] = ty - y


def step_gaze(state: GazeState, config: GazeConfig, *, time: float, dt: float, target_yaw: np.ndarray,
              scans: np.ndarray, rng: np.random.Generator) -> GazeState:
    """Advance the gaze one tick.

    Args:
        state: the previous state.
        config: gaze behaviour.
        time: [s] now.
        dt: [s] the tick.
        target_yaw: ``(B,)`` [rad] direction of the lookahead point (or the goal) in base_link.
        scans: ``(B, C)`` [m] merged scans (channel k at k·2π/C), for the nearest obstacle.
        rng: source of glances and estimator noise.
    """
    draws = rng.random(len(scans))
    # New arrays every tick (callers keep states), made here: the kernel returning them would cost more (boxing).
    stepped = np.empty((3, len(scans)))  # rows: yaw, glance_until, glance_yaw
    _step(state, config, time, dt, np.asarray(target_yaw, dtype=np.float64), _NO_POSES, scans, draws, _NO_NOISE,
          stepped)
    return GazeState(stepped[0], stepped[1], stepped[2])


def gaze_tick(state: GazeState, config: GazeConfig, *, poses: np.ndarray, paths, goals: np.ndarray, ahead: int,
              time: float, dt: float, scans: np.ndarray, rng: np.random.Generator) -> tuple[GazeState, np.ndarray]:
    """The gaze's tick in the triad: :func:`step_gaze` towards :func:`lookahead_yaw`, then :func:`observed_gaze`
    of the new state, with the same draws from ``rng`` in the same order and the same numbers, in fewer calls.

    Args: those of the three functions (``poses`` ``(B, 3)``, ``paths``, ``goals`` and ``ahead`` as in
    :func:`lookahead_yaw`). Returns ``(state, observed gaze (B,) [rad])``.
    """
    poses = np.ascontiguousarray(poses, _FLOAT64)
    directions = _lookahead_directions(poses, paths, goals, ahead)  # map frame: the kernel makes them relative
    n = len(scans)
    draws = rng.random(n)
    noise = rng.normal(0.0, config.noise_std, size=n) if config.noise_std else _NO_NOISE
    stepped = np.empty((4, n))  # rows: yaw, glance_until, glance_yaw, observed yaw
    _step(state, config, time, dt, directions, poses, scans, draws, noise, stepped)
    state = GazeState(stepped[0], stepped[1], stepped[2])
    return state, (stepped[3] if config.noise_std else state.yaw)


def _step(state: GazeState, config: GazeConfig, time: float, dt: float, target: np.ndarray, poses: np.ndarray,
          scans: np.ndarray, draws: np.ndarray, noise: np.ndarray, stepped: np.ndarray) -> None:
    """:func:`_gaze_kernel` with the config's numbers."""
    _gaze_kernel(state.yaw, state.glance_until, state.glance_yaw, target, poses, np.ascontiguousarray(scans), draws,
                 noise, float(time), config.glance_distance, config.glance_rate * dt, config.glance_duration,
                 config.max_yaw, _smoothing(dt, config.time_constant), stepped)


@functools.lru_cache(maxsize=16)
def _smoothing(dt: float, time_constant: float) -> float:
    """The first-order filter's weight of the new target per tick (the same every tick: computed once)."""
    return float(1.0 - np.exp(-dt / time_constant)) if time_constant > 0 else 1.0


@nb.njit(cache=True)
def _gaze_kernel(yaw0, until0, glance0, target, poses, scans, draws, noise, time, glance_distance, glance_chance,
                 glance_duration, max_yaw, alpha, stepped):
    """The gaze one tick on from ``(yaw0, until0, glance0)``, written into the rows of ``stepped`` ``(3+, B)``.

    ``target`` ``(B,)`` [rad] is in base_link, or in the map frame when ``poses`` ``(B, 3)`` are given (``(0, 3)``
    otherwise): then it is made relative to their headings first. With ``noise`` ``(B,)`` (``(0,)`` otherwise),
    ``stepped[3]`` is the new yaw plus the noise (the estimator's report).
    """
    n, channels = scans.shape
    yaw, until, glance = stepped[0], stepped[1], stepped[2]
    for b in range(n):
        until[b], glance[b] = until0[b], glance0[b]
        # The dice first: a glance is rarely due, and only then does the nearest obstacle matter.
        if time >= until[b] and draws[b] < glance_chance:
            nearest, k_near = np.inf, 0
            for k in range(channels):
                r = scans[b, k]
                if r < nearest:  # nan and inf never win
                    nearest, k_near = r, k
            if nearest < glance_distance:
                until[b] = time + glance_duration
                glance[b] = wrap_angle(2 * np.pi * k_near / channels)
        ahead = _relative(target[b], poses[b, 2]) if poses.shape[0] else target[b]
        goal = glance[b] if time < until[b] else ahead
        goal = min(max(wrap_angle(goal), -max_yaw), max_yaw)
        yaw[b] = yaw0[b] + alpha * (goal - yaw0[b])
        if noise.shape[0]:
            stepped[3, b] = yaw[b] + noise[b]


def observed_gaze(state: GazeState, config: GazeConfig, rng: np.random.Generator) -> np.ndarray:
    """The gaze yaw ``(B,)`` [rad] as an estimator reports it (with noise)."""
    return state.yaw + rng.normal(0.0, config.noise_std, size=state.yaw.shape) if config.noise_std else state.yaw
