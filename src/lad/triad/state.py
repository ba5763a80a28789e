"""Everything of a lap that changes from tick to tick: :class:`LapState`, made by :func:`start_lap_state`.

Its parts are values (arrays and records a tick replaces, never changes) except four objects a tick advances
in place: the optimal driver (its plans, maneuvers and recoveries), the instructor (its ring of looks), the
assistants (their memories) and the random streams. :func:`lad.triad.stages.step` takes a state and returns
the next one.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from lad.agents.disability import DisabilityState
from lad.agents.gaze import GazeState
from lad.agents.instructor import Instructor
from lad.agents.optimal_driver import OptimalDriver
from lad.control.safety import SafetyMemory
from lad.core.errors import InputError
from lad.core.rng import SeedLike, spawn_rngs
from lad.sim.collision import footprint_hits_batch
from lad.sim.simulator import SimObservation, SimState, observe
from lad.triad.seats import SeatGroups
from lad.triad.setup import TriadSetup


class LapStreams(NamedTuple):
    """The lap's random streams, split from its seed by name."""

    sim: np.random.Generator  # scan and odometry noise
    agent: np.random.Generator  # the assistants' and the gaze's draws
    disability: np.random.Generator  # the disabilities' draws
    event: np.random.Generator  # what only people cause: seats that change, an endless drive's next goals


class LapProgress(NamedTuple):
    """Where each wheelchair is on its track, ``(B,)`` arrays (replaced when they change, never changed)."""

    track: tuple[int, ...]  # goal ids; the lap starts at the first
    endless: bool  # after the last goal, random goals of the course, without time limit
    goal_index: np.ndarray  # (B,) int: index into track of the goal being driven to
    goal: np.ndarray  # (B,) int: the goal id being driven to
    active: np.ndarray  # (B,) bool: the lap is running
    finish: np.ndarray  # (B,) [s] lap time of a finished lap, nan while running or cut off
    reached: int  # goals reached so far, all wheelchairs together
    ticks: int  # ticks done
    over: bool  # every wheelchair finished
    max_ticks: int | None  # the lap's time limit in ticks (None: endless)

    @property
    def done(self) -> bool:
        """Every wheelchair finished, or the lap's time ran out."""
        return self.over or (self.max_ticks is not None and self.ticks >= self.max_ticks)

    def ticked(self) -> LapProgress:
        """This progress one tick later (``_replace(ticks=ticks + 1)``, made directly: it runs every tick)."""
        return LapProgress(self.track, self.endless, self.goal_index, self.goal, self.active, self.finish,
                           self.reached, self.ticks + 1, self.over, self.max_ticks)


class LapState(NamedTuple):
    """A lap of B wheelchairs between two ticks.

    Attributes:
        seats: who sits where (:class:`~lad.triad.seats.SeatGroups`).
        sim: the ground truth (poses, velocities, contact).
        sensed: the sensing of ``sim`` (scan, odometry, bumper) the next tick observes.
        driver: the optimal driver of the batch (advanced in place).
        instructor: its watch for stuck wheelchairs (advanced in place).
        gaze: the drivers' gaze.
        safety: the safety layer's memory of readings in blind spots (``None``: nothing yet).
        impairments: each disability's state, by the drivers' names.
        help_held: ``(B,)`` [s] until when each help button stays pressed.
        progress: the goals.
        streams: the random streams.
    """

    seats: SeatGroups
    sim: SimState
    sensed: SimObservation
    driver: OptimalDriver
    instructor: Instructor
    gaze: GazeState
    safety: SafetyMemory | None
    impairments: dict[str, DisabilityState]
    help_held: np.ndarray
    progress: LapProgress
    streams: LapStreams

    @property
    def batch_size(self) -> int:
        """B."""
        return len(self.seats.seats)


def goal_pose(setup: TriadSetup, goal: int) -> np.ndarray:
    """The pose ``(3,)`` of the course's goal id ``goal``."""
    return setup.course.goals[int(goal)].as_array()


def start_lap_state(setup: TriadSetup, seats: SeatGroups, track: Sequence[int], *, seed: SeedLike,
                    endless: bool = False) -> LapState:
    """The state at the start of a lap of ``track`` (goal ids), every wheelchair at rest on its first goal.

    ``seats`` serve the lap (their assistants are reset from the lap's agent stream, their disabilities'
    states drawn from its disability stream).

    Raises:
        InputError: a goal id the course lacks, a track of fewer than two goals, or a first goal where the
            footprint meets an obstacle.
    """
    course, n = setup.course, len(seats.seats)
    track = course.checked_track(track)
    # The fourth stream serves what only people cause, so the first three are those of a lap without people.
    streams = LapStreams(*spawn_rngs(seed, 4))
    poses = np.tile(goal_pose(setup, track[0]), (n, 1))
    colliding = np.flatnonzero(footprint_hits_batch(setup.spec.footprint, poses, setup.walls.segments))
    if len(colliding):
        raise InputError(course.name, "track", track, "a first goal whose pose leaves the footprint clear",
                         problem=f"{setup.spec.name}'s footprint overlaps an obstacle at goal {track[0]}")
    sim = SimState(0.0, poses, np.zeros((n, 2)), np.zeros(n, dtype=bool))
    sensed = observe(sim, segments=setup.walls, rig=setup.rig, config=setup.config.sim, rng=streams.sim)
    goal = np.full(n, track[1], dtype=np.int64)
    driver = OptimalDriver(course, setup.limits, setup.config.driver, planner=setup.planner)
    driver.reset(np.stack([goal_pose(setup, g) for g in goal]))
    instructor = Instructor(setup.space, setup.config.instructor, setup.dt)
    instructor.reset(sensed.poses)
    seats.assistants.reset(n, streams.agent)
    impairments = {name: d.initial_state(n, streams.disability) for name, d in seats.disabilities.items()}
    max_ticks = None if endless else int(np.ceil(setup.config.max_lap_time / setup.dt))
    progress = LapProgress(track=track, endless=bool(endless), goal_index=np.ones(n, dtype=np.int64), goal=goal,
                           active=np.ones(n, dtype=bool), finish=np.full(n, np.nan), reached=0, ticks=0, over=False,
                           max_ticks=max_ticks)
    return LapState(seats=seats, sim=sim, sensed=sensed, driver=driver, instructor=instructor,
                    gaze=GazeState.initial(n), safety=None, impairments=impairments, help_held=np.full(n, -np.inf),
                    progress=progress, streams=streams)
