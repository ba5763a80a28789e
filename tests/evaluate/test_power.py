"""The power line of the assistive tables: the minimum detectable effect of the one-sided Welch test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from lad.evaluate.campaign.experiments.stats import detectable_improvement, minimum_detectable_effect, welch_less


def test_for_large_samples_it_is_the_normal_approximation():
    se = math.sqrt(1.5**2 / 4000 + 0.5**2 / 3000)
    expected = (scipy_stats.norm.ppf(0.95) + scipy_stats.norm.ppf(0.8)) * se  # 2.487 standard errors
    assert minimum_detectable_effect(1.5, 4000, 0.5, 3000) == pytest.approx(expected, rel=2e-3)


@pytest.mark.parametrize(("std_control", "n_control", "std_treated", "n_treated"),
                         [(20.0, 10, 12.0, 10), (1.0, 5, 1.0, 5), (0.3, 12, 0.9, 8)])
def test_a_true_improvement_of_that_size_is_found_four_times_in_five(std_control, n_control, std_treated,
                                                                     n_treated):
    """Simulate the experiment many times with the true difference set to the MDE: Welch's one-sided test
    must reject at 0.05 in 80 % of them (3 binomial standard errors of 6,000 draws: ±1.5 %)."""
    shift = minimum_detectable_effect(std_control, n_control, std_treated, n_treated)
    rng = np.random.default_rng(7)
    draws = 6000
    control = rng.normal(100.0, std_control, (draws, n_control))
    treated = rng.normal(100.0 - shift, std_treated, (draws, n_treated))
    p = scipy_stats.ttest_ind(treated, control, axis=1, equal_var=False, alternative="less").pvalue
    assert np.mean(p < 0.05) == pytest.approx(0.8, abs=0.015)
    # and a smaller true improvement is found less often: the MDE is the smallest one with 80 % power
    treated_small = rng.normal(100.0 - 0.8 * shift, std_treated, (draws, n_treated))
    p_small = scipy_stats.ttest_ind(treated_small, control, axis=1, equal_var=False, alternative="less").pvalue
    assert np.mean(p_small < 0.05) < 0.75


def test_more_laps_detect_smaller_improvements_and_too_few_detect_none():
    assert minimum_detectable_effect(10.0, 20, 10.0, 20) < minimum_detectable_effect(10.0, 10, 10.0, 10)
    assert math.isnan(minimum_detectable_effect(10.0, 1, 10.0, 10))
    assert minimum_detectable_effect(0.0, 5, 0.0, 5) == 0.0 and welch_less([3] * 5, [2.9] * 5) == 0.0


def test_from_samples_it_uses_their_finite_values_and_sample_std():
    control, treated = [10.0, 12.0, 11.0, None, 13.0], [9.0, 8.0, float("nan"), 10.0, 7.5]
    a, b = np.array([10.0, 12.0, 11.0, 13.0]), np.array([9.0, 8.0, 10.0, 7.5])
    assert detectable_improvement(control, treated) == pytest.approx(
        minimum_detectable_effect(a.std(ddof=1), 4, b.std(ddof=1), 4))
