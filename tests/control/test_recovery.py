"""Escape recovery: a straight back-up of a set distance at a set speed, with the real simulator."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ARTA, grid_of, walled
from lad.control.failures import ControlStatus
from lad.control.recovery import ESCAPE_STATE, EscapeConfig, EscapeRecovery, needs_escape
from lad.core.errors import ConfigError
from lad.core.geometry import rectangle
from lad.sim.simulator import SimConfig, Simulator

ROOM = walled(rectangle(-4.0, -4.0, 4.0, 4.0))


def _escape(start, config, ticks=200, velocity=(0.0, 0.0)):
    sim = Simulator(ROOM, ARTA, config=SimConfig(scan_noise=False))
    sim.reset([start], seed=0, velocities=[velocity])
    escape = EscapeRecovery(1, config)
    escape.start(np.array([True]), sim.state.poses)
    poses, commands, contact = [sim.state.poses[0].copy()], [], []
    for _ in range(ticks):
        command = escape.command(sim.state.poses)
        if escape.done[0]:
            break
        commands.append(command[0].copy())
        contact.append(bool(sim.step(command).contact[0]))
        poses.append(sim.state.poses[0].copy())
    return escape, np.array(poses), np.array(commands), np.array(contact)


@pytest.mark.parametrize("distance, speed", [(0.3, 0.15), (0.5, 0.1)])
def test_backs_up_straight_for_the_set_distance_at_the_set_speed(distance, speed):
    start = np.array([0.5, -0.5, 0.7])
    escape, poses, commands, contact = _escape(start, EscapeConfig(distance=distance, speed=speed))
    assert escape.done[0] and not escape.timed_out[0] and not escape.active[0]
    np.testing.assert_array_equal(commands, np.tile([-speed, 0.0], (len(commands), 1)))  # ω = 0 throughout
    travelled = poses[-1, :2] - start[:2]
    assert np.hypot(*travelled) == pytest.approx(distance, abs=speed * 0.1)  # within one tick's travel
    heading = np.array([np.cos(start[2]), np.sin(start[2])])
    sideways = heading[0] * travelled[1] - heading[1] * travelled[0]
    assert np.dot(travelled, heading) < 0 and abs(sideways) < 1e-9  # straight back
    np.testing.assert_allclose(poses[:, 2], start[2], atol=1e-12)
    assert not contact.any()
    # The whole manoeuvre at the set speed (after the first acceleration tick): distance / speed seconds.
    assert len(commands) * 0.1 == pytest.approx(distance / speed, abs=0.25)


def test_gives_up_at_the_timeout_when_a_wall_is_behind():
    start = np.array([-4.0 + 0.3 + 0.05, 0.0, 0.0])  # rear edge 5 cm from the wall
    config = EscapeConfig(distance=0.4, speed=0.15, timeout=4.0)
    escape, poses, _, contact = _escape(start, config)
    assert escape.done[0] and escape.timed_out[0]
    assert escape.status()[0] == ControlStatus.PATIENCE_EXCEEDED
    assert contact.any() and np.hypot(*(poses[-1, :2] - start[:2])) < 0.1


def test_only_the_started_wheelchairs_back_up_and_inputs_are_left_alone():
    escape = EscapeRecovery(3, EscapeConfig(distance=0.2, speed=0.1))
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]])
    before = poses.copy()
    escape.start(np.array([True, False, True]), poses)
    assert escape.command(poses)[:, 0].tolist() == [-0.1, 0.0, -0.1]
    assert escape.status().tolist() == [ControlStatus.ESCAPING, ControlStatus.OK, ControlStatus.ESCAPING]
    moved = poses.copy()
    moved[0, 0] -= 0.25
    commands = escape.command(moved)
    assert escape.done.tolist() == [True, False, False] and commands[:, 0].tolist() == [0.0, 0.0, -0.1]
    np.testing.assert_array_equal(poses, before)
    escape.start(np.array([True, True, True]), moved)  # the third carries on from its own start
    np.testing.assert_array_equal(escape.start_xy[2], before[2, :2])
    escape.cancel()
    assert not escape.active.any()


def test_needs_escape_on_contact_no_valid_control_or_low_clearance():
    flags = needs_escape(contact=[True, False, False, False],
                         status=[ControlStatus.OK, ControlStatus.NO_VALID_CONTROL, ControlStatus.OK, ControlStatus.OK],
                         clearance=[0.5, 0.5, 0.01, 0.5], trigger_clearance=0.02)
    assert flags.tolist() == [True, True, True, False]


@pytest.mark.parametrize("kwargs", [dict(distance=0.0), dict(speed=-0.1), dict(timeout=1.0),
                                    dict(trigger_clearance=float("nan"))])
def test_config_is_validated(kwargs):
    with pytest.raises(ConfigError, match=next(iter(kwargs))):
        EscapeConfig(**kwargs)


def test_a_wall_behind_stops_the_escape_before_it_touches():

    from lad.control.dwa import DriveLimits, DWAController

    controller = DWAController(grid_of(ROOM), DriveLimits.from_spec(ARTA))
    sim = Simulator(ROOM, ARTA, config=SimConfig(scan_noise=False))
    start = np.array([-4.0 + 0.3 + 0.25, 0.0, 0.0])  # rear edge 0.25 m from the wall: less than the back-up
    sim.reset([start], seed=0)
    escape = EscapeRecovery(1, EscapeConfig(distance=0.5, speed=0.15))
    escape.start(np.array([True]), sim.state.poses)
    for _ in range(60):
        command = escape.command(sim.state.poses, blocked=~controller.can_back_up(sim.state.poses, 0.05))
        if escape.done[0]:
            break
        assert not sim.step(command).contact[0]
    assert escape.done[0] and escape.blocked_behind[0] and not escape.timed_out[0]
    assert 0.0 < start[0] - sim.state.poses[0, 0] < 0.25


def test_an_escape_keeping_its_state_in_a_larger_record_runs_as_its_own_does():
    holder = np.zeros(3, np.dtype([("own", np.float64), ("escape", ESCAPE_STATE)], align=True))
    holder["own"] = 7.0
    config = EscapeConfig(distance=0.2, speed=0.1)
    kept, alone = EscapeRecovery(3, config, state=holder["escape"]), EscapeRecovery(3, config)
    poses = np.zeros((3, 3))
    for recovery in (kept, alone):
        recovery.start(np.array([True, False, True]), poses)
    covered, behind = np.zeros(3, bool), np.zeros(3, bool)
    for tick in range(6):
        poses[:, 0] -= 0.05 * np.array([1.0, 0.0, 0.5])
        blocked = np.array([False, False, tick == 4])
        np.testing.assert_array_equal(kept.command(poses, blocked), alone.command(poses, blocked))
        np.testing.assert_array_equal(kept.status(), alone.status())
        for name in ESCAPE_STATE.names:
            np.testing.assert_array_equal(holder["escape"][name], getattr(alone, name), err_msg=name)
        covered |= alone.done & ~alone.blocked_behind
        behind |= alone.blocked_behind
    assert covered.tolist() == [True, False, False] and behind.tolist() == [False, False, True]
    assert (holder["own"] == 7.0).all()
    with pytest.raises(ConfigError, match="state"):
        EscapeRecovery(3, config, state=np.zeros(3, holder.dtype))
