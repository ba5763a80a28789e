"""The overseer's takeover rule: it fires on a model that steers the wrong way while the driver pushes the other
way, never on one that copies the demonstrator, nor where the driver's stick sides with the model; while the
demonstrator leads the chair follows the demonstrator's whole stick."""

import numpy as np
import pytest

from lad.agents.assistant import SimulatedAssistant
from lad.agents.help_policy import HelpPolicy
from lad.agents.observation import AssistantObservation, RobotObservation
from lad.control.arbitration import ArbitrationConfig, Steering
from lad.core.errors import ConfigError
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.triad.overseer import Overseer, TakeoverRule
from lad.world.catalogue import get_course

SHORT_TRACK = (4, 8, 9)


class _Mirror:
    """A model that steers the wrong way: the simulated assistant's angular command, negated."""

    name = "mirror"

    def reset(self, batch_size, rng):
        pass

    def act(self, observation):
        return -observation.intended[:, 1]


class _Copy:
    """A model that copies the simulated assistant exactly."""

    name = "copy"

    def reset(self, batch_size, rng):
        pass

    def act(self, observation):
        return observation.intended[:, 1].copy()


def _lap(model, seed=1, demonstrator=None, rule=None):
    overseer = Overseer(model, demonstrator or SimulatedAssistant(), rule or TakeoverRule())
    seat = Seat(driver="driver-1", assistant=overseer, help_policy=HelpPolicy(kind="always"))
    triad = Triad(get_course("test"), get_spec("arta"), [seat, seat],
                  TriadConfig(arbitration=ArbitrationConfig(mode="takeover"), max_lap_time=40.0))
    return triad.run_lap(SHORT_TRACK, seed=seed), overseer


def test_the_rule_fires_on_a_model_that_steers_the_wrong_way():
    trace, overseer = _lap(_Mirror())
    log = overseer.takeover_log()
    assert log.shape == (trace.time.shape[0], 2)  # one row per tick, in step with the trace
    assert log.any(axis=0).all()  # every wheelchair was taken over
    # While taken over, the chair follows the demonstrator (the intended stick) on both axes.
    taken = log & trace.arrays["active"]
    np.testing.assert_allclose(trace.arrays["arbitrated"][taken], trace.arrays["intended"][taken])
    assert (trace.arrays["steering"][taken] == Steering.ASSISTANT).all()


def test_the_rule_never_fires_on_a_model_that_copies_the_demonstrator():
    trace, overseer = _lap(_Copy())
    assert not overseer.takeover_log().any()
    # The model leads: its angular with the driver's own linear stick (what ask-for-help gives).
    active = trace.arrays["active"]
    np.testing.assert_allclose(trace.arrays["arbitrated"][active][:, 0], trace.arrays["executed"][active][:, 0])


def test_hold_and_release_in_ticks():
    rule = TakeoverRule(threshold=0.4, hold=1.0, release=0.5, dt=0.1)
    taken, timer = np.zeros(1, bool), np.zeros(1)
    for _ in range(9):  # 0.9 s of disagreement: not yet
        taken, timer = rule.step(np.ones(1, bool), taken, timer)
    assert not taken[0]
    taken, timer = rule.step(np.ones(1, bool), taken, timer)  # 1.0 s
    assert taken[0]
    taken, timer = rule.step(np.zeros(1, bool), taken, timer)  # one agreeing tick, then a disagreement again
    taken, timer = rule.step(np.ones(1, bool), taken, timer)
    for _ in range(4):
        taken, timer = rule.step(np.zeros(1, bool), taken, timer)
    assert taken[0]
    taken, timer = rule.step(np.zeros(1, bool), taken, timer)  # 0.5 s of agreement: handed back
    assert not taken[0]


def test_rule_settings_are_checked():
    with pytest.raises(ConfigError, match="threshold"):
        TakeoverRule(threshold=0.0)
    with pytest.raises(ConfigError, match="hold"):
        TakeoverRule(hold=-1.0)


_ASKS_DRIVER = TakeoverRule(driver_margin=0.1)  # the rule that asks the driver's stick to agree


