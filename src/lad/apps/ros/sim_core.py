"""The logic of ``lad ros sim``, free of rospy: lad's simulator as a ROS robot's base and scanners.

Each tick (``dt`` of simulated time, paced to the wall clock by the wrapper) the latest ``cmd_vel`` drives the
simulator; a command older than ``cmd_timeout`` counts as zero, as a real base's watchdog does, so a
commanding node that dies without a word (SIGKILL) cannot leave the chair driving. After the step, every
scanner's own scan (the rig's per-scanner beams: body occlusion, noise, ``nan``/``+inf`` as REP 117) is
published in its own frame, with ``base_link -> scanner`` on ``/tf_static`` — what a real chair's drivers
publish, for ``lad ros assist`` to merge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.core.errors import InputError
from lad.core.rng import spawn_rngs
from lad.sim.scanner import ScannerSpec
from lad.sim.simulator import SimConfig, Simulator
from lad.sim.spec import WheelchairSpec
from lad.world.course import Course


@dataclass(frozen=True)
class SimTick:
    """One tick of the robot.

    Attributes:
        time: [s] simulation time after the step (the stamp of everything published).
        pose: ``(3,)`` [m, m, rad] base_link in the map (and odom) frame.
        velocity: ``(2,)`` [m/s, rad/s] odometry.
        scans: ``[(scanner, ranges (n_beams,) float32 [m]), ...]`` in the scanners' frames.
        contact: the chair was stopped at an obstacle during the tick.
        command: ``(2,)`` [m/s, rad/s] the command the tick drove with (zero when it was too old).
    """

    time: float
    pose: np.ndarray
    velocity: np.ndarray
    scans: list[tuple[ScannerSpec, np.ndarray]]
    contact: bool
    command: np.ndarray


class SimCore:
    """One simulated wheelchair on a course, commanded by ``cmd_vel``.

    Args:
        course: the course.
        spec: the wheelchair.
        start: the goal id to start at.
        seed: the scanners' noise.
        dt: [s] the tick.
        cmd_timeout: [s] a command older than this counts as zero (the base's watchdog).
    """

    def __init__(self, course: Course, spec: WheelchairSpec, *, start: int, seed: int = 0, dt: float = 0.1,
                 cmd_timeout: float = 0.5):
        if start not in course.goals:
            raise InputError(course.name, "start", start, f"goal ids of the course: {sorted(course.goals)}")
        if not (math.isfinite(cmd_timeout) and cmd_timeout > 0):
            raise InputError("lad ros sim", "cmd_timeout", cmd_timeout, "a positive time [s]")
        self.course, self.spec, self.cmd_timeout = course, spec, float(cmd_timeout)
        self.sim = Simulator(course.segments, spec, config=SimConfig(dt=dt, scan_noise=False))
        sim_rng, self._noise_rng = spawn_rngs(seed, 2)
        self.sim.reset(course.goals[start].as_array()[None], seed=sim_rng)
        self.command = np.zeros(2)
        self.command_arrival = -math.inf
        self.commands_received = 0

    @property
    def dt(self) -> float:
        """[s] one tick."""
        return self.sim.config.dt

    def on_cmd_vel(self, linear: float, angular: float, now: float) -> None:
        """A ``Twist`` arriving at ``now`` [s, monotonic]; a non-finite one is refused (the last one stays)."""
        command = np.array([float(linear), float(angular)])
        if not np.isfinite(command).all():
            raise InputError("cmd_vel", "twist", command.tolist(), "finite linear.x and angular.z")
        self.command, self.command_arrival = command, now
        self.commands_received += 1

    def step(self, now: float) -> SimTick:
        """Advance one tick with the latest command (zero when older than ``cmd_timeout`` at ``now`` [s])."""
        command = self.command if now - self.command_arrival <= self.cmd_timeout else np.zeros(2)
        obs = self.sim.step(command[None].copy())
        pose = obs.poses[0]
        raw = self.sim.rig.raw_scans(self.sim.segments, obs.poses, self._noise_rng)
        scans = [(scanner, np.asarray(ranges[0], dtype=np.float32)) for scanner, ranges in
                 zip(self.spec.scanners, raw, strict=True)]
        return SimTick(float(obs.time), pose.copy(), obs.odometry[0].copy(), scans, bool(obs.contact[0]),
                       command.copy())

    def initial(self) -> SimTick:
        """The robot at rest at its start, before the first tick (time 0)."""
        state = self.sim.state
        raw = self.sim.rig.raw_scans(self.sim.segments, state.poses, self._noise_rng)
        scans = [(s, np.asarray(r[0], dtype=np.float32)) for s, r in zip(self.spec.scanners, raw, strict=True)]
        return SimTick(0.0, state.poses[0].copy(), state.velocities[0].copy(), scans, False, np.zeros(2))
