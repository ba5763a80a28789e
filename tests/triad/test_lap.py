"""The steppable lap: run_lap is a loop over it, and people's inputs land where the thesis puts them."""


import numpy as np
import pytest

from lad.agents.help_policy import HelpPolicy
from lad.agents.instructor import InstructorConfig
from lad.control.arbitration import Steering
from lad.core.errors import ConfigError
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, SeatInput, Triad, TriadConfig
from lad.triad.trace import TICK_FIELDS
from lad.world.catalogue import get_course

SHORT_TRACK = (4, 8, 9)


@pytest.fixture(scope="module")
def course():
    return get_course("test")


@pytest.fixture(scope="module")
def spec():
    return get_spec("arta")


def _triad(course, spec, seat=None, **config):
    return Triad(course, spec, [seat or Seat()], TriadConfig(max_lap_time=config.pop("max_lap_time", 60.0), **config))


def test_run_lap_is_the_lap_stepped_without_people(course, spec):
    seats = [Seat(), Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="always"))]
    triad = Triad(course, spec, seats, TriadConfig(max_lap_time=20.0))
    whole = triad.run_lap(SHORT_TRACK, seed=2)
    seen = []
    lap = triad.start_lap(SHORT_TRACK, seed=2, sink=seen.append)
    while not lap.done:
        lap.step({})
    stepped = lap.trace()
    assert stepped.n_ticks == whole.n_ticks == len(seen)
    for name in TICK_FIELDS:
        np.testing.assert_array_equal(getattr(stepped, name), getattr(whole, name), err_msg=name)
    assert seen[-1].done and not any(t.done for t in seen[:-1])
    np.testing.assert_array_equal(seen[5].values["pose"], whole.pose[5])


def test_a_persons_stick_drives_the_wheelchair(course, spec):
    lap = _triad(course, spec).start_lap((8, 4), seed=0)  # goal 8 faces an open aisle
    start = lap.obs.poses[0].copy()
    for _ in range(20):
        tick = lap.step({0: SeatInput(driver=[0.6, 0.0])})
    np.testing.assert_array_equal(tick.values["intended"][0], [0.6, 0.0])
    np.testing.assert_array_equal(tick.values["executed"][0], [0.6, 0.0])  # no disability: the stick as it is
    heading = np.array([np.cos(start[2]), np.sin(start[2])])
    assert (lap.obs.poses[0, :2] - start[:2]) @ heading > 0.5  # [m] forward, along its heading


def test_a_persons_stick_goes_through_the_disability(course, spec):
    lap = _triad(course, spec, Seat(driver="driver-3")).start_lap(SHORT_TRACK, seed=0)
    gaps = []
    for _ in range(30):
        v = lap.step({0: SeatInput(driver=[0.5, 0.0])}).values
        np.testing.assert_array_equal(v["intended"][0], [0.5, 0.0])
        gaps.append(np.abs(v["executed"][0] - v["intended"][0]).max())
    assert max(gaps) > 0.05


def test_a_persons_assistant_steers_when_help_is_asked_for(course, spec):
    lap = _triad(course, spec).start_lap(SHORT_TRACK, seed=0)
    v = lap.step({0: SeatInput(driver=[0.4, 0.3], assistant=[0.9, -0.7], help=True)}).values
    assert v["help"][0] and v["steering"][0] == Steering.ASSISTANT
    np.testing.assert_array_equal(v["arbitrated"][0], [0.4, -0.7])  # the driver's linear, the assistant's angular
    v = lap.step({0: SeatInput(driver=[0.4, 0.3], assistant=[0.9, -0.7], help=False)}).values
    assert v["steering"][0] == Steering.DRIVER
    np.testing.assert_array_equal(v["arbitrated"][0], [0.4, 0.3])


def test_takeover_gives_the_assistant_both_axes_and_assistance_off_gives_none(course, spec):
    lap = _triad(course, spec).start_lap(SHORT_TRACK, seed=0)
    v = lap.step({0: SeatInput(driver=[0.4, 0.3], assistant=[0.2, -0.5], takeover=True)}).values
    assert v["help"][0] and v["steering"][0] == Steering.ASSISTANT
    np.testing.assert_array_equal(v["arbitrated"][0], [0.2, -0.5])
    v = lap.step({0: SeatInput(driver=[0.4, 0.3], assistant=[0.2, -0.5], takeover=True, help=True,
                                   assistance=False)}).values
    assert not v["help"][0] and v["steering"][0] == Steering.DRIVER
    np.testing.assert_array_equal(v["arbitrated"][0], [0.4, 0.3])


def test_stop_commands_rest(course, spec):
    lap = _triad(course, spec).start_lap((8, 4), seed=0)
    for _ in range(10):
        lap.step({0: SeatInput(driver=[1.0, 0.0])})
    v = lap.step({0: SeatInput(driver=[1.0, 0.0], stop=True)}).values
    np.testing.assert_array_equal(v["command"][0], [0.0, 0.0])
    assert v["velocity"][0, 0] > 0.1  # it was moving; the dynamics brake it from here


def test_who_sits_in_a_seat_changes_while_driving(course, spec):
    triad = _triad(course, spec, Seat(assistant="simulated", help_policy=HelpPolicy(kind="never")))
    lap = triad.start_lap(SHORT_TRACK, seed=0)
    for _ in range(10):
        v = lap.step().values
        np.testing.assert_array_equal(v["executed"], v["intended"])
    lap.set_seat(0, Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="always")))
    gaps, helped = [], []
    for _ in range(20):
        v = lap.step().values
        gaps.append(np.abs(v["executed"] - v["intended"]).max())
        helped.append(v["steering"][0] == Steering.ASSISTANT)
    assert max(gaps) > 0.05 and all(helped)
    assert lap.trace().drivers == ("driver-3",)


def test_reaching_a_goal_restarts_the_instructors_patience(course, spec):
    # An instructor who finds everyone stuck (nobody drives 50 m within 2 s) steps in as soon as a wheelchair
    # has been watched for longer than the patience: after every placement, and after every goal reached.
    config = InstructorConfig(patience=2.0, check_period=1.0, min_progress=50.0)
    lap = _triad(course, spec, max_lap_time=120.0, instructor=config).start_lap(SHORT_TRACK, seed=3)
    events = []
    while not lap.done:
        tick = lap.step()
        events += [("goal", tick.index)] * len(tick.reached)
        events += [("moved", tick.index)] * int(tick.values["intervention"][0])
    goals = [t for kind, t in events if kind == "goal"]
    assert len(goals) == len(SHORT_TRACK) - 1
    first_goal = goals[0]
    next_move = next(t for kind, t in events if kind == "moved" and t > first_goal)
    assert next_move - first_goal > config.patience / lap.dt  # not before the patience has run out again


def test_an_endless_lap_drives_on_to_random_goals(course, spec):
    lap = _triad(course, spec).start_lap((4, 8), seed=1, endless=True, keep_trace=False)
    goals = set()
    for _ in range(1500):
        tick = lap.step()
        goals.update(g for _, g in tick.reached)
        assert not tick.done
        if len(goals) >= 2:
            break
    assert 8 in goals and len(goals) >= 2
    assert lap.goals[0] in course.goals and lap.goals[0] != 0


def test_seat_inputs_are_validated():
    for bad in ([np.nan, 0.0], [0.0, 1.5], [1.0]):
        with pytest.raises(ConfigError):
            SeatInput(driver=bad)
    with pytest.raises(ConfigError):
        SeatInput(assistant=[np.inf, 0.0])
