"""The ``lad`` experiment (thesis §§5.4.3–5.4.5): for each driver, demonstrations on the training courses (with the
perfect ``simulated`` assistant, or the imperfect ``remote`` one), a dataset, GLAD trained with several seeds
(early stopping on the validation course), the one with the lowest validation loss driving on the unseen test
course; tables 5.1/5.2 (Optimal, Disability, LAD), fig. 5.10 (every lap of every driver) and table 5.3 (each
driver with each driver's model).

Jobs per driver: ``collect`` × courses → ``build_dataset`` → ``train`` × seeds → ``select_model``; then
``evaluate`` jobs: the optimal driver, each driver unassisted, each driver with its own model and, for the
personalisation drivers, with every other one's model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.experiment import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.engine.job import Job, derive_seed
from lad.evaluate.campaign.engine.report import Figure, Section, Table, format_number, format_percent
from lad.evaluate.campaign.experiments.assistive import AssistiveOptions, capped, check_lap_cap
from lad.evaluate.campaign.experiments.pipeline import collect_job, dataset_job, glad_job, select_job
from lad.evaluate.campaign.experiments.references import THESIS_ASSISTIVE, THESIS_PERSONALISATION
from lad.evaluate.campaign.experiments.stats import compare, estimate
from lad.evaluate.campaign.experiments.tables import (
    LABELS,
    OPTIMAL,
    cap_text,
    driver_table,
    finished_text,
    interval_text,
    lap_records,
    save_lap_dots_png,
    summary_table,
)
from lad.evaluate.metrics import METRICS, lad_improvement

LAD = "LAD"


@dataclass(frozen=True, kw_only=True)
class LearningOptions:
    """The settings of offline LAD that the ``lad`` and ``corrections`` experiments share (the keys of their spec
    entries): record demonstrations, train GLAD on them, drive assistive laps with the chosen model.

    Args:
        drivers: the disabled drivers (fig. 5.10: five).
        demonstrator: who demonstrates: ``simulated`` (perfect, the thesis) or ``remote`` (imperfect).
        train_courses, validation_course, test_course: where demonstrations are recorded, by split.
        collect_track: the track driven on every course while recording; or ``collect_random_goals`` goals.
        collect_random_goals: with it, each course's lap is this many random goals (thesis §4.2: "an endless
            list of goals ... for approximately 10 minutes"); a lap cut by ``collect_max_lap_time`` before
            its last goal still gives every sample it drove.
        collect_laps: laps per course (side by side); ``collect_max_lap_time`` [s] cuts a lap.
        collect_help_policy: when the driver asks for help while recording (samples with help weigh 10×).
        seeds: training seeds per driver (per reference driver in ``lad``; thesis: predictive MSE over 10 seeds).
        epochs, patience, learning_rate, max_train_samples: GLAD's training (early stopping on validation;
            ``max_train_samples`` 0: every training sample).
        course, track, goals: where the assistive laps are driven (the unseen test course).
        laps: assistive laps per driver and assistant (thesis: 5), side by side with their own draws.
        max_lap_time: [s] the optimal driver's cap, and everyone's when ``lap_cap_factor`` is 0.
        lap_cap_factor: if positive, every other lap's cap is this × the optimal driver's longest lap on the
            same goals (a job of the campaign); unfinished laps are censored at the cap and counted.
        help_policy: when the driver asks for help while assisted (thesis: always on).
        references: driver -> thesis table whose published values are printed beside ours.
    """

    drivers: tuple[str, ...] = ("driver-1", "driver-2", "driver-3", "driver-4", "driver-5")
    demonstrator: str = "simulated"
    train_courses: tuple[str, ...] = ("train-corridor", "train-office", "train-apartment")
    validation_course: str = "validation"
    test_course: str = "test"
    collect_track: int = 1
    collect_random_goals: int = 0
    collect_laps: int = 1
    collect_max_lap_time: float = 300.0
    collect_help_policy: str = "threshold"
    seeds: int = 10
    epochs: int = 30
    patience: int = 5
    learning_rate: float = 1e-3
    max_train_samples: int = 0
    course: str = "test"
    track: int = 1
    goals: tuple[int, ...] = ()
    laps: int = 5
    max_lap_time: float = 600.0
    lap_cap_factor: float = 0.0
    help_policy: str = "always"
    references: dict = field(default_factory=lambda: {"driver-1": "table-5.1", "driver-2": "table-5.2"})

    def check(self, source: str, positive: tuple[str, ...] = ()) -> None:
        """Validate the shared settings; ``positive`` names more integer fields that must be at least 1.

        Raises:
            ConfigError: naming ``source`` (the kind), the field and its value.
        """
        if self.demonstrator not in ("simulated", "remote"):
            raise ConfigError(source, "demonstrator", self.demonstrator, "'simulated' (perfect) or 'remote'")
        check_lap_cap(source, self.max_lap_time, self.lap_cap_factor)
        if not self.drivers or not self.train_courses:
            raise ConfigError(source, "drivers/train_courses", (self.drivers, self.train_courses), "non-empty lists")
        for name in ("seeds", "epochs", "patience", "laps", "collect_laps", *positive):
            if getattr(self, name) < 1:
                raise ConfigError(source, name, getattr(self, name), "a positive integer")


@dataclass(frozen=True, kw_only=True)
class LadOptions(LearningOptions):
    """Settings of a ``lad`` experiment (the keys of its spec entry): :class:`LearningOptions` and

    Args:
        other_seeds: training seeds for the drivers without a thesis reference table.
        weighting: the train jobs' sample weights: ``dataset`` (help : no help) or ``lupi`` (those times the
            agreement of the demonstrator with the privileged ``lupi_signal``; :mod:`lad.learn.lupi`).
        personalisation: drivers of table 5.3's swap matrix (default: the reference drivers).
    """

    other_seeds: int = 3
    weighting: str = "dataset"
    lupi_signal: str = "privileged.intended"
    personalisation: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.weighting not in ("dataset", "lupi"):
            raise ConfigError("lad", "weighting", self.weighting, "'dataset' or 'lupi' (with lupi_signal)")
        if isinstance(self.drivers, str | dict) or not all(isinstance(d, str) for d in self.drivers):
            raise ConfigError("lad", "drivers", self.drivers, "a list of driver names or disability files (a "
                              "generated population is for assistive experiments)")
        self.check("lad", ("other_seeds",))
        for driver in self.personalisation:
            if driver not in self.drivers:
                raise ConfigError("lad", "personalisation", driver, "drivers of the experiment: " +
                                  ", ".join(self.drivers))
        for driver, table in self.references.items():
            if table not in THESIS_ASSISTIVE:
                raise ConfigError("lad", f"references[{driver}]", table, " or ".join(THESIS_ASSISTIVE))

    def seeds_of(self, driver: str) -> int:
        """Training seeds of ``driver``."""
        return self.seeds if driver in self.references else self.other_seeds

    @property
    def swap_drivers(self) -> tuple[str, ...]:
        """The drivers of the personalisation matrix."""
        return self.personalisation or tuple(d for d in self.drivers if d in self.references)

    def assistive(self) -> AssistiveOptions:
        """The same laps as an ``assistive`` experiment's options (its tables and plot are reused)."""
        return AssistiveOptions(course=self.course, track=self.track, goals=self.goals, drivers=self.drivers,
                                assistants=("none", LAD), optimal=True, laps=self.laps, seeds=1,
                                help_policy=self.help_policy, max_lap_time=self.max_lap_time,
                                lap_cap_factor=self.lap_cap_factor,
                                references={d: t for d, t in self.references.items() if d in self.drivers})


