"""Arrival, progress and the typed failures behind the status codes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import corridor
from lad.control.failures import (
    ControlStatus,
    FailedToMakeProgress,
    NoValidControl,
    PatienceExceeded,
    failure_for,
    raise_for_status,
)
from lad.control.goal_checker import (
    BLOCKED_STATE,
    PROGRESS_STATE,
    BlockedChecker,
    BlockedConfig,
    GoalChecker,
    ProgressChecker,
    ProgressConfig,
)
from lad.core.errors import ConfigError, LadError

GOAL = np.array([[2.0, 1.0, 0.5]])


@pytest.mark.parametrize("pose, velocity, expected", [
    ([2.0, 1.0, 0.5], [0.0, 0.0], True),
    ([2.2, 1.1, 0.8], [0.04, -0.09], True),  # inside every tolerance
    ([2.3, 1.0, 0.5], [0.0, 0.0], False),  # 0.3 m off
    ([2.0, 1.0, 0.9], [0.0, 0.0], False),  # 0.4 rad off
    ([2.0, 1.0, 0.5], [0.2, 0.0], False),  # still moving
    ([2.0, 1.0, 0.5], [0.0, 0.3], False),  # still turning
])
def test_arrival_needs_position_heading_and_standstill(pose, velocity, expected):
    assert GoalChecker().reached([pose], [velocity], GOAL).tolist() == [expected]


def test_heading_tolerance_wraps_round_pi():
    goal = np.array([[0.0, 0.0, math.pi - 0.1]])
    assert GoalChecker().reached([[0.0, 0.0, -math.pi + 0.1]], [[0.0, 0.0]], goal)[0]


def test_a_batch_is_checked_row_by_row():
    poses = np.array([[2.0, 1.0, 0.5], [0.0, 0.0, 0.0], [2.1, 1.0, 0.4]])
    goals = np.repeat(GOAL, 3, axis=0)
    assert GoalChecker().reached(poses, np.zeros((3, 2)), goals).tolist() == [True, False, True]


def test_the_controller_reports_arrival_exactly_when_the_checker_does(drive):
    run = drive(corridor()).run([0.0, 0.0, 0.0], np.array([[0.0, 0.0], [4.0, 0.0]]), [4.0, 0.0, 0.0])
    reached = GoalChecker().reached(run["poses"], run["velocities"], np.tile([4.0, 0.0, 0.0], (len(run["poses"]), 1)))
    np.testing.assert_array_equal(reached, run["status"] == ControlStatus.ARRIVED)
    assert reached[-1] and not reached[:-1].any()
    np.testing.assert_allclose(run["commands"][-1], 0.0, atol=0.1)  # and stays stopped


def test_progress_checker_flags_a_stall_and_forgets_it_on_restart():
    checker = ProgressChecker(2, ProgressConfig(min_progress=0.3, time_allowance=2.0))
    flags = [checker.update(np.array([10.0 - 0.1 * k, 5.0]), 0.1) for k in range(25)]
    assert not flags[-1][0]  # 0.1 m per tick is progress
    assert flags[20][1] and not flags[19][1]  # the second stood still for 2 s (20 ticks after the first)
    checker.restart(np.array([False, True]))
    assert not checker.update(np.array([7.5, 5.0]), 0.1)[1]


def test_config_errors_quote_the_value():
    with pytest.raises(ConfigError, match="xy_tolerance = -0.1"):
        GoalChecker(xy_tolerance=-0.1)
    with pytest.raises(ConfigError, match="yaw_tolerance"):
        GoalChecker(yaw_tolerance=4.0)
    with pytest.raises(ConfigError, match="time_allowance"):
        ProgressConfig(time_allowance=0.0)


def test_status_codes_map_to_typed_failures():
    assert failure_for(ControlStatus.NO_VALID_CONTROL) is NoValidControl
    assert failure_for(ControlStatus.NO_PROGRESS) is FailedToMakeProgress
    assert failure_for(ControlStatus.PATIENCE_EXCEEDED) is PatienceExceeded
    for fine in (ControlStatus.OK, ControlStatus.ARRIVED, ControlStatus.ESCAPING):
        assert failure_for(fine) is None
    raise_for_status(np.array([0, 1, 5], dtype=np.int8))  # nothing to raise
    with pytest.raises(FailedToMakeProgress, match=r"wheelchair 2 at \[1.0, 2.0, 3.0\]") as info:
        raise_for_status(np.array([0, 1, 3]), pose=np.array([[0, 0, 0], [0, 0, 0], [1, 2, 3]]))
    assert isinstance(info.value, LadError) and info.value.index == 2
    assert info.value.status == ControlStatus.NO_PROGRESS


def test_turning_on_the_spot_towards_the_goal_heading_counts_as_progress():
    checker = ProgressChecker(1, ProgressConfig(min_progress=0.3, min_turn=0.5, time_allowance=1.0))
    flags = [checker.update(np.array([0.1]), 0.1, heading_error=np.array([3.0 - 0.1 * k])) for k in range(30)]
    assert not any(f[0] for f in flags)
    assert [checker.update(np.array([0.1]), 0.1)[0] for _ in range(11)][-1]


def test_a_turn_held_back_or_wiggling_is_no_progress():
    """Asked to turn but only wiggling (an obstacle in the way of the sweep): stalled after the allowance."""
    checker = ProgressChecker(1, ProgressConfig(min_progress=0.3, min_turn=0.5, time_allowance=1.0))
    errors = 2.0 + 0.4 * np.sin(np.arange(12))  # swings of 0.8 rad > min_turn, never 0.5 rad closer
    flags = [checker.update(np.array([0.1]), 0.1, heading_error=np.array([e]))[0] for e in errors]
    assert not any(flags[:10]) and flags[-1]


def test_blocked_checker_flags_a_wheelchair_that_is_asked_to_move_but_does_not():
    checker = BlockedChecker(3, BlockedConfig(time_allowance=1.0))
    commanded = np.array([[0.5, 0.0], [0.0, 0.8], [0.5, 0.0]])
    measured = np.array([[0.0, 0.0], [0.0, 0.0], [0.4, 0.0]])  # the third moves
    flags = [checker.update(commanded, measured, 0.1) for _ in range(10)]
    assert flags[-1].tolist() == [True, True, False] and not flags[-2].any()
    assert not checker.update(np.zeros((3, 2)), measured, 0.1).any()  # asked for nothing: not blocked
    assert checker.waited.tolist() == [0.0, 0.0, 0.0]


# A record that keeps both checkers' state beside a field of its own, as the optimal driver's does.
HOLDER = np.dtype([("own", np.float64), ("progress", PROGRESS_STATE), ("blocked", BLOCKED_STATE)], align=True)


def test_checkers_keeping_their_state_in_a_larger_record_flag_as_their_own_do():
    rng = np.random.default_rng(3)
    holder = np.zeros(3, HOLDER)
    holder["own"] = [1.0, 2.0, 3.0]
    config = ProgressConfig(min_progress=0.3, time_allowance=1.0)
    kept, alone = ProgressChecker(3, config, state=holder["progress"]), ProgressChecker(3, config)
    held, free = BlockedChecker(3, state=holder["blocked"]), BlockedChecker(3)
    for tick in range(40):
        distance, heading = rng.uniform(0.0, 5.0, 3) if tick % 7 == 0 else np.full(3, 1.0), rng.uniform(0, 3, 3)
        np.testing.assert_array_equal(kept.update(distance, 0.1, heading), alone.update(distance, 0.1, heading))
        commanded, measured = rng.normal(0.0, 0.2, (3, 2)), rng.normal(0.0, 0.01, (3, 2))
        np.testing.assert_array_equal(held.update(commanded, measured, 0.1), free.update(commanded, measured, 0.1))
        if tick == 20:
            kept.restart(np.array([True, False, False]))
            alone.restart(np.array([True, False, False]))
    # The state is the record's: its fields hold what the checkers hold, and its own field is untouched.
    np.testing.assert_array_equal(holder["progress"]["waited"], alone.waited)
    np.testing.assert_array_equal(holder["progress"]["best"], alone.best)
    np.testing.assert_array_equal(holder["blocked"]["waited"], free.waited)
    assert alone.waited.max() > 0.0 and free.waited.max() > 0.0
    assert holder["own"].tolist() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize("state", [np.zeros(3), np.zeros(2, PROGRESS_STATE), np.zeros(3, BLOCKED_STATE)])
def test_a_progress_checker_refuses_a_state_of_another_shape_or_dtype(state):
    with pytest.raises(ConfigError, match="state"):
        ProgressChecker(3, state=state)
