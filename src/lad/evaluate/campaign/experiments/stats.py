"""Statistics behind every table of a campaign report: mean, std, a 95 % t interval, Welch's t-test, a
bootstrap interval of a difference of means, and the power line: the smallest improvement Welch's test detects.
Non-finite values are left out and the n that remains is what every table states (the assistive tables give
an unfinished lap its lap-time cap, a censored value, so that it is counted rather than dropped).

scipy's ``stats`` and ``optimize`` are imported where they are used: importing the campaign package registers
every experiment, and a campaign's workers, which never write a report, need not load them (seconds each)."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np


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
    from scipy import stats as scipy_stats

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
    from scipy import stats as scipy_stats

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


def welch_df(std_control: float, n_control: int, std_treated: float, n_treated: int) -> float:
    """The Welch–Satterthwaite degrees of freedom of the difference of two means (``nan`` if both spreads are 0)."""
    a, b = std_control**2 / n_control, std_treated**2 / n_treated
    if a + b == 0:
        return math.nan
    return (a + b) ** 2 / (a**2 / (n_control - 1) + b**2 / (n_treated - 1))


def minimum_detectable_effect(std_control: float, n_control: int, std_treated: float, n_treated: int, *,
                              alpha: float = 0.05, power: float = 0.8) -> float:
    """The smallest true improvement (``mean(control) − mean(treated)``, in the metric's units) that the
    one-sided Welch t-test of :func:`welch_less` finds at p < ``alpha`` with probability ``power``, for samples
    of these sizes and standard deviations: the power line of an assistive table.

    It solves ``P(T < −t_{1−alpha, df}) = power`` for the shift, with ``T`` noncentral t of the Welch–Satterthwaite
    ``df`` and noncentrality ``shift / se``, ``se = sqrt(s_c² / n_c + s_t² / n_t)``. For large n it tends to the
    normal approximation ``(z_{1−alpha} + z_{power}) · se`` (1.645 + 0.842 = 2.487 standard errors at the
    defaults); for n = 5 + 5 laps it is about 2.73 standard errors.

    Returns ``nan`` if either side has fewer than 2 values, and 0 if both spreads are 0 (the test then tells
    any difference apart, see :func:`welch_less`).

    Example:
        >>> round(minimum_detectable_effect(10.0, 10, 10.0, 10), 2)   # s = 10 s, 10 laps each: about 11.5 s
        11.56
    """
    if n_control < 2 or n_treated < 2 or not (math.isfinite(std_control) and math.isfinite(std_treated)):
        return math.nan
    se = math.sqrt(std_control**2 / n_control + std_treated**2 / n_treated)
    if se == 0:
        return 0.0
    from scipy import optimize as scipy_optimize
    from scipy import stats as scipy_stats

    df = welch_df(std_control, n_control, std_treated, n_treated)
    critical = float(scipy_stats.t.ppf(1 - alpha, df))

    def shortfall(ncp: float) -> float:
        return float(scipy_stats.nct.sf(critical, df, ncp)) - power

    high = critical + float(scipy_stats.norm.ppf(power)) + 10.0
    return scipy_optimize.brentq(shortfall, 0.0, high, xtol=1e-10) * se


def detectable_improvement(control, treated, *, alpha: float = 0.05, power: float = 0.8) -> float:
    """:func:`minimum_detectable_effect` for the finite values of two samples (their n and sample std)."""
    a, b = finite(control), finite(treated)
    if len(a) < 2 or len(b) < 2:
        return math.nan
    return minimum_detectable_effect(float(a.std(ddof=1)), len(a), float(b.std(ddof=1)), len(b), alpha=alpha,
                                     power=power)