@dataclass(frozen=True)
class _Plan:
    trains: dict[str, list[Job]]  # driver -> train jobs (one per seed)
    models: dict[str, Job]  # driver -> select_model job
    laps: dict[tuple[str, str], Job]  # (driver, model's driver or "none") -> evaluate job


def _plan(o: LadOptions, ctx: ExperimentContext) -> _Plan:
    trains, models, laps = {}, {}, {}
    for driver in o.drivers:
        courses = [*o.train_courses, o.validation_course, o.test_course]
        collects = {f"collect-{c}": collect_job(ctx, c, driver=driver, assistant=o.demonstrator,
                                                track=o.collect_track, random_goals=o.collect_random_goals,
                                                laps=o.collect_laps, max_lap_time=o.collect_max_lap_time,
                                                help_policy=o.collect_help_policy) for c in courses}
        data = dataset_job(collects, train=list(o.train_courses), validation=[o.validation_course],
                           test=[o.test_course], label=f"{ctx.name}: dataset of {driver}+{o.demonstrator}")
        weighting = {"weighting": "lupi", "lupi_signal": o.lupi_signal} if o.weighting == "lupi" else {}
        trains[driver] = [glad_job(data, replicate=s, epochs=o.epochs, patience=o.patience,
                                   learning_rate=o.learning_rate, max_train_samples=o.max_train_samples,
                                   extra=weighting, label=f"{ctx.name}: GLAD for {driver} (seed {s})")
                          for s in range(o.seeds_of(driver))]
        models[driver] = select_job(trains[driver], label=f"{ctx.name}: select {driver}'s model")
    where = {"goals": list(o.goals)} if o.goals else {"track": o.track}
    base = {"course": o.course, **where, "help_policy": o.help_policy, "laps": o.laps, "max_lap_time": o.max_lap_time,
            "wheelchair": ctx.wheelchair, "campaign_seed": ctx.seed, "replicate": 0}
    optimal = laps[(OPTIMAL, "none")] = Job("evaluate", {**base, "driver": OPTIMAL, "assistant": "none"},
                                            label=f"{ctx.name}: optimal")
    pairs = [(d, d) for d in o.drivers] + [(d, m) for d in o.swap_drivers for m in o.swap_drivers if m != d]
    for driver in o.drivers:
        params, deps = capped({**base, "driver": driver, "assistant": "none"}, optimal, o.lap_cap_factor)
        laps[(driver, "none")] = Job("evaluate", params, deps, label=f"{ctx.name}: {driver} unassisted")
    for driver, model in pairs:
        params, deps = capped({**base, "driver": driver, "assistant": "learned", "model_of": model}, optimal,
                              o.lap_cap_factor)
        laps[(driver, model)] = Job("evaluate", params, {"model": models[model], **deps},
                                    label=f"{ctx.name}: {driver} + {model}'s model")
    return _Plan(trains, models, laps)


