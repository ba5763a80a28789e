"""The logic of ``lad ros driver``, free of rospy: a simulated disabled driver at a ROS wheelchair's joystick.

Each tick (a complete set of the chair's scans, merged as ``lad ros assist`` merges them) the optimal driver
plans and controls towards the track's next goal from the chair's pose (odometry; the simulator's ``map ->
odom`` is the identity), the seat's disability distorts that intended stick into the executed one, and the
help policy decides the button — the driver's half of :class:`lad.triad.lap.TriadLap`'s tick. What
it publishes: the executed stick and the button as the driver's ``Joy``, the intended stick as ``Joy``
(``/joy_intended``: the privileged signal bags carry), and the goal when it changes.

The simulated driver has no bumper: ``contact`` is always false (the optimal driver's escape still starts
from a stall).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from lad.agents.disabilities import get_character, get_disability
from lad.agents.help_policy import HelpPolicy, nearest_reading, request_help
from lad.agents.observation import RobotObservation
from lad.agents.optimal_driver import OptimalDriver, OptimalDriverConfig
from lad.control.dwa import DriveLimits
from lad.core.errors import InputError
from lad.core.rng import spawn_rngs
from lad.sim.spec import WheelchairSpec
from lad.triad.lap import OPTIMAL
from lad.world.course import Course


@dataclass(frozen=True)
class DriverOutput:
    """One tick of the driver.

    Attributes:
        executed: ``(2,)`` [-1, 1] the stick after the disability ``[linear, angular]``.
        intended: ``(2,)`` [-1, 1] the optimal driver's stick ``[linear, angular]``.
        help: the help button.
        goal: the goal id driven to (0: the track is done).
        reached: the goal id reached this tick, else ``None``.
    """

    executed: np.ndarray
    intended: np.ndarray
    help: bool
    goal: int
    reached: int | None


class DriverCore:
    """A simulated driver on ``course``: the optimal driver, a catalogue disability, a help policy.

    Args:
        course: the course the chair drives on (its map and goals).
        spec: the wheelchair (limits and joystick mapping).
        track: goal ids; the chair starts at the first and drives to each next one.
        disability: ``optimal``, a catalogue disability (``lad disability list``) or a disability object (e.g.
            :func:`disability_from_file`).
        help_policy: when the driver presses the help button.
        seed: the disability's and the endless goals' random streams.
        endless: after the track, drive on to random goals; else stand still once the track is done.
    """

    def __init__(self, course: Course, spec: WheelchairSpec, track: Sequence[int], *,
                 disability: str | object = OPTIMAL,
                 help_policy: HelpPolicy | None = None, seed: int = 0, endless: bool = False):
        track = course.checked_track(track)
        self.course, self.spec, self.track, self.endless = course, spec, track, bool(endless)
        self.policy = help_policy or HelpPolicy(kind="always")
        self.driver = OptimalDriver(course, DriveLimits.from_spec(spec), OptimalDriverConfig())
        self.driver.planner.precompute(np.array([g.as_array() for g in course.goals.values()]))
        self._disability_rng, self._goal_rng = spawn_rngs(seed, 2)
        if isinstance(disability, str):
            self.disability = None if disability == OPTIMAL else get_disability(disability)
        else:
            self.disability = disability
        self.disability_state = None if self.disability is None else self.disability.initial_state(
            1, self._disability_rng)
        self.index = 1
        self.goal = track[1]
        self.driver.reset(course.goals[self.goal].as_array()[None])
        self.held_until = np.full(1, -np.inf)
        self.reached: list[int] = []

    @property
    def track_done(self) -> bool:
        """Every goal of the track was reached (endless drives go on past it)."""
        return self.index >= len(self.track)

    @property
    def done(self) -> bool:
        """The track is driven (never when endless)."""
        return self.goal == 0

    def step(self, time: float, pose, velocity, scan: np.ndarray) -> DriverOutput:
        """One tick at simulation time ``time`` [s] from the pose ``(3,)`` [m, m, rad] (map frame), the
        odometry ``(2,)`` [m/s, rad/s] and the merged scan ``(720,)`` [m]."""
        if self.done:
            return DriverOutput(np.zeros(2), np.zeros(2), False, 0, None)
        robot = RobotObservation(float(time), np.asarray(pose, dtype=np.float64).reshape(1, 3),
                                 np.asarray(velocity, dtype=np.float64).reshape(1, 2),
                                 np.asarray(scan, dtype=np.float64).reshape(1, -1), np.zeros(1, dtype=bool))
        decision = self.driver.act(robot)
        intended = self.spec.twist_to_joystick(decision.twist)  # (1, 2)
        executed = intended
        if self.disability is not None:
            executed, self.disability_state = self.disability.apply(intended, self.disability_state, time=time,
                                                                    rng=self._disability_rng)
        nearest = nearest_reading(robot.scans) if self.policy.uses_obstacle_distance else None
        help_on, self.held_until = request_help(self.policy, decision.path_distance, nearest, self.held_until, time)
        reached = None
        if decision.arrived[0]:
            reached = self.goal
            self.reached.append(reached)
            self._next_goal()
        return DriverOutput(np.clip(executed[0], -1, 1), np.clip(intended[0], -1, 1), bool(help_on[0]),
                            self.goal, reached)

    def _next_goal(self) -> None:
        self.index += 1
        if self.index < len(self.track):
            self.goal = self.track[self.index]
        elif self.endless:
            others = [g for g in self.course.goals if g != self.goal]
            self.goal = others[int(self._goal_rng.integers(len(others)))]
        else:
            self.goal = 0
            return
        self.driver.set_goal(0, self.course.goals[self.goal].as_array())


def disability_from_file(path: str | Path):
    """A disability from a ``lad disability calibrate`` YAML file: its ``disability``'s character at its
    ``scale`` (the catalogue holds each at its catalogue scale).

    Raises:
        InputError: no such file, not YAML, or without a known ``disability`` and a positive ``scale``.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(str(path), "", problem="no such file", expected="a `lad disability calibrate` YAML") from None
    except yaml.YAMLError as error:
        raise InputError(str(path), "", problem=f"not valid YAML ({error})", expected="YAML") from None
    if not isinstance(data, dict) or not isinstance(data.get("disability"), str):
        raise InputError(str(path), "disability", None if not isinstance(data, dict) else data.get("disability"),
                         "the name of a catalogue disability (lad disability list)")
    scale = data.get("scale")
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not scale > 0:
        raise InputError(str(path), "scale", scale, "a positive amplitude scale")
    return get_character(data["disability"]).scaled(float(scale))
