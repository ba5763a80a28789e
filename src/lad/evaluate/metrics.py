"""Assistive metrics (thesis §5.4.1): pure functions of a trace, one value per lap (wheelchair).

- lap time [s];
- mean distance from the current planned path [m], sampled every tick (0.1 s);
- fraction of lap time spent in escape sequences;
- instructor interventions per lap;

and the two comparisons: LAD improvement = (disability − assisted) / disability, and optimal recovery =
(disability − assisted) / (disability − optimal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lad.triad.trace import Trace

METRICS = ("lap_time", "path_distance", "escape_fraction", "interventions")
UNITS = {"lap_time": "s", "path_distance": "m", "escape_fraction": "", "interventions": ""}


def lap_time(trace: Trace, b: int) -> float:
    """[s] until wheelchair ``b`` reached the last goal (``nan`` if it did not)."""
    return float(trace.finish_time[b])


def path_distance(trace: Trace, b: int) -> float:
    """[m] mean distance from the current planned path over the lap's ticks."""
    active = trace.lap_ticks(b)
    return float(np.mean(trace.plan_distance[active, b])) if active.any() else float("nan")


def escape_fraction(trace: Trace, b: int) -> float:
    """Fraction of the lap's ticks spent in an escape sequence."""
    active = trace.lap_ticks(b)
    return float(np.mean(trace.escape[active, b])) if active.any() else float("nan")


def interventions(trace: Trace, b: int) -> float:
    """Instructor interventions during the lap."""
    return float(np.count_nonzero(trace.intervention[:, b]))


def lap_metrics(trace: Trace) -> dict[str, np.ndarray]:
    """All four metrics for every lap of the trace: name -> ``(B,)``."""
    functions = {"lap_time": lap_time, "path_distance": path_distance, "escape_fraction": escape_fraction,
                 "interventions": interventions}
    return {name: np.array([functions[name](trace, b) for b in range(trace.batch_size)]) for name in METRICS}


@dataclass(frozen=True)
class Summary:
    """Mean and sample standard deviation of a metric over laps."""

    mean: float
    std: float
    n: int

    def __str__(self) -> str:
        return f"{self.mean:.3g} ({self.std:.2g})"


def summarise(values) -> Summary:
    """Mean (std, ddof=1 when n > 1) over the finite values."""
    values = np.asarray(values, dtype=np.float64)
    finite = values[np.isfinite(values)]
    if len(finite) == 0:
        return Summary(float("nan"), float("nan"), 0)
    return Summary(float(finite.mean()), float(finite.std(ddof=1)) if len(finite) > 1 else 0.0, len(finite))


def lad_improvement(disability: float, assisted: float) -> float:
    """(disability − assisted) / disability: the share of the disability's metric the assistance removes."""
    return (disability - assisted) / disability if disability else float("nan")


def optimal_recovery(disability: float, assisted: float, optimal: float) -> float:
    """(disability − assisted) / (disability − optimal): how much of the gap to the optimal driver is closed."""
    gap = disability - optimal
    return (disability - assisted) / gap if gap else float("nan")
