"""DWA local control: closed loops with the simulator, the dynamic window, the critics' weights, geometry."""

from __future__ import annotations

import math
from dataclasses import fields
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ARTA, corridor, doorway, grid_of, walled
from lad.control.critics import CRITICS, cover_footprint, prepare_local_path
from lad.control.dwa import DriveLimits, DWAConfig, DWAController
from lad.control.failures import ControlStatus, NoValidControl
from lad.control.goal_checker import GoalChecker
from lad.control.path_geometry import distance_to_path
from lad.control.rollout import MODE_TURN_BLOCKED, MODE_TURN_TO_PATH, choose_turn, swing_clear
from lad.core.errors import ConfigError, InputError
from lad.core.geometry import points_in_polygon, rectangle, solid_outline

STRAIGHT = np.array([[0.0, 0.0], [9.0, 0.0]])
L_PATH = np.array([[1.0, 0.0], [6.0, 0.0], [6.0, 3.5]])
ROOM = walled(rectangle(-4.0, -4.0, 4.0, 4.0))


def test_follows_a_straight_corridor_and_arrives(drive):
    run = drive(corridor()).run([0.0, 0.0, 0.0], STRAIGHT, [9.0, 0.0, 0.0])
    assert run["status"][-1] == ControlStatus.ARRIVED
    assert GoalChecker().reached(run["poses"][-1:], run["velocities"][-1:], [[9.0, 0.0, 0.0]])[0]
    assert not run["contact"].any()
    assert np.abs(run["poses"][:, 1]).max() < 0.05  # stays on the path
    assert run["velocities"][:, 0].max() == pytest.approx(ARTA.max_linear_speed)  # at full speed in between
    assert len(run["poses"]) * 0.1 < 13.0  # 9 m: 9 s at 1 m/s, plus accelerating and braking


def test_follows_an_l_shaped_path_through_a_doorway_without_contact(drive):
    goal = [6.0, 3.5, math.pi / 2]
    run = drive(doorway(1.0)).run([1.0, 0.0, 0.0], L_PATH, goal, ticks=300)
    assert run["status"][-1] == ControlStatus.ARRIVED
    assert not run["contact"].any()
    assert run["clearance"].min() > 0.0
    assert np.hypot(*(run["poses"][-1, :2] - goal[:2])) <= GoalChecker().xy_tolerance


def test_turns_on_the_spot_to_face_a_path_behind_it():
    result = _CONTROLLER.compute(np.array([[0.0, 0.0, 0.0]]), np.zeros((1, 2)),
                                 [np.array([[0.0, 0.0], [-3.0, 0.0]])], np.array([[-3.0, 0.0, math.pi]]))
    assert result.mode[0] == 1 and result.commands[0, 0] == 0.0 and result.commands[0, 1] != 0.0
    assert result.debrief(0)["rotate_to_goal"] > 0.0


def _pillar(x: float, y: float, half: float = 0.05) -> np.ndarray:
    return solid_outline(rectangle(x - half, y - half, x + half, y + half))


# Facing +x at the origin with its path behind it on the left (135°): the short way round is to the left.
_BEHIND_LEFT = [np.array([[0.0, 0.0], [-3.0, 3.0]])]


def _turn_with(*pillars) -> tuple:
    controller = DWAController(grid_of(np.vstack([ROOM, *pillars])), DriveLimits.from_spec(ARTA))
    result = controller.compute(np.array([[0.0, 0.0, 0.0]]), np.zeros((1, 2)), _BEHIND_LEFT,
                                np.array([[-3.0, 3.0, 0.75 * math.pi]]))
    return int(result.mode[0]), float(result.commands[0, 0]), float(result.commands[0, 1])


def test_turns_the_long_way_round_when_the_short_swing_meets_a_wall():
    mode, v, w = _turn_with()
    assert (mode, v) == (MODE_TURN_TO_PATH, 0.0) and w > 0.0  # in the open: the short way, to the left
    # A pillar at the front left (clear of the footprint now) is in the way of the front's swing to the left:
    # turning that way the wheelchair would stop part-way; the way round to the right is clear.
    mode, v, w = _turn_with(_pillar(0.6, 0.55))
    assert (mode, v) == (MODE_TURN_TO_PATH, 0.0) and w < 0.0


