"""The optimal driver's bookkeeping: the one-call kernel equals its two steps; the escape's back-up check, made
only where an escape may start or runs, decides as checking every wheelchair did."""

from __future__ import annotations

import inspect

import numba as nb
import numpy as np
import pytest

from lad.agents.observation import RobotObservation
from lad.agents.optimal_driver import (
    _ARRIVED,
    _ESCAPING,
    DRIVER_STATE,
    OptimalDriver,
    _bookkeeping,
    _compose,
    _find_stalls,
)
from lad.control.dwa import DriveLimits
from lad.control.failures import ControlStatus
from lad.control.recovery import escape_step, needs_escape_one
from lad.control.rollout import MODE_TURN_BLOCKED, MODE_TURN_TO_PATH, back_up_clear
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course

B = 24


@nb.njit
def _compose_checking_every_row(active, contact, poses, state, dwa, params, grid, twist, status, arrived, escaping):
    """Step 2 as it was first written: the way back checked for every wheelchair, needed or not."""
    p = params[0]
    field, frame, grid_params, circles = grid
    clear_behind = back_up_clear(poses, 0.05, p.resolution, p.margin, field, frame, grid_params, circles)
    for b in range(poses.shape[0]):
        s, d = state[b], dwa[b]
        trigger = s.stalled or needs_escape_one(contact[b], d.status, d.clearance, p.escape.trigger_clearance)
        start = active[b] and not s.maneuvering and clear_behind[b] and trigger
        v = escape_step(s.escape, start, not clear_behind[b], poses[b, 0], poses[b, 1], p.escape)
        if not active[b]:
            twist[b, 0], twist[b, 1] = 0.0, 0.0
        elif s.escape.active:
            twist[b, 0], twist[b, 1] = v, 0.0
        else:
            twist[b, 0], twist[b, 1] = d.commands[0], d.commands[1]
        s.last_twist[0], s.last_twist[1] = twist[b, 0], twist[b, 1]
        busy = s.escape.active or s.maneuvering
        escaping[b] = s.escape.active or (s.maneuvering and s.recovering)
        status[b] = _ESCAPING if busy else d.status
        arrived[b] = active[b] and not busy and d.status == _ARRIVED


@pytest.fixture(scope="module")
def driver():
    course = get_course("test")
    driver = OptimalDriver(course, DriveLimits.from_spec(get_spec("arta")))
    driver.reset(np.tile(course.goals[course.tracks[1][1]].as_array(), (B, 1)))
    return driver


def _names(kernel) -> list[str]:
    return list(inspect.signature(kernel.py_func).parameters)


