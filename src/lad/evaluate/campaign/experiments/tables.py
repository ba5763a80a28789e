"""The tables and figure that the assistive experiments share (``assistive``, ``lad``, ``corrections``): laps
with unfinished ones censored at their cap, the per-cell summary, the thesis-style per-driver table with its
power line, and fig. 5.10's dots. Each takes the assistive settings (:class:`AssistiveCells`, e.g. an
:class:`~lad.evaluate.campaign.experiments.assistive.AssistiveOptions`) and lap rows of :func:`lap_records`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from lad.evaluate.campaign.engine.experiment import ExperimentContext
from lad.evaluate.campaign.engine.job import derive_seed
from lad.evaluate.campaign.engine.report import Table, format_number, format_percent
from lad.evaluate.campaign.experiments.references import THESIS_ASSISTIVE, THESIS_LAPS
from lad.evaluate.campaign.experiments.stats import compare, detectable_improvement, estimate
from lad.evaluate.metrics import METRICS, UNITS, lad_improvement, optimal_recovery

OPTIMAL = "optimal"  # the optimal driver's name in the lap rows and tables
LABELS = {"lap_time": "lap time [s]", "path_distance": "distance from path [m]",
          "escape_fraction": "time in escape [fraction]", "interventions": "instructor interventions"}


class AssistiveCells(Protocol):
    """The settings the shared tables read (:class:`~.assistive.AssistiveOptions` has them all)."""

    course: str
    drivers: tuple[str, ...]
    assistants: tuple[str, ...]
    optimal: bool
    laps: int
    seeds: int
    max_lap_time: float  # [s]
    lap_cap_factor: float
    references: dict


def lap_records(value: dict, params: dict) -> list[dict]:
    """The laps of a finished ``evaluate`` job with unfinished laps *censored*: ``lap_time`` is the cap the job
    ran with (``censored`` True), the other metrics are those of the ticks driven until then."""
    cap = float(value.get("max_lap_time", params.get("max_lap_time", 600.0)))
    rows = []
    for lap in value["laps"]:
        censored = not lap["finished"]
        rows.append({"lap": lap["lap"], "finished": lap["finished"], "censored": censored, "cap": cap,
                     **{m: lap[m] for m in METRICS}} | ({"lap_time": cap} if censored else {}))
    return rows


def cap_text(o: AssistiveCells, optimal_value: dict | None) -> str:
    """How the laps were cut, for a section's text: the fixed cap, or the factor × the optimal lap."""
    if not o.lap_cap_factor or optimal_value is None:
        return f"laps cut at {o.max_lap_time:g} s"
    longest = max(lap["lap_time"] for lap in optimal_value["laps"])
    return (f"laps cut at {o.lap_cap_factor:g} × the optimal driver's longest lap ({longest:.1f} s) = "
            f"{o.lap_cap_factor * longest:.1f} s (the optimal driver's own cap: {o.max_lap_time:g} s)")


def finished_text(laps: list[dict]) -> str:
    """``k/n``: finished laps of ``laps`` (rows of :func:`lap_records`)."""
    return f"{sum(bool(r['finished']) for r in laps)}/{len(laps)}"


def lap_cells(o: AssistiveCells) -> list[tuple[str, str]]:
    """The (driver, assistant) cells of ``o``: the optimal driver unassisted first (if ``o.optimal``), then every
    driver with every assistant."""
    cells = [(OPTIMAL, "none")] if o.optimal else []
    return cells + [(d, a) for d in o.drivers for a in o.assistants]


def metric_values(laps: list[dict], driver: str, assistant: str, metric: str) -> list:
    """``metric`` of every lap in ``laps`` (rows of :func:`lap_records` with ``driver`` and ``assistant``) of
    that driver and assistant."""
    return [r[metric] for r in laps if r["driver"] == driver and r["assistant"] == assistant]


def interval_text(values) -> tuple[str, dict]:
    """``mean ± std [95 % CI]`` of ``values`` for a table cell, and the same numbers for its records (``None``
    where there is no finite value).

    Example:
        >>> interval_text([1.0, 2.0, 3.0])[1]["n"]
        3
    """
    e = estimate(values)
    text = f"{format_number(e.mean)} ± {format_number(e.std, 2)} [{format_number(e.low)}, {format_number(e.high)}]"
    return text, {"mean": e.mean if e.n else None, "std": e.std if e.n else None,
                  "ci_low": e.low if e.n else None, "ci_high": e.high if e.n else None, "n": e.n}