def test_flags_a_turn_no_way_round_is_clear_for():
    mode, v, w = _turn_with(_pillar(0.6, 0.55), _pillar(0.6, -0.55))
    assert mode == MODE_TURN_BLOCKED and v == 0.0 and w != 0.0  # still turning (greedily), for now


def test_a_turn_under_way_goes_on_the_long_way_when_that_is_hardly_longer():
    controller = DWAController(grid_of(ROOM), DriveLimits.from_spec(ARTA))
    # The path straight behind, a little to the left: the short way is left by 3.04 rad, right is 3.24 rad.
    path, goal = [np.array([[0.0, 0.0], [-3.0, 0.3]])], np.array([[-3.0, 0.3, math.pi]])
    pose = np.array([[0.0, 0.0, 0.0]])
    at_rest = controller.compute(pose, np.zeros((1, 2)), path, goal).commands[0, 1]
    turning_right = controller.compute(pose, np.array([[0.0, -0.5]]), path, goal).commands[0, 1]
    assert at_rest > 0.0 and turning_right < 0.0


def test_the_swing_check_follows_the_footprint_round():
    grid = grid_of(np.vstack([ROOM, _pillar(0.6, 0.55)]))
    controller = DWAController(grid, DriveLimits.from_spec(ARTA))
    field, frame, grid_params, circles = (controller._field, controller._frame, controller._grid_params,
                                          controller.circles)
    reach = float(np.max(np.hypot(circles[:, 0], circles[:, 1]) + circles[:, 2]))
    x, y = frame_point(frame, 0.0, 0.0)
    yaw = -frame[4]
    # Left: clear for a few degrees only (the covering circles reach out beyond the footprint's corners);
    # right: clear all the way round to the path's direction.
    assert swing_clear(x, y, yaw, 0.1, field, grid_params[0], grid_params[1], circles, reach, 0.05)
    assert not swing_clear(x, y, yaw, 0.75 * math.pi, field, grid_params[0], grid_params[1], circles, reach, 0.05)
    assert swing_clear(x, y, yaw, -1.25 * math.pi, field, grid_params[0], grid_params[1], circles, reach, 0.05)
    assert choose_turn(x, y, yaw, 0.0, yaw + 0.75 * math.pi, field, grid_params[0], grid_params[1], circles, reach,
                       0.05) == pytest.approx(-1.25 * math.pi)


def frame_point(frame, x: float, y: float) -> tuple[float, float]:
    """Map-frame ``(x, y)`` in the grid frame the kernels work in (``frame = (ox, oy, cos, sin, yaw)``)."""
    rx, ry = x - frame[0], y - frame[1]
    return frame[2] * rx + frame[3] * ry, -frame[3] * rx + frame[2] * ry


def test_turns_to_the_goal_heading_before_reporting_arrival(drive):
    goal = [5.0, 0.0, math.pi / 2]
    run = drive(walled(rectangle(-1.0, -2.0, 8.0, 2.0))).run([0.0, 0.0, 0.0], STRAIGHT[:, :] * [5 / 9, 1], goal)
    assert run["status"][-1] == ControlStatus.ARRIVED
    yaw_error = (run["poses"][-1, 2] - goal[2] + math.pi) % (2 * math.pi) - math.pi
    assert abs(yaw_error) <= GoalChecker().yaw_tolerance
    assert (run["status"][:-1] == ControlStatus.OK).all()


# -- the dynamic window -------------------------------------------------------------------------------------
_CONTROLLER = DWAController(grid_of(ROOM), DriveLimits.from_spec(ARTA))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-2.5, 2.5), st.floats(-2.5, 2.5), st.floats(-math.pi, math.pi),
                          st.floats(-ARTA.max_reverse_speed, ARTA.max_linear_speed),
                          st.floats(-ARTA.max_angular_speed, ARTA.max_angular_speed),
                          st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-math.pi, math.pi)),
                min_size=1, max_size=4))