def _random_state(driver, rng) -> dict:
    """Every argument of :func:`_bookkeeping`, by name: a random tick of B wheelchairs near the course's walls (so
    that some cannot back up), some escaping, stalled, in contact, maneuvering or inactive; ``state`` and
    ``dwa`` are fresh record arrays of the driver's dtypes."""
    grid = driver.course.grid
    near_walls = np.argwhere((grid.distance_field > 0.0) & (grid.distance_field < 0.5))  # (N, 2) [row, col]
    cells = near_walls[rng.integers(0, len(near_walls), B)]
    xy = grid.grid_to_map(cells[:, ::-1] + 0.5)  # (B, 2) [m] cell centres
    poses = np.column_stack([xy, rng.uniform(-np.pi, np.pi, B)])
    flags = lambda p: rng.random(B) < p  # noqa: E731
    state = np.zeros(B, DRIVER_STATE)
    state["goal"] = driver.goals
    state["maneuvering"], state["recovering"] = flags(0.2), flags(0.5)
    state["stalled"], state["turn_at_goal"] = flags(0.5), flags(0.5)
    state["last_twist"] = rng.normal(0.0, 0.3, (B, 2))
    state["rest_pose"] = poses + rng.normal(0, 0.02, (B, 3))
    state["rest_waited"] = rng.uniform(0.0, 1.0, B)
    progress, escape = state["progress"], state["escape"]
    progress["best"], progress["best_heading"] = rng.uniform(0.0, 5.0, B), rng.uniform(0.0, 3.0, B)
    progress["waited"] = rng.uniform(0.0, 2.0, B)
    state["blocked"]["waited"] = rng.uniform(0.0, 1.0, B)
    escape["active"], escape["start_xy"] = flags(0.3), xy + rng.normal(0.0, 0.2, (B, 2))
    escape["elapsed"] = rng.uniform(0.0, 3.0, B)
    escape["done"], escape["timed_out"], escape["blocked_behind"] = flags(0.1), flags(0.1), flags(0.1)
    dwa = driver._dwa.table.copy()
    dwa["distance_to_goal"] = rng.uniform(0.0, 5.0, B)
    dwa["mode"] = rng.integers(0, 4, B).astype(np.int8)
    dwa["status"] = rng.choice([int(ControlStatus.OK)] * 4 + [int(ControlStatus.ARRIVED),
                                                              int(ControlStatus.NO_VALID_CONTROL)], B)
    dwa["commands"] = rng.normal(0.0, 0.3, (B, 2))
    dwa["clearance"] = rng.uniform(-0.05, 0.5, B)
    return dict(poses=poses, velocities=rng.normal(0.0, 0.3, (B, 2)), active=flags(0.9), contact=flags(0.2),
                twist=np.full((B, 2), np.nan), status=np.full(B, -1, dtype=np.int8), arrived=flags(0.5),
                escaping=flags(0.5), state=state, dwa=dwa, params=driver.kernel_params, grid=driver._grid)


def _copy(state: dict) -> dict:
    return {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in state.items()}


def _call(kernel, state: dict):
    """``kernel`` called with the arguments of ``state`` by name."""
    return kernel(*(state[name] for name in _names(kernel)))


def _columns(name: str, array: np.ndarray) -> dict:
    """``{name: array}``, or for a record array every (nested) field's column by its dotted name."""
    if array.dtype.names is None:
        return {name: array}
    return {k: v for field in array.dtype.names for k, v in _columns(f"{name}.{field}", array[field]).items()}


def _assert_same(a: dict, b: dict) -> None:
    for name in a:
        if isinstance(a[name], np.ndarray):
            for column, values in _columns(name, a[name]).items():
                np.testing.assert_array_equal(values, _columns(name, b[name])[column], err_msg=column)


@pytest.mark.parametrize("seed", range(20))
def test_checking_the_way_back_only_where_it_matters_decides_the_same(driver, seed):
    state = _random_state(driver, np.random.default_rng(seed))
    checked = _copy(state)
    _call(_compose, state)
    _call(_compose_checking_every_row, checked)
    _assert_same(state, checked)


def test_the_random_ticks_meet_walls_behind_and_escapes(driver):
    # The comparison above means something only if some escapes are refused or stopped by a wall behind.
    blocked = started = 0
    for seed in range(20):
        state = _random_state(driver, np.random.default_rng(seed))
        model = driver.controller.obstacle_model
        clear = back_up_clear(state["poses"], 0.05, model[4], model[5], *model[:4])
        active = state["state"]["escape"]["active"]  # (a view: it changes with the call)
        running = active.copy()
        _call(_compose, state)
        blocked += int((~clear & (running | active)).sum())
        started += int((active & ~running).sum())
    assert blocked > 0 and started > 0


def test_one_call_does_both_steps_unless_a_maneuver_is_to_be_planned(driver):
    outcomes = set()
    for seed in range(40):
        rng = np.random.default_rng(seed)
        state = _random_state(driver, rng)
        # Fewer stalls than in a random tick, so that some draws need no maneuver; a few at their goal's
        # position facing away from it, to be turned by a maneuver.
        records = state["state"]
        records["progress"]["waited"] = records["blocked"]["waited"] = records["rest_waited"] = 0.0
        records["rest_pose"] = state["poses"] + 1.0
        records["goal"] = state["poses"] + [10.0, 0.0, 0.0]
        at_goal = rng.random(B) < 0.03
        records["goal"][at_goal] = state["poses"][at_goal] + [0.0, 0.0, 2.0]
        stepwise = _copy(state)
        both = _call(_bookkeeping, state)
        fired = _call(_find_stalls, stepwise)
        assert both is not fired
        if not fired:
            _call(_compose, stepwise)
        _assert_same(state, stepwise)
        outcomes.add(both)
    assert outcomes == {True, False}


