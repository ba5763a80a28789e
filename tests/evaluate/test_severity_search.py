"""The amplitude-scale search of ``lad disability calibrate`` on measurements whose answer is known."""

from __future__ import annotations

import math

import pytest

from lad.core.errors import ConfigError
from lad.evaluate.severity import SeverityError
from lad.evaluate.severity_calibration import search_scale


def counting(measure):
    calls = []

    def wrapped(scale: float) -> float:
        calls.append(scale)
        return measure(scale)

    return wrapped, calls


@pytest.mark.parametrize("initial", [0.05, 0.4, 1.0, 3.0])
@pytest.mark.parametrize("target", [1.3, 2.0, 3.5])
def test_the_search_reaches_the_target_of_a_rising_measurement(initial, target):
    measure, calls = counting(lambda s: 1.0 + 0.9 * s ** 1.7 + 0.1 * s)
    result = search_scale(measure, target, initial=initial, tolerance=0.01, max_evaluations=12)
    assert result.converged and abs(result.ratio - target) <= 0.01 * target
    assert result.ratio == pytest.approx(1.0 + 0.9 * result.scale ** 1.7 + 0.1 * result.scale)
    assert [s.scale for s in result.steps] == calls and len(calls) <= 12
    assert calls[0] == initial


def test_a_measurement_that_jumps_past_the_target_returns_the_closest_scale():
    steps = lambda s: 1.5 if s < 0.7 else 2.6  # noqa: E731  (a measurement with a step, as few laps can be)
    result = search_scale(steps, 2.0, initial=1.0, tolerance=0.02, max_evaluations=30)
    assert not result.converged and result.ratio == 1.5  # the closer of the two values there are
    assert all(abs(s.scale - 0.7) < 0.01 for s in result.steps[-2:])  # the bracket closed on the jump
    assert len(result.steps) < 30


def test_out_of_reach_says_the_range_reached_and_bad_targets_are_refused():
    with pytest.raises(SeverityError, match=r"out of reach: scales 1–8 reached ratios 1\.05–1\.4"):
        search_scale(lambda s: min(1.0 + 0.05 * s, 1.4), 3.0, initial=1.0, max_scale=8.0)
    for bad in (1.0, 0.5, math.nan):
        with pytest.raises(ConfigError, match="ratio > 1"):
            search_scale(lambda s: 2.0, bad)


def test_the_evaluations_run_out_with_the_closest_so_far():
    measure, calls = counting(lambda s: 1.0 + s)
    result = search_scale(measure, 9.0, initial=0.01, max_evaluations=3, tolerance=0.001)
    assert len(calls) == 3 and not result.converged and result.scale == 0.04
