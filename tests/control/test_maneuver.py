"""Maneuvers: Hybrid A* over forward and backward arcs and turns on the spot, and the tracker that drives them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ARTA, corridor, grid_of, walled
from lad.control.maneuver import (
    BACKWARD,
    FORWARD,
    ROTATE,
    Maneuver,
    ManeuverConfig,
    ManeuverPlanner,
    ManeuverTracker,
    first_motion,
)
from lad.control.path_geometry import distance_to_path
from lad.core.errors import ConfigError
from lad.core.geometry import rectangle
from lad.sim.simulator import SimConfig, Simulator
from lad.world.reachability import ConfigurationSpace

FOOTPRINT = np.asarray(ARTA.footprint)


def dead_end(width: float = 1.3) -> np.ndarray:
    """A corridor ``width`` wide along x in [0, 4] opening at x = 4 into a 3 x 3 m room (x in [4, 7],
    y in [-1.5, 1.5]): narrower than ARTA's turning circle (0.87 m from the axle), wide enough for its width."""
    half = width / 2
    free = np.array([[0, -half], [4, -half], [4, -1.5], [7, -1.5], [7, 1.5], [4, 1.5], [4, half], [0, half]],
                    dtype=float)
    return walled(free)


def _check_collision_free(segments, maneuver, margin_cells: int = 0):
    """Every pose of the maneuver, and poses interpolated along it, leave the footprint clear of the walls
    (checked with the exact footprint rasterisation of the configuration space, not the planner's circles)."""
    space = ConfigurationSpace.build(grid_of(segments), FOOTPRINT)
    for a, b, kind in zip(maneuver.poses[:-1], maneuver.poses[1:], maneuver.kinds[1:], strict=True):
        turn = (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi
        for f in np.linspace(0.0, 1.0, 6):
            pose = a + f * np.array([b[0] - a[0], b[1] - a[1], turn])
            assert not space.pose_collides(pose), (pose, kind)


def test_turns_round_on_the_spot_in_the_open():
    planner = ManeuverPlanner(grid_of(corridor(width=4.0)), FOOTPRINT)
    start = np.array([3.0, 0.0, 0.0])
    maneuver = planner.plan(start, start + [0.0, 0.0, math.pi])
    assert maneuver is not None
    assert set(maneuver.kinds[1:].tolist()) == {ROTATE}
    np.testing.assert_allclose(maneuver.poses[-1, :2], start[:2])
    assert abs(abs(maneuver.poses[-1, 2]) - math.pi) < 1e-9


def test_a_corridor_too_narrow_to_turn_in_needs_driving_out_backwards():
    segments = dead_end(1.3)
    planner = ManeuverPlanner(grid_of(segments), FOOTPRINT)
    start = np.array([1.2, 0.0, 0.0])  # facing the room, deep in the dead end
    assert planner.clearance(start + [0, 0, math.pi / 2]) < 0  # turning on the spot here would hit the walls
    target = np.array([1.2, 0.0, math.pi])  # facing the dead end's closed end, on the same spot
    maneuver = planner.plan(start, np.array([5.0, 0.0, math.pi]))  # in the room, turned round
    assert maneuver is not None
    assert {FORWARD} <= set(maneuver.kinds[1:].tolist())
    assert np.hypot(*(maneuver.poses[-1, :2] - [5.0, 0.0])) <= planner.config.xy_tolerance + 1e-9
    assert abs((maneuver.poses[-1, 2] - math.pi + math.pi) % (2 * math.pi) - math.pi) < 1e-6
    _check_collision_free(segments, maneuver)
    # Turning round on the same spot: it has to go into the room to turn (or shunt), never spin in the corridor.
    back = planner.plan(start, target)
    assert back is not None
    assert back.poses[:, 0].max() > 4.0 or back.reversals >= 1
    _check_collision_free(segments, back)


def test_gets_out_of_a_dead_end_backwards():
    segments = dead_end(1.0)
    planner = ManeuverPlanner(grid_of(segments), FOOTPRINT)
    start = np.array([1.0, 0.0, math.pi])  # facing the dead end's closed end at x = 0
    maneuver = planner.plan(start, np.array([5.5, 0.0, 0.0]))
    assert maneuver is not None
    assert maneuver.kinds[1] == BACKWARD or (maneuver.kinds[1] == ROTATE and BACKWARD in maneuver.kinds)
    _check_collision_free(segments, maneuver)


def test_the_tracker_drives_a_maneuver_in_the_simulator():
    segments = dead_end(1.0)
    planner = ManeuverPlanner(grid_of(segments), FOOTPRINT)
    start = np.array([1.0, 0.0, math.pi])
    target = np.array([5.5, 0.0, 0.0])
    maneuver = planner.plan(start, target)
    sim = Simulator(segments, ARTA, config=SimConfig(scan_noise=False))
    state = sim.reset([start], seed=0)
    tracker = ManeuverTracker(maneuver, planner.config, 0.1)
    contact, replans = False, 0
    for _ in range(600):
        pose = sim.state.poses[0]
        command = tracker.command(pose, sim.state.velocities[0])
        if tracker.off_plan:  # closed loop, as the optimal driver drives it: plan the rest from here
            replans += 1
            fresh = planner.plan(pose, tracker.target)
            if fresh is None:
                tracker.carry_on()
            else:
                tracker = ManeuverTracker(fresh, planner.config, 0.1)
            command = tracker.command(pose, sim.state.velocities[0])
        if tracker.done:
            break
        state = sim.step(command[None])
        contact |= bool(state.contact[0])
    assert tracker.done and not tracker.failed
    assert not contact
    assert replans <= 3
    pose = sim.state.poses[0]
    assert np.hypot(*(pose[:2] - target[:2])) < 0.3
    assert abs((pose[2] - target[2] + math.pi) % (2 * math.pi) - math.pi) < 0.2


def test_unreachable_targets_give_none_and_bad_input_is_refused():
    segments = walled(rectangle(0.0, -1.0, 4.0, 1.0))
    planner = ManeuverPlanner(grid_of(segments), FOOTPRINT, ManeuverConfig(max_expansions=2000))
    assert planner.plan([1.0, 0.0, 0.0], [20.0, 0.0, 0.0]) is None  # outside the search window
    with pytest.raises(ConfigError, match="finite"):
        planner.plan([np.nan, 0.0, 0.0], [1.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match="heading_bins"):
        ManeuverConfig(heading_bins=3)
    with pytest.raises(ConfigError, match="reverse_penalty"):
        ManeuverConfig(reverse_penalty=0.0)


def test_the_search_is_deterministic():
    planner = ManeuverPlanner(grid_of(dead_end(1.0)), FOOTPRINT)
    a = planner.plan([1.0, 0.0, math.pi], [5.5, 0.0, 0.0])
    b = planner.plan([1.0, 0.0, math.pi], [5.5, 0.0, 0.0])
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.kinds, b.kinds)


def test_a_banned_first_motion_is_not_the_first_motion_of_the_new_plan():
    # The driver bans the first motion the safety layer refused, so that the next plan differs.
    planner = ManeuverPlanner(grid_of(corridor(width=4.0)), FOOTPRINT)
    start = np.array([3.0, 0.0, 0.0])
    target = np.array([4.5, 0.5, math.pi / 2])
    maneuver = planner.plan(start, target)
    assert maneuver is not None
    first = first_motion(maneuver)
    assert first in (FORWARD, BACKWARD, 2, -2)
    again = planner.plan(start, target, banned=first)
    assert again is not None and first_motion(again) != first
    assert np.hypot(*(again.poses[-1, :2] - target[:2])) <= planner.config.xy_tolerance + 1e-9


def _arc_maneuver(kind: int, curvature: float, motions: int = 6, step: float = 0.25) -> Maneuver:
    """A maneuver of ``motions`` arcs of one kind (FORWARD or BACKWARD) at one curvature from the origin."""
    poses = [np.zeros(3)]
    for _ in range(motions):
        x, y, yaw = poses[-1]
        s = kind * step
        if abs(curvature) < 1e-9:
            poses.append(np.array([x + s * math.cos(yaw), y + s * math.sin(yaw), yaw]))
        else:
            end = yaw + curvature * s
            poses.append(np.array([x + (math.sin(end) - math.sin(yaw)) / curvature,
                                   y - (math.cos(end) - math.cos(yaw)) / curvature, end]))
    return Maneuver(np.array(poses), np.array([0] + [kind] * motions, dtype=np.int8), 0.0, 0)


@pytest.mark.parametrize("kind", [FORWARD, BACKWARD])
@pytest.mark.parametrize("curvature", [0.0, 1.0, -2.5])
def test_the_tracker_follows_arcs_closely_even_tight_ones(kind, curvature):
    # Ideal unicycle kinematics; the wheelchair starts 3 cm beside the plan (the tracker is told it may).
    maneuver = _arc_maneuver(kind, curvature)
    tracker = ManeuverTracker(maneuver, ManeuverConfig(), 0.1)
    pose, velocity, worst = np.array([0.0, 0.03, 0.0]), np.zeros(2), 0.0
    for _ in range(300):
        command = tracker.command(pose, velocity)
        if tracker.off_plan:
            tracker.carry_on()
            command = tracker.command(pose, velocity)
        if tracker.done:
            break
        velocity = command
        pose = pose + 0.1 * np.array([command[0] * math.cos(pose[2]), command[0] * math.sin(pose[2]), command[1]])
        worst = max(worst, float(distance_to_path(pose[None, :2], maneuver.poses[:, :2])[0]))
    assert tracker.done and not tracker.failed
    end = maneuver.poses[-1]
    assert np.hypot(*(pose[:2] - end[:2])) < 0.04
    assert abs((pose[2] - end[2] + math.pi) % (2 * math.pi) - math.pi) < 0.06
    assert worst < 0.06  # a pure pursuit cut the tight forward arc by 0.2 m and ended 0.5 rad off its heading


def test_a_wheelchair_off_the_plan_is_held_until_the_caller_decides():
    maneuver = _arc_maneuver(FORWARD, 0.0)
    tracker = ManeuverTracker(maneuver, ManeuverConfig(), 0.1)
    assert np.allclose(tracker.command(np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.0])), 0.0)  # stop first
    assert not tracker.off_plan
    fresh = ManeuverTracker(maneuver, ManeuverConfig(), 0.1)
    off = np.array([0.0, 0.06, 0.0])  # 6 cm beside where the driven segment starts, at rest
    assert np.allclose(fresh.command(off, np.zeros(2)), 0.0) and fresh.off_plan
    fresh.carry_on()
    assert fresh.command(off, np.zeros(2))[0] > 0.0


