"""The ``assistive`` experiment (thesis §5.4.3–5.4.4, tables 5.1/5.2 and fig. 5.10): drivers × assistants ×
laps on one course, the four assistive metrics per lap, and the comparisons with the unassisted driver and the
optimal one.

One ``evaluate`` job per (driver, assistant, seed): its laps drive side by side. The lap-time cap is either set
(``max_lap_time``) or a multiple of the optimal driver's lap in the same campaign (``lap_cap_factor``: the
optimal driver's job runs first, every other job reads its cap from it). A lap that does not finish is
*censored*: its lap time counts as the cap, every table counts it (finished k/n), and none is dropped.

Each driver's table ends in a power line: the smallest improvement its n and spread let the one-sided Welch
test detect at p < 0.05 with 80 % power (:func:`~.stats.minimum_detectable_effect`).

With the built-in assistants
the "assisted" column is the perfect (``simulated``) or the imperfect (``remote``) demonstrator itself — what a
LAD model learns to imitate; the learned-model experiment replaces it with a trained model's assistant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.experiment import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.engine.job import Job, derive_seed
from lad.evaluate.campaign.engine.report import Figure, Section, Table, format_number, format_percent
from lad.evaluate.campaign.experiments.references import THESIS_ASSISTIVE, THESIS_LAPS, THESIS_PERSONALISATION
from lad.evaluate.campaign.experiments.stats import compare, detectable_improvement, estimate
from lad.evaluate.campaign.jobs.drivers import CampaignDrivers, resolve_drivers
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
        drivers: disabled drivers: catalogue names (``lad disability list``) and disability files (``*.yaml``),
            or a generated population ``{generate: {count: 20, seed: S, severity: [1.6, 2.4]}}``
            (:mod:`.drivers`); the tables name each by its label (a file's stem, ``generated-SEED``).
        assistants: ``none``, ``simulated``, ``remote`` (or a registered assistant loader's name).
        optimal: also drive the optimal driver unassisted (the reference of *optimal recovery*).
        laps: laps per (driver, assistant, seed), side by side.
        seeds: independent runs of ``laps`` laps per (driver, assistant).
        help_policy: when the driver asks for help (thesis: always).
        max_lap_time: [s] a lap is cut off then: the optimal driver's cap, and everyone's when
            ``lap_cap_factor`` is 0. An unfinished lap is censored: its lap time counts as the cap.
        lap_cap_factor: if positive, every other lap's cap is this × the optimal driver's longest lap here
            (needs ``optimal``; thesis-sized campaigns use 3).
        references: driver -> thesis table whose published values are shown beside ours.
    """

    course: str = "test"
    track: int = 1
    goals: tuple[int, ...] = ()
    drivers: Any = ("driver-1", "driver-2", "driver-3", "driver-4", "driver-5")
    assistants: tuple[str, ...] = ("none", "simulated", "remote")
    optimal: bool = True
    laps: int = 5
    seeds: int = 1
    help_policy: str = "always"
    max_lap_time: float = 600.0
    lap_cap_factor: float = 0.0
    references: dict = field(default_factory=lambda: {"driver-1": "table-5.1", "driver-2": "table-5.2"})
    roster: CampaignDrivers = field(init=False, repr=False, compare=False)  # the drivers resolved

    def __post_init__(self) -> None:
        roster = resolve_drivers(self.drivers, "assistive")
        object.__setattr__(self, "roster", roster)
        object.__setattr__(self, "drivers", roster.labels)
        check_lap_cap("assistive", self.max_lap_time, self.lap_cap_factor, self.optimal)
        if self.laps < 1 or self.seeds < 1:
            raise ConfigError("assistive", "laps/seeds", (self.laps, self.seeds), "positive numbers")
        if "none" not in self.assistants:
            raise ConfigError("assistive", "assistants", self.assistants, "a list that includes 'none' (the baseline)")
        for driver, table in self.references.items():
            if table not in THESIS_ASSISTIVE:
                raise ConfigError("assistive", f"references[{driver}]", table, " or ".join(THESIS_ASSISTIVE))
        if self.goals and len(self.goals) < 2:
            raise ConfigError("assistive", "goals", self.goals, "at least two goal ids")