def plan(o: LadOptions, ctx: ExperimentContext) -> list[Job]:
    """Every evaluate job (their train, dataset and collect jobs come along as dependencies) and every train job
    (all seeds count for the predictive MSE)."""
    p = _plan(o, ctx)
    return [*p.laps.values(), *(job for jobs in p.trains.values() for job in jobs)]


def _lap_rows(o: LadOptions, ctx: ExperimentContext, p: _Plan) -> list[dict]:
    rows = []
    for (driver, model), job in p.laps.items():
        assistant = "none" if model == "none" else (LAD if model == driver else f"model of {model}")
        for lap in lap_records(ctx.result(job).value, job.params):
            rows.append({"experiment": ctx.name, "demonstrator": o.demonstrator, "weighting": o.weighting,
                         "course": o.course, "driver": driver, "assistant": assistant, "model_of": model, "seed": 0,
                         **lap})
    return rows


def _predictive(o: LadOptions, ctx: ExperimentContext, p: _Plan) -> tuple[Table, Table]:
    per_seed, rows, records = [], [], []
    for driver, jobs in p.trains.items():
        values = [ctx.result(job).value for job in jobs]
        chosen = ctx.result(p.models[driver]).value
        for s, v in enumerate(values):
            per_seed.append({"driver": driver, "demonstrator": o.demonstrator, "seed_index": s, "seed": v["seed"],
                             "best_epoch": v["best_epoch"], "train_samples": v["train_samples"],
                             "validation_mse": v["splits"]["validation"]["model"]["weighted_mse"],
                             "test_mse_help": v["splits"]["test"]["model"]["help_mse"],
                             "test_mse": v["splits"]["test"]["model"]["weighted_mse"]})
        test = estimate([v["splits"]["test"]["model"]["help_mse"] for v in values])
        driver_input = values[0]["splits"]["test"]["driver_input"]["help_mse"]
        epochs = estimate([v["best_epoch"] for v in values])
        text, numbers = interval_text([v["splits"]["test"]["model"]["help_mse"] for v in values])
        beats = test.n > 1 and driver_input is not None and test.high < driver_input
        rows.append([driver, o.demonstrator, f"{test.n} of {len(values)}", str(values[0]["train_samples"]),
                     format_number(epochs.mean), text, format_number(driver_input), "yes" if beats else "not shown",
                     f"seed {chosen['chosen'][5:]} (validation {format_number(chosen['best_validation'])})"])
        records.append({"driver": driver, "demonstrator": o.demonstrator, "seeds": test.n,
                        "train_samples": values[0]["train_samples"], "best_epoch_mean": epochs.mean,
                        **{f"test_mse_help_{k}": v for k, v in numbers.items() if k != "n"},
                        "driver_input_test_mse_help": driver_input, "model_beats_driver_input": beats,
                        "chosen_seed_index": int(chosen["chosen"][5:]),
                        "chosen_validation_mse": chosen["best_validation"]})
    table = Table(f"{ctx.name}-predictive", "Predictive MSE on the unseen test course (help samples): GLAD over "
                  "training seeds", ["driver", "demonstrator", "seeds scored (n)", "training samples",
                                     "best epoch (mean)", "test MSE mean ± std [95 % CI]", "driver input MSE",
                                     "CI below driver input", "model driving (lowest validation loss)"], rows,
                  "MSE between the model's angular stick and the demonstrator's, on the test course's samples where "
                  "help was asked for (a seed without such samples has no score); n = training seeds; interval: "
                  "Student t, 95 %. 'driver input' predicts the demonstrator with the driver's own stick. The thesis "
                  "publishes no per-driver MSE table.", records)
    return table, Table(f"{ctx.name}-predictive-seeds", "Every training seed", list(per_seed[0]), [],
                        "one row per training run", per_seed, shown=False)


