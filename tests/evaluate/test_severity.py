"""Severity measurements: censored laps are counted at the cap, scale 0 is the optimal driver, the test course is
never used, and calibration reaches its ratio on a training course."""

from __future__ import annotations

import numpy as np
import pytest

from lad.agents.disabilities import get_character, get_disability
from lad.core.errors import InputError
from lad.evaluate.severity import measure_severity, optimal_lap_times, summarise_severity
from lad.evaluate.severity_calibration import calibrate

SHORT = {"train-office": [2]}  # the shortest training track (about 235 s for the optimal driver)


def test_laps_still_running_at_the_cap_are_counted_at_the_cap_not_dropped():
    # Optimal times of 10 s put the cap (2 ×) at 20 s, long before any lap of this track can end.
    optimal = {("train-office", 2): np.array([10.0, 12.0])}
    laps = measure_severity(get_disability("driver-1"), ["train-office"], 2, seed=0, tracks=SHORT, cap_factor=2.0,
                            optimal_times=optimal, workers=1)
    assert [(lap.chair, lap.censored, lap.cap, lap.lap_time) for lap in laps] == [(0, True, 22.0, 22.0),
                                                                                 (1, True, 22.0, 22.0)]
    assert [lap.ratio for lap in laps] == [2.2, 22.0 / 12.0]
    overall = summarise_severity(laps)[-1]
    assert (overall["course"], overall["n"], overall["censored"]) == ("all", 2, 2)
    assert overall["ratio"]["mean"] == pytest.approx((2.2 + 22.0 / 12.0) / 2)


def test_scale_zero_drives_the_optimal_drivers_laps_exactly():
    optimal = optimal_lap_times(["train-office"], 1, seed=3, tracks=SHORT, workers=1)
    laps = measure_severity(get_character("driver-5").scaled(0.0), ["train-office"], 1, seed=3, tracks=SHORT,
                            optimal_times=optimal, workers=1)
    assert [(lap.ratio, lap.censored, lap.interventions) for lap in laps] == [(1.0, False, 0)]


def test_the_test_course_and_unknown_tracks_are_refused():
    with pytest.raises(InputError, match="never measured on the test course"):
        measure_severity(get_disability("driver-1"), ["test"], 1)
    with pytest.raises(InputError, match="track"):
        measure_severity(get_disability("driver-1"), ["train-office"], 1, tracks={"train-office": [7]})


@pytest.mark.slow
def test_calibration_reaches_its_ratio_within_ten_percent_on_a_training_course():
    target = 1.8
    result = calibrate(get_character("driver-1"), target, ["train-office"], 1, seed=1, tracks=SHORT,
                       tolerance=0.05, max_evaluations=8, workers=1)
    # measured afresh (optimal laps included) with the calibrated disability the search returns
    again = measure_severity(result.disability, ["train-office"], 1, seed=1, tracks=SHORT, workers=1)
    ratio = summarise_severity(again)[-1]["ratio"]["mean"]
    assert abs(ratio - target) <= 0.1 * target, (result.search, ratio)
    assert ratio == pytest.approx(result.search.ratio)
