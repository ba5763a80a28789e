"""A remote assistant who does not know the goal (thesis §3.3, §4.1): it infers it, then helps towards it.

Like the thesis' human assistant at a base station, it sees the wheelchair on the course's map (localisation)
and how it moves, but not the driver's goal or intention. Each tick it updates a belief over the course's goals
from the motion the driver produces: moving along the best route to a goal (the goal's cost-to-go falls as fast
as the chair moves) is evidence for that goal; moving away is evidence against. Evidence fades (people revise
their guesses), so the belief follows a driver who changes goal. The assistant then drives as the optimal
driver would towards its best guess — as firmly as it is sure: its angular stick is the confidence-weighted
mix of its own and the driver's — and its stick reaches the wheelchair late (latency) and imprecisely (noise):
demonstrations as imperfect as a person's.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lad.agents.observation import AssistantObservation, RobotObservation
from lad.agents.optimal_driver import OptimalDriver, OptimalDriverConfig
from lad.control.dwa import DriveLimits
from lad.core.errors import ConfigError
from lad.world.course import Course


@dataclass(frozen=True, kw_only=True)
class RemoteAssistantConfig:
    """How the remote assistant infers the goal and how late and noisy its help is."""

    latency: float = 0.3  # [s] from the assistant's decision to the wheelchair
    noise_std: float = 0.05  # [-] Gaussian noise on its angular stick (joystick units)
    evidence_gain: float = 4.0  # [1/m] log-belief gained per metre of progress along a goal's best route
    reached_radius: float = 1.0  # [m] a goal this close is where the driver is, not where they are going
    forgetting: float = 0.97  # [-] per tick, the share of past evidence kept
    dt: float = 0.1  # [s] the tick

    def __post_init__(self) -> None:
        for name in ("latency", "noise_std", "evidence_gain"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError("RemoteAssistantConfig", name, value, "a non-negative number")
        if not 0.0 < self.forgetting <= 1.0:
            raise ConfigError("RemoteAssistantConfig", "forgetting", self.forgetting, "a fraction in (0, 1]")
        if not self.dt > 0:
            raise ConfigError("RemoteAssistantConfig", "dt", self.dt, "a positive tick [s]")


class RemoteAssistant:
    """An assistant that infers the driver's goal among the course's goals (see the module docstring).

    Args:
        course: the course (its map and its goals: the candidates).
        limits: the wheelchair's limits and footprint.
        joystick: converts twists to the stick (``twist_to_joystick``; a WheelchairSpec has it).
        config: latency, noise and inference settings.
        driver_config: the planner and controller it drives with.
    """

    name = "remote"

    def __init__(self, course: Course, limits: DriveLimits, joystick, config: RemoteAssistantConfig | None = None,
                 driver_config: OptimalDriverConfig | None = None):
        self.config = config or RemoteAssistantConfig()
        self.course = course
        self.joystick = joystick
        self.driver = OptimalDriver(course, limits, driver_config)
        self.goal_ids = np.array(sorted(course.goals))
        self.goal_poses = np.array([course.goals[g].as_array() for g in self.goal_ids])  # (G, 3)
        self._fields = [self.driver.planner.goal_field(goal) for goal in self.goal_poses]
        self.log_belief = np.zeros((0, len(self.goal_ids)))  # (B, G)
        self.guess = np.zeros(0, dtype=np.int64)  # (B,) index of the believed goal
        self.confidence = np.zeros(0)  # (B,) belief in the guess
        self._previous: np.ndarray | None = None  # (B, 2) positions at the last tick
        self._queue: deque[np.ndarray] = deque()
        self._rng = np.random.default_rng(0)

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """A fresh run: uniform belief, an empty latency queue."""
        self.log_belief = np.zeros((batch_size, len(self.goal_ids)))
        self.guess = np.full(batch_size, -1, dtype=np.int64)
        self.confidence = np.zeros(batch_size)
        self._previous = None
        self._queue = deque()
        self._rng = rng
        self.driver.reset(np.repeat(self.goal_poses[:1], batch_size, axis=0))

    def belief(self) -> np.ndarray:
        """``(B, G)`` probabilities of the goals ``goal_ids``."""
        z = self.log_belief - self.log_belief.max(axis=1, keepdims=True)
        p = np.exp(z)
        return p / p.sum(axis=1, keepdims=True)

    def _update_belief(self, robot: RobotObservation) -> None:
        xy = robot.poses[:, :2]
        if self._previous is not None:
            step = np.hypot(*(xy - self._previous).T)  # (B,) [m]
            before = np.stack([f.cost_to_go(self._previous) for f in self._fields], axis=1)  # (B, G)
            after = np.stack([f.cost_to_go(xy) for f in self._fields], axis=1)
            progress = np.where(np.isfinite(before) & np.isfinite(after), before - after, -step[:, None])
            # On the best route to g, g's cost-to-go falls by about the distance moved: no evidence against.
            evidence = self.config.evidence_gain * (progress - step[:, None])
            self.log_belief = self.config.forgetting * self.log_belief + evidence
        self._previous = xy.copy()
        offsets = xy[:, None, :] - self.goal_poses[None, :, :2]  # (B, G, 2)
        here = np.hypot(offsets[..., 0], offsets[..., 1]) < self.config.reached_radius
        candidates = np.where(here, -np.inf, self.log_belief)  # (B, G)
        z = candidates - candidates.max(axis=1, keepdims=True)
        p = np.exp(z)
        self.confidence = (p / p.sum(axis=1, keepdims=True)).max(axis=1)  # (B,)
        guess = np.argmax(candidates, axis=1)
        for b in np.flatnonzero(guess != self.guess):
            self.driver.set_goal(int(b), self.goal_poses[guess[b]])
        self.guess = guess

    def command(self, observation: AssistantObservation) -> np.ndarray:
        """The assistant's stick ``(B, 2)`` reaching the wheelchair this tick (decided ``latency`` ago)."""
        robot = observation.robot
        self._update_belief(robot)
        decision = self.driver.act(robot)
        stick = np.asarray(self.joystick.twist_to_joystick(decision.twist), dtype=np.float64)
        stick[:, 1] = self.confidence * stick[:, 1] + (1.0 - self.confidence) * observation.driver[:, 1]
        if self.config.noise_std:
            stick[:, 1] += self._rng.normal(0.0, self.config.noise_std, size=len(stick))
        stick = np.clip(stick, -1.0, 1.0)
        self._queue.append(stick)
        delay = int(round(self.config.latency / self.config.dt))
        if len(self._queue) > delay:
            return self._queue.popleft()
        return np.stack([observation.driver[:, 0], np.zeros(len(stick))], axis=1)  # nothing has arrived yet

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The angular stick ``(B,)``."""
        return self.command(observation)[:, 1]


def remote_assistant_factory(course: Course, spec, config: RemoteAssistantConfig | None = None
                             ) -> Callable[[], RemoteAssistant]:
    """A factory for :class:`lad.triad.loop.Triad`'s ``make_remote``: remote assistants for ``spec`` on ``course``."""
    limits = DriveLimits.from_spec(spec)
    return lambda: RemoteAssistant(course, limits, spec, config)
