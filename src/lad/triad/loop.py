"""The loop of the triadic interaction, one 0.1 s tick at a time (thesis §5.1.1, §4.1.3):

1. **observe** — the simulator's sensing (scan, odometry, bumper; localisation on the map);
2. **act** — the optimal driver's intended command; the disability turns it into the executed stick; the
   assistant gives its command; the help policy decides the help button; the gaze moves;
3. **arbitrate** — ask-for-help (or takeover, or blending) combines driver and assistant;
4. **safety** — the safety layer bends or slows the command against the scan;
5. **step** — the simulator advances the wheelchairs;
6. **instructor** — a wheelchair stuck for too long is moved past the obstacle;

and the lap's bookkeeping: the next goal of the track when the current one is reached. B wheelchairs, each
with its own driver, assistant and help policy (a :class:`Seat`), drive the same track of one course in one
batched run; every tick goes into the :class:`~lad.triad.trace.Trace`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from lad.agents.assistant import Assistant, NoAssistant, SimulatedAssistant, assistant_command
from lad.agents.disabilities import get_disability
from lad.agents.gaze import GazeConfig, GazeState, lookahead_yaw, observed_gaze, step_gaze
from lad.agents.help_policy import HelpPolicy, nearest_reading, request_help
from lad.agents.instructor import Instructor, InstructorConfig
from lad.agents.observation import AssistantObservation, RobotObservation
from lad.agents.optimal_driver import OptimalDriver, OptimalDriverConfig
from lad.control.arbitration import ArbitrationConfig, arbitrate
from lad.control.dwa import DriveLimits
from lad.control.safety import SafetyConfig, SafetyFilter
from lad.core.errors import ConfigError, InputError
from lad.core.rng import SeedLike, spawn_rngs
from lad.sim.simulator import SimConfig, Simulator
from lad.sim.spec import WheelchairSpec
from lad.triad.trace import Trace, TraceRecorder
from lad.world.course import Course
from lad.world.reachability import ConfigurationSpace

OPTIMAL = "optimal"


@dataclass(frozen=True, kw_only=True)
class Seat:
    """Who sits in one wheelchair of the batch: the driver, the assistant and when help is asked for.

    Args:
        driver: ``"optimal"`` or a disability's name (``lad disability list``).
        assistant: ``"none"``, ``"simulated"``, ``"remote"``, or an :class:`~lad.agents.assistant.Assistant`.
        help_policy: when the driver holds the help button.
    """

    driver: str = OPTIMAL
    assistant: str | Assistant = "none"
    help_policy: HelpPolicy = field(default_factory=lambda: HelpPolicy(kind="never"))

    @property
    def assistant_name(self) -> str:
        """The assistant's name for traces and tables."""
        return self.assistant if isinstance(self.assistant, str) else getattr(self.assistant, "name", "model")