def _drive_then_turn() -> Maneuver:
    """0.5 m forwards from the origin, a quarter turn to the left on the spot, 0.5 m forwards again."""
    poses = np.array([[0.0, 0.0, 0.0], [0.25, 0.0, 0.0], [0.5, 0.0, 0.0], [0.5, 0.0, math.pi / 4],
                      [0.5, 0.0, math.pi / 2], [0.5, 0.25, math.pi / 2], [0.5, 0.5, math.pi / 2]])
    kinds = np.array([0, FORWARD, FORWARD, ROTATE, ROTATE, FORWARD, FORWARD], dtype=np.int8)
    return Maneuver(poses, kinds, 0.0, 0)


@pytest.mark.parametrize("beside, held", [(0.02, False), (0.10, True)])
def test_a_turn_on_the_spot_is_held_where_it_was_not_planned(beside, held):
    # The driven segment ended `beside` metres to the side of where the turn was planned: a few centimetres off
    # the turn goes ahead (whatever the heading), farther off its swing was never checked, so the caller decides.
    tracker = ManeuverTracker(_drive_then_turn(), ManeuverConfig(), 0.1)
    tracker.index = 1  # the drive is done
    assert tracker.turn_next
    command = tracker.command(np.array([0.5, beside, 0.1]), np.zeros(2))
    assert tracker.off_plan is held
    assert bool(command[1] == 0.0) is held


def test_the_remaining_cost_is_the_search_cost_without_its_clearance_term():
    # In the middle of a 4 m corridor no motion comes within the clearance influence: the costs agree.
    config = ManeuverConfig()
    planner = ManeuverPlanner(grid_of(corridor(width=4.0)), FOOTPRINT, config)
    start = np.array([3.0, 0.0, 0.0])
    maneuver = planner.plan(start, np.array([4.0, 0.5, math.pi / 2]))
    assert maneuver is not None and np.min(maneuver.clearances) > config.clearance_influence
    tracker = ManeuverTracker(maneuver, config, 0.1)
    assert tracker.remaining_cost() == pytest.approx(maneuver.cost, abs=1e-9)
    tracker.index = len(tracker.segments)  # all driven: nothing left
    assert tracker.remaining_cost() == 0.0
