"""The batched simulator: B wheelchairs of one model on one course, advanced one 0.1 s control tick at a time.

One tick is: joystick → twist (the spec's mapping) → dynamics with acceleration limits and exact footprint
collision (stop at contact) → lidar from the new poses (exact casting, merge into the 720-channel scan, range
noise) → odometry. :func:`simulate_tick` is the pure function; :class:`Simulator` holds the state between ticks.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numba as nb
import numpy as np

from lad.core.errors import ConfigError, InputError
from lad.core.rng import SeedLike, make_rng
from lad.core.segment_index import SegmentIndex, build_segment_index
from lad.sim.collision import footprint_hits_batch
from lad.sim.dynamics import (
    CONTACT_TOLERANCE,
    PARALLEL_MIN_BATCH,
    SUBSTEP,
    odometry,
    step_dynamics_into,
    step_dynamics_into_parallel,
)
from lad.sim.lidar import LidarRig, all_finite
from lad.sim.lidar_sweep import as_segments
from lad.sim.spec import WheelchairSpec

_FLOAT64, _BOOL = np.dtype(np.float64), np.dtype(np.bool_)  # (dtype objects: numpy converts a type every call)


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """How the simulator advances time and how noisy its sensors are."""

    dt: float = 0.1  # [s] one control tick (10 Hz, the rate of the scanners)
    substep: float = SUBSTEP  # [s] integration substep of the dynamics
    scan_noise: bool = True  # add each scanner's Gaussian range noise (its spec's noise_std)
    odometry_linear_noise_std: float = 0.0  # [m/s]
    odometry_angular_noise_std: float = 0.0  # [rad/s]

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ConfigError("SimConfig", "dt", self.dt, "a positive tick length in seconds, e.g. 0.1")
        if not (np.isfinite(self.substep) and 0 < self.substep <= self.dt):
            raise ConfigError("SimConfig", "substep", self.substep, f"a positive length <= dt = {self.dt} s")
        for name in ("odometry_linear_noise_std", "odometry_angular_noise_std"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError("SimConfig", name, value, "a standard deviation >= 0")

    @cached_property  # read every tick
    def n_substeps(self) -> int:
        """Dynamics substeps per tick."""
        return max(1, int(round(self.dt / self.substep)))


class SimState(NamedTuple):
    """Ground truth of a batch at one instant (the inputs are never modified; each tick makes a new state)."""

    time: float  # [s] since reset
    poses: np.ndarray  # (B, 3) [m, m, rad] base_link in the map frame
    velocities: np.ndarray  # (B, 2) [m/s, rad/s] actual linear and angular velocity
    contact: np.ndarray  # (B,) bool: a move was stopped at an obstacle in the last tick

    @property
    def batch_size(self) -> int:
        """B, the number of wheelchairs."""
        return len(self.poses)


class SimObservation(NamedTuple):
    """What the wheelchairs' sensors report after a tick."""

    time: float  # [s]
    scan: np.ndarray  # (B, 720) [m] merged scan in base_link; +inf no return, nan invalid (REP 117)
    odometry: np.ndarray  # (B, 2) [m/s, rad/s] measured velocities
    contact: np.ndarray  # (B,) bool bumper: stopped at an obstacle during the tick
    poses: np.ndarray  # (B, 3) ground-truth poses (for localisation-free experiments and evaluation)


def simulate_tick(state: SimState, twist: np.ndarray, *, segments: np.ndarray, spec: WheelchairSpec,
                  rig: LidarRig, config: SimConfig, rng: np.random.Generator | None
                  ) -> tuple[SimState, SimObservation]:
    """Advance ``state`` by one tick under commanded velocities ``twist (B, 2)`` [m/s, rad/s].

    Pure apart from drawing noise from ``rng`` (``None`` disables every noise source). ``twist`` is clipped to
    the spec's limits by the dynamics; it must be finite.
    """
    twist = np.ascontiguousarray(twist, dtype=np.float64)
    if not isinstance(segments, SegmentIndex):  # (finiteness: the scan checks it)
        segments = build_segment_index(as_segments(segments, "simulate_tick", check_finite=False))
    return _tick(state, twist, segments, spec, rig, config, rng)