def test_commands_stay_inside_the_limits_and_the_dynamic_window(rows):
    rows = np.array(rows)
    poses, velocities, goals = rows[:, :3].copy(), rows[:, 3:5].copy(), rows[:, [5, 6, 7]].copy()
    paths = [np.array([p[:2], [0.0, 0.0], g[:2]]) for p, g in zip(poses, goals, strict=True)]
    inputs = [a.copy() for a in (poses, velocities, goals)]
    result = _CONTROLLER.compute(poses, velocities, paths, goals)
    v, w = result.commands.T
    period = _CONTROLLER.config.control_period
    assert (v <= ARTA.max_linear_speed + 1e-12).all() and (v >= -ARTA.max_reverse_speed - 1e-12).all()
    assert (np.abs(w) <= ARTA.max_angular_speed + 1e-12).all()
    assert (np.abs(v - velocities[:, 0]) <= ARTA.max_linear_acceleration * period + 1e-9).all()
    assert (np.abs(w - velocities[:, 1]) <= ARTA.max_angular_acceleration * period + 1e-9).all()
    assert set(result.status.tolist()) <= {int(s) for s in ControlStatus}
    for before, after in zip(inputs, (poses, velocities, goals), strict=True):  # inputs untouched
        np.testing.assert_array_equal(before, after)


def test_without_an_admissible_rollout_it_brakes_and_reports_no_valid_control():
    # 0.15 m in front of a wall at full speed: no velocity in the window can stop in time.
    pose, velocity = np.array([[2.0, 0.0, 0.0]]), np.array([[1.0, 0.0]])
    pose[0, 0] = 4.0 - 0.8 - 0.15 - 0.05  # the front edge is 0.8 m ahead of base_link
    path, goal = np.array([[pose[0, 0], 0.0], [3.9, 0.0]]), np.array([[3.9, 0.0, 0.0]])
    result = _CONTROLLER.compute(pose, velocity, [path], goal)
    assert result.status[0] == ControlStatus.NO_VALID_CONTROL and result.admissible[0] == 0
    np.testing.assert_allclose(result.commands[0], [1.0 - ARTA.max_linear_acceleration * 0.1, 0.0])
    assert np.isinf(result.cost[0]) and np.isnan(result.critic_costs[0]).all()
    with pytest.raises(NoValidControl, match="wheelchair 0"):
        _CONTROLLER.compute_one(pose[0], velocity[0], path, goal[0])


def test_a_dead_end_is_flagged_as_stopped(drive):
    # The path runs on through the room's east wall: the wheelchair drives up to it and stops there.
    run = drive(ROOM).run([1.0, 0.0, 0.0], np.array([[1.0, 0.0], [6.0, 0.0]]), [6.0, 0.0, 0.0], ticks=100)
    assert not run["contact"].any()
    controller = DWAController(grid_of(ROOM), DriveLimits.from_spec(ARTA))
    result = controller.compute(run["poses"][-1:], run["velocities"][-1:], [np.array([[1.0, 0.0], [6.0, 0.0]])],
                                np.array([[6.0, 0.0, 0.0]]))
    np.testing.assert_allclose(run["velocities"][-1], 0.0, atol=1e-3)
    assert result.status[0] == ControlStatus.OK and result.mode[0] == 3
    assert run["poses"][-1, 0] + 0.8 > 4.0 - 0.3  # close to the wall


