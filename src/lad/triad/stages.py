"""One 0.1 s tick of the triadic interaction as stages, state in and state out (thesis §5.1.1, §4.1.3).

:func:`step` ``(setup, state, hands) -> (state, tick)`` calls the stages in order; each stage is a function
``(setup, part, inputs) -> (part, outputs)`` of the unchanging :class:`~lad.triad.setup.TriadSetup`, its part
of the :class:`~lad.triad.state.LapState` and what the stages before it made:

1. :func:`observe` — the robot's sensing (scan, odometry, bumper; localisation on the map);
2. :func:`drive` — the optimal driver's plan and command, and the hands on the driver's stick (a person's, or
   the simulated driver's): the *intended* stick;
3. :func:`impair` — each seat's disability turns the intended stick into the *executed* one;
4. :func:`assist` — the help button (the seat's policy, or a person's hand) and the assistant's stick;
5. :func:`arbitrate` — ask-for-help (or takeover, or blending) combines driver and assistant;
6. :func:`filter` — the safety layer bends or slows the command against the scan; a finished lap and a
   ``stop`` rest;
7. :func:`look` — the drivers' gaze;
8. :func:`advance` — the goals reached (the next goal of the track, a random one when endless, or the lap's
   end), then the simulator moves the wheelchairs;
9. :func:`instruct` — a wheelchair stuck for too long is moved past the obstacle.

People take part only through :class:`~lad.agents.observation.Hands` and the person policies of the seats
(:mod:`lad.agents.person`), which every tick asks the same way: a tick with nobody's hands on anything
(:data:`~lad.agents.observation.NOBODY`) is the lap without people, number for number.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lad.agents.gaze import GazeState, gaze_tick
from lad.agents.help_policy import nearest_reading
from lad.agents.instructor import Instructor
from lad.agents.observation import NOBODY, AssistantObservation, Hands, RobotObservation
from lad.agents.optimal_driver import DriverDecision, OptimalDriver
from lad.control.arbitration import Steering
from lad.control.arbitration import arbitrate as combine
from lad.control.safety import SafetyMemory
from lad.core.errors import InputError
from lad.sim.simulator import SimObservation, SimState, simulate_tick
from lad.sim.simulator import observe as sense
from lad.triad.seats import SeatGroups
from lad.triad.setup import TriadSetup
from lad.triad.state import LapProgress, LapState, LapStreams, goal_pose

_BOOL = np.dtype(np.bool_)  # (a dtype object: numpy converts a type to a dtype on every call)


class Tick(NamedTuple):
    """What happened in one tick.

    Attributes:
        index: the tick's number in the lap (0 first).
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


class Driven(NamedTuple):
    """What :func:`drive` made."""

    decision: DriverDecision  # the optimal driver's
    optimal: np.ndarray  # (B, 2) [-1, 1] its command as a stick (what the simulated assistant knows)
    intended: np.ndarray  # (B, 2) [-1, 1] the stick the driver means, a person's where one drives
    escape: np.ndarray  # (B,) bool: the simulated driver runs a recovery
    plans: tuple[tuple[int, int, np.ndarray], ...]  # (wheelchair, goal id, path) of the plans made


class Assisted(NamedTuple):
    """What :func:`assist` made."""

    help: np.ndarray  # (B,) bool the help buttons
    assistant: np.ndarray  # (B, 2) [-1, 1] the assistants' sticks
    repeated: np.ndarray | None  # (B,) bool: rows whose assistant only repeats the driver's stick (None: none)


def observe(setup: TriadSetup, sensed: SimObservation, inputs: None = None
            ) -> tuple[SimObservation, RobotObservation]:
    """Stage 1: the robot's sensing as the agents see it."""
    return sensed, RobotObservation(sensed.time, sensed.poses, sensed.odometry, sensed.scan, sensed.contact)