def _tick(state: SimState, twist: np.ndarray, walls: SegmentIndex, spec: WheelchairSpec, rig: LidarRig,
          config: SimConfig, rng: np.random.Generator | None) -> tuple[SimState, SimObservation]:
    """:func:`simulate_tick` for a C-contiguous float64 ``twist`` and the segments' index (the simulator's
    loop)."""
    n = len(state.poses)
    poses, velocities, contact = np.empty((n, 3)), np.empty((n, 2)), np.empty(n, _BOOL)
    # The kernels behind lad.sim.dynamics.step_dynamics, without its per-call checks (done here, once).
    kernel = _step_parallel if n >= PARALLEL_MIN_BATCH else _step_serial
    if twist.shape != (n, 2) or not kernel(state.poses, state.velocities, twist, spec.footprint, spec.limits,
                                           *walls, config.dt, config.n_substeps, CONTACT_TOLERANCE, poses,
                                           velocities, contact):
        raise InputError("simulate_tick", "twist", twist.tolist(), f"finite commands of shape ({n}, 2) [m/s, rad/s]")
    new_state = SimState(state.time + config.dt, poses, velocities, contact)
    # observe(new_state, ...) for the tick's own arrays and C-contiguous float64 segments
    scan = rig.scan_validated(walls, poses, rng if config.scan_noise else None)
    return new_state, _readings(new_state, scan, config, rng)


@nb.njit(cache=True)
def _step_serial(poses, velocities, twist, footprint, limits, segments, frame, starts, items, listed, dt, n_substeps,
                 tolerance, out_poses, out_velocities, out_contact) -> bool:
    """:func:`step_dynamics_into` if every command is finite (else False, nothing done); the walls' index as
    its five arrays."""
    if not all_finite(twist):
        return False
    walls = SegmentIndex(segments, frame, starts, items, listed)
    step_dynamics_into(poses, velocities, twist, footprint, limits, walls, dt, n_substeps, tolerance,
                       out_poses, out_velocities, out_contact)
    return True


@nb.njit(cache=True)
def _step_parallel(poses, velocities, twist, footprint, limits, segments, frame, starts, items, listed, dt, n_substeps,
                   tolerance, out_poses, out_velocities, out_contact) -> bool:
    """:func:`step_dynamics_into_parallel` if every command is finite (else False, nothing done)."""
    if not all_finite(twist):
        return False
    walls = SegmentIndex(segments, frame, starts, items, listed)
    step_dynamics_into_parallel(poses, velocities, twist, footprint, limits, walls, dt, n_substeps,
                                tolerance, out_poses, out_velocities, out_contact)
    return True


def observe(state: SimState, *, segments: np.ndarray, rig: LidarRig, config: SimConfig,
            rng: np.random.Generator | None) -> SimObservation:
    """The sensor readings for ``state``: merged scan, odometry and bumper."""
    return _readings(state, rig.scan(segments, state.poses, rng if config.scan_noise else None), config, rng)


def _readings(state: SimState, scan: np.ndarray, config: SimConfig,
              rng: np.random.Generator | None) -> SimObservation:
    odom = state.velocities
    if rng is not None and (config.odometry_linear_noise_std > 0 or config.odometry_angular_noise_std > 0):
        odom = odometry(state.velocities, rng, linear_noise_std=config.odometry_linear_noise_std,
                        angular_noise_std=config.odometry_angular_noise_std)
    return SimObservation(state.time, scan, odom, state.contact, state.poses)


