"""A lap of the triadic interaction one tick at a time, with people in the seats (thesis §§ 3.1–3.3, 5.1.1).

:meth:`lad.triad.loop.Triad.start_lap` makes a :class:`TriadSession`; each :meth:`~TriadSession.step` is one
0.1 s tick of the loop (observe → act → arbitrate → safety → step → instructor) and returns a :class:`Tick`:
the tick's values (the trace's fields), the goals reached, the plans made, whether the lap is over.
``Triad.run_lap`` is a loop over ``step()`` and nothing else, so a session without people gives the same
trace, bit for bit.

People take part through a :class:`SeatInput` per seat and tick:

- ``driver``: a person's stick replaces the optimal driver's *intended* command; the seat's disability still
  acts on it, as the thesis imposed a simulated impairment on a real joystick. The optimal driver keeps
  planning to the goal, so the simulated assistant (which follows the plan) still knows where to go;
- ``assistant``: a person's stick replaces the assistant's command;
- ``help``: the help button, instead of the seat's help policy;
- ``takeover``: the assistant takes over both axes (help is recorded as on);
- ``assistance``: ``False`` switches assistance off for the tick (help and takeover ignored: the driver
  drives alone);
- ``stop``: the wheelchair is commanded to rest (the web app's failsafe for a stale driver).

The instructor watches simulated drivers only: a person standing still may mean to.

Who sits in a seat can change between ticks (:meth:`TriadSession.set_seat`), and an *endless* session draws a
random next goal whenever one is reached (free driving). A ``sink`` is called with every :class:`Tick`
(e.g. to stream a bag while driving).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from lad.agents.assistant import Assistant, NoAssistant, SimulatedAssistant, assistant_command
from lad.agents.disabilities import get_disability
from lad.agents.gaze import GazeState, gaze_tick
from lad.agents.help_policy import HelpPolicy, nearest_reading, request_help
from lad.agents.instructor import Instructor
from lad.agents.observation import AssistantObservation, RobotObservation
from lad.control.arbitration import Steering, arbitrate
from lad.core.errors import ConfigError, InputError
from lad.core.rng import SeedLike, spawn_rngs
from lad.sim.simulator import Simulator
from lad.triad.trace import Trace, TraceRecorder

if TYPE_CHECKING:
    from lad.triad.loop import Seat, Triad

OPTIMAL = "optimal"
# A dtype object, not the scalar type: numpy converts a type to a dtype on every call (step runs every tick).
_BOOL = np.dtype(np.bool_)


def make_assistant(seat: Seat, make_remote: Callable[[], Assistant] | None) -> Assistant:
    """The assistant a seat names: ``none``, ``simulated``, ``remote`` (through ``make_remote``) or its object."""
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


def assistant_key(seat: Seat) -> object:
    """Seats with the same key share one assistant object (one batched call)."""
    return seat.assistant if isinstance(seat.assistant, str) else id(seat.assistant)


def assistant_groups(seats: Sequence[Seat], known: Mapping[object, Assistant],
                     make: Callable[[Seat], Assistant]) -> tuple[list[tuple[Assistant, np.ndarray]], list[object]]:
    """Who assists which seats: ``([(assistant, members (B,) bool)], keys)``, one group per
    :func:`assistant_key`, in the order the seats first name it.

    A key in ``known`` keeps its assistant (and its memory); a new one gets ``make(first seat naming it)``. A
    known assistant no seat names any more is kept, with no members, in case a seat names it again.
    """
    n = len(seats)
    members: dict[object, list[int]] = {}
    for b, seat in enumerate(seats):
        members.setdefault(assistant_key(seat), []).append(b)
    groups, keys = [], []
    for key, rows in members.items():
        helper = known.get(key)
        if helper is None:
            helper = make(seats[rows[0]])
        mask = np.zeros(n, dtype=bool)
        mask[rows] = True
        groups.append((helper, mask))
        keys.append(key)
    for key, helper in known.items():
        if key not in members:
            groups.append((helper, np.zeros(n, dtype=bool)))
            keys.append(key)
    return groups, keys


def policy_groups(seats: Sequence[Seat]) -> list[tuple[HelpPolicy, np.ndarray]]:
    """The seats' help policies, each with the indices ``(k,)`` of the seats that follow it."""
    policies: dict[HelpPolicy, list[int]] = {}
    for b, seat in enumerate(seats):
        policies.setdefault(seat.help_policy, []).append(b)
    return [(policy, np.array(members)) for policy, members in policies.items()]


