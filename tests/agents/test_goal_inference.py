"""The remote assistant's goal inference (a Bayesian observer of the chair on the map): what each cue says."""

from __future__ import annotations

import numpy as np
import pytest

from lad.agents.goal_inference import CandidateFields, GoalInference, GoalInferenceConfig
from lad.core.errors import ConfigError
from lad.sim.spec_yaml import get_spec
from lad.world.course import Course

ARTA = get_spec("arta")
DT = 0.1  # [s]


def _loop(corners):
    return [(*a, *b) for a, b in zip(corners, corners[1:] + corners[:1], strict=True)]


def _course(inside, goals) -> Course:
    """A room of 0.2 m walls around the polygon ``inside`` (counter-clockwise corners)."""
    xs, ys = [x for x, _ in inside], [y for _, y in inside]
    outside = [(min(xs) - 0.2, min(ys) - 0.2), (max(xs) + 0.2, min(ys) - 0.2), (max(xs) + 0.2, max(ys) + 0.2),
               (min(xs) - 0.2, max(ys) + 0.2)]
    segments = _loop(outside) + _loop(inside[::-1])
    return Course.from_segments(name="room", segments=np.array(segments, dtype=np.float64), goals=goals,
                                tracks={1: tuple(goals)[:2]})


@pytest.fixture(scope="module")
def aisle():
    """A 2 m wide aisle east: the start (1), goal 2 at 5 m and goal 3 at 7.5 m further down, both facing east."""
    return _course([(0, 4), (10, 4), (10, 6), (0, 6)],
                   {1: [1.0, 5.0, 0.0], 2: [5.0, 5.0, 0.0], 3: [7.5, 5.0, 0.0]})


@pytest.fixture(scope="module")
def junction():
    """A T: the chair at the junction, one goal up the north arm (2), one down the south arm (3)."""
    return _course([(0, 4), (8, 4), (8, 0), (10, 0), (10, 10), (8, 10), (8, 6), (0, 6)],
                   {1: [1.0, 5.0, 0.0], 2: [9.0, 8.5, np.pi / 2], 3: [9.0, 1.5, -np.pi / 2]})


def _inference(course, goals, config=None) -> GoalInference:
    inference = GoalInference(CandidateFields(course, goals, ARTA.footprint), config, DT)
    inference.reset(1)
    return inference


def _drive(inference, poses, velocities) -> np.ndarray:
    """The posterior ``(T, G)`` after each tick of poses ``(T, 3)`` and velocities ``(T, 2)`` (no stick)."""
    return np.stack([inference.update(p[None], v[None], None)[0] for p, v in zip(poses, velocities, strict=True)])