def summary_table(o: AssistiveCells, ctx: ExperimentContext, laps: list[dict]) -> Table:
    """The experiment's summary: per (driver, assistant) cell the finished laps and each metric's
    :func:`interval_text`; ``laps`` are rows of :func:`lap_records` with ``driver`` and ``assistant``."""
    rows, records = [], []
    for driver, assistant in lap_cells(o):
        mine = [r for r in laps if r["driver"] == driver and r["assistant"] == assistant]
        row = [driver, assistant, f"{sum(r['finished'] for r in mine)}/{len(mine)}", str(o.seeds)]
        record = {"driver": driver, "assistant": assistant, "laps": len(mine),
                  "finished": sum(r["finished"] for r in mine), "seeds": o.seeds}
        for m in METRICS:
            text, numbers = interval_text([r[m] for r in mine])
            row.append(text)
            record |= {f"{m}_{k}": v for k, v in numbers.items()}
        rows.append(row)
        records.append(record)
    return Table(f"{ctx.name}-summary", f"Assistive metrics on {o.course}: mean ± std [95 % CI of the mean]",
                 ["driver", "assistant", "finished laps", "seeds", *(LABELS[m] for m in METRICS)], rows,
                 f"n = {o.laps} laps × {o.seeds} seed(s) per row, every lap counted: an unfinished lap's lap "
                 "time is censored at the cap (a lower bound), so the lap-time mean of a row with unfinished laps "
                 "underestimates the true one; interval: Student t, 95 %.", records)


def driver_table(o: AssistiveCells, ctx: ExperimentContext, laps: list[dict], driver: str) -> tuple[Table, list]:
    """The thesis-style table of ``driver`` (tables 5.1/5.2): per assistant and metric the optimal, unassisted
    and assisted means, improvement, optimal recovery, the one-sided Welch test, a bootstrap interval, the
    detectable improvement and the thesis' values when ``o.references`` names a table; and the claims
    ``(driver, assistant, metric, significant)``."""
    reference = THESIS_ASSISTIVE.get(o.references.get(driver, ""))
    columns = ["metric", "assistant", "finished (disability; assisted)", "optimal", "disability", "assisted",
               "improvement", "optimal recovery", "p (Welch, one-sided)", "Δ 95 % CI (bootstrap)",
               "detectable improvement (80 % power)", "claim"]
    if reference:
        columns += ["thesis disability (ref.)", "thesis LAD (ref.)", "thesis improvement (ref.)"]
    rows, records, claims = [], [], []
    for assistant in (a for a in o.assistants if a != "none"):
        for m in METRICS:
            control, treated = metric_values(laps, driver, "none", m), metric_values(laps, driver, assistant, m)
            best = estimate(metric_values(laps, OPTIMAL, "none", m)) if o.optimal else None
            worse = estimate(control)
            helped = estimate(treated)
            test = compare(control, treated, seed=derive_seed(driver, assistant, m) % 2**32)
            improvement = lad_improvement(worse.mean, helped.mean)
            recovery = optimal_recovery(worse.mean, helped.mean, best.mean) if best else float("nan")
            detectable = detectable_improvement(control, treated)
            detectable_share = detectable / worse.mean if worse.n and worse.mean else float("nan")
            claim = ("improves" if test.significant() else "no significant improvement")
            claims.append((driver, assistant, m, test.significant()))
            finished = (f"{finished_text(lap_rows(laps, driver, 'none'))}; "
                        f"{finished_text(lap_rows(laps, driver, assistant))}")
            row = [LABELS[m], assistant, finished,
                   f"{format_number(best.mean)} ({format_number(best.std, 2)})" if best else "—",
                   f"{format_number(worse.mean)} ({format_number(worse.std, 2)})",
                   f"{format_number(helped.mean)} ({format_number(helped.std, 2)})", format_percent(improvement),
                   format_percent(recovery), format_number(test.p_value, 2),
                   f"[{format_number(test.low)}, {format_number(test.high)}]",
                   f"{format_number(detectable)} ({format_percent(detectable_share)})", claim]
            record = {"driver": driver, "assistant": assistant, "metric": m, "unit": UNITS[m],
                      "optimal_mean": finite_or_none(best.mean) if best else None,
                      "disability_mean": finite_or_none(worse.mean), "disability_std": finite_or_none(worse.std),
                      "assisted_mean": finite_or_none(helped.mean), "assisted_std": finite_or_none(helped.std),
                      "n_disability": test.n_control, "n_assisted": test.n_treated,
                      "improvement": finite_or_none(improvement), "optimal_recovery": finite_or_none(recovery),
                      "welch_p": finite_or_none(test.p_value), "diff_ci_low": finite_or_none(test.low),
                      "diff_ci_high": finite_or_none(test.high), "significant": test.significant(),
                      "finished_disability": sum(bool(r["finished"]) for r in lap_rows(laps, driver, "none")),
                      "finished_assisted": sum(bool(r["finished"]) for r in lap_rows(laps, driver, assistant)),
                      "detectable_improvement": finite_or_none(detectable),
                      "detectable_improvement_share": finite_or_none(detectable_share)}
            if reference:
                (_, _), (d_mean, d_std), (l_mean, l_std), ref_improvement, _ = reference[m]
                row += [f"{format_number(d_mean)} ({format_number(d_std, 2)})",
                        f"{format_number(l_mean)} ({format_number(l_std, 2)})", format_percent(ref_improvement)]
                record |= {"thesis_disability_mean": d_mean, "thesis_lad_mean": l_mean,
                           "thesis_improvement": ref_improvement}
            rows.append(row)
            records.append(record)
    ref_note = (f" Columns marked (ref.) are the reference thesis' published values ({o.references[driver]}, "
                f"LAD = a GLAD model; n = {THESIS_LAPS} laps), not ours." if reference else "")
    table = Table(f"{ctx.name}-{driver}", f"{driver} on {o.course}: optimal, disability and assisted — mean (std)",
                  columns, rows, f"n = {o.laps} laps × {o.seeds} seed(s) per cell, every lap counted (an unfinished "
                  "lap's lap time is censored at the cap). improvement = (disability − assisted) / disability; "
                  "optimal recovery = (disability − assisted) / (disability − optimal). 'improves' only where the "
                  "one-sided Welch t-test gives p < 0.05; Δ = assisted − disability with a 4000-resample bootstrap "
                  "interval. " + power_line(laps, driver, [a for a in o.assistants if a != "none"]) + ref_note,
                  records)
    return table, claims