def check_lap_cap(source: str, max_lap_time: float, factor: float, optimal: bool = True) -> None:
    """Validate a cap setting shared by the assistive experiments.

    Raises:
        ConfigError: a non-positive ``max_lap_time``, a negative ``lap_cap_factor``, or a factor without the
            optimal driver's laps to take it from.
    """
    if not max_lap_time > 0:
        raise ConfigError(source, "max_lap_time", max_lap_time, "a positive time [s]")
    if factor < 0 or (factor and not optimal):
        raise ConfigError(source, "lap_cap_factor", factor, "0 (use max_lap_time) or a positive multiple of the "
                          "optimal driver's lap time, with optimal: true")


def capped(params: dict, optimal: Job, factor: float) -> tuple[dict, dict]:
    """An ``evaluate`` job's parameters and dependencies with its cap taken from the optimal driver's job
    (``factor`` > 0), or unchanged (``factor`` 0: the fixed ``max_lap_time``)."""
    if not factor:
        return params, {}
    return {**params, "lap_cap_factor": float(factor)}, {"lap_cap": optimal}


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


def cap_text(o, optimal_value: dict | None) -> str:
    """How the laps were cut, for a section's text: the fixed cap, or the factor × the optimal lap."""
    if not o.lap_cap_factor or optimal_value is None:
        return f"laps cut at {o.max_lap_time:g} s"
    longest = max(lap["lap_time"] for lap in optimal_value["laps"])
    return (f"laps cut at {o.lap_cap_factor:g} × the optimal driver's longest lap ({longest:.1f} s) = "
            f"{o.lap_cap_factor * longest:.1f} s (the optimal driver's own cap: {o.max_lap_time:g} s)")


def finished_text(laps: list[dict]) -> str:
    """``k/n``: finished laps of ``laps`` (rows of :func:`lap_records`)."""
    return f"{sum(bool(r['finished']) for r in laps)}/{len(laps)}"


def _cells(o: AssistiveOptions) -> list[tuple[str, str]]:
    cells = [(OPTIMAL, "none")] if o.optimal else []
    return cells + [(d, a) for d in o.drivers for a in o.assistants]


def plan(o: AssistiveOptions, ctx: ExperimentContext) -> list[Job]:
    """One ``evaluate`` job per (driver, assistant, seed); with ``lap_cap_factor`` the others depend on the
    optimal driver's first job for their cap."""
    where = {"goals": list(o.goals)} if o.goals else {"track": o.track}

    def params(driver: str, assistant: str, s: int) -> dict:
        return {"course": o.course, **where, "driver": driver, "assistant": assistant, "help_policy": o.help_policy,
                "laps": o.laps, "max_lap_time": o.max_lap_time, "wheelchair": ctx.wheelchair,
                "campaign_seed": ctx.seed, "replicate": s}

    jobs = []
    generated = o.roster.generate_jobs()
    optimal = Job("evaluate", params(OPTIMAL, "none", 0), label=f"{ctx.name}: {OPTIMAL} + none (seed 0)")
    for driver, assistant in _cells(o):
        for s in range(o.seeds):
            if driver == OPTIMAL:
                jobs.append(optimal if s == 0 else Job("evaluate", params(driver, assistant, s),
                                                       label=f"{ctx.name}: {driver} + {assistant} (seed {s})"))
                continue
            p, deps = capped(params(driver, assistant, s), optimal, o.lap_cap_factor)
            extra, driver_deps = o.roster.job_inputs(driver, generated)
            jobs.append(Job("evaluate", p | extra, deps | driver_deps,
                            label=f"{ctx.name}: {driver} + {assistant} (seed {s})"))
    return jobs


def _laps(o: AssistiveOptions, ctx: ExperimentContext, jobs: list[Job]) -> list[dict]:
    rows = []
    for job in jobs:
        for lap in lap_records(ctx.result(job).value, job.params):
            rows.append({"experiment": ctx.name, "course": o.course, "driver": job.params["driver"],
                         "assistant": job.params["assistant"], "seed": job.params["replicate"], **lap})
    return rows


def _values(laps: list[dict], driver: str, assistant: str, metric: str) -> list:
    return [r[metric] for r in laps if r["driver"] == driver and r["assistant"] == assistant]