def drive(setup: TriadSetup, driver: OptimalDriver, inputs: tuple[RobotObservation, LapProgress, Hands]
          ) -> tuple[OptimalDriver, Driven]:
    """Stage 2: the optimal driver plans and acts for every running lap (``driver`` advances in place); the
    hands on the stick make the intended command of it."""
    robot, progress, hands = inputs
    decision = driver.act(robot, progress.active)
    plans = ()
    if np.count_nonzero(decision.replanned):
        plans = tuple((int(b), int(progress.goal[b]), driver.paths[b]) for b in np.flatnonzero(decision.replanned))
    optimal = setup.spec.twist_to_joystick(decision.twist)
    intended = setup.hands.intend(optimal, hands)
    # The optimal driver's recoveries are not a person's.
    return driver, Driven(decision, optimal, intended, setup.hands.simulated(decision.escaping, hands), plans)


def impair(setup: TriadSetup, part: tuple[SeatGroups, dict], inputs: tuple[np.ndarray, float, np.random.Generator]
           ) -> tuple[dict, np.ndarray]:
    """Stage 3: the executed sticks ``(B, 2)``: each seat's disability applied to its intended stick.

    ``part`` is ``(seats, impairments)``; returns the new impairments. Seats sharing a disability are served by
    one call, in the order the lap first met the disabilities (the draws' order).
    """
    seats, states = part
    intended, time, rng = inputs
    executed = intended  # replaced, never modified in place
    states = dict(states)
    for name, disability in seats.disabilities.items():
        if name not in seats.rows:
            continue
        out, states[name] = disability.apply(intended, states[name], time=time, rng=rng)
        if seats.everyone[name]:
            executed = out
        else:
            executed = executed.copy() if executed is intended else executed
            executed[seats.rows[name]] = out[seats.rows[name]]
    return states, executed


def assist(setup: TriadSetup, part: tuple[SeatGroups, np.ndarray],
           inputs: tuple[RobotObservation, Driven, np.ndarray, Hands]) -> tuple[np.ndarray, Assisted]:
    """Stage 4: the help buttons, then the assistants' sticks (the assistants see the buttons).

    ``part`` is ``(seats, help_held)``; returns the new ``help_held`` ``(B,)`` [s].
    """
    seats, held = part
    robot, driven, executed, hands = inputs
    nearest = nearest_reading(robot.scans) if seats.help.uses_obstacle_distance else None
    pressed, held = seats.help.request(driven.decision.path_distance, nearest, held, robot.time, hands)
    # The simulated assistant knows what the optimal driver means, whoever holds the stick.
    seen = AssistantObservation(robot, executed, driven.optimal, pressed, hands)
    return held, Assisted(pressed, seats.assistant.command(seen), seats.assistant.repeated(seen))


def arbitrate(setup: TriadSetup, part: None, inputs: tuple[np.ndarray, Assisted, Hands]
              ) -> tuple[None, tuple[np.ndarray, np.ndarray]]:
    """Stage 5: ``(arbitrated (B, 2) [-1, 1], steering (B,) int8)``; a takeover gives the assistant both axes."""
    executed, assisted, hands = inputs
    arbitrated, steering = combine(executed, assisted.assistant, assisted.help, setup.config.arbitration)
    if hands.takeover is not None:
        arbitrated[hands.takeover] = assisted.assistant[hands.takeover]
        steering[hands.takeover] = Steering.ASSISTANT
    if assisted.repeated is not None:
        # Arbitration marks help as the assistant's, but these rows' assistant only repeats the driver's stick.
        steering[assisted.repeated] = Steering.DRIVER
    return None, (arbitrated, steering)


def filter(setup: TriadSetup, memory: SafetyMemory | None,
           inputs: tuple[np.ndarray, RobotObservation, np.ndarray, Hands]) -> tuple[SafetyMemory, np.ndarray]:
    """Stage 6: the safe commands ``(B, 2)`` [m/s, rad/s]; ``memory`` is the safety layer's (the new one is
    returned). A finished lap's wheelchair, and one a person stops, is commanded to rest."""
    arbitrated, robot, active, hands = inputs
    twist = setup.spec.joystick_to_twist(arbitrated)
    command, debrief = setup.safety.filter(twist, robot.scans, robot.velocities, odom_poses=robot.poses,
                                           memory=memory)
    if np.count_nonzero(active) != len(active):
        command[~active] = 0.0
    if hands.stop is not None:
        command[hands.stop] = 0.0
    return debrief.memory, command