def _stop_at(x_stop: float, speed: float = 0.4, dwell: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Along the aisle from x = 1.5 m at ``speed`` [m/s], braking (0.5 m/s²) to a stop at ``x_stop``, standing
    there ``dwell`` seconds."""
    xs, vs, x, v = [], [], 1.5, speed
    while x < x_stop:
        v = min(speed, np.sqrt(2 * 0.5 * max(x_stop - x, 0.0)) + 0.02)
        x = min(x + v * DT, x_stop)
        xs.append(x)
        vs.append(v)
    xs += [x_stop] * int(dwell / DT)
    vs += [0.0] * int(dwell / DT)
    poses = np.stack([xs, np.full(len(xs), 5.0), np.zeros(len(xs))], axis=1)
    return poses, np.stack([vs, np.zeros(len(vs))], axis=1)


def test_a_chair_that_stops_at_a_goal_facing_its_heading_is_believed_to_be_there(aisle):
    """Progress alone cannot tell a goal from one further down the same way (the way to 3 passes 2); a driver
    who slows down and stands at goal 2's pose, facing its heading, is arriving there."""
    inference = _inference(aisle, (2, 3), GoalInferenceConfig(arrival_radius=0.0))  # a study drive: one leg
    posterior = _drive(inference, *_stop_at(5.0))
    assert posterior[-1, 0] > 0.8
    # ... and a driver who keeps going past it is not.
    inference = _inference(aisle, (2, 3), GoalInferenceConfig(arrival_radius=0.0))
    posterior = _drive(inference, *_stop_at(7.5))
    assert posterior[-1, 1] > 0.8


def _turn_north():
    """At the junction, a quarter turn on the spot from facing east to facing north in 1.5 s."""
    yaws = np.linspace(0.0, np.pi / 2, 16)
    poses = np.stack([np.full(16, 9.0), np.full(16, 5.0), yaws], axis=1)
    return poses, np.stack([np.zeros(16), np.full(16, (np.pi / 2) / (15 * DT))], axis=1)


def test_a_turn_on_the_spot_towards_one_arm_of_a_junction_is_evidence_for_its_goal(junction):
    """Standing at the junction facing east, the chair turns on the spot to face north: the goal up the north
    arm becomes the likelier (no look-ahead point moves while it turns on the spot). The same turn made by the
    assistant (the driver's share 0), or while backing up, is no evidence."""
    poses, velocities = _turn_north()
    posterior = _drive(_inference(junction, (2, 3)), poses, velocities)
    assert posterior[-1, 0] > 0.75
    inference = _inference(junction, (2, 3))
    for p, v in zip(poses, velocities, strict=True):
        posterior = inference.update(p[None], v[None], None, driver_share=0.0)
    np.testing.assert_allclose(posterior, 0.5)
    backing = velocities + [-0.3, 0.0]
    np.testing.assert_allclose(_drive(_inference(junction, (2, 3)), poses, backing)[-1], 0.5)


def test_a_reached_goal_is_left_out_of_the_next_legs_prior(aisle):
    """Standing at goal 2's pose (stopped) ends a leg: the belief restarts from the prior without goal 2."""
    inference = _inference(aisle, (2, 3))
    posterior = inference.update(np.array([[5.0, 5.0, 0.0]]), np.zeros((1, 2)), None)
    np.testing.assert_allclose(posterior, [[0.0, 1.0]])
    np.testing.assert_allclose(inference.prior(), [[0.0, 1.0]])


def test_its_config_names_a_bad_value():
    with pytest.raises(ConfigError, match="approach_speed"):
        GoalInferenceConfig(approach_speed=0.0)
    with pytest.raises(ConfigError, match="beta_heading"):
        GoalInferenceConfig(beta_heading=-1.0)


def _ahead_reference(fields: CandidateFields, xy: np.ndarray, distance: float, step: float = 0.25) -> np.ndarray:
    """The way ahead to each goal written with numpy: every point descends its own goal's field by ``step``
    against the central-difference gradient (two cells apart), never past the goal; ``(N, G, 2)`` [m]."""
    n, g = len(xy), len(fields.goal_ids)
    points = np.repeat(xy[:, None, :], g, axis=1)
    h = fields.grid.resolution
    own, rows = np.arange(n * g) % g, np.arange(n * g)
    for _ in range(int(round(distance / step))):
        flat = points.reshape(-1, 2)
        dx = fields.at(flat + [h, 0.0])[rows, own] - fields.at(flat - [h, 0.0])[rows, own]
        dy = fields.at(flat + [0.0, h])[rows, own] - fields.at(flat - [0.0, h])[rows, own]
        grad = np.stack([dx, dy], axis=-1).reshape(n, g, 2)
        norm = np.linalg.norm(grad, axis=-1, keepdims=True)
        move = np.where(norm > 1e-12, -grad / np.maximum(norm, 1e-12), 0.0)
        left = np.linalg.norm(fields.goal_poses[None, :, :2] - points, axis=-1, keepdims=True)
        points = points + move * np.minimum(step, left)
    return points


@pytest.mark.parametrize("distance", [1.0, 3.0])
def test_the_way_ahead_kernel_walks_each_field_as_the_numpy_reference_does(junction, distance):
    """``descend_fields`` (the kernel behind ``CandidateFields.ahead``) equals the numpy reference bit for bit
    over random starts in and around the T (off the grid too), and starts at the goals stay there."""
    from lad.agents.goal_inference import descend_fields

    fields = CandidateFields(junction, [1, 2, 3], ARTA.footprint)
    rng = np.random.default_rng(7)
    xy = np.vstack([rng.uniform(-1.0, 11.0, size=(300, 2)), fields.goal_poses[:, :2]])
    np.testing.assert_array_equal(fields.ahead(xy, distance), _ahead_reference(fields, xy, distance))
    origin = fields.grid.origin
    frame = np.array([origin.x, origin.y, np.cos(origin.yaw), np.sin(origin.yaw), fields.grid.resolution])
    at_goals = descend_fields(fields.values, fields.goal_poses[:, :2].copy(), fields.goal_poses[:, :2].copy(), frame,
                              4, 0.25)
    np.testing.assert_array_equal(at_goals[np.arange(3), np.arange(3)], fields.goal_poses[:, :2])
