"""Statistics behind every table of a campaign report: mean, std, a 95 % t interval, Welch's t-test and a
bootstrap interval of a difference of means. Non-finite values (laps that did not finish) are left out and the
n that remains is what every table states."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats as scipy_stats


def finite(values) -> np.ndarray:
    """The finite values of ``values`` (``None`` counts as missing) as float64."""
    array = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    return array[np.isfinite(array)]


@dataclass(frozen=True)
class Estimate:
    """Mean, sample std (ddof 1), the 95 % t interval of the mean, and n; ``nan`` fields when n is too small."""

    mean: float
    std: float
    low: float
    high: float
    n: int


def estimate(values, confidence: float = 0.95) -> Estimate:
    """Mean (std) and the ``confidence`` t interval of the mean of the finite ``values``."""
    x = finite(values)
    n = len(x)
    if n == 0:
        return Estimate(math.nan, math.nan, math.nan, math.nan, 0)
    mean = float(x.mean())
    if n == 1:
        return Estimate(mean, 0.0, mean, mean, 1)
    std = float(x.std(ddof=1))
    half = float(scipy_stats.t.ppf(0.5 + confidence / 2, n - 1)) * std / math.sqrt(n)
    return Estimate(mean, std, mean - half, mean + half, n)


@dataclass(frozen=True)
class Comparison:
    """Is ``treated`` lower than ``control``? (every assistive metric is better when lower)

    Attributes:
        difference: mean(treated) − mean(control).
        p_value: one-sided Welch t-test p for ``treated < control`` (``nan`` if either side has n < 2 and
            the means cannot be told apart).
        low, high: 95 % bootstrap interval of the difference.
        n_control, n_treated: finite values on each side.
    """

    difference: float
    p_value: float
    low: float
    high: float
    n_control: int
    n_treated: int

    def significant(self, alpha: float = 0.05) -> bool:
        """Whether the improvement (treated lower) is significant at ``alpha``."""
        return bool(self.p_value == self.p_value and self.p_value < alpha)


def welch_less(control, treated) -> float:
    """One-sided Welch t-test p-value for mean(treated) < mean(control).

    Degenerate cases are decided exactly: two constant samples are different (p 0 or 1) or equal (p 1).
    """
    a, b = finite(control), finite(treated)
    if len(a) < 2 or len(b) < 2:
        return math.nan
    if a.std() == 0 and b.std() == 0:
        return 0.0 if b.mean() < a.mean() else 1.0
    with warnings.catch_warnings():  # nearly equal samples: scipy warns of precision loss; p is still defined
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(scipy_stats.ttest_ind(b, a, equal_var=False, alternative="less").pvalue)


def compare(control, treated, *, seed: int = 0, resamples: int = 4000) -> Comparison:
    """Welch's test and a percentile bootstrap interval (seeded: the same inputs give the same interval)."""
    a, b = finite(control), finite(treated)
    if len(a) == 0 or len(b) == 0:
        return Comparison(math.nan, math.nan, math.nan, math.nan, len(a), len(b))
    rng = np.random.default_rng(seed)
    boot = (rng.choice(b, (resamples, len(b))).mean(axis=1) - rng.choice(a, (resamples, len(a))).mean(axis=1))
    low, high = np.percentile(boot, [2.5, 97.5])
    return Comparison(float(b.mean() - a.mean()), welch_less(a, b), float(low), float(high), len(a), len(b))