@dataclass(frozen=True, kw_only=True)
class TriadConfig:
    """Everything about the interaction except who sits where."""

    sim: SimConfig = field(default_factory=SimConfig)
    driver: OptimalDriverConfig = field(default_factory=OptimalDriverConfig)
    arbitration: ArbitrationConfig = field(default_factory=ArbitrationConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    instructor: InstructorConfig = field(default_factory=InstructorConfig)
    gaze: GazeConfig = field(default_factory=GazeConfig)
    max_lap_time: float = 600.0  # [s] a lap not finished by then is cut off (its lap time is nan)
    record_scans: bool = True  # keep every scan in the trace (the largest part of it)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_lap_time) and self.max_lap_time > 0):
            raise ConfigError("TriadConfig", "max_lap_time", self.max_lap_time, "a positive time [s]")


def _make_assistant(seat: Seat, make_remote: Callable[[], Assistant] | None) -> Assistant:
    if not isinstance(seat.assistant, str):
        return seat.assistant
    if seat.assistant == "none":
        return NoAssistant()
    if seat.assistant == "simulated":
        return SimulatedAssistant()
    if seat.assistant == "remote":
        if make_remote is None:
            raise InputError("Seat", "assistant", "remote", "'none' or 'simulated' (no remote assistant factory)")
        return make_remote()
    raise InputError("Seat", "assistant", seat.assistant, "'none', 'simulated', 'remote' or an Assistant")


class Triad:
    """B wheelchairs of one model on one course, each with its own :class:`Seat`.

    Args:
        course: the course.
        spec: the wheelchair model.
        seats: one per wheelchair.
        config: the interaction's settings.
        make_remote: builds a remote assistant for seats that ask for one (see ``lad.agents.remote_assistant``).

    Example:
        >>> from lad.world.catalogue import get_course
        >>> from lad.sim.spec_yaml import get_spec
        >>> triad = Triad(get_course("test"), get_spec("arta"), [Seat(driver="driver-3", assistant="simulated",
        ...               help_policy=HelpPolicy(kind="always"))])
        >>> trace = triad.run_lap((1, 2), seed=0)  # doctest: +SKIP
    """

    def __init__(self, course: Course, spec: WheelchairSpec, seats: Sequence[Seat],
                 config: TriadConfig | None = None, *, make_remote: Callable[[], Assistant] | None = None):
        if not seats:
            raise InputError("Triad", "seats", seats, "at least one Seat")
        self.course, self.spec, self.seats = course, spec, tuple(seats)
        self.config = config or TriadConfig()
        self.limits = DriveLimits.from_spec(spec)
        self.driver = OptimalDriver(course, self.limits, self.config.driver)
        self.driver.planner.precompute(np.array([g.as_array() for g in course.goals.values()]))
        self.space = ConfigurationSpace.build(course.grid, spec.footprint)
        scan_angles = 2 * np.pi * np.arange(720) / 720  # the merged scan's channels in base_link
        self.safety = SafetyFilter(spec.footprint, scan_angles, self.limits.as_array(), self.config.safety,
                                   scanners=spec.scanners)
        self.disabilities = {s.driver: get_disability(s.driver) for s in self.seats if s.driver != OPTIMAL}
        # One assistant per kind, serving all the seats that name it (a remote assistant keeps one belief per
        # wheelchair); an Assistant object given in a seat serves that seat.
        kinds: dict[object, list[int]] = {}
        for b, seat in enumerate(self.seats):
            kinds.setdefault(seat.assistant if isinstance(seat.assistant, str) else id(seat.assistant), []).append(b)
        self._assistant_groups = []
        for members in kinds.values():
            mask = np.zeros(len(self.seats), dtype=bool)
            mask[members] = True
            self._assistant_groups.append((_make_assistant(self.seats[members[0]], make_remote), mask))
        self.assistants = [helper for helper, _ in self._assistant_groups]
        policies: dict[HelpPolicy, list[int]] = {}
        for b, seat in enumerate(self.seats):
            policies.setdefault(seat.help_policy, []).append(b)
        self._policy_groups = [(policy, np.array(members)) for policy, members in policies.items()]
        self._needs_nearest = any(policy.uses_obstacle_distance for policy in policies)

    @property
    def batch_size(self) -> int:
        """B."""
        return len(self.seats)

    def run_lap(self, track: Sequence[int], *, seed: SeedLike, progress: Callable[[int, int], None] | None = None
                ) -> Trace:
        """Every wheelchair drives ``track`` (goal ids) once from its first goal; returns the trace.

        Args:
            track: goal ids; the lap starts at the first goal's pose and ends on reaching the last.
            seed: the run's seed (the same seed gives the same trace, bit for bit).
            progress: called as ``progress(goals_reached, goals_total)`` when a wheelchair reaches a goal.
        """
        track = tuple(int(g) for g in track)
        for g in track:
            if g not in self.course.goals:
                raise InputError(self.course.name, "track", g, f"goal ids of the course: {sorted(self.course.goals)}")
        if len(track) < 2:
            raise InputError(self.course.name, "track", track, "at least two goals")
        cfg, n = self.config, self.batch_size
        dt = cfg.sim.dt
        sim_rng, agent_rng, disability_rng = spawn_rngs(seed, 3)
        sim = Simulator(self.course.segments, self.spec, config=cfg.sim)
        start = self.course.goals[track[0]].as_array()
        obs = sim.reset(np.tile(start, (n, 1)), seed=sim_rng)
        goal_index = np.ones(n, dtype=np.int64)  # index into track of the goal being driven to
        goal_pose = lambda b: self.course.goals[track[goal_index[b]]].as_array()  # noqa: E731
        goal_ids = np.array([*track, 0], dtype=np.int64)  # by goal_index; 0 once the lap is over
        self.driver.reset(np.stack([goal_pose(b) for b in range(n)]))
        instructor = Instructor(self.space, cfg.instructor, dt)
        instructor.reset(obs.poses)
        for assistant in self.assistants:
            assistant.reset(n, agent_rng)
        states = {name: d.initial_state(n, disability_rng) for name, d in self.disabilities.items()}
        rows = {name: np.array([s.driver == name for s in self.seats]) for name in self.disabilities}
        # Seats that share a disability, an assistant or a help policy are served by one batched call; a
        # group that is the whole batch needs no row selection.
        everyone = {name: bool(mask.all()) for name, mask in rows.items()}
        gaze = GazeState.initial(n)
        held_until = np.full(n, -np.inf)
        safety_memory = None
        active = np.ones(n, dtype=bool)
        finish = np.full(n, np.nan)
        max_ticks = int(np.ceil(cfg.max_lap_time / dt))
        recorder = TraceRecorder(n, record_scans=cfg.record_scans,
                                 capacity=min(max_ticks + 1, max(64, 65536 // n)))
        lookahead_vertices = int(cfg.gaze.lookahead / cfg.driver.planner.waypoint_spacing)
        reached = 0
        for _tick in range(max_ticks):
            robot = RobotObservation(obs.time, obs.poses, obs.odometry, obs.scan, obs.contact)
            decision = self.driver.act(robot, active)
            if decision.replanned.any():
                for b in np.flatnonzero(decision.replanned):
                    recorder.add_plan(int(b), int(track[goal_index[b]]), self.driver.paths[b])
            intended = self.spec.twist_to_joystick(decision.twist)  # (B, 2) [-1, 1]
            executed = intended  # replaced, never modified in place
            for name, disability in self.disabilities.items():
                out, states[name] = disability.apply(intended, states[name], time=obs.time, rng=disability_rng)
                if everyone[name]:
                    executed = out
                else:
                    executed = executed.copy() if executed is intended else executed
                    executed[rows[name]] = out[rows[name]]
            seen = AssistantObservation(robot, executed, intended)
            if len(self._assistant_groups) == 1:
                assistant = assistant_command(self._assistant_groups[0][0], seen)
            else:
                assistant = np.empty((n, 2))
                for helper, members in self._assistant_groups:
                    assistant[members] = assistant_command(helper, seen)[members]
            help_on, held_until = self._help(decision.path_distance, obs.scan, held_until, obs.time)
            arbitrated, steering = arbitrate(executed, assistant, help_on, cfg.arbitration)
            command, safety_debrief = self.safety.filter(self.spec.joystick_to_twist(arbitrated), obs.scan,
                                                         obs.odometry, odom_poses=obs.poses, memory=safety_memory)
            safety_memory = safety_debrief.memory
            if not active.all():
                command[~active] = 0.0
            target_yaw = lookahead_yaw(obs.poses, self.driver.paths, self.driver.goals, lookahead_vertices)
            gaze = step_gaze(gaze, cfg.gaze, time=obs.time, dt=dt, target_yaw=target_yaw, scans=obs.scan,
                             rng=agent_rng)
            moved = np.zeros(n, dtype=bool)
            tick_time = obs.time
            values = dict(pose=obs.poses, velocity=obs.odometry, scan=obs.scan, intended=intended,
                          executed=executed, assistant=assistant[:, 1:], help=help_on, arbitrated=arbitrated,
                          command=command, steering=steering, gaze=observed_gaze(gaze, cfg.gaze, agent_rng),
                          goal=np.where(active, goal_ids[goal_index], 0), plan_distance=decision.path_distance,
                          escape=decision.escaping, contact=obs.contact, active=active.copy())
            # Goals reached this tick: the next goal of the track, or the end of the lap.
            if decision.arrived.any():
                for b in np.flatnonzero(decision.arrived & active):
                    goal_index[b] += 1
                    reached += 1
                    if progress is not None:
                        progress(reached, n * (len(track) - 1))
                    if goal_index[b] >= len(track):
                        active[b] = False
                        finish[b] = obs.time
                    else:
                        self.driver.set_goal(int(b), goal_pose(b))
                if not active.any():
                    recorder.record(tick_time, intervention=moved, **values)
                    break
            obs = sim.step(command)
            # The instructor: a wheelchair stuck too long goes onto its plan, past the obstacle.
            stuck = instructor.stuck(obs.poses, active)
            if stuck.any():
                for b in np.flatnonzero(stuck):
                    path = self.driver.paths[b]
                    if path is None:
                        continue
                    pose = instructor.placement(obs.poses[b], path)
                    sim.teleport(int(b), pose)
                    instructor.forget(int(b), pose)
                    self.driver.moved(int(b))
                    moved[b] = True
                if moved.any():
                    obs = sim.observe()  # sensing from where the instructor put them
            recorder.record(tick_time, intervention=moved, **values)
        drivers = tuple(s.driver for s in self.seats)
        return recorder.finish(dt=dt, course=self.course.name, track=track, drivers=drivers,
                               assistants=tuple(s.assistant_name for s in self.seats), finish_time=finish)

    def _help(self, path_distance: np.ndarray, scans: np.ndarray, held_until: np.ndarray, time: float
              ) -> tuple[np.ndarray, np.ndarray]:
        """The help buttons ``(B,)`` of every seat's policy and the updated hold times ``(B,)`` [s]."""
        nearest = nearest_reading(scans) if self._needs_nearest else None
        if len(self._policy_groups) == 1:
            return request_help(self._policy_groups[0][0], path_distance, nearest, held_until, time)
        held_until = held_until.copy()
        help_on = np.zeros(len(path_distance), dtype=bool)
        for policy, members in self._policy_groups:
            flag, held_until[members] = request_help(policy, path_distance[members],
                                                     None if nearest is None else nearest[members],
                                                     held_until[members], time)
            help_on[members] = flag
        return help_on, held_until