def test_non_finite_input_is_refused_with_the_row_quoted():
    poses, velocities = np.zeros((2, 3)), np.zeros((2, 2))
    velocities[1, 1] = np.nan
    paths, goals = [STRAIGHT, STRAIGHT], np.tile([9.0, 0.0, 0.0], (2, 1))
    with pytest.raises(InputError, match="row 1"):
        _CONTROLLER.compute(poses, velocities, paths, goals)
    with pytest.raises(InputError, match=r"paths\[0\]"):
        _CONTROLLER.compute(poses[:1], velocities[:1], [np.zeros((3, 3))], goals[:1])
    with pytest.raises(InputError, match="row 1"):  # a non-finite row is reported before a bad path
        _CONTROLLER.compute(poses, velocities, [STRAIGHT, np.zeros((3, 3))], goals)
    out = _CONTROLLER.compute(poses[:1], velocities[:1], paths[:1], goals[:1])
    before = [np.array(getattr(out, f.name), copy=True) for f in fields(out) if f.name != "critic_names"]
    goals[0, 2] = np.inf
    with pytest.raises(InputError, match="row 0"):
        _CONTROLLER.compute(poses[:1], velocities[:1], paths[:1], goals[:1], out=out)
    after = [getattr(out, f.name) for f in fields(out) if f.name != "critic_names"]
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(before, after, strict=True))  # left as it was


def test_a_batch_decides_like_its_wheelchairs_one_by_one():
    poses = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 2.0], [-2.0, 2.0, -1.0]])
    velocities = np.array([[0.5, 0.1], [0.0, 0.0], [0.2, -0.3]])
    goals = np.array([[2.0, 2.0, 0.0], [-2.0, -2.0, 1.0], [2.0, -2.0, 3.0]])
    paths = [np.array([p[:2], g[:2]]) for p, g in zip(poses, goals, strict=True)]
    batch = _CONTROLLER.compute(poses, velocities, paths, goals)
    for b in range(3):
        one = _CONTROLLER.compute(poses[b:b + 1], velocities[b:b + 1], paths[b:b + 1], goals[b:b + 1])
        np.testing.assert_array_equal(one.commands[0], batch.commands[b])
        assert one.status[0] == batch.status[b]


def test_a_result_overwritten_in_place_equals_a_fresh_one():
    poses = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 2.0]])
    velocities = np.array([[0.5, 0.1], [0.0, 0.0]])
    goals = np.array([[2.0, 2.0, 0.0], [-2.0, -2.0, 1.0]])
    paths = [np.array([p[:2], g[:2]]) for p, g in zip(poses, goals, strict=True)]
    out = _CONTROLLER.compute(poses[::-1], velocities[::-1], paths[::-1], goals[::-1])  # another decision
    fresh = _CONTROLLER.compute(poses, velocities, paths, goals)
    assert _CONTROLLER.compute(poses, velocities, paths, goals, out=out) is out
    for name in ("commands", "status", "cost", "critic_costs", "clearance", "distance_to_goal", "admissible",
                 "mode"):
        np.testing.assert_array_equal(getattr(out, name), getattr(fresh, name))
    with pytest.raises(InputError, match="same batch size"):
        _CONTROLLER.compute(poses[:1], velocities[:1], paths[:1], goals[:1], out=out)


def test_moving_the_whole_world_moves_nothing_else():
    shift = np.array([3.25, -1.75])
    segments = corridor()
    shifted = segments + np.tile(shift, 2)
    here = DWAController(grid_of(segments), DriveLimits.from_spec(ARTA))
    there = DWAController(grid_of(shifted), DriveLimits.from_spec(ARTA))
    pose, velocity, goal = np.array([[2.0, 0.4, 0.3]]), np.array([[0.6, 0.2]]), np.array([[8.0, 0.0, 0.0]])
    a = here.compute(pose, velocity, [STRAIGHT], goal)
    b = there.compute(pose + [*shift, 0.0], velocity, [STRAIGHT + shift], goal + [*shift, 0.0])
    np.testing.assert_allclose(a.commands, b.commands, atol=1e-9)
    np.testing.assert_allclose(a.clearance, b.clearance, atol=1e-9)


