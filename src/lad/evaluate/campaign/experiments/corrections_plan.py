"""The ``corrections`` experiment's settings and jobs (learning from corrections, round by round; the report and
the registration are in :mod:`.corrections`).

Per driver: round 0 is the ``lad`` experiment's ``collect`` → ``build_dataset`` → ``train`` × seeds, and its
model is the seed that assists best on the validation course (a ``select_closed_loop`` job over every seed's
``evaluate`` laps there; the ``lad`` experiment's ``select_model`` choice drives the test laps beside it, in the
selection table); round k ≥ 1 adds ``oversee`` jobs that record on every training course with round k − 1's
model, a dataset of every earlier source and those corrections, ``train`` × ``round_seeds`` (warm-started from
round k − 1's model), and a ``select_closed_loop`` job that *accepts* round k's model: round k − 1's model and
each retrained seed drive the same laps on the validation course (``evaluate`` jobs with equal parameters, so
equal draws), and the best assistive score wins, round k − 1's on a tie. A round whose retrained models assist
worse keeps its predecessor's model. On the test course each round's model drives an ``evaluate`` job (alone)
and an ``oversee`` job (watched: the burden); beside the per-round acceptance, ``select_model`` and
``select_closed_loop`` over every (round, seed) model choose once among all rounds, and each choice drives the
test laps once more.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.experiment import ExperimentContext
from lad.evaluate.campaign.engine.job import Job
from lad.evaluate.campaign.experiments.assistive import AssistiveOptions, capped
from lad.evaluate.campaign.experiments.learned import LearningOptions
from lad.evaluate.campaign.experiments.pipeline import collect_job, dataset_job, glad_job, select_job
from lad.evaluate.campaign.experiments.tables import OPTIMAL
from lad.evaluate.campaign.jobs.oversee import PREVIOUS

CHOICES = ("validation MSE", "closed-loop")  # among every round's seeds
ROUND_0_CHOICES = ("validation MSE, round 0", "closed-loop, round 0")  # among round 0's seeds (the lad experiment's
# choice, and round 0's model)


def round_name(k: int) -> str:
    """The assistant's name of round ``k``'s model in tables: ``LAD r0``, ``LAD r1``, ..."""
    return f"LAD r{k}"


@dataclass(frozen=True, kw_only=True)
class CorrectionsOptions(LearningOptions):
    """Settings of a ``corrections`` experiment (the keys of its spec entry).

    Round 0 is the ``lad`` experiment's offline LAD: :class:`.learned.LearningOptions` (recording, training and
    the assistive laps mean what they mean there), here with two drivers, 3 seeds each and no thesis tables. With
    the settings of a ``lad`` experiment of the same campaign (``seeds`` included), round 0 *is* that
    experiment's jobs: its demonstrations, dataset, trainings, chosen model and test laps are run once.

    Args:
        rounds: correction rounds after round 0 (the issue's target: 3).
        round_seeds: training seeds in each round k ≥ 1 (0: as many as round 0's ``seeds``). Fewer than round 0
            keeps the rounds cheap where round 0 shares a ``lad`` experiment's many seeds: a warm-started round
            starts from one chosen model, so its seeds differ only by dropout and sample order.
        correction_laps: overseen laps per training course and round (side by side).
        correction_max_lap_time: [s] an overseen lap is cut then.
        correction_help_policy: when the driver asks for help in overseen laps (the model helps only then, and
            the demonstrator judges it only then).
        threshold, hold, release, driver_margin: the takeover rule (:class:`lad.triad.overseer.TakeoverRule`):
            stick units, seconds, seconds, stick units (``null``, the default: the demonstrator takes over on its own
            judgement; a number: only where the driver's stick sides with it by that margin).
        correction_weight: factor on the corrections' sample weights (on top of help : no help).
        context: [s] history kept before each correction at weight 0 (a window: 20 frames = 1.9 s).
        warm_start: train round k from round k − 1's chosen model (default) instead of from scratch. Compared
            once (driver-1, perfect demonstrator, 300 frames, 2 epochs, 2 rounds; docs/architecture.md): by round
            2 the warm start had test MSE 0.017 against 0.121 and a burden of 4 % against 16 %; round 1 was
            mixed (MSE 0.110 vs 0.121, burden 21 % vs 14 %). It carries the earlier rounds' epochs, which is
            part of why it wins at a fixed epoch budget.
        select_course, select_track, select_goals, select_laps: the closed-loop model selection's laps on the
            validation course (a short run: its goals, or a track), which accept each round's model and choose
            among every round's seeds at the end.
    """

    drivers: tuple[str, ...] = ("driver-1", "driver-2")
    seeds: int = 3
    references: dict = field(default_factory=dict)
    rounds: int = 3
    round_seeds: int = 0
    correction_laps: int = 1
    correction_max_lap_time: float = 300.0
    correction_help_policy: str = "always"
    threshold: float = 0.4
    hold: float = 1.0
    release: float = 1.0
    driver_margin: float | None = None
    correction_weight: float = 1.0
    context: float = 1.9
    warm_start: bool = True
    select_course: str = "validation"
    select_track: int = 1
    select_goals: tuple[int, ...] = ()
    select_laps: int = 2

    def __post_init__(self) -> None:
        self.check("corrections", ("correction_laps", "select_laps"))
        if self.rounds < 0:
            raise ConfigError("corrections", "rounds", self.rounds, "0 (offline LAD only) or more rounds")
        if self.round_seeds < 0:
            raise ConfigError("corrections", "round_seeds", self.round_seeds, "a positive number of seeds, or 0 for "
                              "round 0's seeds")
        if not 0 < self.threshold < 2:
            raise ConfigError("corrections", "threshold", self.threshold, "a stick difference in (0, 2)")
        if self.driver_margin is not None and not 0 <= self.driver_margin < 2:
            raise ConfigError("corrections", "driver_margin", self.driver_margin,
                              "a stick difference in [0, 2), or null to leave the driver's stick out")
        for name in ("hold", "release", "context"):
            if getattr(self, name) < 0:
                raise ConfigError("corrections", name, getattr(self, name), "a non-negative time [s]")
        if not self.correction_weight > 0:
            raise ConfigError("corrections", "correction_weight", self.correction_weight, "a positive weight")

    def seeds_of(self, k: int) -> int:
        """Training seeds of round ``k``."""
        return self.seeds if k == 0 or not self.round_seeds else self.round_seeds

    def assistive(self) -> AssistiveOptions:
        """The test-course laps as an ``assistive`` experiment's options: one assistant per round."""
        return AssistiveOptions(course=self.course, track=self.track, goals=self.goals, drivers=self.drivers,
                                assistants=("none", *(round_name(k) for k in range(self.rounds + 1))),
                                optimal=True, laps=self.laps, seeds=1, help_policy=self.help_policy,
                                max_lap_time=self.max_lap_time, lap_cap_factor=self.lap_cap_factor,
                                references={})


@dataclass(frozen=True)
class RoundsPlan:
    """Every job of a ``corrections`` experiment, by role."""

    datasets: dict[tuple[str, int], Job]  # (driver, round) -> build_dataset job
    trains: dict[tuple[str, int], list[Job]]  # (driver, round) -> train jobs, one per seed
    models: dict[tuple[str, int], Job]  # (driver, round) -> its select_closed_loop job (the accepted model)
    corrections: dict[tuple[str, int], list[Job]]  # (driver, round ≥ 1) -> recording oversee jobs
    laps: dict[tuple[str, str], Job]  # (driver, assistant name) -> evaluate job on the test course
    burden: dict[tuple[str, int], Job]  # (driver, round) -> oversee job on the test course (its model watched)
    select: dict[tuple[str, int, int], Job]  # (driver, round, seed) -> evaluate job on the validation course
    select_none: dict[str, Job]  # driver -> unassisted evaluate job on the validation course
    held: dict[tuple[str, int], Job]  # (driver, round ≥ 1) -> round k − 1's model's evaluate job there
    choosers: dict[tuple[str, str], Job]  # (driver, CHOICES or ROUND_0_CHOICES) -> the selecting job
    chosen: dict[tuple[str, str], Job]  # (driver, CHOICES or ROUND_0_CHOICES) -> its test evaluate job


def seeds_text(o: CorrectionsOptions) -> str:
    """The training seeds per round in words: ``3 seed(s)``, or ``10 seed(s) in round 0, 2 in each later round``."""
    if not o.rounds or o.seeds_of(1) == o.seeds:
        return f"{o.seeds} seed(s)"
    return f"{o.seeds} seed(s) in round 0, {o.seeds_of(1)} in each later round"


def _rule(o: CorrectionsOptions) -> dict:
    """The oversee jobs' takeover-rule parameters. ``driver_margin`` is named only when set, so the default rule's
    jobs keep the parameters, and with them the seeds and draws, they had before the option existed."""
    rule = {"threshold": o.threshold, "hold": o.hold, "release": o.release}
    if o.driver_margin is not None:
        rule["driver_margin"] = o.driver_margin
    return rule


def plan_rounds(o: CorrectionsOptions, ctx: ExperimentContext) -> RoundsPlan:
    datasets, trains, models, corrections, burden, select, select_none = {}, {}, {}, {}, {}, {}, {}
    held, choosers, chosen, lowest = {}, {}, {}, {}
    where = {"goals": list(o.goals)} if o.goals else {"track": o.track}
    base = {"course": o.course, **where, "help_policy": o.help_policy, "laps": o.laps, "max_lap_time": o.max_lap_time,
            "wheelchair": ctx.wheelchair, "campaign_seed": ctx.seed, "replicate": 0}
    optimal = Job("evaluate", {**base, "driver": OPTIMAL, "assistant": "none"}, label=f"{ctx.name}: optimal")
    laps: dict[tuple[str, str], Job] = {(OPTIMAL, "none"): optimal}
    on_validation = {"goals": list(o.select_goals)} if o.select_goals else {"track": o.select_track}
    select_base = {"course": o.select_course, **on_validation, "help_policy": o.help_policy, "laps": o.select_laps,
                   "max_lap_time": o.max_lap_time, "wheelchair": ctx.wheelchair, "campaign_seed": ctx.seed,
                   "replicate": 0}
    for driver in o.drivers:
        select_none[driver] = Job("evaluate", {**select_base, "driver": driver, "assistant": "none"},
                                  label=f"{ctx.name}: {driver} unassisted on {o.select_course}")
        on_select = {**select_base, "driver": driver, "assistant": "learned", "model_of": driver}
        courses = [*o.train_courses, o.validation_course, o.test_course]
        collects = {f"collect-{c}": collect_job(ctx, c, driver=driver, assistant=o.demonstrator,
                                                track=o.collect_track, random_goals=o.collect_random_goals,
                                                laps=o.collect_laps, max_lap_time=o.collect_max_lap_time,
                                                help_policy=o.collect_help_policy) for c in courses}
        sources = dict(collects)
        for k in range(o.rounds + 1):
            if k:
                previous = models[(driver, k - 1)]
                corrections[(driver, k)] = [
                    Job("oversee", {"course": c, "track": o.collect_track, "driver": driver,
                                    "demonstrator": o.demonstrator, "laps": o.correction_laps,
                                    "max_lap_time": o.correction_max_lap_time,
                                    "help_policy": o.correction_help_policy, **_rule(o), "record": True, "round": k,
                                    "weight": o.correction_weight, "context": o.context,
                                    "wheelchair": ctx.wheelchair, "campaign_seed": ctx.seed, "replicate": 0},
                        {"model": previous}, label=f"{ctx.name}: {driver} round {k}: corrections on {c}")
                    for c in o.train_courses]
                sources |= {f"round-{k}-{c}": job for c, job in zip(o.train_courses, corrections[(driver, k)],
                                                                    strict=True)}
            data = datasets[(driver, k)] = dataset_job(
                sources, train=list(o.train_courses), validation=[o.validation_course], test=[o.test_course],
                label=f"{ctx.name}: dataset of {driver}+{o.demonstrator}" + (f", round {k}" if k else ""))
            warm = {"init": models[(driver, k - 1)]} if k and o.warm_start else None
            # With a warm start, a round whose oversight recorded no correction keeps round k − 1's model.
            trains[(driver, k)] = [glad_job(data, replicate=s, epochs=o.epochs, patience=o.patience,
                                            learning_rate=o.learning_rate, max_train_samples=o.max_train_samples,
                                            extra={"round": k} if k else None, deps=warm,
                                            label=f"{ctx.name}: GLAD for {driver} round {k} (seed {s})")
                                   for s in range(o.seeds_of(k))]
            for s, train in enumerate(trains[(driver, k)]):
                select[(driver, k, s)] = Job("evaluate", on_select, {"model": train},
                                             label=f"{ctx.name}: {driver} + round {k} seed {s} on {o.select_course}")
            if not k:
                # The lad experiment's choice (lowest validation loss) stays in the plan for the report; round 0
                # drives with the seed that assists best on the validation laps every seed drives anyway.
                lowest[driver] = select_job(trains[(driver, k)],
                                            label=f"{ctx.name}: select {driver}'s model of round {k}")
                models[(driver, k)] = Job(
                    "select_closed_loop", {},
                    {"none": select_none[driver],
                     **{f"model-seed-{s:02d}": train for s, train in enumerate(trains[(driver, k)])},
                     **{f"laps-seed-{s:02d}": select[(driver, k, s)] for s in range(o.seeds_of(k))}},
                    label=f"{ctx.name}: {driver}'s model of round 0 (closed loop on {o.select_course})")
            else:
                # Round k − 1's model drives the validation laps with the candidates' parameters, so with their
                # draws: the comparison is paired, and a retrained model replaces it only if it assists better.
                held[(driver, k)] = Job("evaluate", on_select, {"model": models[(driver, k - 1)]},
                                        label=f"{ctx.name}: {driver} + round {k - 1}'s model on {o.select_course}")
                models[(driver, k)] = Job(
                    "select_closed_loop", {},
                    {"none": select_none[driver], f"model-{PREVIOUS}": models[(driver, k - 1)],
                     f"laps-{PREVIOUS}": held[(driver, k)],
                     **{f"model-seed-{s:02d}": train for s, train in enumerate(trains[(driver, k)])},
                     **{f"laps-seed-{s:02d}": select[(driver, k, s)] for s in range(o.seeds_of(k))}},
                    label=f"{ctx.name}: accept {driver}'s model of round {k} (closed loop on {o.select_course})")
            # Like the evaluate jobs, every round's oversight keeps the same draws: rounds differ by their model.
            params, deps = capped({**base, "driver": driver, "demonstrator": o.demonstrator, **_rule(o),
                                   "record": False}, optimal, o.lap_cap_factor)
            burden[(driver, k)] = Job("oversee", params, {"model": models[(driver, k)], **deps},
                                      label=f"{ctx.name}: {driver} round {k} overseen on {o.course}")
            # The lad experiment's evaluate job for round 0 (shared); later rounds' laps keep its draws.
            params, deps = capped({**base, "driver": driver, "assistant": "learned", "model_of": driver}, optimal,
                                  o.lap_cap_factor)
            laps[(driver, round_name(k))] = Job("evaluate", params, {"model": models[(driver, k)], **deps},
                                                label=f"{ctx.name}: {driver} + round {k}'s model")
        params, deps = capped({**base, "driver": driver, "assistant": "none"}, optimal, o.lap_cap_factor)
        laps[(driver, "none")] = Job("evaluate", params, deps, label=f"{ctx.name}: {driver} unassisted")
        every = [(k, s, train) for k in range(o.rounds + 1) for s, train in enumerate(trains[(driver, k)])]
        choosers[(driver, "validation MSE")] = Job(
            "select_model", {}, {f"round-{k}-seed-{s:02d}": train for k, s, train in every},
            label=f"{ctx.name}: {driver}'s model of every round with the lowest validation loss")
        choosers[(driver, "closed-loop")] = Job(
            "select_closed_loop", {}, {"none": select_none[driver],
                                       **{f"model-round-{k}-seed-{s:02d}": train for k, s, train in every},
                                       **{f"laps-round-{k}-seed-{s:02d}": select[(driver, k, s)]
                                          for k, s, _ in every}},
            label=f"{ctx.name}: {driver}'s model of every round that assists best on {o.select_course}")
        choosers[(driver, ROUND_0_CHOICES[0])] = lowest[driver]
        choosers[(driver, ROUND_0_CHOICES[1])] = models[(driver, 0)]
        for how in (*ROUND_0_CHOICES, *CHOICES):
            params, deps = capped({**base, "driver": driver, "assistant": "learned", "model_of": driver}, optimal,
                                  o.lap_cap_factor)
            chosen[(driver, how)] = Job("evaluate", params, {"model": choosers[(driver, how)], **deps},
                                        label=f"{ctx.name}: {driver} + the model chosen by {how}")
    return RoundsPlan(datasets, trains, models, corrections, laps, burden, select, select_none, held, choosers,
                      chosen)


def plan(o: CorrectionsOptions, ctx: ExperimentContext) -> list[Job]:
    """Every test-course evaluate and oversee job and every validation-course selection job (their models,
    datasets, corrections and collects come along as dependencies), and every train job."""
    p = plan_rounds(o, ctx)
    return [*p.laps.values(), *p.burden.values(), *p.chosen.values(),
            *(job for jobs in p.trains.values() for job in jobs)]


def round_jobs(o: CorrectionsOptions, ctx: ExperimentContext) -> list[tuple[str, int, list[Job], list[Job], Job]]:
    """Per driver and round: ``(driver, round, the jobs the round needs (its model's test laps, its oversight on
    the test course, its trainings; from round 1, its model's acceptance and the validation laps that decide it),
    its recording oversee jobs, the oversee job on the test course)`` — what ``lad corrections status`` counts."""
    p = plan_rounds(o, ctx)
    out = []
    for driver in o.drivers:
        for k in range(o.rounds + 1):
            jobs = [p.laps[(driver, round_name(k))], p.burden[(driver, k)], *p.trains[(driver, k)]]
            out.append((driver, k, jobs, p.corrections.get((driver, k), []), p.burden[(driver, k)]))
    return out