class Simulator:
    """B wheelchairs of one model on one course.

    Args:
        segments: ``(N, 4)`` obstacle outlines of the course [m] (``course.segments``), or a course object
            with a ``segments`` attribute.
        spec: the wheelchair model.
        config: tick length and noise levels.
        rig: the lidar rig; built from ``spec`` when omitted.

    Example:
        >>> from lad.sim.spec import get_spec
        >>> from lad.core.geometry import polygon_segments, rectangle
        >>> room = polygon_segments(rectangle(-5, -5, 5, 5)[::-1])  # walls around free space
        >>> sim = Simulator(room, get_spec("ARTA"))
        >>> obs = sim.reset([[0.0, 0.0, 0.0]], seed=0)
        >>> obs = sim.step_joystick([[1.0, 0.0]])  # full speed ahead for 0.1 s
        >>> obs.scan.shape, sim.state.poses.shape
        ((1, 720), (1, 3))
    """

    def __init__(self, segments, spec: WheelchairSpec, *, config: SimConfig | None = None,
                 rig: LidarRig | None = None):
        segments = getattr(segments, "segments", segments)
        self.segments = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 4)
        self._validated = self.segments  # as_segments(self.segments), until someone replaces self.segments
        self.walls = build_segment_index(self.segments)  # the index of self._validated
        self.spec = spec
        self.config = config or SimConfig()
        self.rig = rig or LidarRig.from_wheelchair(spec)
        self._state: SimState | None = None
        self._rng: np.random.Generator | None = None

    @property
    def state(self) -> SimState:
        """The current ground truth (after :meth:`reset`)."""
        if self._state is None:
            raise RuntimeError("call Simulator.reset(poses, seed=...) before stepping or reading the state")
        return self._state

    @property
    def range_max(self) -> float:
        """[m] the longest range among the scanners (the merged scan's nominal maximum)."""
        return max(s.range_max for s in self.spec.scanners)

    def reset(self, poses, *, seed: SeedLike = None, velocities=None) -> SimObservation:
        """Place the batch at ``poses (B, 3)`` (map frame), at rest unless ``velocities (B, 2)`` are given.

        Raises:
            InputError: a pose is not finite or puts the footprint into an obstacle.
        """
        poses = np.array(poses, dtype=np.float64).reshape(-1, 3)
        if not np.isfinite(poses).all():
            raise InputError("Simulator.reset", "poses", poses.tolist(), "finite [x, y, yaw] rows")
        colliding = np.flatnonzero(footprint_hits_batch(self.spec.footprint, poses, self.segments))
        if len(colliding):
            b = int(colliding[0])
            raise InputError("Simulator.reset", f"poses[{b}]", poses[b].tolist(),
                             "a pose whose footprint is clear of every obstacle",
                             problem=f"{self.spec.name}'s footprint overlaps an obstacle")
        v = np.zeros((len(poses), 2)) if velocities is None else np.array(velocities, dtype=np.float64)
        self._rng = make_rng(seed)
        self._state = SimState(0.0, poses, v.reshape(len(poses), 2), np.zeros(len(poses), dtype=bool))
        return observe(self._state, segments=self._walls(), rig=self.rig, config=self.config, rng=self._rng)

    def _walls(self) -> SegmentIndex:
        """The index of ``self.segments`` (made again when someone has replaced them)."""
        if self.segments is not self._validated:
            self._validated = as_segments(self.segments, "Simulator.segments", check_finite=False)
            self.walls = build_segment_index(self._validated)
        return self.walls

    def step(self, twist) -> SimObservation:
        """Advance one tick with commanded velocities ``twist (B, 2)`` [m/s, rad/s]."""
        if not (type(twist) is np.ndarray and twist.dtype is _FLOAT64 and twist.ndim == 2 and twist.shape[1] == 2
                and twist.flags.c_contiguous):  # the loop's own commands skip the conversions
            twist = np.ascontiguousarray(np.asarray(twist, dtype=np.float64).reshape(-1, 2))
        self._state, obs = _tick(self.state, twist, self._walls(), self.spec, self.rig, self.config, self._rng)
        return obs

    def step_joystick(self, joystick) -> SimObservation:
        """Advance one tick with normalised joystick commands ``(B, 2)`` in [-1, 1] (linear, angular)."""
        return self.step(self.spec.joystick_to_twist(np.asarray(joystick, dtype=np.float64).reshape(-1, 2)))

    def observe(self) -> SimObservation:
        """Sense the current state again (e.g. after :meth:`teleport`), noise from the run's Generator."""
        return observe(self.state, segments=self._walls(), rig=self.rig, config=self.config, rng=self._rng)

    def teleport(self, index: int, pose) -> None:
        """Move wheelchair ``index`` to ``pose`` at rest (used by an instructor after the wheelchair is stuck)."""
        state = self.state
        poses, velocities = state.poses.copy(), state.velocities.copy()
        poses[index] = np.asarray(pose, dtype=np.float64)
        velocities[index] = 0.0
        self._state = state._replace(poses=poses, velocities=velocities)