class _Fixed:
    """An assistant steering a fixed angular command for every wheelchair."""

    def __init__(self, angular):
        self.angular, self.name = angular, f"fixed {angular}"

    def reset(self, batch_size, rng):
        pass

    def act(self, observation):
        return np.full(len(observation.driver), self.angular)


def _observation(stick_angular):
    """One tick's observation of a single wheelchair whose driver's stick is ``[0.5, stick_angular]``."""
    robot = RobotObservation(time=0.0, poses=np.zeros((1, 3)), velocities=np.zeros((1, 2)),
                             scans=np.full((1, 720), np.inf), contact=np.zeros(1, bool))
    return AssistantObservation(robot=robot, driver=np.array([[0.5, stick_angular]]), help=np.ones(1, bool))


def _leads(overseer, sticks):
    """Who leads after each tick, the driver's angular stick given per tick."""
    leads = []
    for stick in sticks:
        overseer.command(_observation(stick))
        leads.append(bool(overseer.takeover[0]))
    return leads


def test_the_driver_stick_decides_whether_the_demonstrator_takes_over():
    # The model turns right (-0.6), the demonstrator left (+0.6). The driver pushes left, its stick distorted:
    # the demonstrator takes over after the hold's 10 ticks (1 s).
    overseer = Overseer(_Fixed(-0.6), _Fixed(0.6), _ASKS_DRIVER)
    leads = _leads(overseer, [0.3, 0.1, 0.45, 0.2, 0.35, 0.25, 0.4, 0.15, 0.3, 0.3, 0.3])
    assert not any(leads[:9]) and leads[9]
    # The same disagreement with the driver's stick on the model's side: no takeover, however long.
    overseer = Overseer(_Fixed(-0.6), _Fixed(0.6), _ASKS_DRIVER)
    assert not any(_leads(overseer, [-0.5] * 50))
    # A stick between the two, nearer the demonstrator by less than the margin (0.1), does not vote either.
    overseer = Overseer(_Fixed(-0.6), _Fixed(0.6), _ASKS_DRIVER)
    assert not any(_leads(overseer, [0.04] * 50))  # |−0.6 − 0.04| − |0.6 − 0.04| = 0.08
    # Without the driver's stick consulted (a person judging by themselves) the same disagreement takes over.
    overseer = Overseer(_Fixed(-0.6), _Fixed(0.6), TakeoverRule(driver_margin=None))
    assert _leads(overseer, [-0.5] * 11)[-1]


def test_the_demonstrator_hands_back_once_the_driver_sides_with_the_model():
    overseer = Overseer(_Fixed(-0.6), _Fixed(0.6), _ASKS_DRIVER)
    assert _leads(overseer, [0.5] * 10)[-1]
    # The driver now steers with the model: the preference's mean over the last second falls below the margin
    # within a few ticks, and the demonstrator hands back 1 s (the release) after that.
    leads = _leads(overseer, [-0.5] * 20)
    assert leads[0] and not leads[-1]
    assert leads.index(False) <= 16


def test_the_rule_stays_out_when_the_driver_sides_with_the_model_on_a_lap():
    # A demonstrator that steers the wrong way (the intended angular, negated) watching a model that copies the
    # driver's intent: they disagree in every bend, but the driver's stick is with the model.
    trace, overseer = _lap(_Copy(), demonstrator=_Mirror(), rule=_ASKS_DRIVER)
    active = trace.arrays["active"]
    disagree = np.abs(2 * trace.arrays["intended"][..., 1]) > 0.4
    assert (disagree & active).sum() > 20  # they did disagree, for more than the hold
    assert not overseer.takeover_log().any()


def test_driver_margin_is_checked_and_a_person_judges_by_themselves():
    with pytest.raises(ConfigError, match="driver_margin"):
        TakeoverRule(driver_margin=-0.1)
    with pytest.raises(ConfigError, match="driver_margin"):
        TakeoverRule(driver_margin=float("nan"))
    assert TakeoverRule.for_person().driver_margin is None
    assert TakeoverRule().driver_margin is None
