"""Dynamics: acceleration limits, exact integration, contact without penetration, purity, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lad.core.errors import InputError
from lad.core.geometry import rectangle, solid_outline
from lad.core.kinematics import diff_drive_step_one
from lad.core.segment_index import build_segment_index
from lad.sim.collision import footprint_hits, min_distance
from lad.sim.dynamics import (
    dynamics_limits,
    odometry,
    step_dynamics,
    step_dynamics_into,
    step_dynamics_into_parallel,
)
from lad.sim.spec import get_spec

ARTA = get_spec("arta")
NO_WALLS = np.empty((0, 4))
ROOM = solid_outline(rectangle(-4.0, -4.0, 4.0, 4.0)[::-1])  # walls of an 8 x 8 m room, seen from inside


def _run(spec, pose, velocity, command, segments, ticks, dt=0.1):
    poses, velocities = np.array([pose], float), np.array([velocity], float)
    history = []
    for _ in range(ticks):
        poses, velocities, contact = step_dynamics(poses, velocities, np.array([command], float), spec,
                                                   segments, dt=dt)
        history.append((poses[0].copy(), velocities[0].copy(), bool(contact[0])))
    return history


def test_constant_velocity_straight_line_is_exact():
    (pose, velocity, contact), = _run(ARTA, [1.0, 2.0, 0.5], [0.8, 0.0], [0.8, 0.0], NO_WALLS, 1)
    np.testing.assert_allclose(pose, [1.0 + 0.08 * np.cos(0.5), 2.0 + 0.08 * np.sin(0.5), 0.5], atol=1e-12)
    assert velocity.tolist() == [0.8, 0.0] and not contact


def test_constant_velocity_arc_matches_the_circle():
    v, w = 0.5, 0.4
    history = _run(ARTA, [0, 0, 0], [v, w], [v, w], NO_WALLS, 30)
    for k, (pose, _, _) in enumerate(history, start=1):
        t = 0.1 * k
        expected = [v / w * np.sin(w * t), v / w * (1 - np.cos(w * t)), (w * t + np.pi) % (2 * np.pi) - np.pi]
        np.testing.assert_allclose(pose, expected, atol=1e-9)


def test_acceleration_from_rest_follows_the_trapezoid_profile():
    a, v_max = ARTA.max_linear_acceleration, ARTA.max_linear_speed
    history = _run(ARTA, [0, 0, 0], [0, 0], [5.0, 0.0], NO_WALLS, 25)  # over the limit: clipped
    t_ramp = v_max / a
    for k, (pose, velocity, _) in enumerate(history, start=1):
        t = 0.1 * k
        x = 0.5 * a * t**2 if t <= t_ramp else 0.5 * a * t_ramp**2 + v_max * (t - t_ramp)
        assert pose[0] == pytest.approx(x, abs=1e-12)
        assert velocity[0] == pytest.approx(min(a * t, v_max), abs=1e-12)
        assert pose[1] == 0.0 and pose[2] == 0.0


def test_turning_in_place_stays_put():
    (pose, _, _), = _run(ARTA, [1.0, -1.0, 3.1], [0.0, 1.0], [0.0, 1.0], NO_WALLS, 1)
    np.testing.assert_allclose(pose, [1.0, -1.0, 3.2 - 2 * np.pi], atol=1e-12)  # wrapped to [-pi, pi)


velocity_st = st.tuples(st.floats(-0.5, 1.0), st.floats(-1.0, 1.0))
command_st = st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))


@settings(max_examples=200, deadline=None)
@given(velocity_st, command_st, st.sampled_from([0.02, 0.1, 0.25]))
def test_acceleration_and_speed_limits_are_respected(velocity, command, dt):
    (_, new, _), = _run(ARTA, [0, 0, 0], velocity, command, NO_WALLS, 1, dt=dt)
    eps = 1e-12
    assert abs(new[0] - velocity[0]) <= ARTA.max_linear_acceleration * dt + eps
    assert abs(new[1] - velocity[1]) <= ARTA.max_angular_acceleration * dt + eps
    target = np.clip(command, [-ARTA.max_reverse_speed, -ARTA.max_angular_speed],
                     [ARTA.max_linear_speed, ARTA.max_angular_speed])
    # It moves towards the target and reaches it when the limit allows.
    for i, limit in ((0, ARTA.max_linear_acceleration), (1, ARTA.max_angular_acceleration)):
        assert abs(target[i] - new[i]) <= abs(target[i] - velocity[i]) + eps
        if abs(target[i] - velocity[i]) <= limit * dt:
            assert new[i] == pytest.approx(target[i], abs=1e-12)


def test_full_speed_into_a_wall_stops_at_contact_without_penetrating():
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])
    front = ARTA.footprint[:, 0].max()
    history = _run(ARTA, [0, 0, 0], [ARTA.max_linear_speed, 0], [1.0, 0.0], wall, 60)
    first = next(k for k, (_, _, contact) in enumerate(history) if contact)
    gap = 3.0 - (history[first][0][0] + front)
    assert 0.0 < gap <= 1e-3
    for pose, velocity, contact in history[first:]:
        assert contact and velocity.tolist() == [0.0, 0.0]
        assert 0.0 < 3.0 - (pose[0] + front) <= 1e-3
        assert not footprint_hits(ARTA.footprint, pose, wall)
    # Backing away works from contact.
    (pose, velocity, contact), = _run(ARTA, history[-1][0], [0, 0], [-0.5, 0.0], wall, 1)
    assert pose[0] < history[-1][0][0] and not contact


def test_a_turn_that_would_swing_the_body_into_a_wall_is_cut():
    wall = np.array([[-5.0, 0.45, 5.0, 0.45]])  # just left of ARTA's side (half width 0.34)
    history = _run(ARTA, [0, 0, 0], [0, 1.0], [0.0, 1.0], wall, 10)
    assert any(c for _, _, c in history)
    for pose, _, _ in history:
        assert not footprint_hits(ARTA.footprint, pose, wall)
        assert min_distance(ARTA.footprint, pose, wall) > 0


wall_st = st.lists(st.tuples(*[st.floats(-4.0, 4.0)] * 4), min_size=1, max_size=12).map(
    lambda rows: np.vstack([np.array(rows), ROOM]))
commands_st = st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), min_size=1, max_size=5)


@settings(max_examples=80, deadline=None)
@given(wall_st, st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-np.pi, np.pi)), commands_st,
       st.sampled_from(["arta", "arty"]))
def test_random_driving_never_penetrates(segments, pose, commands, name):
    spec = get_spec(name)
    pose = np.array(pose)
    assume(not footprint_hits(spec.footprint, pose, segments))
    poses, velocities = pose[None, :], np.zeros((1, 2))
    for tick in range(40):
        joystick = np.array([commands[(tick // 8) % len(commands)]])
        poses, velocities, contact = step_dynamics(poses, velocities, spec.joystick_to_twist(joystick), spec,
                                                   segments)
        assert not footprint_hits(spec.footprint, poses[0], segments)
        if contact[0]:
            assert velocities[0].tolist() == [0.0, 0.0]
            assert min_distance(spec.footprint, poses[0], segments) <= 2e-3 + 1e-12


def test_start_in_collision_never_goes_deeper():
    wall = np.array([[0.5, -5.0, 0.5, 5.0]])  # through ARTA's front
    (pose, velocity, contact), = _run(ARTA, [0, 0, 0], [0.5, 0], [1.0, 0.0], wall, 1)
    assert pose.tolist() == [0.0, 0.0, 0.0] and contact and velocity.tolist() == [0.0, 0.0]
    history = _run(ARTA, [0, 0, 0], [0.0, 0], [-0.5, 0.0], wall, 20)  # backing out is allowed
    xs = [pose[0] for pose, _, _ in history]
    assert all(b < a for a, b in zip([0.0] + xs[:-1], xs, strict=True))
    assert xs[-1] < -0.3 and not history[-1][2]
    assert not footprint_hits(ARTA.footprint, history[-1][0], wall)
    # Turning while overlapping would swing the body deeper into the wall: refused.
    (pose, _, contact), = _run(ARTA, [0, 0, 0], [0.0, 0], [0.0, 1.0], wall, 1)
    assert pose.tolist() == [0.0, 0.0, 0.0] and contact


def _batch(n, seed):
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-np.pi, np.pi, n)])
    velocities = np.column_stack([rng.uniform(-0.5, 1, n), rng.uniform(-1, 1, n)])
    commands = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)])
    return poses, velocities, commands


def test_pure_deterministic_and_parallel_equals_serial():
    poses, velocities, commands = _batch(100, 0)
    segments = np.vstack([ROOM, [[0.0, -2.0, 0.0, 2.0], [-2.0, 1.0, 2.0, 1.5]]])
    copies = [a.copy() for a in (poses, velocities, commands, segments)]
    first = step_dynamics(poses, velocities, commands, ARTA, segments, parallel=False)
    second = step_dynamics(poses, velocities, commands, ARTA, segments, parallel=False)
    for original, copy in zip((poses, velocities, commands, segments), copies, strict=True):
        assert np.array_equal(original, copy)
    args = (poses, velocities, commands, ARTA.footprint, dynamics_limits(ARTA), build_segment_index(segments), 0.1,
            5, 1e-3)
    outputs = []
    for kernel in (step_dynamics_into, step_dynamics_into_parallel):
        out = (np.empty((100, 3)), np.empty((100, 2)), np.empty(100, dtype=bool))
        kernel(*args, *out)
        outputs.append(out)
    in_place = [a.copy() for a in (poses, velocities)] + [np.empty(100, dtype=bool)]
    step_dynamics_into(in_place[0], in_place[1], commands, *args[3:], *in_place)  # outputs alias inputs
    for a, b, c, d, e in zip(first, second, *outputs, in_place, strict=True):
        assert np.array_equal(a, b) and np.array_equal(a, c) and np.array_equal(a, d) and np.array_equal(a, e)
    assert first[2].any() and not first[2].all()  # the scene has both free and blocked wheelchairs


@pytest.mark.parametrize(("name", "value"), [
    ("commanded", np.array([[np.nan, 0.0]])),
    ("commanded", np.zeros((2, 2))),
    ("poses", np.zeros((1, 2))),
])
def test_bad_input_raises(name, value):
    args = {"poses": np.zeros((1, 3)), "velocities": np.zeros((1, 2)), "commanded": np.zeros((1, 2))}
    args[name] = value
    with pytest.raises(InputError):
        step_dynamics(args["poses"], args["velocities"], args["commanded"], ARTA, NO_WALLS)


def test_odometry_noise_is_seeded():
    velocities = np.tile([[0.5, -0.2]], (20000, 1))
    assert np.array_equal(odometry(velocities), velocities)
    a = odometry(velocities, np.random.default_rng(7), linear_noise_std=0.02, angular_noise_std=0.05)
    b = odometry(velocities, np.random.default_rng(7), linear_noise_std=0.02, angular_noise_std=0.05)
    assert np.array_equal(a, b)
    np.testing.assert_allclose((a - velocities).std(axis=0), [0.02, 0.05], rtol=0.05)
    np.testing.assert_allclose((a - velocities).mean(axis=0), [0.0, 0.0], atol=2e-3)
    with pytest.raises(InputError, match="rng"):
        odometry(velocities, linear_noise_std=0.1)


def test_a_corner_sweeping_past_a_post_mid_substep_is_caught():
    # Turning in place by 0.5 rad in one long substep: the post is outside the square at both ends of the
    # substep but inside it halfway, so testing the end pose alone would let the body pass through it.
    square = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    spec = dataclasses.replace(ARTA, footprint=square, scanners=())
    angle = np.radians(59.0)
    post = np.array([[0.69 * np.cos(angle), 0.69 * np.sin(angle), 0.69 * np.cos(angle) + 1e-3,
                      0.69 * np.sin(angle)]])
    assert not footprint_hits(square, np.array([0.0, 0.0, 0.0]), post)
    assert not footprint_hits(square, np.array([0.0, 0.0, 0.5]), post)
    assert footprint_hits(square, np.array([0.0, 0.0, 0.25]), post)
    poses, _, contact = step_dynamics(np.zeros((1, 3)), np.array([[0.0, 1.0]]), np.array([[0.0, 1.0]]), spec,
                                      post, dt=0.5, substep=0.5)
    assert contact[0] and 0.0 < poses[0, 2] < 0.25
    assert not footprint_hits(square, poses[0], post)


def _mean_velocity(current, target, max_delta):
    """Closed-form mean of a velocity ramping at a bounded rate towards ``target`` over one substep."""
    gap = abs(target - current)
    if gap <= max_delta:
        f = gap / max_delta
        return 0.5 * (current + target) * f + target * (1.0 - f)
    return current + 0.5 * np.sign(target - current) * max_delta


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_no_contact_is_skipped_inside_a_substep(seed):
    """One substep per tick: sample the arc between accepted poses densely; it never touches anything."""
    rng = np.random.default_rng(seed)
    spec = get_spec("arty")
    posts = rng.uniform(-3.5, 3.5, (12, 2)).repeat(2, axis=1) + rng.normal(0.0, 0.03, (12, 4))
    segments = np.vstack([ROOM, rng.uniform(-4, 4, (4, 4)), posts])
    pose = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
    assume(not footprint_hits(spec.footprint, pose, segments))
    poses, velocities, h = pose[None, :], np.zeros((1, 2)), 0.05
    for tick in range(60):
        if tick % 15 == 0:
            command = spec.joystick_to_twist(rng.uniform(-1, 1, (1, 2)))
        new_poses, new_velocities, contact = step_dynamics(poses, velocities, command, spec, segments, dt=h,
                                                           substep=h)
        if not contact[0]:
            v = _mean_velocity(velocities[0, 0], command[0, 0], spec.max_linear_acceleration * h)
            w = _mean_velocity(velocities[0, 1], command[0, 1], spec.max_angular_acceleration * h)
            x, y, yaw = poses[0]
            for s in np.linspace(0.0, 1.0, 33)[1:]:
                between = np.array(diff_drive_step_one(x, y, yaw, v, w, s * h))
                assert not footprint_hits(spec.footprint, between, segments)
        poses, velocities = new_poses, new_velocities
