"""The triadic loop: determinism, the trace's contents, and the lap bookkeeping."""

import numpy as np
import pytest

from lad.agents.help_policy import HelpPolicy
from lad.control.arbitration import Steering
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.triad.trace import TICK_FIELDS, Trace
from lad.world.catalogue import get_course

SHORT_TRACK = (4, 8, 9)  # test course: three goals down the west side


@pytest.fixture(scope="module")
def course():
    return get_course("test")


@pytest.fixture(scope="module")
def trace(course):
    seats = [Seat(), Seat(driver="driver-3"),
             Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="always"))]
    return Triad(course, get_spec("arta"), seats, TriadConfig(max_lap_time=200.0)).run_lap(SHORT_TRACK, seed=4)


def test_same_seed_same_trace_bit_for_bit(course, trace):
    seats = [Seat(), Seat(driver="driver-3"),
             Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="always"))]
    again = Triad(course, get_spec("arta"), seats, TriadConfig(max_lap_time=200.0)).run_lap(SHORT_TRACK, seed=4)
    assert again.n_ticks == trace.n_ticks
    for name in TICK_FIELDS:
        np.testing.assert_array_equal(getattr(again, name), getattr(trace, name), err_msg=name)
    np.testing.assert_array_equal(again.finish_time, trace.finish_time)


def test_every_lap_finishes_and_visits_the_track_in_order(trace):
    assert np.isfinite(trace.finish_time).all()
    for b in range(trace.batch_size):
        goals = trace.goal[trace.lap_ticks(b), b]
        order = [g for i, g in enumerate(goals) if i == 0 or g != goals[i - 1]]
        assert order == list(SHORT_TRACK[1:])
        last = np.flatnonzero(trace.lap_ticks(b))[-1]
        assert trace.time[last] == pytest.approx(trace.finish_time[b])


def test_trace_records_who_steered(trace):
    optimal, disabled, assisted = range(3)
    assert (trace.steering[:, optimal] == Steering.DRIVER).all()
    assert not trace.help[:, disabled].any()
    active = trace.lap_ticks(assisted)
    assert trace.help[active, assisted].all()
    assert (trace.steering[active, assisted] == Steering.ASSISTANT).all()
    # Ask-for-help: the driver's linear stick, the assistant's angular one.
    np.testing.assert_allclose(trace.arbitrated[active, assisted, 0], trace.executed[active, assisted, 0])
    np.testing.assert_allclose(trace.arbitrated[active, assisted, 1], trace.assistant[active, assisted, 0])


def test_the_simulated_assistant_is_the_intended_command(trace):
    assisted = 2
    active = trace.lap_ticks(assisted)
    np.testing.assert_array_equal(trace.assistant[active, assisted, 0], trace.intended[active, assisted, 1])


def test_the_disability_changes_the_executed_command_only_for_disabled_drivers(trace):
    optimal, disabled = 0, 1
    np.testing.assert_array_equal(trace.executed[:, optimal], trace.intended[:, optimal])
    active = trace.lap_ticks(disabled)
    assert np.abs(trace.executed[active, disabled] - trace.intended[active, disabled]).max() > 0.1


def test_trace_round_trips_through_npz(trace, tmp_path):
    path = trace.save(tmp_path / "lap.npz")
    loaded = Trace.load(path)
    assert loaded.track == trace.track and loaded.drivers == trace.drivers
    for name in TICK_FIELDS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(trace, name))
    assert len(loaded.plans) == len(trace.plans)
    np.testing.assert_array_equal(loaded.plans[-1].path, trace.plans[-1].path)


def test_bad_track_is_rejected(course):
    triad = Triad(course, get_spec("arta"), [Seat()])
    with pytest.raises(ValueError, match="track"):
        triad.run_lap((1, 999), seed=0)