def _personalisation(o: LadOptions, ctx: ExperimentContext, laps: list[dict]) -> Table:
    drivers = o.swap_drivers
    numbers = {d: int(d.rsplit("-", 1)[1]) if d.rsplit("-", 1)[-1].isdigit() else None for d in drivers}
    with_ref = all(numbers[d] in (1, 2) for d in drivers) and o.demonstrator == "simulated"
    columns = ["metric", "driver", "finished (unassisted; " + "; ".join(f"{m}'s model" for m in drivers) + ")",
               *(f"{m}'s model" for m in drivers)]
    if with_ref:
        columns += [f"thesis: model {numbers[m]} (ref.)" for m in drivers]
    rows, records = [], []
    for metric in METRICS:
        for driver in drivers:
            alone = [r[metric] for r in laps if r["driver"] == driver and r["model_of"] == "none"]
            finished = "; ".join(finished_text([r for r in laps if r["driver"] == driver and r["model_of"] == m])
                                 for m in ("none", *drivers))
            row = [LABELS[metric], driver, finished]
            for model in drivers:
                helped = [r[metric] for r in laps if r["driver"] == driver and r["model_of"] == model]
                improvement = lad_improvement(estimate(alone).mean, estimate(helped).mean)
                test = compare(alone, helped, seed=derive_seed(driver, model, metric) % 2**32)
                mark = "*" if test.significant() else ""
                cell = f"{format_percent(improvement)}{mark} (p {format_number(test.p_value, 2)})"
                row.append(f"**{cell}**" if model == driver else cell)
                records.append({"metric": metric, "driver": driver, "model_of": model,
                                "improvement": improvement if improvement == improvement else None,
                                "welch_p": test.p_value if test.p_value == test.p_value else None,
                                "significant": test.significant(), "n_unassisted": test.n_control,
                                "n_assisted": test.n_treated})
            if with_ref:
                row += [format_percent(THESIS_PERSONALISATION[metric][(numbers[driver], numbers[m])]) for m in drivers]
            rows.append(row)
    return Table(f"{ctx.name}-personalisation", "Table 5.3 style: LAD improvement of each driver with each driver's "
                 "model (own model in bold)", columns, rows,
                 f"improvement = (unassisted − assisted) / unassisted of the mean over n = {o.laps} laps each, "
                 "every lap counted (an unfinished lap's lap time is censored at the cap); "
                 "* marks p < 0.05 in a one-sided Welch t-test that the model lowers the metric; p shown. "
                 + ("Columns marked (ref.) are the reference thesis' published table 5.3, not ours." if with_ref
                    else "No published values for these drivers/demonstrator."), records)


TICK = 0.1  # [s] a recorded sample: the triad's tick, 10 Hz


