"""A remote assistant who does not know the goal (thesis §3.3, §4.1): it infers it, then helps towards it.

Like the thesis' human assistant at a base station, it sees the wheelchair on the course's map and how it
moves, feels the driver's stick through the paired joystick and sees the help button, but never the driver's
goal or intended command. Each tick:

1. **infer** — its belief over the course's goals (:class:`lad.agents.goal_inference.GoalInference`, a
   Bayesian filter from a uniform prior: progress along each goal's cost-to-go and turns towards its way that
   the *driver* caused, slowing down at a goal's pose facing its heading, and where the driver's stick
   points); its guess is the goal down whose way (the next few metres) most of its belief lies
   (``follow_way``), changed only when another way is clearly more probable (``switch_margin``, the guess's
   hysteresis);
2. **decide** — it drives as the optimal driver would towards its guess (plan, local controller, maneuvers at
   doors and at a goal's heading), with a hand that is not perfectly steady (``noise_std``);
3. **hand over** — how much of the steering it takes, its *share*, grows with how sure it is of that way: nothing below
   ``commit`` (the paired stick lets the driver's command through), all of it from ``sure`` on. It takes none
   until it has noticed the help request (``notice_time`` after the button is pressed), and none while the
   driver's stick drives the other way (forward against its backing up, or back against its forward): its
   angular command is meant for one direction of travel. It **yields to a driver who resists**: through the
   paired joystick it feels the driver's angular stick against its own; where that push, averaged over
   ``resist_window``, stays beyond ``resist_threshold`` while it means to steer, it hands the steering back
   (its authority, a factor of its share, falls to 0 within ``yield_time``) and takes it again only slowly
   once the push stops (``regain_time``). While it has let go, the chair's motion is the driver's again and
   counts as evidence of the driver's goal;
4. **act late** — its decision (its own command and its share) reaches the wheelchair ``latency`` later, where
   it is mixed with the driver's stick of that moment. It leads that delay as a practised operator does: it
   decides for the pose and velocity it expects the chair to have when the decision arrives
   (``anticipation``), not for the ones it sees. It knows what it has already sent: the decisions still on
   their way, mixed with the driver's stick as the chair will mix them, carry the sensed pose and velocity
   forward through the chair's acceleration limits (:func:`foresee_motion`, a Smith predictor). Holding the
   sensed twist instead ignores those decisions, and at a turn on the spot the assistant keeps correcting an
   error its last three decisions already correct: the chair swings about the heading it should stop at
   until the instructor frees it (docs/investigations/remote-assistant.md). A late decision whose linear
   opposes the driver's stick of the moment (made before the driver backed out of a contact, say) does not
   reach the chair: the driver's stick passes.

Every imperfection is a parameter of :class:`RemoteAssistantConfig` with its source.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from lad.agents.goal_inference import CandidateFields, GoalInference, GoalInferenceConfig
from lad.agents.observation import AssistantObservation, RobotObservation
from lad.agents.optimal_driver import OptimalDriver, OptimalDriverConfig
from lad.control.dwa import DriveLimits
from lad.core.errors import ConfigError
from lad.core.kinematics import diff_drive_step_one, ramp, wrap_angle
from lad.world.course import Course


@dataclass(frozen=True, kw_only=True)
class RemoteAssistantConfig:
    """The remote assistant's imperfections and how it hands steering over.

    Sources of the defaults:

    - ``latency`` 0.3 s: a person's visuomotor reaction to a continuous tracking display, ~0.2 s (the
      human-operator crossover model of McRuer & Jex 1967 puts the effective delay at 0.1-0.3 s), plus the
      WiFi/ROS link from the wheelchair to the base station (thesis §3.2) and back, ~0.1 s (judgement);
    - ``anticipation`` 1.0 (all of ``latency``): a person controlling through a delay learns to lead it,
      steering for where the chair will be when the command arrives (the crossover model's lead
      equalisation, McRuer & Jex 1967), knowing what they have already commanded (the internal model of the
      delayed plant, the Smith predictor's structure, Smith 1957; Miall et al. 1993 for the cerebellum's).
      The prediction runs the commands on their way through the chair's acceleration limits
      (:func:`foresee_motion`); what it does not know is the driver's next stick (held) and contact;
    - ``notice_time`` 1.0 s: from the help button to the first help, the time a supervising operator takes to
      notice an alert and act on it (brake-reaction and alarm-response times of ~0.7-1.5 s, Green 2000,
      "How long does it take to stop?"); judgement within that range;
    - ``noise_std`` 0.05: the jitter of an unimpaired hand on a joystick, a few per cent of its range
      (judgement);
    - ``commit`` 0.5 and ``sure`` 0.8: it starts to steer when it believes one goal more than all others
      together, and steers fully at the study's take-over threshold (the simulated participant's 0.8, thesis
      §3.4's people took over at 77-80 % of a drive with accuracies 0.83-0.92);
    - ``switch_margin`` 0.15: hysteresis of the guess (judgement: people stick to a guess until it is clearly
      wrong);
    - ``conflict_deadband`` 0.15: sticks below this are not a direction of travel (judgement, above the
      catalogue drivers' linear noise of 0.02-0.05);
    - ``resist_threshold`` 0.3, ``resist_window`` 1 s, ``yield_time`` 1 s, ``regain_time`` 3 s: yielding to a
      driver who pushes against its steering, as haptic shared control shifts authority to an operator who
      exerts force against the guidance (Abbink, Mulder & Boer 2012, "Haptic shared control: smoothly shifting
      control authority"; Losey et al. 2018's review of arbitration in physical human-robot interaction adapts
      the robot's share to the human's applied force). The push is the driver's angular stick minus its own,
      averaged over the study participant's stick window (1 s); 0.3 is well above what 1 s of averaging leaves
      of the catalogue hands' white noise and below the half stick of a deliberate turn (judgement); it lets go
      within the time a person takes to notice and act on a cue (``notice_time``, 0.7-1.5 s, Green 2000) and
      takes the steering back three times slower, the driver having shown it may be wrong (judgement).
      ``resist_threshold`` ``inf`` never yields;
    - ``follow_way`` True: it guesses the goal whose way (the next ``route_lookahead``) the most belief runs
      along, and steers with that way's posterior ("I do not know which room, but they are going down this
      corridor"; judgement; on the development courses it gave shorter laps, nearer the path and no more
      interventions than guessing the single most probable goal, docs/investigations/remote-assistant.md); the
      goal's own posterior only breaks ties between goals of one way. False guesses the single most probable
      goal and steers with the posterior of the goals whose way runs with that goal's.
    """

    latency: float = 0.3  # [s] from the assistant's decision to the wheelchair
    anticipation: float = 1.0  # [-] share of its latency it leads (it decides for the pose that far ahead)
    notice_time: float = 1.0  # [s] from the help request to the first help
    noise_std: float = 0.05  # [-] Gaussian noise on its angular stick (joystick units)
    commit: float = 0.5  # [-] posterior of its guess below which it leaves the steering to the driver
    sure: float = 0.8  # [-] posterior from which it steers fully
    switch_margin: float = 0.15  # [-] another goal must be this much more probable to change the guess
    route_lookahead: float = 3.0  # [m] how far along the way to each goal it looks for where the ways part
    route_tolerance: float = 0.35  # [rad] ways to two goals this close in direction are the same way here
    conflict_deadband: float = 0.15  # [-] joystick units: a linear stick beyond this is a direction of travel
    resist_threshold: float = 0.3  # [-] joystick units: the driver's averaged angular push it yields to (inf: never)
    resist_window: float = 1.0  # [s] time constant of the averaged push (driver's angular stick minus its own)
    yield_time: float = 1.0  # [s] from full authority to none while the driver resists
    regain_time: float = 3.0  # [s] from no authority back to full once the resistance stops
    follow_way: bool = True  # guess the goal whose way (the next route_lookahead) the likely goals share most
    inference: GoalInferenceConfig = field(default_factory=GoalInferenceConfig)
    dt: float = 0.1  # [s] the tick

    def __post_init__(self) -> None:
        for name in ("latency", "anticipation", "notice_time", "noise_std", "switch_margin", "conflict_deadband",
                     "route_lookahead", "route_tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError("RemoteAssistantConfig", name, value, "a finite number >= 0")
        if not (isinstance(self.resist_threshold, (int, float)) and self.resist_threshold >= 0):
            raise ConfigError("RemoteAssistantConfig", "resist_threshold", self.resist_threshold,
                              "a number >= 0 [joystick units], or inf to never yield")
        for name in ("resist_window", "yield_time", "regain_time"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError("RemoteAssistantConfig", name, value, "a finite time > 0 [s]")
        if not 0.0 <= self.commit < self.sure <= 1.0:
            raise ConfigError("RemoteAssistantConfig", "commit/sure", (self.commit, self.sure),
                              "probabilities with 0 <= commit < sure <= 1")
        if not isinstance(self.follow_way, bool):
            raise ConfigError("RemoteAssistantConfig", "follow_way", self.follow_way, "True or False")
        if not self.dt > 0:
            raise ConfigError("RemoteAssistantConfig", "dt", self.dt, "a positive tick [s]")

    def share_of(self, confidence: np.ndarray) -> np.ndarray:
        """The share of the steering ``(B,)`` in [0, 1] it takes at a posterior ``confidence (B,)`` of its guess."""
        return np.clip((np.asarray(confidence) - self.commit) / (self.sure - self.commit), 0.0, 1.0)


class RemoteAssistant:
    """An assistant that infers the driver's goal among the course's goals (see the module docstring).

    Attributes (per tick, ``(B,)``): ``guess`` (index into ``goal_ids``, -1 for none), ``confidence`` (the
    posterior of the guess), ``agreement`` (the posterior of the goals whose way runs with the guess's for the
    next ``route_lookahead``), ``push`` (the driver's angular stick minus its own, averaged over
    ``resist_window``), ``authority`` (in [0, 1]: how much of its share it keeps, lowered while the driver
    resists), ``share`` (the share of the steering decided this tick), ``applied`` (the share that reached the
    wheelchair this tick: the one decided ``latency`` ago, 0 where its late linear opposes the driver's).

    Args:
        course: the course (its map and its goals: the candidates).
        limits: the wheelchair's limits and footprint.
        joystick: converts twists to the stick and back (``twist_to_joystick``, ``joystick_to_twist``; a
            WheelchairSpec has both).
        config: imperfections and hand-over.
        driver_config: the planner and controller it drives with.
    """

    name = "remote"

    def __init__(self, course: Course, limits: DriveLimits, joystick, config: RemoteAssistantConfig | None = None,
                 driver_config: OptimalDriverConfig | None = None):
        self.config = config or RemoteAssistantConfig()
        self.course = course
        self.joystick = joystick
        self.limits = limits
        self.driver = OptimalDriver(course, limits, driver_config)
        fields = CandidateFields(course, sorted(course.goals), limits.footprint)
        self.goal_ids = fields.goal_ids  # (G,)
        self.goal_poses = fields.goal_poses  # (G, 3)
        self.inference = GoalInference(fields, self.config.inference, self.config.dt)
        self.reset(0, np.random.default_rng(0))

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """A fresh run: uniform belief, no guess, nothing noticed, an empty latency queue."""
        self.inference.reset(batch_size)
        self.guess = np.full(batch_size, -1, dtype=np.int64)
        self.confidence = np.zeros(batch_size)
        self.agreement = np.zeros(batch_size)  # (B,) the posterior of the goals whose way runs with the guess's
        self.share = np.zeros(batch_size)
        self.push = np.zeros(batch_size)  # (B,) [joystick units] the driver's averaged angular push against it
        self.authority = np.ones(batch_size)  # (B,) [-] the factor of its share it keeps
        self.pinned = np.full(batch_size, -1, dtype=np.int64)  # (B,) goal indices fixed by pin()
        self._pressed_since = np.full(batch_size, np.inf)  # (B,) [s] when the current help request began
        self.applied = np.zeros(batch_size)  # (B,) the share that reached the wheelchair last tick
        self._queue: deque[tuple[np.ndarray, np.ndarray]] = deque()
        self._rng = rng
        self.driver.reset(np.repeat(self.goal_poses[:1], batch_size, axis=0))

    def pin(self, goal_ids) -> None:
        """Fix the belief of each wheelchair to goal ids ``(B,)`` (0: infer as usual): an ablation and a test of
        everything but the inference."""
        goal_ids = np.asarray(goal_ids, dtype=np.int64).reshape(-1)
        for b, goal in enumerate(goal_ids):
            if goal and goal not in self.goal_ids:
                raise ConfigError("RemoteAssistant.pin", "goal_ids", int(goal), f"goal ids {self.goal_ids.tolist()}")
            self.pinned[b] = -1 if not goal else int(np.flatnonzero(self.goal_ids == goal)[0])

    def belief(self) -> np.ndarray:
        """``(B, G)`` probabilities of the goals ``goal_ids``."""
        return self.inference.posterior

    def _infer(self, observation: AssistantObservation) -> None:
        robot, cfg = observation.robot, self.config
        stick_twist = np.asarray(self.joystick.joystick_to_twist(observation.driver), dtype=np.float64)
        posterior = self.inference.update(robot.poses, robot.velocities, stick_twist, 1.0 - self.applied)
        rows = np.arange(len(posterior))
        # Wherever the driver is going, if the likely goals' ways run together here, steering along the guess's
        # way helps: the probability that the next stretch of the guess's way is the driver's.
        points = self.inference.fields.ahead(robot.poses[:, :2], cfg.route_lookahead)  # (B, G, 2)
        heading = np.arctan2(points[..., 1] - robot.poses[:, None, 1], points[..., 0] - robot.poses[:, None, 0])
        together = np.abs(wrap_angle(heading[:, :, None] - heading[:, None, :])) < cfg.route_tolerance  # (B, G, G)
        way_mass = (together * posterior[:, None, :]).sum(axis=2)  # (B, G) the posterior of the way through each goal
        # What it chooses its guess by: the goal's posterior, or (follow_way) the posterior of the goal's way and,
        # among goals of equal way, the goal's own (the posterior is below 1, so it only breaks ties). A goal out
        # of the candidates (just reached: posterior 0) is never the guess, whatever its way carries.
        score = np.where(posterior > 0.0, way_mass + 1e-3 * posterior, 0.0) if cfg.follow_way else posterior
        best = np.argmax(score, axis=1)
        current = np.where(self.guess >= 0, score[rows, np.clip(self.guess, 0, None)], -1.0)
        switch = (self.guess < 0) | (score[rows, best] > current + cfg.switch_margin) | (current <= 0.0)
        guess = np.where(switch, best, self.guess)
        guess = np.where(self.pinned >= 0, self.pinned, guess)
        for b in np.flatnonzero(guess != self.guess):
            self.driver.set_goal(int(b), self.goal_poses[guess[b]])
        self.guess = guess
        self.confidence = np.where(self.pinned >= 0, 1.0, posterior[rows, guess])
        self.agreement = np.where(self.pinned >= 0, 1.0, way_mass[rows, guess])

    def _opposed(self, driver: np.ndarray, stick: np.ndarray) -> np.ndarray:
        """``(B,)`` where the linear of ``stick (B, 2)`` and the driver's ``(B, 2)`` are opposite directions of
        travel (beyond ``conflict_deadband``)."""
        band = self.config.conflict_deadband
        return ((driver[:, 0] > band) & (stick[:, 0] < -band)) | ((driver[:, 0] < -band) & (stick[:, 0] > band))

    def _foreseen(self, robot: RobotObservation, driver: np.ndarray) -> RobotObservation:
        """The robot as the assistant expects it when its decision arrives, ``anticipation * latency`` seconds
        from now: the pose and velocity that its decisions already on their way (mixed, as the chair will mix
        them, with the driver's stick ``(B, 2)`` of this moment, held) produce from the sensed pose and
        velocity (:func:`foresee_motion`). Scans and contact as sensed."""
        cfg = self.config
        lead = int(round(cfg.anticipation * cfg.latency / cfg.dt))
        if not lead:
            return robot
        # What reaches the chair in each of the next ticks: nothing of its own until its first decision arrives,
        # then its decisions in the order sent.
        delay = int(round(cfg.latency / cfg.dt))
        arriving = [None] * (delay - len(self._queue)) + list(self._queue)
        sticks = np.repeat(driver[None], lead, axis=0)  # (K, B, 2); ask for help: the linear is the driver's
        for k, sent in enumerate(arriving[:lead]):
            if sent is not None:
                own, share = sent
                share = np.where(self._opposed(driver, own), 0.0, share)
                sticks[k, :, 1] = share * own[:, 1] + (1.0 - share) * driver[:, 1]
        twists = np.stack([np.asarray(self.joystick.joystick_to_twist(stick), dtype=np.float64) for stick in sticks])
        poses, velocities = foresee_motion(robot.poses, robot.velocities, twists, self.limits, cfg.dt)
        return RobotObservation(robot.time, poses, velocities, robot.scans, robot.contact)

    def command(self, observation: AssistantObservation) -> np.ndarray:
        """The assistant's stick ``(B, 2)`` reaching the wheelchair this tick (decided ``latency`` ago)."""
        cfg, robot, driver = self.config, observation.robot, observation.driver
        self._infer(observation)
        own = np.asarray(self.joystick.twist_to_joystick(self.driver.act(self._foreseen(robot, driver)).twist),
                         dtype=np.float64)
        if cfg.noise_std:
            own[:, 1] += self._rng.normal(0.0, cfg.noise_std, size=len(own))
        share = cfg.share_of(self.agreement)
        pressed = np.ones(len(own), dtype=bool) if observation.help is None else np.asarray(observation.help, bool)
        self._pressed_since = np.where(pressed, np.minimum(self._pressed_since, robot.time), np.inf)
        share = np.where(robot.time - self._pressed_since >= cfg.notice_time - 1e-9, share, 0.0)
        share = np.where(self._opposed(driver, own), 0.0, share)
        self.share = share * self._yield(driver, np.clip(own, -1.0, 1.0), share)
        self._queue.append((np.clip(own, -1.0, 1.0), self.share))
        delay = int(round(cfg.latency / cfg.dt))
        if len(self._queue) > delay:
            late, applied = self._queue.popleft()
        else:  # nothing has arrived yet
            late, applied = np.zeros_like(own), np.zeros(len(own))
        # A late angular meant for the other direction of travel (decided before the driver backed out of a
        # contact, or while backing up, now that the driver goes forward again) would turn the chair the wrong
        # way: where the chair mixes it with the driver's stick of this moment, the driver's stick passes.
        applied = np.where(self._opposed(driver, late), 0.0, applied)
        self.applied = applied
        return applied[:, None] * late + (1.0 - applied[:, None]) * driver

    def _yield(self, driver: np.ndarray, own: np.ndarray, share: np.ndarray) -> np.ndarray:
        """``(B,)`` its authority after this tick: lowered while the driver's stick ``(B, 2)`` pushes against its
        own ``(B, 2)`` (the averaged angular difference beyond ``resist_threshold``) where it means to steer
        (``share (B,)`` > 0), regained otherwise. With the goal pinned it knows the goal and never yields."""
        cfg = self.config
        self.push += (cfg.dt / cfg.resist_window) * ((driver[:, 1] - own[:, 1]) - self.push)
        resisted = (np.abs(self.push) > cfg.resist_threshold) & (share > 0.0) & (self.pinned < 0)
        self.authority = np.clip(np.where(resisted, self.authority - cfg.dt / cfg.yield_time,
                                          self.authority + cfg.dt / cfg.regain_time), 0.0, 1.0)
        return self.authority

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The angular stick ``(B,)``."""
        return self.command(observation)[:, 1]


def remote_assistant_factory(course: Course, spec, config: RemoteAssistantConfig | None = None
                             ) -> Callable[[], RemoteAssistant]:
    """A factory for :class:`lad.triad.loop.Triad`'s ``make_remote``: remote assistants for ``spec`` on ``course``."""
    limits = DriveLimits.from_spec(spec)
    return lambda: RemoteAssistant(course, limits, spec, config)


def foresee_motion(poses: np.ndarray, velocities: np.ndarray, twists: np.ndarray, limits: DriveLimits,
                   dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Where commands already sent take the chair: poses ``(B, 3)`` [m, m, rad] and velocities ``(B, 2)``
    [m/s, rad/s] after ``K`` ticks of ``dt`` [s] under the commanded ``twists (K, B, 2)`` [m/s, rad/s], from
    ``poses`` and ``velocities`` (the odometry). Each tick the velocity moves towards the command within the
    acceleration limits and the pose follows the arc of the tick's mean velocity (the simulator's law,
    :func:`lad.core.kinematics.ramp`, one step per tick; contact and the safety layer are not foreseen).

    Example:
        >>> from lad.sim.spec_yaml import get_spec
        >>> limits = DriveLimits.from_spec(get_spec("arta"))
        >>> poses, velocities = foresee_motion(np.zeros((1, 3)), np.zeros((1, 2)), np.ones((3, 1, 2)), limits, 0.1)
        >>> velocities.round(2).tolist()  # 0.8 m/s², 1.5 rad/s² for 0.3 s
        [[0.24, 0.45]]
    """
    poses, velocities = np.array(poses, dtype=np.float64), np.array(velocities, dtype=np.float64)
    _foresee_into(poses, velocities, np.ascontiguousarray(twists, dtype=np.float64),
                  float(limits.max_linear_acceleration * dt), float(limits.max_angular_acceleration * dt), float(dt))
    poses[:, 2] = wrap_angle(poses[:, 2])
    return poses, velocities


@nb.njit(cache=True)
def _foresee_into(poses, velocities, twists, linear_step, angular_step, dt) -> None:
    """:func:`foresee_motion`'s ticks, in place on ``poses (B, 3)`` and ``velocities (B, 2)`` (yaw not wrapped)."""
    for k in range(twists.shape[0]):
        for b in range(poses.shape[0]):
            v, v_mean = ramp(velocities[b, 0], twists[k, b, 0], linear_step)
            w, w_mean = ramp(velocities[b, 1], twists[k, b, 1], angular_step)
            poses[b, 0], poses[b, 1], poses[b, 2] = diff_drive_step_one(poses[b, 0], poses[b, 1], poses[b, 2],
                                                                        v_mean, w_mean, dt)
            velocities[b, 0], velocities[b, 1] = v, w
