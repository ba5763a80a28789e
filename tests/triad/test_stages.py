"""The tick as stages, state in and state out: one setup serves many laps, a step leaves its input state alone."""

import numpy as np
import pytest

from lad.agents.help_policy import HelpPolicy
from lad.agents.observation import Hands
from lad.control.arbitration import Steering
from lad.core.errors import InputError
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, SeatInput, Triad, TriadConfig
from lad.triad.seats import SeatedAssistants, assistant_groups, group_seats, make_assistant
from lad.triad.stages import step
from lad.triad.state import start_lap_state
from lad.world.catalogue import get_course

SHORT_TRACK = (4, 8, 9)
SEATS = (Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="always")),)


@pytest.fixture(scope="module")
def triad():
    return Triad(get_course("test"), get_spec("arta"), SEATS, TriadConfig(max_lap_time=6.0))


def _fresh_state(triad, seed):
    groups, keys = assistant_groups(SEATS, {}, lambda seat: make_assistant(seat, None))
    seats = group_seats(SEATS, triad.disabilities, SeatedAssistants(groups, keys))
    return start_lap_state(triad.setup, seats, SHORT_TRACK, seed=seed)


def test_one_setup_serves_two_laps_stepped_side_by_side(triad):
    alone = {seed: triad.run_lap(SHORT_TRACK, seed=seed) for seed in (0, 1)}
    states = {seed: _fresh_state(triad, seed) for seed in (0, 1)}
    poses = {0: [], 1: []}
    while not all(state.progress.done for state in states.values()):
        for seed, state in states.items():  # the two laps' ticks interleaved
            if not state.progress.done:
                states[seed], tick = step(triad.setup, state)
                poses[seed].append(tick.values["pose"])
    for seed in (0, 1):
        np.testing.assert_array_equal(np.stack(poses[seed]), alone[seed].pose)
    assert not np.array_equal(alone[0].pose, alone[1].pose)


def test_a_step_returns_a_new_state_and_leaves_the_one_it_was_given(triad):
    state = _fresh_state(triad, 0)
    for _ in range(5):
        state, _ = step(triad.setup, state)
    before = {"poses": state.sim.poses.copy(), "velocities": state.sim.velocities.copy(),
              "scan": state.sensed.scan.copy(), "gaze": state.gaze.yaw.copy(), "held": state.help_held.copy(),
              "goal": state.progress.goal.copy(), "active": state.progress.active.copy()}
    after, tick = step(triad.setup, state)
    assert after.progress.ticks == state.progress.ticks + 1 == tick.index + 1
    np.testing.assert_array_equal(state.sim.poses, before["poses"])
    np.testing.assert_array_equal(state.sim.velocities, before["velocities"])
    np.testing.assert_array_equal(state.sensed.scan, before["scan"])
    np.testing.assert_array_equal(state.gaze.yaw, before["gaze"])
    np.testing.assert_array_equal(state.help_held, before["held"])
    np.testing.assert_array_equal(state.progress.goal, before["goal"])
    np.testing.assert_array_equal(state.progress.active, before["active"])
    assert not np.array_equal(after.sim.poses, state.sim.poses)  # (it drove on)


def test_a_finished_lap_takes_no_step(triad):
    state = _fresh_state(triad, 0)
    while not state.progress.done:
        state, _ = step(triad.setup, state)
    with pytest.raises(InputError):
        step(triad.setup, state)


def test_hands_reach_the_stages_the_thesis_puts_them_in(triad):
    state = _fresh_state(triad, 0)
    hands = Hands(driver=np.array([True]), driver_stick=np.array([[0.4, 0.3]]), assistant=np.array([True]),
                  assistant_stick=np.array([[0.9, -0.7]]), stop=np.array([True]))
    _, tick = step(triad.setup, state, hands)
    v = tick.values
    np.testing.assert_array_equal(v["intended"][0], [0.4, 0.3])
    assert v["steering"][0] == Steering.ASSISTANT and v["arbitrated"][0, 1] == -0.7
    np.testing.assert_array_equal(v["command"][0], [0.0, 0.0])


def test_a_person_seated_at_the_assistants_seat():
    course, spec = get_course("test"), get_spec("arta")
    seat = Seat(assistant="person", help_policy=HelpPolicy(kind="always"))
    lap = Triad(course, spec, [seat], TriadConfig(max_lap_time=5.0)).start_lap(SHORT_TRACK, seed=0)
    v = lap.step({0: SeatInput(assistant=[0.9, -0.6])}).values
    assert v["steering"][0] == Steering.ASSISTANT and v["arbitrated"][0, 1] == -0.6
    v = lap.step().values  # no stick given: the driver's own passes, and the driver steered
    assert v["help"][0] and v["steering"][0] == Steering.DRIVER
    np.testing.assert_array_equal(v["arbitrated"][0], v["executed"][0])
    assert lap.trace().assistants == ("person",)


def test_a_tick_later_the_progress_differs_in_its_tick_count_only(triad):
    state = _fresh_state(triad, 0)
    progress = state.progress._replace(reached=3, over=True, finish=np.array([12.5]))
    ticked = progress.ticked()
    assert type(ticked) is type(progress)
    for name in progress._fields:
        expected = progress.ticks + 1 if name == "ticks" else getattr(progress, name)
        assert getattr(ticked, name) is expected or getattr(ticked, name) == expected, name