def test_the_kernel_state_gathered_at_reset_stays_the_drivers_own(driver):
    # act() hands the kernels the record arrays made at reset, whose fields the driver's arrays (and its
    # checkers' and escape's) are views of: whatever the driver does between resets must change them in place,
    # never replace them.
    course = driver.course
    driver = OptimalDriver(course, driver.limits, planner=driver.planner)
    goals = np.array([course.goals[g].as_array() for g in course.tracks[1][:2]])
    driver.reset(goals)
    records = driver.state, driver._dwa.table
    views = lambda: (driver.goals, driver._maneuvering, driver._stalled, driver._turn_at_goal,  # noqa: E731
                     driver._recovering, driver._last_twist, driver._rest_waited, driver.progress.best,
                     driver.progress.best_heading, driver.progress.waited, driver.blocked.waited, driver.escape.active,
                     driver.escape.start_xy, driver.escape.elapsed, driver.escape.done, driver.escape.timed_out,
                     driver.escape.blocked_behind)
    poses = goals[::-1].copy()
    for tick in range(12):
        observation = RobotObservation(time=0.1 * tick, poses=poses, velocities=np.zeros((2, 2)),
                                       scans=np.full((2, 720), np.inf), contact=np.array([tick % 3 == 0, False]))
        driver.act(observation, np.array([True, tick < 6]))
        if tick == 4:
            driver.set_goal(0, goals[0])
        if tick == 8:
            driver.moved(1)
    assert driver.state is records[0] and driver._dwa.table is records[1]
    assert all(np.shares_memory(view, driver.state) for view in views())
    assert all(np.shares_memory(view, driver._dwa.table) for view in (driver._dwa.commands, driver._dwa.status))
    # And the records hold what the arrays say: a tick's escapes and the goal just set.
    np.testing.assert_array_equal(driver.state["escape"]["active"], driver.escape.active)
    np.testing.assert_array_equal(driver.state["goal"], goals)


def test_a_turn_no_way_round_is_clear_for_is_a_stall_away_from_the_goal(driver):
    state = _random_state(driver, np.random.default_rng(7))
    # Nothing else stalls anyone: no waiting on any checker, far from where they rested, all free to act.
    records = state["state"]
    records["progress"]["waited"] = records["blocked"]["waited"] = records["rest_waited"] = 0.0
    records["rest_pose"] = state["poses"] + 1.0
    state["active"][:], records["maneuvering"], records["escape"]["active"] = True, False, False
    state["dwa"]["status"] = int(ControlStatus.OK)
    records["goal"] = state["poses"] + [10.0, 0.0, 0.0]
    at_goal = np.arange(B) % 4 == 0
    records["goal"][at_goal] = state["poses"][at_goal] + [0.0, 0.0, 2.0]  # at its position, facing away
    outcome = {}
    for mode in (MODE_TURN_TO_PATH, MODE_TURN_BLOCKED):
        trial = _copy(state)
        trial["dwa"]["mode"] = mode
        _call(_find_stalls, trial)
        outcome[mode] = trial["state"]["stalled"].copy(), trial["state"]["turn_at_goal"].copy()
    assert not outcome[MODE_TURN_TO_PATH][0].any()
    stalled, turn_at_goal = outcome[MODE_TURN_BLOCKED]
    # Away from the goal: a maneuver now. At the goal's position: the maneuver to the goal's pose instead.
    np.testing.assert_array_equal(stalled, ~at_goal)
    np.testing.assert_array_equal(turn_at_goal, at_goal)