def interval_text(values) -> tuple[str, dict]:
    e = estimate(values)
    text = f"{format_number(e.mean)} ± {format_number(e.std, 2)} [{format_number(e.low)}, {format_number(e.high)}]"
    return text, {"mean": e.mean if e.n else None, "std": e.std if e.n else None,
                  "ci_low": e.low if e.n else None, "ci_high": e.high if e.n else None, "n": e.n}


def summary_table(o: AssistiveOptions, ctx: ExperimentContext, laps: list[dict]) -> Table:
    rows, records = [], []
    for driver, assistant in _cells(o):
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


def driver_table(o: AssistiveOptions, ctx: ExperimentContext, laps: list[dict], driver: str) -> tuple[Table, list]:
    reference = THESIS_ASSISTIVE.get(o.references.get(driver, ""))
    columns = ["metric", "assistant", "finished (disability; assisted)", "optimal", "disability", "assisted",
               "improvement", "optimal recovery", "p (Welch, one-sided)", "Δ 95 % CI (bootstrap)",
               "detectable improvement (80 % power)", "claim"]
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
            detectable = detectable_improvement(_values(laps, driver, "none", m), _values(laps, driver, assistant, m))
            detectable_share = detectable / worse.mean if worse.n and worse.mean else float("nan")
            claim = ("improves" if test.significant() else "no significant improvement")
            claims.append((driver, assistant, m, test.significant()))
            finished = (f"{finished_text(_rows(laps, driver, 'none'))}; "
                        f"{finished_text(_rows(laps, driver, assistant))}")
            row = [LABELS[m], assistant, finished,
                   f"{format_number(best.mean)} ({format_number(best.std, 2)})" if best else "—",
                   f"{format_number(worse.mean)} ({format_number(worse.std, 2)})",
                   f"{format_number(helped.mean)} ({format_number(helped.std, 2)})", format_percent(improvement),
                   format_percent(recovery), format_number(test.p_value, 2),
                   f"[{format_number(test.low)}, {format_number(test.high)}]",
                   f"{format_number(detectable)} ({format_percent(detectable_share)})", claim]
            record = {"driver": driver, "assistant": assistant, "metric": m, "unit": UNITS[m],
                      "optimal_mean": _finite(best.mean) if best else None,
                      "disability_mean": _finite(worse.mean), "disability_std": _finite(worse.std),
                      "assisted_mean": _finite(helped.mean), "assisted_std": _finite(helped.std),
                      "n_disability": test.n_control, "n_assisted": test.n_treated,
                      "improvement": _finite(improvement), "optimal_recovery": _finite(recovery),
                      "welch_p": _finite(test.p_value), "diff_ci_low": _finite(test.low),
                      "diff_ci_high": _finite(test.high), "significant": test.significant(),
                      "finished_disability": sum(bool(r["finished"]) for r in _rows(laps, driver, "none")),
                      "finished_assisted": sum(bool(r["finished"]) for r in _rows(laps, driver, assistant)),
                      "detectable_improvement": _finite(detectable),
                      "detectable_improvement_share": _finite(detectable_share)}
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


def _rows(laps: list[dict], driver: str, assistant: str) -> list[dict]:
    return [r for r in laps if r["driver"] == driver and r["assistant"] == assistant]


def power_line(laps: list[dict], driver: str, assistants: list[str]) -> str:
    """The table's power line: per assistant and metric, the smallest improvement (in the metric's units and as
    a share of the unassisted mean) that these n and spreads let the one-sided Welch test find at p < 0.05 with
    80 % power; an improvement smaller than it may be real yet go undetected."""
    parts = []
    for assistant in assistants:
        cells = []
        for m in METRICS:
            control, treated = _values(laps, driver, "none", m), _values(laps, driver, assistant, m)
            detectable = detectable_improvement(control, treated)
            base = estimate(control).mean
            unit = f" {UNITS[m]}" if UNITS[m] else ""
            share = format_percent(detectable / base) if base and detectable == detectable else "—"
            cells.append(f"{LABELS[m].split(' [')[0]} {format_number(detectable)}{unit} ({share})")
        n_control = len(_rows(laps, driver, "none"))
        n_treated = len(_rows(laps, driver, assistant))
        parts.append(f"{assistant} (n = {n_control} + {n_treated} laps): " + ", ".join(cells))
    return ("Power: the smallest improvement detectable at p < 0.05 (one-sided Welch) with 80 % power, given "
            "these n and spreads — " + "; ".join(parts) + ".")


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