def _demonstrations(o: LadOptions, ctx: ExperimentContext, p: _Plan) -> Table:
    """Minutes of demonstrations per driver and course (the thesis drove about 10 minutes per course, §4.2)."""
    rows, records = [], []
    for driver, jobs in p.trains.items():
        dataset = jobs[0].deps["dataset"]
        for collect in dataset.deps.values():
            bags = ctx.result(collect).value["bags"]
            seconds = sum(lap["ticks"] for lap in bags) * TICK
            course = collect.params["courses"][0]
            split = ("train" if course in o.train_courses else "validation" if course == o.validation_course
                     else "test")
            rows.append([driver, course, split, f"{sum(lap['finish_time'] is not None for lap in bags)}/{len(bags)}",
                         f"{seconds / 60:.1f}"])
            records.append({"driver": driver, "demonstrator": o.demonstrator, "course": course, "split": split,
                            "laps": len(bags), "finished": sum(lap["finish_time"] is not None for lap in bags),
                            "seconds": seconds})
    return Table(f"{ctx.name}-demonstrations", "Demonstrations recorded per driver and course", ["driver", "course",
                 "split", "laps finished", "minutes"], rows,
                 f"{o.collect_laps} lap(s) per course"
                 + (f" of {o.collect_random_goals} random goals" if o.collect_random_goals else
                    f" of track {o.collect_track}") + f", cut at {o.collect_max_lap_time:g} s; minutes of driving "
                 f"recorded at 10 Hz (the thesis: about 10 minutes per course, §4.2).", records)


def report(o: LadOptions, ctx: ExperimentContext, jobs: list[Job]) -> Section:
    """Demonstrations, predictive MSE, tables 5.1/5.2 per driver, the summary, fig. 5.10 and table 5.3."""
    p = _plan(o, ctx)
    laps = _lap_rows(o, ctx, p)
    a = o.assistive()
    own = [r for r in laps if r["model_of"] in ("none", r["driver"]) or r["driver"] == OPTIMAL]
    predictive, per_seed = _predictive(o, ctx, p)
    tables = [Table(f"{ctx.name}-laps", "Every lap", list(laps[0]), [], "one row per lap", laps, shown=False),
              _demonstrations(o, ctx, p), predictive, per_seed, summary_table(a, ctx, own)]
    claims = []
    for driver in o.drivers:
        table, found = driver_table(a, ctx, own, driver)
        tables.append(table)
        claims += found
    if len(o.swap_drivers) > 1:
        tables.append(_personalisation(o, ctx, laps))
    figure = ctx.figures / f"{ctx.name}-laps.png"
    save_lap_dots_png(a, own, figure)
    significant = sum(1 for c in claims if c[3])
    where = f"goals {list(o.goals)}" if o.goals else f"track {o.track}"
    optimal = ctx.result(p.laps[(OPTIMAL, "none")]).value
    weighting = (f" with LUPI weights (privileged signal {o.lupi_signal})" if o.weighting == "lupi" else "")
    cap_note = o.max_train_samples
    text = [f"Demonstrations by the {o.demonstrator} assistant for {len(o.drivers)} driver(s) on "
            f"{', '.join(o.train_courses)} (training), {o.validation_course} (early stopping and model choice) and "
            f"{o.test_course} (predictive test): {o.collect_laps} lap(s) per course, cut at "
            f"{o.collect_max_lap_time:g} s. GLAD trained with {o.seeds} seed(s) for "
            f"{', '.join(d for d in o.drivers if d in o.references) or 'no driver'} and {o.other_seeds} for the others "
            f"(at most {o.epochs} epochs, patience {o.patience}"
            + (f", at most {cap_note:,} training samples" if cap_note else ", on every training sample")
            + f"){weighting}; the seed with the lowest validation loss drives.",
            f"Assistive laps: {o.laps} per driver and assistant on {o.course}, {where}, help '{o.help_policy}', "
            f"{cap_text(o, optimal)}; {sum(not r['finished'] for r in own)} of {len(own)} laps unfinished, "
            f"censored at the cap and counted in every table. LAD improves {significant} of {len(claims)} (driver, "
            "metric) comparisons with the unassisted driver at p < 0.05 (one-sided Welch t-test); the tables say "
            "which, and their power lines how large an improvement these n could detect."]
    caption = (f"One dot per lap (n = {o.laps} per driver and assistant), one panel per metric, as the thesis' "
               f"fig. 5.10; 'LAD' is each driver's own model trained on the {o.demonstrator} assistant's "
               "demonstrations. An open triangle is an unfinished lap, its lap time censored at the cap.")
    return Section(f"LAD with GLAD models{weighting}, demonstrations by the {o.demonstrator} assistant ({ctx.name})",
                   text,
                   tables, [Figure(figure, "Fig. 5.10: every lap, every driver, with and without LAD", caption)])


register_experiment_kind(ExperimentKind("lad", LadOptions, plan, report,
                                        "GLAD per driver → tables 5.1/5.2, fig. 5.10, table 5.3 (personalisation)"))