def look(setup: TriadSetup, gaze: GazeState, inputs: tuple[RobotObservation, OptimalDriver, np.random.Generator]
         ) -> tuple[GazeState, np.ndarray]:
    """Stage 7: the drivers' gaze ``(new state, observed gaze (B,) [rad])`` towards their plans."""
    robot, driver, rng = inputs
    return gaze_tick(gaze, setup.config.gaze, poses=robot.poses, paths=driver.paths, goals=driver.goals,
                     ahead=setup.lookahead_vertices, time=robot.time, dt=setup.dt, scans=robot.scans, rng=rng)


class Advanced(NamedTuple):
    """The parts :func:`advance` changes."""

    progress: LapProgress
    sim: SimState
    sensed: SimObservation


def advance(setup: TriadSetup, part: tuple[LapProgress, SimState, SimObservation, OptimalDriver, Instructor],
            inputs: tuple[np.ndarray, np.ndarray, LapStreams]) -> tuple[Advanced, tuple[tuple[int, int], ...]]:
    """Stage 8: the goals reached this tick, then (unless every lap is over) the simulator's tick.

    ``part`` is ``(progress, sim, sensed, driver, instructor)`` (the driver and the instructor learn of new goals
    in place); ``inputs`` are ``(arrived (B,) bool, command (B, 2) [m/s, rad/s], streams)``. Returns the new
    progress, ground truth and sensing, and ``(wheelchair, goal id)`` of every goal reached.
    """
    progress, sim, sensed, driver, instructor = part
    arrived, command, streams = inputs
    reached = ()
    if np.count_nonzero(arrived):
        reached = tuple((int(b), int(progress.goal[b])) for b in np.flatnonzero(arrived & progress.active))
        progress = next_goals(setup, progress, reached, sensed, driver, instructor, streams.event)
        if not np.count_nonzero(progress.active):
            return Advanced(progress._replace(over=True), sim, sensed), reached
    sim, sensed = simulate_tick(sim, command, segments=setup.walls, spec=setup.spec, rig=setup.rig,
                                config=setup.config.sim, rng=streams.sim)
    return Advanced(progress, sim, sensed), reached


def next_goals(setup: TriadSetup, progress: LapProgress, reached: tuple[tuple[int, int], ...],
               sensed: SimObservation, driver: OptimalDriver, instructor: Instructor,
               rng: np.random.Generator) -> LapProgress:
    """``progress`` after the goals ``reached`` (``(wheelchair, goal id)``) where ``sensed`` saw the chairs: each
    drives on to the track's next goal (or a random other goal of the course when endless), or its lap ends
    (at ``sensed.time``).

    Reaching a goal is progress: the instructor's patience starts again from there (turning to a goal's heading
    in a dead end and round again for the next one is not being stuck).
    """
    goal_index, goal = progress.goal_index.copy(), progress.goal.copy()
    active, finish = progress.active.copy(), progress.finish.copy()
    track = progress.track
    for b, _ in reached:
        instructor.forget(b, sensed.poses[b])
        goal_index[b] += 1
        if goal_index[b] < len(track):
            goal[b] = track[goal_index[b]]
        elif progress.endless:
            others = [gid for gid in setup.course.goals if gid != goal[b]]
            goal[b] = others[int(rng.integers(len(others)))]
        else:
            active[b] = False
            finish[b] = sensed.time
            continue
        driver.set_goal(b, goal_pose(setup, goal[b]))
    return progress._replace(goal_index=goal_index, goal=goal, active=active, finish=finish,
                             reached=progress.reached + len(reached))