def lap_rows(laps: list[dict], driver: str, assistant: str) -> list[dict]:
    """The rows of ``laps`` of ``driver`` with ``assistant``."""
    return [r for r in laps if r["driver"] == driver and r["assistant"] == assistant]


def power_line(laps: list[dict], driver: str, assistants: list[str]) -> str:
    """The table's power line: per assistant and metric, the smallest improvement (in the metric's units and as
    a share of the unassisted mean) that these n and spreads let the one-sided Welch test find at p < 0.05 with
    80 % power; an improvement smaller than it may be real yet go undetected."""
    parts = []
    for assistant in assistants:
        cells = []
        for m in METRICS:
            control, treated = metric_values(laps, driver, "none", m), metric_values(laps, driver, assistant, m)
            detectable = detectable_improvement(control, treated)
            base = estimate(control).mean
            unit = f" {UNITS[m]}" if UNITS[m] else ""
            share = format_percent(detectable / base) if base and detectable == detectable else "—"
            cells.append(f"{LABELS[m].split(' [')[0]} {format_number(detectable)}{unit} ({share})")
        n_control = len(lap_rows(laps, driver, "none"))
        n_treated = len(lap_rows(laps, driver, assistant))
        parts.append(f"{assistant} (n = {n_control} + {n_treated} laps): " + ", ".join(cells))
    return ("Power: the smallest improvement detectable at p < 0.05 (one-sided Welch) with 80 % power, given "
            "these n and spreads — " + "; ".join(parts) + ".")


def finite_or_none(value: float | None) -> float | None:
    """``value`` as a float, or ``None`` when it is missing, NaN or infinite (a record's missing number)."""
    return float(value) if value is not None and np.isfinite(value) else None


def save_lap_dots_png(o: AssistiveCells, laps: list[dict], path) -> None:
    """Fig. 5.10 style: one panel per metric, one column of dots per driver, one dot per lap, a colour per
    assistant; an unfinished lap's lap time is an open triangle at its cap (censored)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    drivers = ([OPTIMAL] if o.optimal else []) + list(o.drivers)
    colours = dict(zip(o.assistants, plt.get_cmap("tab10").colors, strict=False))
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4 * len(METRICS), 3.6))
    offsets = np.linspace(-0.25, 0.25, len(o.assistants)) if len(o.assistants) > 1 else np.zeros(1)
    jitter = np.random.default_rng(0)
    for ax, m in zip(axes, METRICS, strict=True):
        for k, assistant in enumerate(o.assistants):
            xs, ys, censored = [], [], []
            for i, driver in enumerate(drivers):
                mine = [r for r in lap_rows(laps, driver, assistant) if r[m] is not None]
                xs += list(i + offsets[k] + jitter.uniform(-0.04, 0.04, len(mine)))
                ys += [r[m] for r in mine]
                censored += [m == "lap_time" and bool(r.get("censored")) for r in mine]
            xs, ys, censored = np.array(xs), np.array(ys), np.array(censored, dtype=bool)
            ax.scatter(xs[~censored], ys[~censored], s=14, color=colours[assistant], label=assistant, alpha=0.8)
            if censored.any():
                ax.scatter(xs[censored], ys[censored], s=22, marker="^", facecolors="none",
                           edgecolors=colours[assistant], alpha=0.9)
        ax.set_xticks(range(len(drivers)), drivers, rotation=30, fontsize=8)
        ax.set_title(LABELS[m], fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(title="assistant", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
