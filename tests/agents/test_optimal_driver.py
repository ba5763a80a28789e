"""The optimal driver's anticipated maneuvers: through a plan's footprint conflict before stalling in it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lad.agents.observation import RobotObservation
from lad.agents.optimal_driver import OptimalDriver, OptimalDriverConfig
from lad.control.dwa import DriveLimits
from lad.control.failures import ControlStatus
from lad.control.maneuver import first_motion
from lad.core.errors import ConfigError
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course

ARTA = get_spec("arta")
# In train-apartment's entrance hall (1.9 m wide), heading east towards the door in its south wall: the plan
# bends into the door where the footprint, facing along the plan, overlaps the door frame.
HALL = np.array([12.22, 5.47, -0.03])
SOUTH_ROOM_GOAL = 7


@pytest.fixture(scope="module")
def course():
    return get_course("train-apartment")


def _observation(pose: np.ndarray, time: float = 0.0) -> RobotObservation:
    return RobotObservation(time=time, poses=pose.reshape(1, 3), velocities=np.zeros((1, 2)),
                            scans=np.full((1, 720), np.inf), contact=np.zeros(1, dtype=bool))


def _driver(course, **overrides) -> OptimalDriver:
    driver = OptimalDriver(course, DriveLimits.from_spec(ARTA), replace(OptimalDriverConfig(), **overrides))
    driver.reset(course.goals[SOUTH_ROOM_GOAL].as_array()[None])
    return driver


def test_a_conflict_ahead_starts_a_maneuver_before_any_stall(course):
    driver = _driver(course)
    decision = driver.act(_observation(HALL))
    assert driver.maneuvers_anticipated == 1 and driver._trackers[0] is not None
    # A maneuver planned ahead is driving, not an escape sequence (the metric counts recoveries only).
    assert not bool(decision.escaping[0]) and decision.status[0] == ControlStatus.ESCAPING
    end = driver._trackers[0].segments[-1][1][-1]
    assert end[1] < 4.5  # through the door, in the room south of the hall


def test_without_anticipation_the_dwa_drives_on(course):
    driver = _driver(course, anticipate=False)
    decision = driver.act(_observation(HALL))
    assert driver.maneuvers_anticipated == 0 and not bool(decision.escaping[0])


def test_a_conflict_is_maneuvered_once_per_leg(course):
    driver = _driver(course)
    driver.act(_observation(HALL))
    driver._trackers[0] = None  # as if the maneuver had been abandoned where it started
    driver._replanners[0].reset()
    driver.act(_observation(HALL, 0.1))
    assert driver.maneuvers_anticipated == 1
    driver.set_goal(0, course.goals[SOUTH_ROOM_GOAL].as_array())  # a new leg: the conflict counts again
    driver.act(_observation(HALL, 0.2))
    assert driver.maneuvers_anticipated == 2


def _held_at_its_first_motion(driver, pose):
    """Start a stall maneuver at ``pose`` and make its tracker fail there, unmoved, as the safety layer would."""
    assert driver._start_maneuver(0, pose)
    refused = driver._trackers[0]
    refused.failed = True  # as if the safety layer had held it for the tracker's patience, unmoved
    refused.held_kind = first_motion(refused.maneuver)
    return refused


def test_a_maneuver_refused_at_its_first_motion_is_not_planned_again(course):
    # At the hall's goal 1, facing east, to leave through the door in its north wall towards goal 5. Without
    # replans on the way, the driver drops the maneuver and the next stall's maneuver avoids that motion.
    driver = OptimalDriver(course, DriveLimits.from_spec(ARTA), OptimalDriverConfig(anticipate=False,
                                                                                   maneuver_replans=0))
    driver.reset(course.goals[5].as_array()[None])
    pose = course.goals[1].as_array()
    driver.act(_observation(pose))
    refused = _held_at_its_first_motion(driver, pose)
    driver._drive_maneuver(0, pose, np.zeros(2))
    assert driver._trackers[0] is None
    assert driver._start_maneuver(0, pose)
    assert first_motion(driver._trackers[0].maneuver) != first_motion(refused.maneuver)


def test_a_held_maneuver_is_planned_again_without_any_motion_refused_there(course):
    driver = OptimalDriver(course, DriveLimits.from_spec(ARTA), OptimalDriverConfig(anticipate=False))
    driver.reset(course.goals[5].as_array()[None])
    pose = course.goals[1].as_array()
    driver.act(_observation(pose))
    first = _held_at_its_first_motion(driver, pose)
    driver._drive_maneuver(0, pose, np.zeros(2))
    second = driver._trackers[0]
    assert second is not None and second is not first and second.replans == 1
    assert first_motion(second.maneuver) != first_motion(first.maneuver)
    second.failed, second.held_kind = True, first_motion(second.maneuver)  # refused again, still unmoved
    driver._drive_maneuver(0, pose, np.zeros(2))
    third = driver._trackers[0]
    if third is not None:  # both refusals stay banned at this pose
        assert first_motion(third.maneuver) not in (first_motion(first.maneuver), first_motion(second.maneuver))


# Leaving train-apartment's hall end for goal 2, far west, after turning on the spot as far as the wall beside
# it allows: the DWA dithers about zero (0.03 rad/s), which neither the blocked checker (no command to refuse)
# nor, for 5 s, the progress checker notices.
DITHER = np.array([14.65, 5.5, -1.01])


@pytest.mark.parametrize("allowance", [1.5, 1e9])
def test_the_dwa_keeping_the_chair_in_place_is_a_stall(course, allowance):
    driver = OptimalDriver(course, DriveLimits.from_spec(ARTA),
                           OptimalDriverConfig(anticipate=False, idle_allowance=allowance))
    driver.reset(course.goals[2].as_array()[None])
    started = []
    for k in range(20):  # 2 s at rest
        decision = driver.act(_observation(DITHER, 0.1 * k))
        started.append(driver._trackers[0] is not None or bool(driver.escape.active[0]))
    if allowance < 2.0:
        assert not any(started[:14]) and started[15]  # noticed after 1.5 s: a maneuver (or the back-up)
    else:
        assert not any(started) and np.all(np.abs(decision.twist[0]) < 0.1)  # the DWA alone stays put


def test_idle_settings_are_checked():
    with pytest.raises(ConfigError, match="idle_allowance"):
        OptimalDriverConfig(idle_allowance=0.0)