def _stick(name: str, value) -> np.ndarray | None:
    if value is None:
        return None
    stick = np.asarray(value, dtype=np.float64).reshape(-1)
    if stick.shape != (2,) or not np.isfinite(stick).all() or np.abs(stick).max() > 1.0:
        raise ConfigError("SeatInput", name, value, "a finite [linear, angular] stick in [-1, 1]")
    return stick


@dataclass(frozen=True, kw_only=True)
class SeatInput:
    """What people do in one seat during one tick; ``None`` leaves that part to the simulated agent.

    Args:
        driver: ``(2,)`` [-1, 1] a person's ``[linear, angular]`` stick, before the seat's disability.
        assistant: ``(2,)`` [-1, 1] a person's assistant stick (ask-for-help uses its angular axis only).
        help: the help button (instead of the seat's help policy).
        takeover: the assistant takes over both axes.
        assistance: ``False``: no assistance this tick, whatever the help button and takeover say.
        stop: command the wheelchair to rest (after the safety layer).
    """

    driver: np.ndarray | None = None
    assistant: np.ndarray | None = None
    help: bool | None = None
    takeover: bool = False
    assistance: bool = True
    stop: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "driver", _stick("driver", self.driver))
        object.__setattr__(self, "assistant", _stick("assistant", self.assistant))


@dataclass(frozen=True)
class Tick:
    """What happened in one tick.

    Attributes:
        index: the tick's number in the session (0 first).
        time: [s] simulation time at the start of the tick (the trace's ``time``).
        values: every field of :data:`lad.triad.trace.TICK_FIELDS` for the tick, ``(B, ...)``.
        reached: ``(wheelchair, goal id)`` of every goal reached this tick.
        plans: ``(wheelchair, goal id, path (K, 2) [m])`` of every plan made this tick.
        done: the lap is over (every wheelchair finished, or the lap's time limit).
    """

    index: int
    time: float
    values: dict[str, np.ndarray]
    reached: tuple[tuple[int, int], ...] = ()
    plans: tuple[tuple[int, int, np.ndarray], ...] = ()
    done: bool = False


@dataclass
class _Groups:
    """Who serves which seats: disabilities (with their states), assistants, help policies."""

    disabilities: dict[str, object]
    rows: dict[str, np.ndarray]
    everyone: dict[str, bool]
    assistants: list[tuple[Assistant, np.ndarray]]
    assistant_keys: list[object]
    policies: list[tuple[HelpPolicy, np.ndarray]]
    needs_nearest: bool
    states: dict[str, object] = field(default_factory=dict)
    unassisted: np.ndarray | None = None  # (B,) bool: seats served by NoAssistant; None when there are none


def unassisted_seats(assistants: Sequence[tuple[Assistant, np.ndarray]]) -> np.ndarray | None:
    """``(B,)`` bool: the seats whose assistant is :class:`NoAssistant`, or ``None`` when there are none."""
    masks = [members for helper, members in assistants if isinstance(helper, NoAssistant)]
    return np.logical_or.reduce(masks) if masks else None