def _generated_table(o: AssistiveOptions, ctx: ExperimentContext, jobs: list[Job]) -> Table | None:
    """The generated drivers: components, scale, and when calibrated the target and the severity reached."""
    found = {}
    for job in jobs:
        dep = job.deps.get("disability")
        if dep is not None and dep.kind == "generate_driver":
            found.setdefault(job.params["driver"], dep)
    if not found:
        return None
    rows, records = [], []
    for label in o.drivers:
        if label not in found:
            continue
        value = ctx.result(found[label]).value
        kinds = ", ".join(c["kind"] for c in value["disability"]["components"])
        c = value.get("calibration") or {}
        target = c.get("target_ratio")
        reached = (f"{c['ratio']:.2f} ± {c['ratio_std']:.2f} (n = {c['n']}"
                   f"{'' if c['converged'] else ', not within tolerance'})") if c else "not calibrated"
        rows.append([label, kinds, f"{value['scale']:.4g}", "–" if target is None else f"{target:g}", reached])
        records.append({"driver": label, "kinds": kinds, "scale": value["scale"], "target_ratio": target,
                        "ratio": c.get("ratio"), "ratio_std": c.get("ratio_std"), "n": c.get("n"),
                        "converged": c.get("converged"), "seed": found[label].params["seed"]})
    return Table(f"{ctx.name}-generated-drivers", "Generated drivers (lad disability generate --seed SEED)",
                 ["driver", "components", "scale", "target severity", "severity reached (mean ± std)"], rows,
                 "severity: unassisted lap time ÷ the optimal driver's on the calibration courses, seed 0, mean ± "
                 "sample std over n laps (lad.evaluate.severity).", records)


def save_lap_dots_png(o: AssistiveOptions, laps: list[dict], path) -> None:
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
                mine = [r for r in _rows(laps, driver, assistant) if r[m] is not None]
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


def report(o: AssistiveOptions, ctx: ExperimentContext, jobs: list[Job]) -> Section:
    """Per-lap data, the summary, one thesis-style table per driver, fig. 5.10 and the reference's table 5.3."""
    laps = _laps(o, ctx, jobs)
    tables = [Table(f"{ctx.name}-laps", "Every lap", list(laps[0]), [], "one row per lap", laps, shown=False),
              summary_table(o, ctx, laps)]
    claims = []
    for driver in o.drivers:
        table, found = driver_table(o, ctx, laps, driver)
        tables.append(table)
        claims += found
    generated = _generated_table(o, ctx, jobs)
    if generated is not None:
        tables.insert(2, generated)
    tables.append(_personalisation_reference())
    figure = ctx.figures / f"{ctx.name}-laps.png"
    save_lap_dots_png(o, laps, figure)
    significant = sum(1 for c in claims if c[3])
    where = f"goals {list(o.goals)}" if o.goals else f"track {o.track}"
    optimal = next((ctx.result(j).value for j in jobs if j.params["driver"] == OPTIMAL), None)
    text = [f"{len(o.drivers)} driver(s) × {len(o.assistants)} assistant(s) × {o.laps} laps × {o.seeds} seed(s) on "
            f"{o.course}, {where}, help policy '{o.help_policy}', {cap_text(o, optimal)}; "
            f"{sum(not r['finished'] for r in laps)} of {len(laps)} laps unfinished, censored at the cap.",
            f"Assistance improves {significant} of {len(claims)} (driver, assistant, metric) comparisons with the "
            "unassisted driver at p < 0.05 (one-sided Welch t-test); the tables say which."]
    caption = (f"One dot per lap (n = {o.laps} × {o.seeds} per driver and assistant), one panel per metric, as in "
               "the thesis' fig. 5.10. An open triangle is an unfinished lap, its lap time censored at the cap.")
    return Section(f"Assistive performance ({ctx.name})", text, tables,
                   [Figure(figure, "Fig. 5.10 style: every lap, every driver, with and without assistance", caption)])


register_experiment_kind(ExperimentKind("assistive", AssistiveOptions, plan, report,
                                        "drivers × assistants × laps on one course; tables 5.1/5.2, fig. 5.10"))