def instruct(setup: TriadSetup, part: tuple[SimState, SimObservation, OptimalDriver, Instructor],
             inputs: tuple[np.ndarray, np.random.Generator]) -> tuple[tuple[SimState, SimObservation], np.ndarray]:
    """Stage 9: the instructor looks at the wheelchairs it watches (``inputs[0]`` ``(B,)`` bool) and puts each one
    stuck for too long onto its plan past the obstacle; returns the new ``(sim, sensed)`` (sensed again, with
    ``inputs[1]``'s noise, where one was moved) and who was moved ``(B,)`` bool.

    ``part`` is ``(sim, sensed, driver, instructor)``; the driver (its plan dropped) and the instructor (its
    patience restarted) learn of a move in place.
    """
    sim, sensed, driver, instructor = part
    watched, rng = inputs
    moved = np.zeros(len(watched), _BOOL)
    stuck = instructor.stuck(sensed.poses, watched)
    if not np.count_nonzero(stuck):
        return (sim, sensed), moved
    poses, velocities = sim.poses, sim.velocities
    for b in np.flatnonzero(stuck):
        path = driver.paths[b]
        if path is None:
            continue
        pose = instructor.placement(sensed.poses[b], path)
        if not moved.any():
            poses, velocities = poses.copy(), velocities.copy()
        poses[b], velocities[b] = pose, 0.0
        instructor.forget(int(b), pose)
        driver.moved(int(b))
        moved[b] = True
    if moved.any():
        sim = sim._replace(poses=poses, velocities=velocities)
        sensed = sense(sim, segments=setup.walls, rig=setup.rig, config=setup.config.sim, rng=rng)
    return (sim, sensed), moved


def step(setup: TriadSetup, state: LapState, hands: Hands = NOBODY) -> tuple[LapState, Tick]:
    """One tick of the lap: the stages in order. Returns the next state and the :class:`Tick`.

    ``hands`` is what people do at the seats this tick (:data:`~lad.agents.observation.NOBODY`: nothing).

    Raises:
        InputError: the lap is over (``state.progress.done``).
    """
    progress, streams, seats = state.progress, state.streams, state.seats
    if progress.done:
        raise InputError("step", "state", progress.ticks, "a lap that is not over (state.progress.done is False)")
    sensed, robot = observe(setup, state.sensed)
    driver, driven = drive(setup, state.driver, (robot, progress, hands))
    impairments, executed = impair(setup, (seats, state.impairments), (driven.intended, robot.time,
                                                                       streams.disability))
    help_held, assisted = assist(setup, (seats, state.help_held), (robot, driven, executed, hands))
    _, (arbitrated, steering) = arbitrate(setup, None, (executed, assisted, hands))
    active = progress.active
    safety, command = filter(setup, state.safety, (arbitrated, robot, active, hands))
    gaze, gazed = look(setup, state.gaze, (robot, driver, streams.agent))
    goal = progress.goal if np.count_nonzero(active) == len(active) else np.where(active, progress.goal, 0)
    values = {"pose": robot.poses, "velocity": robot.velocities, "scan": robot.scans, "intended": driven.intended,
              "executed": executed, "assistant": assisted.assistant[:, 1:], "help": assisted.help,
              "arbitrated": arbitrated, "command": command, "steering": steering, "gaze": gazed, "goal": goal,
              "plan_distance": driven.decision.path_distance, "escape": driven.escape, "contact": robot.contact,
              "active": active}
    (progress, sim, sensed), reached = advance(setup, (progress, state.sim, sensed, driver, state.instructor),
                                               (driven.decision.arrived, command, streams))
    if progress.over:
        moved = np.zeros(len(active), _BOOL)
    else:
        # The instructor watches the simulated drivers only: a person who stands still may mean to.
        watched = setup.hands.simulated(progress.active, hands)
        (sim, sensed), moved = instruct(setup, (sim, sensed, driver, state.instructor), (watched, streams.sim))
    values["intervention"] = moved
    progress = progress.ticked()
    tick = Tick(progress.ticks - 1, robot.time, values, reached, driven.plans, progress.done)
    return LapState(seats=seats, sim=sim, sensed=sensed, driver=driver, instructor=state.instructor, gaze=gaze,
                    safety=safety, impairments=impairments, help_held=help_held, progress=progress,
                    streams=streams), tick
