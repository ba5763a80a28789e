"""Arbitration between driver and assistant: the semantics of each mode, who steered, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from lad.control.arbitration import (
    ArbitrationConfig,
    ArbitrationMode,
    Steering,
    arbitrate,
    ask_for_help,
    blend,
    takeover,
)
from lad.core.errors import ConfigError, InputError

DRIVER = np.array([[0.8, 0.3], [0.6, -0.2], [-0.4, 0.9]])
ASSISTANT = np.array([[0.5, -0.6], [0.1, 0.7], [0.9, -0.1]])
HELP = np.array([False, True, True])


def batches():
    """(driver, assistant, help) batches of commands within the joystick square."""
    return st.integers(1, 6).flatmap(lambda b: st.tuples(
        arrays(np.float64, (b, 2), elements=st.floats(-1, 1)),
        arrays(np.float64, (b, 2), elements=st.floats(-1, 1)),
        arrays(np.bool_, (b,))))


def test_ask_for_help_takes_the_assistants_angular_and_keeps_the_drivers_linear():
    commands, steering = ask_for_help(DRIVER, ASSISTANT, HELP)
    np.testing.assert_array_equal(commands[:, 0], DRIVER[:, 0])  # the driver always keeps the speed
    np.testing.assert_array_equal(commands[:, 1], np.where(HELP, ASSISTANT[:, 1], DRIVER[:, 1]))
    assert steering.tolist() == [Steering.DRIVER, Steering.ASSISTANT, Steering.ASSISTANT]
    assert steering.dtype == np.int8


def test_takeover_hands_the_whole_command_to_the_assistant_while_help_is_on():
    commands, steering = takeover(DRIVER, ASSISTANT, HELP)
    np.testing.assert_array_equal(commands, np.where(HELP[:, None], ASSISTANT, DRIVER))
    assert steering.tolist() == [0, 1, 1]


def test_a_single_help_flag_applies_to_the_whole_batch():
    on, _ = takeover(DRIVER, ASSISTANT, True)
    off, steering = takeover(DRIVER, ASSISTANT, False)
    np.testing.assert_array_equal(on, ASSISTANT)
    np.testing.assert_array_equal(off, DRIVER)
    assert (steering == Steering.DRIVER).all()


def test_blend_weights_the_assistant_by_alpha_and_reports_who_steered():
    alpha = np.array([0.0, 0.25, 1.0])
    commands, steering = blend(DRIVER, ASSISTANT, alpha)
    np.testing.assert_allclose(commands, alpha[:, None] * ASSISTANT + (1 - alpha[:, None]) * DRIVER)
    assert steering.tolist() == [Steering.DRIVER, Steering.BLENDED, Steering.ASSISTANT]
    half, steering = blend(DRIVER, ASSISTANT, 0.5)  # one alpha for all
    np.testing.assert_allclose(half, 0.5 * (DRIVER + ASSISTANT))
    assert (steering == Steering.BLENDED).all()


def test_arbitrate_dispatches_on_the_configured_mode():
    for mode, expected in ((ArbitrationMode.ASK_FOR_HELP, ask_for_help(DRIVER, ASSISTANT, HELP)),
                           ("takeover", takeover(DRIVER, ASSISTANT, HELP))):
        got = arbitrate(DRIVER, ASSISTANT, HELP, ArbitrationConfig(mode=mode))
        np.testing.assert_array_equal(got[0], expected[0])
        np.testing.assert_array_equal(got[1], expected[1])
    blended, _ = arbitrate(DRIVER, ASSISTANT, HELP, ArbitrationConfig(mode="blend", blend_alpha=0.2))
    np.testing.assert_allclose(blended, 0.2 * ASSISTANT + 0.8 * DRIVER)  # blending ignores the help button
    per_tick, _ = arbitrate(DRIVER, ASSISTANT, HELP, ArbitrationConfig(mode="blend"), alpha=[1.0, 0.0, 0.5])
    np.testing.assert_allclose(per_tick, [ASSISTANT[0], DRIVER[1], 0.5 * (DRIVER[2] + ASSISTANT[2])])
    assert arbitrate(DRIVER, ASSISTANT, HELP)[1].tolist() == [0, 1, 1]  # ask for help by default


@settings(max_examples=100, deadline=None)
@given(batch=batches(), alpha=st.floats(0, 1))
def test_every_mode_stays_between_the_two_commands(batch, alpha):
    driver, assistant, help_on = batch
    low, high = np.minimum(driver, assistant), np.maximum(driver, assistant)
    for commands, _ in (ask_for_help(driver, assistant, help_on), takeover(driver, assistant, help_on),
                        blend(driver, assistant, alpha)):
        assert ((commands >= low - 1e-12) & (commands <= high + 1e-12)).all()
    commands, steering = ask_for_help(driver, assistant, help_on)
    np.testing.assert_array_equal(commands[:, 0], driver[:, 0])
    np.testing.assert_array_equal(steering, help_on.astype(np.int8))


def test_inputs_are_not_modified():
    driver, assistant, help_on = DRIVER.copy(), ASSISTANT.copy(), HELP.copy()
    for mode in ArbitrationMode:
        arbitrate(driver, assistant, help_on, ArbitrationConfig(mode=mode))
    np.testing.assert_array_equal(driver, DRIVER)
    np.testing.assert_array_equal(assistant, ASSISTANT)
    np.testing.assert_array_equal(help_on, HELP)


@pytest.mark.parametrize("call", [
    lambda: ask_for_help(DRIVER, ASSISTANT[:2], HELP),  # batch sizes differ
    lambda: ask_for_help(DRIVER[:, :1], ASSISTANT, HELP),  # not (B, 2)
    lambda: takeover(DRIVER, ASSISTANT, HELP[:2]),  # one help flag short
    lambda: ask_for_help(np.array([[np.nan, 0.0]]), ASSISTANT[:1], [True]),
    lambda: takeover(DRIVER, np.full((3, 2), np.inf), HELP),
    lambda: blend(DRIVER, ASSISTANT, 1.5),
    lambda: blend(DRIVER, ASSISTANT, [0.5, np.nan, 0.5]),
    lambda: arbitrate(DRIVER, ASSISTANT, HELP, ArbitrationConfig(mode="takeover"), alpha=0.5),
])
def test_bad_input_raises_an_input_error(call):
    with pytest.raises(InputError):
        call()


@pytest.mark.parametrize(("kwargs", "quoted"), [({"mode": "shared"}, "'shared'"),
                                                ({"blend_alpha": 1.2}, "1.2"),
                                                ({"blend_alpha": True}, "True")])
def test_config_rejects_bad_values_and_quotes_them(kwargs, quoted):
    with pytest.raises(ConfigError, match=quoted):
        ArbitrationConfig(**kwargs)
