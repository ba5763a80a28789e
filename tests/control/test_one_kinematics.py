"""One kinematics: the safety layer predicts what the simulator does, and a chair whose wheels share one speed
limit is limited the same way by the dynamics, the safety layer and the DWA."""

import dataclasses
import math
from importlib import resources

import numpy as np
import pytest
import yaml

from lad.control.dwa import DriveLimits, DWAController
from lad.control.safety import SafetyConfig, SafetyFilter
from lad.core.geometry import polygon_segments, rectangle, solid_outline
from lad.core.kinematics import kernel_limits, limit_command, ramp, wrap_angle
from lad.sim.dynamics import step_dynamics
from lad.sim.spec_yaml import get_spec, list_specs, spec_from_dict, spec_to_yaml
from lad.world.grid import OccupancyGrid

ARTA = get_spec("arta")
SHARED = dataclasses.replace(ARTA, max_wheel_speed=0.8)  # [m/s] e.g. 0.7 m/s straight + 0.36 rad/s


def _rest_pose(spec, velocity, command, period=0.1):
    """Where the simulator's wheelchair comes to rest: ``command`` for one tick, then zero, in free space."""
    pose, vel = np.zeros((1, 3)), np.array([velocity], dtype=float)
    nothing = np.zeros((0, 4))
    pose, vel, _ = step_dynamics(pose, vel, np.array([command], dtype=float), spec, nothing, dt=period)
    for _ in range(200):
        if not vel.any():
            break
        pose, vel, _ = step_dynamics(pose, vel, np.zeros((1, 2)), spec, nothing, dt=period)
    assert not vel.any()
    return pose[0]


@pytest.mark.parametrize("spec", [ARTA, SHARED], ids=["independent", "shared-wheel-limit"])
def test_the_safety_prediction_is_the_simulators_motion(spec):
    safety = SafetyFilter.from_wheelchair(spec, SafetyConfig())
    rng = np.random.default_rng(7)
    for _ in range(40):
        velocity = rng.uniform([-0.5, -1.0], [1.0, 1.0])
        command = rng.uniform([-0.7, -1.2], [1.2, 1.2])  # beyond the limits too: both clip it the same way
        velocity = np.array(limit_command(velocity[0], velocity[1], spec.limits, spec.limits[5], spec.limits[6]))
        predicted = safety.predicted_trajectory(velocity, command)[-1]
        simulated = _rest_pose(spec, velocity, command)
        np.testing.assert_allclose(predicted[:2], simulated[:2], rtol=0, atol=1e-9)
        assert abs(wrap_angle(predicted[2] - simulated[2])) < 1e-9


def test_wrap_and_ramp_are_the_formulas_they_replace():
    angles = np.linspace(-20.0, 20.0, 4001)
    np.testing.assert_array_equal(wrap_angle(angles), (angles + np.pi) % (2.0 * np.pi) - np.pi)
    assert all(wrap_angle(float(a)) == (a + math.pi) % (2.0 * math.pi) - math.pi for a in angles[::97])
    assert ramp(0.2, 1.0, 0.1) == (0.30000000000000004, 0.25)  # still ramping: the mean of start and end
    new, mean = ramp(0.95, 1.0, 0.1)  # reaches the target after half the step, then holds it
    assert new == 1.0 and mean == pytest.approx(0.5 * 0.975 + 0.5 * 1.0)


def test_presets_state_how_their_limits_combine():
    for name in list_specs():
        text = (resources.files("lad.sim") / "specs" / f"{name}.yaml").read_text(encoding="utf-8")
        assert "max_wheel_speed" in yaml.safe_load(text), name
    assert ARTA.max_wheel_speed is None and ARTA.limits[5] == 0.0  # the default: independent limits
    assert spec_from_dict(yaml.safe_load(spec_to_yaml(SHARED))).max_wheel_speed == 0.8
    np.testing.assert_array_equal(kernel_limits(ARTA.limits[:5]), ARTA.limits[:5].tolist() + [0.0, 0.0])


def _wheel_speed(v, w, spec):
    return np.abs(v) + np.abs(w) * 0.5 * spec.wheel_separation


def test_the_dynamics_scale_a_command_into_the_shared_limit_keeping_its_curvature():
    pose, vel = np.zeros((1, 3)), np.zeros((1, 2))
    for _ in range(40):
        pose, vel, _ = step_dynamics(pose, vel, np.array([[1.0, 1.0]]), SHARED, np.zeros((0, 4)))
    assert _wheel_speed(vel[0, 0], vel[0, 1], SHARED) == pytest.approx(0.8)
    assert vel[0, 1] / vel[0, 0] == pytest.approx(1.0)  # the arc asked for, driven slower
    independent = step_dynamics(np.zeros((1, 3)), np.array([[1.0, 1.0]]), np.array([[1.0, 1.0]]), ARTA,
                                np.zeros((0, 4)))[1]
    np.testing.assert_array_equal(independent, [[1.0, 1.0]])  # without the option both axes run at their limit


def test_safety_and_dwa_commands_stay_inside_the_shared_limit():
    safety = SafetyFilter.from_wheelchair(SHARED, SafetyConfig())
    scans = np.full((1, 720), np.inf)
    safe, _ = safety.filter([[1.0, 1.0]], scans, [[0.5, 0.5]])
    assert _wheel_speed(safe[0, 0], safe[0, 1], SHARED) <= 0.8 + 1e-12
    walls = np.vstack([solid_outline(rectangle(-1.2, -2.2, 9.2, 2.2)),
                       polygon_segments(rectangle(-1, -2, 9, 2)[::-1])])
    room = OccupancyGrid.from_segments(walls)
    path, goal = np.array([[0.0, 0.0], [8.0, 0.0]]), np.array([[8.0, 0.0, 0.0]])
    speeds = {}
    for spec in (SHARED, ARTA):
        dwa = DWAController(room, DriveLimits.from_spec(spec))
        v, w = dwa.compute(np.zeros((1, 3)), [[0.75, 0.0]], [path], goal).commands[0]
        speeds[spec.max_wheel_speed] = _wheel_speed(v, w, spec)
    assert speeds[0.8] <= 0.8 + 1e-12  # the chair's own limit
    assert speeds[None] > 0.8  # where the independent limits let it speed up further
