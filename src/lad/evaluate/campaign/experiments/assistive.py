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

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.experiment import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.engine.job import Job
from lad.evaluate.campaign.engine.report import Figure, Section, Table, format_percent
from lad.evaluate.campaign.experiments.references import THESIS_ASSISTIVE, THESIS_PERSONALISATION
from lad.evaluate.campaign.experiments.tables import (
    LABELS,
    OPTIMAL,
    cap_text,
    driver_table,
    lap_cells,
    lap_records,
    save_lap_dots_png,
    summary_table,
)
from lad.evaluate.campaign.jobs.drivers import CampaignDrivers, resolve_drivers


@dataclass(frozen=True, kw_only=True)
class AssistiveOptions:
    """Settings of an ``assistive`` experiment (the keys of its spec entry).

    Args:
        course: the course every lap is driven on (thesis: the unseen test course).
        track: its track; or ``goals``: explicit goal ids (a short lap for quick runs).
        drivers: disabled drivers: catalogue names (``lad disability list``) and disability files (``*.yaml``),
            or a generated population ``{generate: {count: 20, seed: S, severity: [1.6, 2.4]}}``
            (:mod:`~lad.evaluate.campaign.jobs.drivers`); the tables name each by its label
            (a file's stem, ``generated-SEED``).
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
    for driver, assistant in lap_cells(o):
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
