"""The overseer's takeover rule: it fires on a model that steers the wrong way, never on one that copies the
demonstrator, and while the demonstrator leads the chair follows the demonstrator's whole stick."""

import numpy as np
import pytest

from lad.agents.assistant import SimulatedAssistant
from lad.agents.help_policy import HelpPolicy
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


def _lap(model, seed=1):
    overseer = Overseer(model, SimulatedAssistant())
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