# -- the critics' weights do what their names say --------------------------------------------------------------
def test_prefer_forward_decides_between_reversing_and_turning_round(drive):
    room = walled(rectangle(-2.0, -2.5, 10.0, 2.5))
    path, goal = np.array([[5.0, 0.0], [1.0, 0.0]]), [1.0, 0.0, math.pi]
    base = dict(rotate_to_path_angle=math.pi)  # no turning on the spot first: the critics decide
    lax = drive(room, DWAConfig(prefer_forward=0.0, **base)).run([5.0, 0.0, 0.0], path, goal, ticks=40)
    strict = drive(room, DWAConfig(prefer_forward=20.0, **base)).run([5.0, 0.0, 0.0], path, goal, ticks=40)
    assert lax["commands"][:, 0].min() < -0.2  # backs towards the goal
    assert strict["commands"][:, 0].min() >= 0.0  # never reverses: turns round instead
    assert np.abs(strict["poses"][-1, 2]) > 1.0


def test_footprint_clearance_keeps_away_from_walls(drive):
    hall = walled(rectangle(-1.0, -1.5, 11.0, 1.5))
    path, goal = np.array([[0.0, 0.95], [9.0, 0.95]]), [9.0, 0.95, 0.0]  # 0.21 m from the wall's side
    hugging = drive(hall, DWAConfig(footprint_clearance=0.0)).run([0.0, 0.95, 0.0], path, goal, ticks=80)
    wary = drive(hall, DWAConfig(footprint_clearance=20.0)).run([0.0, 0.95, 0.0], path, goal, ticks=80)
    along = {name: run["poses"][:, 0] < 7.0 for name, run in (("hugging", hugging), ("wary", wary))}
    assert np.abs(hugging["poses"][along["hugging"], 1] - 0.95).max() < 0.03
    assert wary["poses"][along["wary"], 1].mean() < 0.95 - 0.1
    assert wary["clearance"][along["wary"]].mean() > hugging["clearance"][along["hugging"]].mean() + 0.05


def test_path_dist_keeps_the_wheelchair_on_the_path_round_a_corner(drive):
    room = walled(rectangle(-2.0, -3.0, 10.0, 8.0))
    corner, goal = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]]), [5.0, 5.0, math.pi / 2]
    loose = drive(room, DWAConfig(path_dist=0.0)).run([0.0, 0.0, 0.0], corner, goal)
    tight = drive(room, DWAConfig(path_dist=20.0)).run([0.0, 0.0, 0.0], corner, goal)
    assert loose["status"][-1] == tight["status"][-1] == ControlStatus.ARRIVED
    deviation = {name: distance_to_path(run["poses"][:, :2], corner).max()
                 for name, run in (("loose", loose), ("tight", tight))}
    assert deviation["tight"] < deviation["loose"] - 0.1


def test_debrief_sums_to_the_cost():
    result = _CONTROLLER.compute(np.array([[0.0, 0.0, 0.0]]), np.array([[0.3, 0.0]]),
                                 [np.array([[0.0, 0.0], [3.0, 0.0]])], np.array([[3.0, 0.0, 0.0]]))
    debrief = result.debrief(0)
    assert tuple(debrief) == CRITICS
    assert sum(debrief.values()) == pytest.approx(result.cost[0])


# -- geometry -----------------------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(st.floats(0.01, 1.0), st.floats(0.3, 1.0), st.floats(-0.5, 0.0), st.floats(0.005, 0.05),
       st.integers(1, 3), st.integers(0, 2 ** 31))
def test_covering_circles_contain_the_footprint(extra_length, width, rear, excess, rows, seed):
    length = width + extra_length  # longer than wide, as wheelchairs are
    footprint = rectangle(rear, -width / 2, rear + length, width / 2)
    circles = cover_footprint(footprint, excess, rows)
    points = np.random.default_rng(seed).uniform(footprint.min(0), footprint.max(0), (500, 2))
    points = np.vstack([points, footprint])
    inside = np.hypot(points[:, None, 0] - circles[:, 0], points[:, None, 1] - circles[:, 1]) <= circles[:, 2] + 1e-9
    assert inside.any(axis=1).all()
    # ... and they overhang the long sides by no more than the excess allowed.
    assert (np.abs(circles[:, 1]) + circles[:, 2]).max() <= width / 2 + excess + 1e-9


