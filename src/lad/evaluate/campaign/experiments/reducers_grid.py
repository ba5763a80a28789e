"""The ``reducers_grid`` experiment (thesis §4.2, table 4.2): validation RMSE of every scan reducer × baseline
model, on demonstrations recorded on the training courses, scored on the validation course's help samples.

One ``train`` job per (reducer, model, seed), all on one dataset (whose scans keep ``channels`` readings, 360 as
in the thesis' chapter 4), so the grid spreads over every worker of a cluster.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.experiment import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.engine.job import Job
from lad.evaluate.campaign.engine.report import Section, Table, format_number
from lad.evaluate.campaign.experiments.pipeline import collect_job, dataset_job
from lad.evaluate.campaign.experiments.references import THESIS_TABLE_4_2, THESIS_TABLE_4_2_BEST, THESIS_TABLE_4_2_PRIOR
from lad.evaluate.campaign.experiments.stats import estimate

THESIS_REDUCERS = tuple(THESIS_TABLE_4_2)
THESIS_MODELS = tuple(THESIS_TABLE_4_2["full"])


@dataclass(frozen=True, kw_only=True)
class ReducersGridOptions:
    """Settings of a ``reducers_grid`` experiment (table 4.2).

    Args:
        reducers, models: the grid (default: the thesis' 14 reducers × 11 models).
        train_courses, validation_course, test_course: where demonstrations are recorded, by split.
        driver, assistant, track, laps, max_lap_time, help_policy: the demonstrations.
        channels: scan readings kept in the dataset (thesis: 360).
        max_train_samples: training samples per fit (evenly spaced; 0: all).
        max_kernel_points: the cap on GP and SVR training samples.
        seeds: fits per cell (the table shows the mean).
    """

    reducers: tuple[str, ...] = THESIS_REDUCERS
    models: tuple[str, ...] = THESIS_MODELS
    train_courses: tuple[str, ...] = ("train-corridor", "train-office", "train-apartment")
    validation_course: str = "validation"
    test_course: str = "test"
    driver: str = "driver-1"
    assistant: str = "simulated"
    track: int = 1
    laps: int = 1
    max_lap_time: float = 300.0
    help_policy: str = "threshold"
    channels: int = 360
    max_train_samples: int = 3000
    max_kernel_points: int = 400
    seeds: int = 1

    def __post_init__(self) -> None:
        from lad.learn.baselines import MODELS  # sklearn and torch load only when a model is fitted

        for model in self.models:
            if model not in MODELS:
                raise ConfigError("reducers_grid", "models", model, "one of the baselines " + ", ".join(MODELS))
        if not self.reducers or self.seeds < 1:
            raise ConfigError("reducers_grid", "reducers/seeds", (self.reducers, self.seeds), "a reducer, seeds >= 1")


def _trainings(o: ReducersGridOptions, ctx: ExperimentContext) -> dict[tuple[str, str], list[Job]]:
    courses = [*o.train_courses, o.validation_course, o.test_course]
    collects = {f"collect-{c}": collect_job(ctx, c, driver=o.driver, assistant=o.assistant, track=o.track,
                                            laps=o.laps, max_lap_time=o.max_lap_time, help_policy=o.help_policy)
                for c in courses}
    data = dataset_job(collects, train=list(o.train_courses), validation=[o.validation_course],
                       test=[o.test_course], channels=o.channels,
                       label=f"{ctx.name}: dataset with {o.channels} scan readings")
    return {(r, m): [Job("train", {"model": m, "reducer": r, "replicate": s, "max_train_samples": o.max_train_samples,
                                   "max_kernel_points": o.max_kernel_points}, {"dataset": data},
                         label=f"{ctx.name}: {m} on {r} (seed {s})") for s in range(o.seeds)]
            for r in o.reducers for m in o.models}


def plan(o: ReducersGridOptions, ctx: ExperimentContext) -> list[Job]:
    """Every cell's fits."""
    return [job for jobs in _trainings(o, ctx).values() for job in jobs]


def _rmse(value: dict, split: str) -> float | None:
    mse = value["splits"][split]["model"]["help_mse"]
    return math.sqrt(mse) if mse is not None else None


def _matrix(name: str, title: str, o: ReducersGridOptions, cells: dict[tuple[str, str], float | None], note: str,
            reducers: tuple[str, ...], models: tuple[str, ...]) -> Table:
    finite = {k: v for k, v in cells.items() if v is not None}
    best = min(finite, key=finite.get) if finite else None
    rows, records = [], []
    for r in reducers:
        values = [cells.get((r, m)) for m in models]
        rows.append([r, *(f"**{format_number(v, 4)}**" if (r, m) == best else format_number(v, 4)
                          for m, v in zip(models, values, strict=True)), format_number(estimate(values).mean, 4)])
        records.append({"reducer": r, **{m: v for m, v in zip(models, values, strict=True)},
                        "average": estimate(values).mean if estimate(values).n else None})
    column_means = [estimate([cells.get((r, m)) for r in reducers]).mean for m in models]
    rows.append(["average", *(format_number(v, 4) for v in column_means),
                 format_number(estimate([v for v in cells.values()]).mean, 4)])
    return Table(name, title, ["reducer", *models, "average"], rows, note, records)


def report(o: ReducersGridOptions, ctx: ExperimentContext, jobs: list[Job]) -> Section:
    """Our grid (validation RMSE, mean over seeds), our test RMSE beside it as data, and the thesis' table 4.2."""
    trainings = _trainings(o, ctx)
    validation, test, fits = {}, {}, []
    for (r, m), group in trainings.items():
        values = [ctx.result(job).value for job in group]
        validation[(r, m)] = estimate([_rmse(v, "validation") for v in values]).mean
        test[(r, m)] = estimate([_rmse(v, "test") for v in values]).mean
        fits += [{"reducer": r, "model": m, "seed": v["seed"], "train_samples": v["train_samples"],
                  "validation_rmse": _rmse(v, "validation"), "test_rmse": _rmse(v, "test")} for v in values]
    validation = {k: (v if v == v else None) for k, v in validation.items()}
    test = {k: (v if v == v else None) for k, v in test.items()}
    samples = fits[0]["train_samples"]
    ours = _matrix(f"{ctx.name}-validation", "Table 4.2: validation RMSE (help samples), reducers × models", o,
                   validation, f"RMSE on {o.validation_course}'s help samples; mean of n = {o.seeds} fit(s) per cell "
                   f"on {samples} training samples ({o.channels} scan readings; GPs and SVRs on at most "
                   f"{o.max_kernel_points}); the lowest in bold. Ours, not the thesis'.", o.reducers, o.models)
    ours_test = _matrix(f"{ctx.name}-test", f"The same fits on the unseen test course ({o.test_course})", o, test,
                        f"RMSE on {o.test_course}'s help samples; n = {o.seeds} fit(s) per cell.", o.reducers,
                        o.models)
    reference = {(r, m): THESIS_TABLE_4_2.get(r, {}).get(m) for r in o.reducers for m in o.models}
    shown = tuple(r for r in o.reducers if r in THESIS_TABLE_4_2)
    thesis = _matrix("thesis-table-4.2", "Thesis table 4.2 (the reference's published values): validation RMSE",
                     o, {k: v for k, v in reference.items() if k[0] in shown},
                     "These are the reference thesis' numbers (a real wheelchair, one human driver, chapter 4), not "
                     f"ours; its best cell is {THESIS_TABLE_4_2_BEST[1]} on {THESIS_TABLE_4_2_BEST[0]}, the prior "
                     f"work's combination {THESIS_TABLE_4_2_PRIOR[1]} on {THESIS_TABLE_4_2_PRIOR[0]}. Cells of "
                     "our grid only.", shown, o.models)
    finite = {k: v for k, v in validation.items() if v is not None}
    best = min(finite, key=finite.get)
    text = [f"{len(o.reducers)} reducer(s) × {len(o.models)} model(s), {o.seeds} seed(s) each, on demonstrations by "
            f"{o.driver} with the {o.assistant} assistant ({o.laps} lap(s) of track {o.track} per course, cut at "
            f"{o.max_lap_time:g} s). Our lowest validation RMSE: {best[1]} on {best[0]} "
            f"({format_number(finite[best], 4)})."]
    return Section(f"Reducers × models ({ctx.name})", text,
                   [ours, ours_test, thesis, Table(f"{ctx.name}-fits", "Every fit", list(fits[0]), [], "one row per "
                                                   "fit", fits, shown=False)])


register_experiment_kind(ExperimentKind("reducers_grid", ReducersGridOptions, plan, report,
                                        "table 4.2: validation RMSE of scan reducers × baseline models"))
