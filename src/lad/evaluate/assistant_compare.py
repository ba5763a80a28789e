"""None, remote and simulated assistants side by side: the four assistive metrics for each driver, with tests.

:func:`compare_assistants` drives every (driver, assistant) cell ``laps`` times, all in one batched run (help
always, ask-for-help), and :func:`cell_statistics` summarises each cell: mean, sample std, 95 % t interval and
n. The comparisons are one-sided Welch tests (:func:`welch_less`): the remote assistant against the unassisted
driver (is it lower, i.e. better, on each metric; is it significantly higher, i.e. worse) and against the
simulated (perfect) assistant (is the simulated one lower). Lower is better for all four metrics. A lap not
finished within ``max_lap_time`` has no lap time; for the tests its lap time counts as ``max_lap_time`` (a
censored value: the true one is longer), and the table gives the number finished.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

from lad.evaluate.metrics import METRICS, UNITS, lap_metrics

ASSISTANTS = ("none", "remote", "simulated")


@dataclass(frozen=True)
class CellStat:
    """One metric of one (driver, assistant) cell."""

    mean: float
    std: float  # sample std (ddof 1)
    ci95: float  # half-width of the 95 % t interval of the mean
    n: int

    def __str__(self) -> str:
        return f"{self.mean:.3g} ± {self.ci95:.2g}"


@dataclass(frozen=True)
class Comparison:
    """Every cell's laps: ``values[driver][assistant][metric]`` is ``(laps,)``; ``finished`` counts the laps."""

    course: str
    track: tuple[int, ...]
    drivers: tuple[str, ...]
    laps: int
    seed: int
    max_lap_time: float
    values: dict[str, dict[str, dict[str, np.ndarray]]]
    finished: dict[str, dict[str, int]]


def summarise_cell(values: np.ndarray) -> CellStat:
    """Mean, std, 95 % t half-width and n of the finite values."""
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    n = len(finite)
    if n == 0:
        return CellStat(math.nan, math.nan, math.nan, 0)
    std = float(finite.std(ddof=1)) if n > 1 else 0.0
    half = float(stats.t.ppf(0.975, n - 1) * std / math.sqrt(n)) if n > 1 else math.nan
    return CellStat(float(finite.mean()), std, half, n)