def test_local_path_is_the_stretch_ahead_resampled_and_extended_past_the_goal():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    xy, s = np.empty((40, 2)), np.empty(40)
    n, goal_arc, to_go = prepare_local_path(path, 0, 3, 0.3, 0.1, 5.0, 0.2, 0.5, xy, s)
    assert to_go == pytest.approx(0.1 + 1.7)  # to the path, then along it
    assert goal_arc == pytest.approx(1.7)
    np.testing.assert_allclose(xy[0], [0.3, 0.0])
    np.testing.assert_allclose(np.diff(s[:n]) <= 0.2 + 1e-12, True)
    np.testing.assert_allclose(xy[n - 1], [1.0, 1.5])  # 0.5 m past the goal, along the last segment
    inside = points_in_polygon(xy[:n], rectangle(-0.01, -0.01, 1.01, 1.51))
    assert inside.all()


# -- configuration --------------------------------------------------------------------------------------------
def test_limits_come_from_anything_shaped_like_a_spec():
    spec = SimpleNamespace(max_linear_speed=0.8, max_reverse_speed=0.0, max_angular_speed=0.9,
                           max_linear_acceleration=0.5, max_angular_acceleration=1.0,
                           footprint=[[-0.2, -0.3], [0.6, -0.3], [0.6, 0.3], [-0.2, 0.3]])
    assert DriveLimits.from_spec(spec).max_reverse_speed == 0.0
    assert DriveLimits.from_spec(ARTA).footprint.shape == (4, 2)
    with pytest.raises(ConfigError, match="max_angular_speed"):
        DriveLimits.from_spec(SimpleNamespace(**{**vars(spec), "max_angular_speed": -1.0}))
    with pytest.raises(ConfigError, match="lacks"):
        DriveLimits.from_spec(SimpleNamespace(max_linear_speed=1.0))


@pytest.mark.parametrize("field, value", [("sim_time", 0.05), ("linear_samples", 0), ("path_dist", -1.0),
                                          ("control_period", float("nan")), ("rotate_to_path_angle", 4.0),
                                          ("angular_samples", 2.5)])
def test_config_rejects_bad_values_and_quotes_them(field, value):
    with pytest.raises(ConfigError, match=field):
        DWAConfig(**{field: value})


def test_rotating_radius_must_sit_inside_the_goal_tolerance(limits):
    with pytest.raises(ConfigError, match="rotate_to_goal_distance"):
        DWAController(grid_of(ROOM), limits, DWAConfig(rotate_to_goal_distance=0.3),
                      goal_checker=GoalChecker(xy_tolerance=0.25))


# -- with the global planner in the loop ----------------------------------------------------------------------
def test_drives_legs_of_a_built_in_course_with_the_planner_in_the_loop():
    planner_module = pytest.importorskip("lad.control.planner")
    from lad.sim.simulator import SimConfig, Simulator
    from lad.world.catalogue import get_course

    course = get_course("train-corridor")
    planner = planner_module.Planner(course.grid, ARTA.footprint, planner_module.PlannerConfig(cost_weight=5.0))
    controller = DWAController(course.grid, DriveLimits.from_spec(ARTA))
    sim = Simulator(course.segments, ARTA, config=SimConfig(scan_noise=False))
    track = course.tracks[1][:4]
    sim.reset([course.goals[track[0]].as_array()], seed=0)
    for goal_id in track[1:]:
        goal = course.goals[goal_id].as_array()
        for tick in range(600):  # 60 s per leg at most; each takes 20-30 s
            state = sim.state
            if tick % 10 == 0:  # replan once a second from where the wheelchair is
                path = planner.plan(state.poses[0], goal)
            result = controller.compute(state.poses, state.velocities, [path], goal[None])
            if result.status[0] == ControlStatus.ARRIVED:
                break
            assert result.status[0] == ControlStatus.OK
            assert not sim.step(result.commands).contact[0]
        assert result.status[0] == ControlStatus.ARRIVED, f"goal {goal_id} not reached from {state.poses[0]}"
