"""The ``assistive`` experiment (thesis §5.4.3–5.4.4, tables 5.1/5.2 and fig. 5.10): drivers × assistants ×
laps on one course, the four assistive metrics per lap, and the comparisons with the unassisted driver and the
optimal one.

One ``evaluate`` job per (driver, assistant, seed): its laps drive side by side. With the built-in assistants
the "assisted" column is the perfect (``simulated``) or the imperfect (``remote``) demonstrator itself — what a
LAD model learns to imitate; the learned-model experiment replaces it with a trained model's assistant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lad.core.errors import ConfigError
from lad.evaluate.campaign.experiments import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.jobs import Job, derive_seed
from lad.evaluate.campaign.references import THESIS_ASSISTIVE, THESIS_LAPS, THESIS_PERSONALISATION
from lad.evaluate.campaign.report import Figure, Section, Table, format_number, format_percent
from lad.evaluate.campaign.stats import compare, estimate
from lad.evaluate.metrics import METRICS, UNITS, lad_improvement, optimal_recovery

OPTIMAL = "optimal"
LABELS = {"lap_time": "lap time [s]", "path_distance": "distance from path [m]",
          "escape_fraction": "time in escape [fraction]", "interventions": "instructor interventions"}


@dataclass(frozen=True, kw_only=True)
class AssistiveOptions:
    """Settings of an ``assistive`` experiment (the keys of its spec entry).

    Args:
        course: the course every lap is driven on (thesis: the unseen test course).
        track: its track; or ``goals``: explicit goal ids (a short lap for quick runs).
        drivers: disabled drivers (``lad disability list``).
        assistants: ``none``, ``simulated``, ``remote`` (or a registered assistant loader's name).
        optimal: also drive the optimal driver unassisted (the reference of *optimal recovery*).
        laps: laps per (driver, assistant, seed), side by side.
        seeds: independent runs of ``laps`` laps per (driver, assistant).
        help_policy: when the driver asks for help (thesis: always).
        max_lap_time: [s] a lap is cut off then (it counts as unfinished; its lap time is left out).
        references: driver -> thesis table whose published values are shown beside ours.
    """

    course: str = "test"
    track: int = 1
    goals: tuple[int, ...] = ()
    drivers: tuple[str, ...] = ("driver-1", "driver-2", "driver-3", "driver-4", "driver-5")
    assistants: tuple[str, ...] = ("none", "simulated", "remote")
    optimal: bool = True
    laps: int = 5
    seeds: int = 1
    help_policy: str = "always"
    max_lap_time: float = 600.0
    references: dict = field(default_factory=lambda: {"driver-1": "table-5.1", "driver-2": "table-5.2"})

    def __post_init__(self) -> None:
        if self.laps < 1 or self.seeds < 1:
            raise ConfigError("assistive", "laps/seeds", (self.laps, self.seeds), "positive numbers")
        if "none" not in self.assistants:
            raise ConfigError("assistive", "assistants", self.assistants, "a list that includes 'none' (the baseline)")
        for driver, table in self.references.items():
            if table not in THESIS_ASSISTIVE:
                raise ConfigError("assistive", f"references[{driver}]", table, " or ".join(THESIS_ASSISTIVE))
        if self.goals and len(self.goals) < 2:
            raise ConfigError("assistive", "goals", self.goals, "at least two goal ids")


def _cells(o: AssistiveOptions) -> list[tuple[str, str]]:
    cells = [(OPTIMAL, "none")] if o.optimal else []
    return cells + [(d, a) for d in o.drivers for a in o.assistants]


def plan(o: AssistiveOptions, ctx: ExperimentContext) -> list[Job]:
    """One ``evaluate`` job per (driver, assistant, seed)."""
    where = {"goals": list(o.goals)} if o.goals else {"track": o.track}
    return [Job("evaluate", {"course": o.course, **where, "driver": driver, "assistant": assistant,
                             "help_policy": o.help_policy, "laps": o.laps, "max_lap_time": o.max_lap_time,
                             "wheelchair": ctx.wheelchair, "campaign_seed": ctx.seed, "replicate": s},
                label=f"{ctx.name}: {driver} + {assistant} (seed {s})")
            for driver, assistant in _cells(o) for s in range(o.seeds)]


def _laps(o: AssistiveOptions, ctx: ExperimentContext, jobs: list[Job]) -> list[dict]:
    rows = []
    for job in jobs:
        for lap in ctx.result(job).value["laps"]:
            rows.append({"experiment": ctx.name, "course": o.course, "driver": job.params["driver"],
                         "assistant": job.params["assistant"], "seed": job.params["replicate"], "lap": lap["lap"],
                         "finished": lap["finished"], **{m: lap[m] for m in METRICS}})
    return rows


def _values(laps: list[dict], driver: str, assistant: str, metric: str) -> list:
    return [r[metric] for r in laps if r["driver"] == driver and r["assistant"] == assistant]


def _interval(values) -> tuple[str, dict]:
    e = estimate(values)
    text = f"{format_number(e.mean)} ± {format_number(e.std, 2)} [{format_number(e.low)}, {format_number(e.high)}]"
    return text, {"mean": e.mean if e.n else None, "std": e.std if e.n else None,
                  "ci_low": e.low if e.n else None, "ci_high": e.high if e.n else None, "n": e.n}


def _summary_table(o: AssistiveOptions, ctx: ExperimentContext, laps: list[dict]) -> Table:
    rows, records = [], []
    for driver, assistant in _cells(o):
        mine = [r for r in laps if r["driver"] == driver and r["assistant"] == assistant]
        row = [driver, assistant, f"{sum(r['finished'] for r in mine)}/{len(mine)}", str(o.seeds)]
        record = {"driver": driver, "assistant": assistant, "laps": len(mine),
                  "finished": sum(r["finished"] for r in mine), "seeds": o.seeds}
        for m in METRICS:
            text, numbers = _interval([r[m] for r in mine])
            row.append(text)
            record |= {f"{m}_{k}": v for k, v in numbers.items()}
        rows.append(row)
        records.append(record)
    return Table(f"{ctx.name}-summary", f"Assistive metrics on {o.course}: mean ± std [95 % CI of the mean]",
                 ["driver", "assistant", "finished laps", "seeds", *(LABELS[m] for m in METRICS)], rows,
                 f"n = {o.laps} laps × {o.seeds} seed(s) per row (lap time over finished laps only); "
                 "interval: Student t, 95 %.", records)


def _driver_table(o: AssistiveOptions, ctx: ExperimentContext, laps: list[dict], driver: str) -> tuple[Table, list]:
    reference = THESIS_ASSISTIVE.get(o.references.get(driver, ""))
    columns = ["metric", "assistant", "optimal", "disability", "assisted", "improvement", "optimal recovery",
               "p (Welch, one-sided)", "Δ 95 % CI (bootstrap)", "claim"]
    if reference:
        columns += ["thesis disability (ref.)", "thesis LAD (ref.)", "thesis improvement (ref.)"]
    rows, records, claims = [], [], []
    for assistant in (a for a in o.assistants if a != "none"):
        for m in METRICS:
            best = estimate(_values(laps, OPTIMAL, "none", m)) if o.optimal else None
            worse = estimate(_values(laps, driver, "none", m))
            helped = estimate(_values(laps, driver, assistant, m))
            test = compare(_values(laps, driver, "none", m), _values(laps, driver, assistant, m),
                           seed=derive_seed(driver, assistant, m) % 2**32)
            improvement = lad_improvement(worse.mean, helped.mean)
            recovery = optimal_recovery(worse.mean, helped.mean, best.mean) if best else float("nan")
            claim = ("improves" if test.significant() else "no significant improvement")
            claims.append((driver, assistant, m, test.significant()))
            row = [LABELS[m], assistant, f"{format_number(best.mean)} ({format_number(best.std, 2)})" if best else "—",
                   f"{format_number(worse.mean)} ({format_number(worse.std, 2)})",
                   f"{format_number(helped.mean)} ({format_number(helped.std, 2)})", format_percent(improvement),
                   format_percent(recovery), format_number(test.p_value, 2),
                   f"[{format_number(test.low)}, {format_number(test.high)}]", claim]
            record = {"driver": driver, "assistant": assistant, "metric": m, "unit": UNITS[m],
                      "optimal_mean": _finite(best.mean) if best else None,
                      "disability_mean": _finite(worse.mean), "disability_std": _finite(worse.std),
                      "assisted_mean": _finite(helped.mean), "assisted_std": _finite(helped.std),
                      "n_disability": test.n_control, "n_assisted": test.n_treated,
                      "improvement": _finite(improvement), "optimal_recovery": _finite(recovery),
                      "welch_p": _finite(test.p_value), "diff_ci_low": _finite(test.low),
                      "diff_ci_high": _finite(test.high), "significant": test.significant()}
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
                  columns, rows, f"n = {o.laps} laps × {o.seeds} seed(s) per cell (lap time: finished laps only). "
                  "improvement = (disability − assisted) / disability; optimal recovery = (disability − assisted) / "
                  "(disability − optimal). 'improves' only where the one-sided Welch t-test gives p < 0.05; Δ = "
                  "assisted − disability with a 4000-resample bootstrap interval." + ref_note, records)
    return table, claims


def _finite(value: float) -> float | None:
    return float(value) if value is not None and np.isfinite(value) else None


def _personalisation_reference() -> Table:
    rows, records = [], []
    for m, cells in THESIS_PERSONALISATION.items():
        for driver in (1, 2):
            rows.append([LABELS[m], f"driver {driver}", format_percent(cells[(driver, 1)]),
                         format_percent(cells[(driver, 2)])])
            records.append({"metric": m, "driver": driver, "model_1": cells[(driver, 1)],
                            "model_2": cells[(driver, 2)]})
    return Table("thesis-table-5.3", "Thesis table 5.3 (reference's published values): LAD improvement of each "
                 "driver with each driver's model", ["metric", "driver", "model 1", "model 2"], rows,
                 "These are the reference thesis' numbers, not ours: our personalisation matrix needs trained models "
                 "(the learned-model stage of lad.learn).", records)


def save_lap_dots_png(o: AssistiveOptions, laps: list[dict], path) -> None:
    """Fig. 5.10 style: one panel per metric, one column of dots per driver, one dot per lap, a colour per
    assistant (unfinished laps have no lap time)."""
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
            xs, ys = [], []
            for i, driver in enumerate(drivers):
                values = [v for v in _values(laps, driver, assistant, m) if v is not None]
                xs += list(i + offsets[k] + jitter.uniform(-0.04, 0.04, len(values)))
                ys += values
            ax.scatter(xs, ys, s=14, color=colours[assistant], label=assistant, alpha=0.8)
        ax.set_xticks(range(len(drivers)), drivers, rotation=30, fontsize=8)
        ax.set_title(LABELS[m], fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(title="assistant", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(o: AssistiveOptions, ctx: ExperimentContext, jobs: list[Job]) -> Section:
    """Per-lap data, the summary, one thesis-style table per driver, fig. 5.10 and the reference's table 5.3."""
    laps = _laps(o, ctx, jobs)
    tables = [Table(f"{ctx.name}-laps", "Every lap", list(laps[0]), [], "one row per lap", laps, shown=False),
              _summary_table(o, ctx, laps)]
    claims = []
    for driver in o.drivers:
        table, found = _driver_table(o, ctx, laps, driver)
        tables.append(table)
        claims += found
    tables.append(_personalisation_reference())
    figure = ctx.figures / f"{ctx.name}-laps.png"
    save_lap_dots_png(o, laps, figure)
    significant = sum(1 for c in claims if c[3])
    where = f"goals {list(o.goals)}" if o.goals else f"track {o.track}"
    text = [f"{len(o.drivers)} driver(s) × {len(o.assistants)} assistant(s) × {o.laps} laps × {o.seeds} seed(s) on "
            f"{o.course}, {where}, help policy '{o.help_policy}', laps cut at {o.max_lap_time:g} s.",
            f"Assistance improves {significant} of {len(claims)} (driver, assistant, metric) comparisons with the "
            "unassisted driver at p < 0.05 (one-sided Welch t-test); the tables say which."]
    caption = (f"One dot per lap (n = {o.laps} × {o.seeds} per driver and assistant), one panel per metric, as in "
               "the thesis' fig. 5.10.")
    return Section(f"Assistive performance ({ctx.name})", text, tables,
                   [Figure(figure, "Fig. 5.10 style: every lap, every driver, with and without assistance", caption)])


register_experiment_kind(ExperimentKind("assistive", AssistiveOptions, plan, report,
                                        "drivers × assistants × laps on one course; tables 5.1/5.2, fig. 5.10"))