class TriadSession:
    """One lap (or an endless drive) of a :class:`~lad.triad.loop.Triad`, stepped by the caller.

    Made by :meth:`lad.triad.loop.Triad.start_lap`; a Triad runs one session at a time (its optimal driver and
    assistants hold the session's state).

    Example:
        >>> session = triad.start_lap((1, 2), seed=0)  # doctest: +SKIP
        >>> while not session.done:  # doctest: +SKIP
        ...     tick = session.step({0: SeatInput(driver=[0.5, 0.0])})
        >>> trace = session.trace()  # doctest: +SKIP
    """

    def __init__(self, triad: Triad, track: Sequence[int], *, seed: SeedLike, endless: bool = False,
                 progress: Callable[[int, int], None] | None = None, sink: Callable[[Tick], None] | None = None,
                 keep_trace: bool = True):
        track = tuple(int(g) for g in track)
        course = triad.course
        for g in track:
            if g not in course.goals:
                raise InputError(course.name, "track", g, f"goal ids of the course: {sorted(course.goals)}")
        if len(track) < 2:
            raise InputError(course.name, "track", track, "at least two goals")
        self.triad, self.track, self.endless = triad, track, bool(endless)
        self.progress, self.sink = progress, sink
        cfg, n = triad.config, triad.batch_size
        self.dt = dt = cfg.sim.dt
        # The fourth stream serves what only people cause (role changes, endless goals): the first three are
        # those of a lap without people, so run_lap's traces are unchanged.
        self._sim_rng, self._agent_rng, self._disability_rng, self._event_rng = spawn_rngs(seed, 4)
        self.sim = Simulator(course.segments, triad.spec, config=cfg.sim)
        start = course.goals[track[0]].as_array()
        self.obs = self.sim.reset(np.tile(start, (n, 1)), seed=self._sim_rng)
        self._goal_index = np.ones(n, dtype=np.int64)  # index into track of the goal being driven to
        self._goal = np.full(n, track[1], dtype=np.int64)  # goal id being driven to
        triad.driver.reset(np.stack([self._goal_pose(b) for b in range(n)]))
        self.instructor = Instructor(triad.space, cfg.instructor, dt)
        self.instructor.reset(self.obs.poses)
        for assistant in triad.assistants:
            assistant.reset(n, self._agent_rng)
        self.seats = list(triad.seats)
        states = {name: d.initial_state(n, self._disability_rng) for name, d in triad.disabilities.items()}
        rows = {name: np.array([s.driver == name for s in self.seats]) for name in triad.disabilities}
        # Seats that share a disability, an assistant or a help policy are served by one batched call; a
        # group that is the whole batch needs no row selection.
        self._groups = _Groups(
            disabilities=dict(triad.disabilities), rows=rows,
            everyone={name: bool(mask.all()) for name, mask in rows.items()},
            assistants=list(triad.assistant_groups), assistant_keys=list(triad.assistant_keys),
            policies=policy_groups(self.seats), needs_nearest=False, states=states,
            unassisted=unassisted_seats(triad.assistant_groups))
        self._groups.needs_nearest = any(policy.uses_obstacle_distance for policy, _ in self._groups.policies)
        self.gaze = GazeState.initial(n)
        self._held_until = np.full(n, -np.inf)
        self._safety_memory = None
        self.active = np.ones(n, dtype=bool)
        self.finish = np.full(n, np.nan)
        self.max_ticks = None if self.endless else int(np.ceil(cfg.max_lap_time / dt))
        capacity = 4096 if self.max_ticks is None else min(self.max_ticks + 1, max(64, 65536 // n))
        self._recorder = TraceRecorder(n, record_scans=cfg.record_scans, capacity=capacity) if keep_trace else None
        self._lookahead_vertices = int(cfg.gaze.lookahead / cfg.driver.planner.waypoint_spacing)
        self.reached = 0
        self.n_ticks = 0
        self._over = False

    # -- state ------------------------------------------------------------------------------------------
    @property
    def batch_size(self) -> int:
        """B."""
        return len(self.seats)

    @property
    def done(self) -> bool:
        """The lap is over: every wheelchair finished its track, or the lap's time ran out (never if endless)."""
        return self._over or (self.max_ticks is not None and self.n_ticks >= self.max_ticks)

    @property
    def goals(self) -> np.ndarray:
        """``(B,)`` the goal id each wheelchair drives to (0 once its lap is over)."""
        return np.where(self.active, self._goal, 0)

    def _goal_pose(self, b: int) -> np.ndarray:
        return self.triad.course.goals[int(self._goal[b])].as_array()

    # -- changes between ticks ---------------------------------------------------------------------------
    def set_goal(self, b: int, goal: int) -> None:
        """Wheelchair ``b`` drives to goal id ``goal`` from now on (its lap keeps running)."""
        if goal not in self.triad.course.goals:
            raise InputError(self.triad.course.name, "goal", goal, f"goal ids {sorted(self.triad.course.goals)}")
        self._goal[b] = int(goal)
        self.active[b] = True
        self.triad.driver.set_goal(int(b), self._goal_pose(b))

    def set_seat(self, b: int, seat: Seat) -> None:
        """Who sits in wheelchair ``b`` from the next tick on: its driver (disability), assistant, help policy.

        A disability or assistant new to the session starts fresh (its state drawn from the session's event
        stream); one already serving another seat, or this seat before, keeps its state.
        """
        if not 0 <= b < self.batch_size:
            raise InputError("TriadSession", "wheelchair", b, f"0 <= b < {self.batch_size}")
        self.seats[b] = seat
        self._regroup()

    def _regroup(self) -> None:
        triad, g, n = self.triad, self._groups, self.batch_size
        for seat in self.seats:
            if seat.driver != OPTIMAL and seat.driver not in g.disabilities:
                g.disabilities[seat.driver] = get_disability(seat.driver)
                g.states[seat.driver] = g.disabilities[seat.driver].initial_state(n, self._event_rng)
        g.rows = {name: np.array([s.driver == name for s in self.seats]) for name in g.disabilities}
        g.rows = {name: mask for name, mask in g.rows.items() if mask.any()}
        g.everyone = {name: bool(mask.all()) for name, mask in g.rows.items()}
        known = dict(zip(g.assistant_keys, (helper for helper, _ in g.assistants), strict=True))

        def fresh(seat: Seat) -> Assistant:
            helper = make_assistant(seat, triad.make_remote)
            helper.reset(n, self._event_rng)
            return helper

        groups, keys = assistant_groups(self.seats, known, fresh)
        g.assistants, g.assistant_keys = groups, keys
        g.unassisted = unassisted_seats(groups)
        g.policies = policy_groups(self.seats)
        g.needs_nearest = any(policy.uses_obstacle_distance for policy, _ in g.policies)

    # -- one tick ---------------------------------------------------------------------------------------
    def step(self, inputs: Mapping[int, SeatInput] | None = None) -> Tick:
        """Advance one tick (``dt`` of simulated time); ``inputs`` maps wheelchair index to what people do."""
        if self.done:
            raise InputError("TriadSession", "step", self.n_ticks, "a session whose lap is not over (session.done)")
        triad, g = self.triad, self._groups
        cfg, n, obs, spec, driver = triad.config, self.batch_size, self.obs, triad.spec, triad.driver
        active = self.active
        people = _People.of(inputs, n) if inputs else _NOBODY
        robot = RobotObservation(obs.time, obs.poses, obs.odometry, obs.scan, obs.contact)
        decision = driver.act(robot, active)
        plans = ()
        if np.count_nonzero(decision.replanned):  # (cheaper than .any() on a few elements)
            plans = tuple((int(b), int(self._goal[b]), driver.paths[b]) for b in np.flatnonzero(decision.replanned))
            if self._recorder is not None:
                for b, goal, path in plans:
                    self._recorder.add_plan(b, goal, path)
        optimal = spec.twist_to_joystick(decision.twist)  # (B, 2) [-1, 1]
        intended = people.drive(optimal)
        executed = intended  # replaced, never modified in place
        for name, disability in g.disabilities.items():
            if name not in g.rows:
                continue
            out, g.states[name] = disability.apply(intended, g.states[name], time=obs.time, rng=self._disability_rng)
            if g.everyone[name]:
                executed = out
            else:
                executed = executed.copy() if executed is intended else executed
                executed[g.rows[name]] = out[g.rows[name]]
        help_on, self._held_until = self._help(decision.path_distance, obs.scan, obs.time)
        help_on = people.press(help_on)
        # The simulated assistant knows what the optimal driver means, whoever holds the stick.
        seen = AssistantObservation(robot, executed, optimal, help_on)
        if len(g.assistants) == 1:
            assistant = assistant_command(g.assistants[0][0], seen)
        else:
            assistant = np.empty((n, 2))
            for helper, members in g.assistants:
                if members.any():
                    assistant[members] = assistant_command(helper, seen)[members]
        assistant = people.assist(assistant)
        arbitrated, steering = people.take_over(*arbitrate(executed, assistant, help_on, cfg.arbitration), assistant)
        if g.unassisted is not None:
            # Arbitration marks help as the assistant's, but NoAssistant only repeats the driver's own stick:
            # the driver steered these seats, unless a person gave the assistant's stick this tick.
            steering[people.without_assistant(g.unassisted)] = Steering.DRIVER
        twist = spec.joystick_to_twist(arbitrated)
        command, safety_debrief = triad.safety.filter(twist, obs.scan, obs.odometry, odom_poses=obs.poses,
                                                      memory=self._safety_memory)
        self._safety_memory = safety_debrief.memory
        every_lap_on = np.count_nonzero(active) == n
        if not every_lap_on:
            command[~active] = 0.0
        people.halt(command)
        self.gaze, gaze = gaze_tick(self.gaze, cfg.gaze, poses=obs.poses, paths=driver.paths, goals=driver.goals,
                                    ahead=self._lookahead_vertices, time=obs.time, dt=self.dt, scans=obs.scan,
                                    rng=self._agent_rng)
        moved = np.zeros(n, _BOOL)
        tick_time = obs.time
        escape = people.without_driver(decision.escaping)  # the optimal driver's recoveries are not a person's
        goal = self._goal.copy()  # (np.where(active, self._goal, 0) costs four times as much)
        if not every_lap_on:
            goal[~active] = 0
        # (a dict display: dict(...) with keywords costs twice as much)
        values = {"pose": obs.poses, "velocity": obs.odometry, "scan": obs.scan, "intended": intended,
                  "executed": executed, "assistant": assistant[:, 1:], "help": help_on, "arbitrated": arbitrated,
                  "command": command, "steering": steering, "gaze": gaze, "goal": goal,
                  "plan_distance": decision.path_distance, "escape": escape, "contact": obs.contact,
                  "active": active.copy()}
        reached = ()
        # Goals reached this tick: the next goal of the track (or a random one, endless), or the end of the lap.
        if np.count_nonzero(decision.arrived):
            reached = tuple((int(b), int(self._goal[b])) for b in np.flatnonzero(decision.arrived & active))
            for b, _goal in reached:
                self._next_goal(b, tick_time)
            if not np.count_nonzero(active):
                self._over = True
                return self._finish_tick(tick_time, moved, values, reached, plans)
        self.obs = obs = self.sim.step(command)
        # The instructor: a wheelchair stuck too long goes onto its plan, past the obstacle. It watches the
        # simulated drivers only: a person who stands still may mean to.
        watched = people.without_driver(active)
        stuck = self.instructor.stuck(obs.poses, watched)
        if np.count_nonzero(stuck):
            for b in np.flatnonzero(stuck):
                path = driver.paths[b]
                if path is None:
                    continue
                pose = self.instructor.placement(obs.poses[b], path)
                self.sim.teleport(int(b), pose)
                self.instructor.forget(int(b), pose)
                driver.moved(int(b))
                moved[b] = True
            if moved.any():
                self.obs = self.sim.observe()  # sensing from where the instructor put them
        return self._finish_tick(tick_time, moved, values, reached, plans)

    def _finish_tick(self, time: float, moved: np.ndarray, values: dict, reached, plans) -> Tick:
        values["intervention"] = moved
        if self._recorder is not None:
            self._recorder.record_values(time, values)
        self.n_ticks += 1
        tick = Tick(self.n_ticks - 1, time, values, reached, plans, self.done)
        if self.sink is not None:
            self.sink(tick)
        return tick

    def _next_goal(self, b: int, time: float) -> None:
        self.reached += 1
        track, n = self.track, self.batch_size
        if self.progress is not None:
            self.progress(self.reached, n * (len(track) - 1))
        # Reaching a goal is progress: the instructor's patience starts again from here (turning to a goal's
        # heading in a dead end and round again for the next one is not being stuck).
        self.instructor.forget(int(b), self.obs.poses[b])
        self._goal_index[b] += 1
        if self._goal_index[b] < len(track):
            self._goal[b] = track[self._goal_index[b]]
        elif self.endless:
            others = [gid for gid in self.triad.course.goals if gid != self._goal[b]]
            self._goal[b] = others[int(self._event_rng.integers(len(others)))]
        else:
            self.active[b] = False
            self.finish[b] = time
            return
        self.triad.driver.set_goal(int(b), self._goal_pose(b))

    def _help(self, path_distance: np.ndarray, scans: np.ndarray, time: float) -> tuple[np.ndarray, np.ndarray]:
        """The help buttons ``(B,)`` of every seat's policy and the updated hold times ``(B,)`` [s]."""
        g, held_until = self._groups, self._held_until
        nearest = nearest_reading(scans) if g.needs_nearest else None
        if len(g.policies) == 1:
            return request_help(g.policies[0][0], path_distance, nearest, held_until, time)
        held_until = held_until.copy()
        help_on = np.zeros(len(path_distance), dtype=bool)
        for policy, members in g.policies:
            flag, held_until[members] = request_help(policy, path_distance[members],
                                                     None if nearest is None else nearest[members],
                                                     held_until[members], time)
            help_on[members] = flag
        return help_on, held_until

    # -- the record -------------------------------------------------------------------------------------
    def trace(self) -> Trace:
        """The trace of every tick so far (a session made with ``keep_trace=False`` has none)."""
        if self._recorder is None:
            raise InputError("TriadSession", "keep_trace", False, "a session started with keep_trace=True")
        return self._recorder.finish(dt=self.dt, course=self.triad.course.name, track=self.track,
                                     drivers=tuple(s.driver for s in self.seats),
                                     assistants=tuple(s.assistant_name for s in self.seats), finish_time=self.finish)


@dataclass(frozen=True)
class _People:
    """The seat inputs of one tick as batch masks and values, and the people's part of each stage.

    Each method takes what the simulated agents made for the batch and returns it with the people's part:
    unchanged where nobody acts (the tick without people, :data:`_NOBODY`), so the tick calls every stage the
    same way whoever sits in the seats.
    """

    driver: np.ndarray | None  # (B,) bool: a person's stick
    driver_sticks: np.ndarray | None  # (B, 2)
    assistant: np.ndarray | None  # (B,) bool
    assistant_sticks: np.ndarray | None  # (B, 2)
    help: np.ndarray | None  # (B,) bool: the button is a person's
    help_values: np.ndarray | None  # (B,) bool
    takeover: np.ndarray | None  # (B,) bool
    off: np.ndarray | None  # (B,) bool: assistance off
    stop: np.ndarray | None  # (B,) bool

    @classmethod
    def of(cls, inputs: Mapping[int, SeatInput], n: int) -> _People:
        driver, assistant, helped, takeover, off, stop = (np.zeros(n, dtype=bool) for _ in range(6))
        driver_sticks, assistant_sticks, help_values = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n, dtype=bool)
        for b, seat in inputs.items():
            if not 0 <= b < n:
                raise InputError("TriadSession.step", "inputs", b, f"wheelchair indices 0 <= b < {n}")
            if seat.driver is not None:
                driver[b], driver_sticks[b] = True, seat.driver
            if seat.assistant is not None:
                assistant[b], assistant_sticks[b] = True, seat.assistant
            if seat.help is not None:
                helped[b], help_values[b] = True, bool(seat.help)
            off[b] = not seat.assistance
            takeover[b] = seat.takeover and seat.assistance
            stop[b] = seat.stop
        some = lambda mask: mask if mask.any() else None  # noqa: E731
        return cls(some(driver), driver_sticks, some(assistant), assistant_sticks, some(helped), help_values,
                   some(takeover), some(off), some(stop))

    def drive(self, optimal: np.ndarray) -> np.ndarray:
        """The intended sticks ``(B, 2)``: a person's where one drives, else the optimal driver's."""
        if self.driver is None:
            return optimal
        return np.where(self.driver[:, None], self.driver_sticks, optimal)

    def without_driver(self, mask: np.ndarray) -> np.ndarray:
        """``mask (B,)`` where no person drives (a simulated driver's recoveries and the instructor's watch)."""
        return mask if self.driver is None else mask & ~self.driver

    def without_assistant(self, mask: np.ndarray) -> np.ndarray:
        """``mask (B,)`` where no person gives the assistant's stick."""
        return mask if self.assistant is None else mask & ~self.assistant

    def take_over(self, arbitrated: np.ndarray, steering: np.ndarray,
                  assistant: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arbitration's ``(arbitrated (B, 2), steering (B,))`` after the people's take-overs (changed in place)."""
        if self.takeover is not None:
            arbitrated[self.takeover] = assistant[self.takeover]
            steering[self.takeover] = Steering.ASSISTANT
        return arbitrated, steering

    def halt(self, command: np.ndarray) -> None:
        """Zero the commands ``(B, 2)`` of the seats a person stops, in place."""
        if self.stop is not None:
            command[self.stop] = 0.0

    def assist(self, assistant: np.ndarray) -> np.ndarray:
        """The assistant sticks after the people's part."""
        if self.assistant is not None:
            assistant = np.where(self.assistant[:, None], self.assistant_sticks, assistant)
        return assistant

    def press(self, help_on: np.ndarray) -> np.ndarray:
        """The help buttons after the people's part (a person's button, take-over, assistance off)."""
        if self.help is not None:
            help_on = np.where(self.help, self.help_values, help_on)
        if self.takeover is not None:
            help_on = help_on | self.takeover
        if self.off is not None:
            help_on = help_on & ~self.off
        return help_on


_NOBODY = _People(None, None, None, None, None, None, None, None, None)  # a tick without people
