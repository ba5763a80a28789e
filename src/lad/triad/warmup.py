"""Compiling the closed loop's kernels in parts, so that several processes share the work.

numba compiles a kernel at its first call and writes it to its cache, where every later process finds it. Two
campaign workers that start on laps at once each compile every kernel of the loop (about 100 s of one core on a
2-core laptop), the same work twice. :func:`warm` instead compiles one *part* of the loop in each of them:
:data:`PARTS` splits the loop's kernels into the sensing side (the lidar, the dynamics, the safety layer, with the
disabilities) and the driving side (the planner, the optimal driver, its DWA), of about equal compile time.
Each part calls the real code with the arguments a lap gives it (types, shapes and configuration as in
:func:`lad.triad.state.start_lap_state`), so the kernels it compiles are the ones the laps then load; it drives
nothing and returns nothing.

Example::

    from lad.triad.warmup import warm
    warm(0, 2)  # in one process: the sensing side
    warm(1, 2)  # in another, at the same time: the driving side
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lad.agents.observation import RobotObservation
from lad.agents.optimal_driver import OptimalDriver
from lad.core.errors import InputError
from lad.sim.simulator import SimState, observe, simulate_tick
from lad.triad.setup import TriadSetup
from lad.triad.state import goal_pose

# The built-in course and wheelchair the parts run on: kernels are compiled per argument type, never per course,
# so one small course compiles what every course's laps use.
COURSE = "test"
WHEELCHAIR = "arta"


def _setup() -> TriadSetup:
    from lad.sim.spec import get_spec
    from lad.world.catalogue import get_course

    return TriadSetup.build(get_course(COURSE), get_spec(WHEELCHAIR))


def _start(setup: TriadSetup) -> tuple[np.ndarray, np.ndarray]:
    """One wheelchair's pose on the course's first track's first goal, and the goal it drives to next."""
    track = setup.course.tracks[1]
    return goal_pose(setup, track[0])[None, :], goal_pose(setup, track[1])[None, :]


def sensing(setup: TriadSetup) -> None:
    """The lidar rig, the simulator's tick and the safety layer, called as a lap calls them."""
    pose, _ = _start(setup)
    rng = np.random.default_rng(0)
    state = SimState(0.0, pose, np.zeros((1, 2)), np.zeros(1, dtype=bool))
    sensed = observe(state, segments=setup.walls, rig=setup.rig, config=setup.config.sim, rng=rng)
    memory = None
    for _ in range(2):  # the second call remembers the first's readings
        command, debrief = setup.safety.filter(np.array([[0.3, 0.1]]), sensed.scan, sensed.odometry,
                                               odom_poses=sensed.poses, memory=memory)
        memory = debrief.memory
        state, sensed = simulate_tick(state, command, segments=setup.walls, spec=setup.spec, rig=setup.rig,
                                      config=setup.config.sim, rng=rng)


def impairing(setup: TriadSetup) -> None:
    """The catalogue's disabilities, each turning a stick as a lap's impair stage does."""
    from lad.agents.disabilities import CATALOGUE_NAMES, get_disability

    rng = np.random.default_rng(0)
    for name in CATALOGUE_NAMES:
        disability = get_disability(name)
        state = disability.initial_state(1, rng)
        for tick in range(2):
            _, state = disability.apply(np.array([[0.5, 0.2]]), state, time=tick * setup.dt, rng=rng)


def driving(setup: TriadSetup) -> None:
    """The planner, the optimal driver and its DWA, deciding on a scan that sees nothing (a lap's scan has
    the same type, so the same kernels serve it)."""
    pose, goal = _start(setup)
    driver = OptimalDriver(setup.course, setup.limits, setup.config.driver, planner=setup.planner)
    driver.reset(goal)
    robot = RobotObservation(0.0, pose, np.zeros((1, 2)), np.full((1, 720), np.inf), np.zeros(1, dtype=bool))
    active = np.ones(1, dtype=bool)
    for _ in range(2):
        driver.act(robot, active)


# The loop's kernels in shares of about equal compile time: the sensing side and the disabilities (the lidar,
# dynamics and safety kernels, the disabilities' components), then the driving side (the DWA, the driver's
# bookkeeping, the planner's path finishing and the conflict checks). ``PARTS[part::parts]`` is one share.
PARTS: tuple[Callable[[TriadSetup], None], ...] = (sensing, driving, impairing)


def warm(part: int, parts: int) -> None:
    """Compile (or load from numba's cache) the kernels of share ``part`` of ``parts`` of :data:`PARTS`; with
    ``parts == 1`` all of them.

    Raises:
        InputError: ``part`` is not one of ``range(parts)``.
    """
    if not (isinstance(parts, int) and parts >= 1 and isinstance(part, int) and 0 <= part < parts):
        raise InputError("warm", "part", part, f"an integer in 0..{parts - 1} (and parts a positive integer)")
    mine = PARTS[part::parts]
    if not mine:
        return
    setup = _setup()
    for compile_part in mine:
        compile_part(setup)