def welch_less(a: np.ndarray, b: np.ndarray) -> float:
    """One-sided Welch p-value that ``a``'s mean is lower than ``b``'s (nan when a side has < 2 values or both
    are constant and equal)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if len(a) < 2 or len(b) < 2:
        return math.nan
    if a.std() == 0 and b.std() == 0:
        return 0.0 if a.mean() < b.mean() else 1.0
    with warnings.catch_warnings():  # one constant side (every lap cut off at the cap) is a valid sample
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(a, b, equal_var=False, alternative="less").pvalue)


def tested_values(comparison: Comparison, driver: str, assistant: str, metric: str) -> np.ndarray:
    """The values a test uses: lap times of unfinished laps count as ``max_lap_time``."""
    values = comparison.values[driver][assistant][metric]
    return np.where(np.isfinite(values), values, comparison.max_lap_time) if metric == "lap_time" else values


def compare_assistants(course, spec, drivers: Sequence[str], track: Sequence[int], *, laps: int, seed: int,
                       max_lap_time: float, make_remote: Callable,
                       progress: Callable[[int, int], None] | None = None) -> Comparison:
    """Drive ``laps`` laps of ``track`` for every driver with no, the remote and the simulated assistant.

    Args:
        course: the course.
        spec: the wheelchair.
        drivers: disabilities' names.
        track: goal ids.
        laps: laps per cell (all cells in one batched run of ``len(drivers) * 3 * laps`` wheelchairs).
        seed: the run's seed.
        max_lap_time: [s] laps not finished by then are cut off.
        make_remote: builds the remote assistant (:func:`lad.agents.remote_assistant.remote_assistant_factory`).
        progress: called as ``progress(goals_reached, goals_total)``.
    """
    from lad.agents.help_policy import HelpPolicy
    from lad.triad.loop import Seat, Triad, TriadConfig

    cells = [(d, a) for d in drivers for a in ASSISTANTS]
    seats = [Seat(driver=d, assistant=a, help_policy=HelpPolicy(kind="always")) for d, a in cells for _ in range(laps)]
    triad = Triad(course, spec, seats, TriadConfig(max_lap_time=max_lap_time, record_scans=False),
                  make_remote=make_remote)
    trace = triad.run_lap(tuple(track), seed=seed, progress=progress)
    metrics = lap_metrics(trace)
    values: dict[str, dict[str, dict[str, np.ndarray]]] = {d: {} for d in drivers}
    finished: dict[str, dict[str, int]] = {d: {} for d in drivers}
    for k, (d, a) in enumerate(cells):
        rows = slice(k * laps, (k + 1) * laps)
        values[d][a] = {m: metrics[m][rows] for m in METRICS}
        finished[d][a] = int(np.isfinite(trace.finish_time[rows]).sum())
    return Comparison(course.name, tuple(track), tuple(drivers), laps, seed, max_lap_time, values, finished)


def verdicts(comparison: Comparison, alpha: float = 0.05) -> dict[str, dict]:
    """Per driver: the metrics the remote assistant improves over none (p < alpha), worsens (p < alpha), and
    where it is worse than the simulated assistant, with the p-values."""
    out = {}
    for d in comparison.drivers:
        row = {"improves": [], "worsens": [], "worse_than_simulated": [], "p": {}}
        for m in METRICS:
            none, remote, perfect = (tested_values(comparison, d, a, m) for a in ASSISTANTS)
            p_better, p_worse, p_perfect = welch_less(remote, none), welch_less(none, remote), welch_less(perfect,
                                                                                                          remote)
            row["p"][m] = {"remote<none": p_better, "none<remote": p_worse, "simulated<remote": p_perfect}
            if p_better < alpha:
                row["improves"].append(m)
            if p_worse < alpha:
                row["worsens"].append(m)
            if p_perfect < alpha:
                row["worse_than_simulated"].append(m)
        out[d] = row
    return out


def comparison_table(comparison: Comparison, alpha: float = 0.05) -> str:
    """A Markdown table: per driver and assistant, every metric's mean ± 95 % half-width, laps finished; and the
    verdicts (metrics improved over none / worsened / worse than simulated, one-sided Welch p < alpha)."""
    head = ["driver", "assistant"] + [f"{m} [{UNITS[m]}]" if UNITS[m] else m for m in METRICS] + ["finished"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for d in comparison.drivers:
        for a in ASSISTANTS:
            cells = [str(summarise_cell(comparison.values[d][a][m])) for m in METRICS]
            lines.append(f"| {d} | {a} | " + " | ".join(cells) + f" | {comparison.finished[d][a]}/{comparison.laps} |")
    lines += ["", f"Remote assistant, one-sided Welch p < {alpha} (n = {comparison.laps} laps per cell; lap time of an "
              f"unfinished lap counted as {comparison.max_lap_time:g} s):", "",
              "| driver | improves over none | worsens vs none | worse than simulated |", "|---|---|---|---|"]
    for d, v in verdicts(comparison, alpha).items():
        lines.append(f"| {d} | {len(v['improves'])}/4 {', '.join(v['improves'])} | {', '.join(v['worsens']) or '—'} | "
                     f"{len(v['worse_than_simulated'])}/4 {', '.join(v['worse_than_simulated'])} |")
    return "\n".join(lines) + "\n"


def comparison_record(comparison: Comparison, alpha: float = 0.05) -> dict:
    """Everything as JSON-ready data: the settings, every lap's values, the cells' statistics, the verdicts."""
    return {"course": comparison.course, "track": list(comparison.track), "laps": comparison.laps,
            "seed": comparison.seed, "max_lap_time": comparison.max_lap_time,
            "cells": {d: {a: {"finished": comparison.finished[d][a],
                              **{m: {"values": [None if not np.isfinite(x) else float(x)
                                                for x in comparison.values[d][a][m]],
                                     **asdict(summarise_cell(comparison.values[d][a][m]))} for m in METRICS}}
                          for a in ASSISTANTS} for d in comparison.drivers},
            "verdicts": verdicts(comparison, alpha)}


def save_comparison_png(comparison: Comparison, path) -> object:
    """One figure: a panel per metric, per driver the three assistants' means with 95 % intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(METRICS), figsize=(4.2 * len(METRICS), 3.6))
    x = np.arange(len(comparison.drivers))
    width = 0.27
    colours = {"none": "#999999", "remote": "#d95f02", "simulated": "#1b9e77"}
    for ax, m in zip(axes, METRICS, strict=True):
        for k, a in enumerate(ASSISTANTS):
            cell = [summarise_cell(comparison.values[d][a][m]) for d in comparison.drivers]
            ax.bar(x + (k - 1) * width, [c.mean for c in cell], width, yerr=[c.ci95 for c in cell], capsize=2,
                   color=colours[a], label=a)
        ax.set_xticks(x, comparison.drivers, rotation=30, fontsize=8)
        ax.set_title(f"{m} [{UNITS[m]}]" if UNITS[m] else m, fontsize=10)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{comparison.course}, track {' '.join(map(str, comparison.track))}: help always, "
                 f"n = {comparison.laps} laps per bar, 95 % t intervals (lap time: finished laps)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def comparison_from_records(records: Sequence[dict]) -> Comparison:
    """The :class:`Comparison` of one or more :func:`comparison_record` s (e.g. ``compare.json`` files of runs
    with different ``--drivers`` on the same course, track, laps and cap), to table or plot them together."""
    first = records[0]
    for key in ("course", "track", "laps", "max_lap_time"):
        if any(r[key] != first[key] for r in records):
            from lad.core.errors import InputError

            raise InputError("comparison records", key, [r[key] for r in records], "the same value in every record")
    values, finished = {}, {}
    for record in records:
        for d, cells in record["cells"].items():
            values[d] = {a: {m: np.array([np.nan if x is None else x for x in cells[a][m]["values"]])
                             for m in METRICS} for a in ASSISTANTS}
            finished[d] = {a: int(cells[a]["finished"]) for a in ASSISTANTS}
    return Comparison(first["course"], tuple(first["track"]), tuple(values), int(first["laps"]), int(first["seed"]),
                      float(first["max_lap_time"]), values, finished)
