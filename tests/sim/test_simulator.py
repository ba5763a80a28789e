"""The batched simulator: determinism, exact observations, and the no-penetration invariant."""

import math

import numpy as np
import pytest

from lad.core.errors import InputError
from lad.core.geometry import polygon_segments, rectangle, solid_outline
from lad.sim.collision import footprint_hits_batch
from lad.sim.simulator import SimConfig, Simulator
from lad.sim.spec_yaml import get_spec

ROOM = np.vstack([polygon_segments(rectangle(-4, -3, 4, 3)[::-1]),  # walls around free space
                  solid_outline(rectangle(1.0, -0.5, 1.6, 0.5))])  # a box ahead of the start


@pytest.fixture(scope="module")
def arta():
    return get_spec("arta")


def drive(sim: Simulator, commands: np.ndarray, seed: int):
    obs = sim.reset(np.zeros((commands.shape[1], 3)) + [-2.5, 0.0, 0.0], seed=seed)
    scans, poses = [obs.scan], [obs.poses]
    for cmd in commands:
        obs = sim.step_joystick(cmd)
        scans.append(obs.scan)
        poses.append(obs.poses)
    return np.array(scans), np.array(poses)


def test_same_seed_same_trajectory_bit_for_bit(arta):
    commands = np.random.default_rng(7).uniform(-1, 1, size=(60, 3, 2))
    sim = Simulator(ROOM, arta)
    a_scans, a_poses = drive(sim, commands, seed=11)
    b_scans, b_poses = drive(Simulator(ROOM, arta), commands, seed=11)
    np.testing.assert_array_equal(a_poses, b_poses)
    np.testing.assert_array_equal(a_scans, b_scans)  # nan compares equal in assert_array_equal
    c_scans, _ = drive(sim, commands, seed=12)
    assert not np.array_equal(np.nan_to_num(a_scans), np.nan_to_num(c_scans)), "noise must depend on the seed"


def test_observation_is_the_rig_scan_at_the_true_pose(arta):
    sim = Simulator(ROOM, arta, config=SimConfig(scan_noise=False))
    sim.reset([[-2.5, 0.0, 0.3]], seed=0)
    obs = sim.step_joystick([[0.8, 0.4]])
    expected = sim.rig.scan(ROOM, obs.poses)
    np.testing.assert_array_equal(obs.scan, expected)
    assert obs.time == pytest.approx(0.1)


def test_driving_into_the_box_stops_at_contact_without_penetrating(arta):
    sim = Simulator(ROOM, arta, config=SimConfig(scan_noise=False))
    sim.reset([[-1.0, 0.0, 0.0]], seed=0)
    contact = False
    for _ in range(40):
        obs = sim.step_joystick([[1.0, 0.0]])
        contact |= bool(obs.contact[0])
        assert not footprint_hits_batch(arta.footprint, obs.poses, ROOM).any()
    assert contact
    front = obs.poses[0, 0] + arta.footprint[:, 0].max()
    assert 1.0 - 0.01 < front <= 1.0, "the chair's front stops at the box face (x = 1.0 m)"


def test_random_driving_never_penetrates(arta):
    rng = np.random.default_rng(3)
    sim = Simulator(ROOM, arta, config=SimConfig(scan_noise=False))
    sim.reset(np.c_[np.full(8, -2.5), np.linspace(-1.5, 1.5, 8), np.linspace(-math.pi, math.pi, 8)], seed=0)
    command = np.zeros((8, 2))
    for _ in range(150):
        command = np.clip(command + rng.normal(0, 0.3, size=command.shape), -1, 1)
        obs = sim.step_joystick(command)
        assert not footprint_hits_batch(arta.footprint, obs.poses, ROOM).any()


def test_reset_rejects_a_pose_inside_an_obstacle(arta):
    sim = Simulator(ROOM, arta)
    with pytest.raises(InputError, match=r"poses\[1\]"):
        sim.reset([[-2.5, 0.0, 0.0], [1.3, 0.0, 0.0]], seed=0)


def test_config_rejects_bad_values():
    with pytest.raises(InputError, match="dt"):
        SimConfig(dt=0.0)
    with pytest.raises(InputError, match="substep"):
        SimConfig(dt=0.1, substep=0.5)


def test_step_and_simulate_tick_agree_and_check_the_command(arta):
    from lad.sim.simulator import SimObservation, SimState, simulate_tick

    sim = Simulator(ROOM, arta)
    sim.reset([[-2.5, 0.0, 0.0], [-2.5, 1.5, 0.5]], seed=3)
    start = sim.state
    twist = [[0.5, 0.2], [0.3, -0.4]]  # a list, converted like an array would be
    obs = sim.step(twist)
    state, expected = simulate_tick(start, np.array(twist), segments=ROOM, spec=arta, rig=sim.rig,
                                    config=sim.config, rng=np.random.default_rng(3))
    # The tick's state and observation are immutable records, what their constructors make.
    for made, cls in ((sim.state, SimState), (obs, SimObservation), (state, SimState), (expected, SimObservation)):
        assert type(made) is cls
        assert made == cls(*(getattr(made, name) for name in cls._fields))
        with pytest.raises(AttributeError):
            made.time = 1.0  # still frozen
    np.testing.assert_array_equal(sim.state.poses, state.poses)
    np.testing.assert_array_equal(obs.poses, expected.poses)
    assert sim.state.time == state.time == obs.time
    for bad in ([[np.nan, 0.0], [0.0, 0.0]], [[0.1, 0.0]], [[0.0, np.inf], [0.0, 0.0]]):
        with pytest.raises(InputError, match="twist"):
            sim.step(bad)
    np.testing.assert_array_equal(sim.state.poses, state.poses)  # a refused command moves nothing
    sim.segments = ROOM + 100.0  # a replaced course is the one the next tick sees
    far = sim.step(np.zeros((2, 2)))
    assert not np.isfinite(far.scan).any()
