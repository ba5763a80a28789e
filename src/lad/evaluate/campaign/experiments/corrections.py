"""The ``corrections`` experiment: learning from corrections, round by round (interactive imitation, HG-DAgger).

Round 0 is the offline LAD of the ``lad`` experiment, with the same jobs (the same ``collect``, ``build_dataset``,
``train`` and ``select_model`` parameters, so a campaign running both shares them). In round k ≥ 1 the model of
round k − 1 assists the driver on every training course while the demonstrator watches and takes over where the
takeover rule says so (``oversee`` jobs, :mod:`lad.evaluate.campaign.jobs.oversee`); the takeover spans are the
round's corrections, aggregated with all earlier data (round 0's demonstrations and the corrections of rounds
1..k) into round k's dataset, on which GLAD is trained again (from scratch by default, or warm-started from
round k − 1's model).

Per round and driver it reports, on the unseen test course: the predictive MSE (help samples, the test course's
demonstrations), the four assistive metrics of the round's model assisting alone (the ``lad`` experiment's
tables), and the assistant's burden while it watches that model (fraction of driving time taken over,
takeovers per minute); one figure per driver across rounds. Closed-loop model selection: every (round, seed)
model also drives a few laps on the validation course, and the one with the best assistive score there drives
on the test course beside the one with the lowest validation MSE.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.experiment import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.engine.job import Job, derive_seed
from lad.evaluate.campaign.engine.report import Figure, Section, Table, format_number
from lad.evaluate.campaign.experiments.assistive import AssistiveOptions, capped
from lad.evaluate.campaign.experiments.learned import LearningOptions
from lad.evaluate.campaign.experiments.pipeline import collect_job, dataset_job, glad_job, select_job
from lad.evaluate.campaign.experiments.stats import compare, estimate
from lad.evaluate.campaign.experiments.tables import (
    LABELS,
    OPTIMAL,
    cap_text,
    driver_table,
    interval_text,
    lap_records,
    summary_table,
)
from lad.evaluate.metrics import METRICS

CHOICES = ("validation MSE", "closed-loop")


def round_name(k: int) -> str:
    """The assistant's name of round ``k``'s model in tables: ``LAD r0``, ``LAD r1``, ..."""
    return f"LAD r{k}"


@dataclass(frozen=True, kw_only=True)
class CorrectionsOptions(LearningOptions):
    """Settings of a ``corrections`` experiment (the keys of its spec entry).

    Round 0 is the ``lad`` experiment's offline LAD: :class:`.learned.LearningOptions` (recording, training and
    the assistive laps mean what they mean there), here with two drivers, 3 seeds each and no thesis tables.

    Args:
        rounds: correction rounds after round 0 (the issue's target: 3).
        correction_laps: overseen laps per training course and round (side by side).
        correction_max_lap_time: [s] an overseen lap is cut then.
        correction_help_policy: when the driver asks for help in overseen laps (the model helps only then, and
            the demonstrator judges it only then).
        threshold, hold, release: the takeover rule (:class:`lad.triad.overseer.TakeoverRule`): stick units,
            seconds, seconds.
        correction_weight: factor on the corrections' sample weights (on top of help : no help).
        context: [s] history kept before each correction at weight 0 (a window: 20 frames = 1.9 s).
        warm_start: train round k from round k − 1's chosen model (default) instead of from scratch. Compared
            once (driver-1, perfect demonstrator, 300 frames, 2 epochs, 2 rounds; docs/architecture.md): by round
            2 the warm start had test MSE 0.017 against 0.121 and a burden of 4 % against 16 %; round 1 was
            mixed (MSE 0.110 vs 0.121, burden 21 % vs 14 %). It carries the earlier rounds' epochs, which is
            part of why it wins at a fixed epoch budget.
        select_course, select_track, select_goals, select_laps: the closed-loop model selection's laps on the
            validation course (a short run: its goals, or a track).
    """

    drivers: tuple[str, ...] = ("driver-1", "driver-2")
    seeds: int = 3
    references: dict = field(default_factory=dict)
    rounds: int = 3
    correction_laps: int = 1
    correction_max_lap_time: float = 300.0
    correction_help_policy: str = "always"
    threshold: float = 0.4
    hold: float = 1.0
    release: float = 1.0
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
        if not 0 < self.threshold < 2:
            raise ConfigError("corrections", "threshold", self.threshold, "a stick difference in (0, 2)")
        for name in ("hold", "release", "context"):
            if getattr(self, name) < 0:
                raise ConfigError("corrections", name, getattr(self, name), "a non-negative time [s]")
        if not self.correction_weight > 0:
            raise ConfigError("corrections", "correction_weight", self.correction_weight, "a positive weight")

    def assistive(self) -> AssistiveOptions:
        """The test-course laps as an ``assistive`` experiment's options: one assistant per round."""
        return AssistiveOptions(course=self.course, track=self.track, goals=self.goals, drivers=self.drivers,
                                assistants=("none", *(round_name(k) for k in range(self.rounds + 1))),
                                optimal=True, laps=self.laps, seeds=1, help_policy=self.help_policy,
                                max_lap_time=self.max_lap_time, lap_cap_factor=self.lap_cap_factor,
                                references={})


@dataclass(frozen=True)
class _Plan:
    datasets: dict[tuple[str, int], Job]  # (driver, round) -> build_dataset job
    trains: dict[tuple[str, int], list[Job]]  # (driver, round) -> train jobs, one per seed
    models: dict[tuple[str, int], Job]  # (driver, round) -> select_model job
    corrections: dict[tuple[str, int], list[Job]]  # (driver, round ≥ 1) -> recording oversee jobs
    laps: dict[tuple[str, str], Job]  # (driver, assistant name) -> evaluate job on the test course
    burden: dict[tuple[str, int], Job]  # (driver, round) -> oversee job on the test course (its model watched)
    select: dict[tuple[str, int, int], Job]  # (driver, round, seed) -> evaluate job on the validation course
    select_none: dict[str, Job]  # driver -> unassisted evaluate job on the validation course
    choosers: dict[tuple[str, str], Job]  # (driver, "validation MSE" | "closed-loop") -> the selecting job
    chosen: dict[tuple[str, str], Job]  # (driver, "validation MSE" | "closed-loop") -> its test evaluate job


def _rule(o: CorrectionsOptions) -> dict:
    return {"threshold": o.threshold, "hold": o.hold, "release": o.release}


def _plan(o: CorrectionsOptions, ctx: ExperimentContext) -> _Plan:
    datasets, trains, models, corrections, burden, select, select_none = {}, {}, {}, {}, {}, {}, {}
    choosers, chosen = {}, {}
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
            trains[(driver, k)] = [glad_job(data, replicate=s, epochs=o.epochs, patience=o.patience,
                                            learning_rate=o.learning_rate, max_train_samples=o.max_train_samples,
                                            deps=warm, label=f"{ctx.name}: GLAD for {driver} round {k} (seed {s})")
                                   for s in range(o.seeds)]
            models[(driver, k)] = select_job(trains[(driver, k)],
                                             label=f"{ctx.name}: select {driver}'s model of round {k}")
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
            for s, train in enumerate(trains[(driver, k)]):
                select[(driver, k, s)] = Job("evaluate", {**select_base, "driver": driver, "assistant": "learned",
                                                          "model_of": driver},
                                             {"model": train}, label=f"{ctx.name}: {driver} + round {k} seed {s} "
                                             f"on {o.select_course}")
        params, deps = capped({**base, "driver": driver, "assistant": "none"}, optimal, o.lap_cap_factor)
        laps[(driver, "none")] = Job("evaluate", params, deps, label=f"{ctx.name}: {driver} unassisted")
        select_none[driver] = Job("evaluate", {**select_base, "driver": driver, "assistant": "none"},
                                  label=f"{ctx.name}: {driver} unassisted on {o.select_course}")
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
        for how in CHOICES:
            params, deps = capped({**base, "driver": driver, "assistant": "learned", "model_of": driver}, optimal,
                                  o.lap_cap_factor)
            chosen[(driver, how)] = Job("evaluate", params, {"model": choosers[(driver, how)], **deps},
                                        label=f"{ctx.name}: {driver} + the model chosen by {how}")
    return _Plan(datasets, trains, models, corrections, laps, burden, select, select_none, choosers, chosen)


def plan(o: CorrectionsOptions, ctx: ExperimentContext) -> list[Job]:
    """Every test-course evaluate and oversee job and every validation-course selection job (their models,
    datasets, corrections and collects come along as dependencies), and every train job."""
    p = _plan(o, ctx)
    return [*p.laps.values(), *p.burden.values(), *p.chosen.values(),
            *(job for jobs in p.trains.values() for job in jobs)]


# -- report ------------------------------------------------------------------------------------------------

def _burden(value: dict) -> dict:
    driven = sum(lap["driven_s"] for lap in value["laps"])
    taken = sum(lap["takeover_s"] for lap in value["laps"])
    count = sum(lap["takeovers"] for lap in value["laps"])
    return {"driven_s": driven, "takeover_s": taken, "takeovers": count,
            "fraction": taken / driven if driven else float("nan"),
            "per_minute": count / (driven / 60) if driven else float("nan"),
            "lap_fractions": [lap["takeover_s"] / lap["driven_s"] if lap["driven_s"] else None
                              for lap in value["laps"]]}


def _lap_rows(o: CorrectionsOptions, ctx: ExperimentContext, p: _Plan) -> list[dict]:
    rows = []
    for (driver, assistant), job in p.laps.items():
        for lap in lap_records(ctx.result(job).value, job.params):
            rows.append({"experiment": ctx.name, "demonstrator": o.demonstrator, "course": o.course,
                         "driver": driver, "assistant": assistant, "seed": 0, **lap})
    return rows


def _rounds_table(o: CorrectionsOptions, ctx: ExperimentContext, p: _Plan) -> Table:
    rows, records = [], []
    for driver in o.drivers:
        for k in range(o.rounds + 1):
            data = ctx.result(p.datasets[(driver, k)]).value["splits"]["train"]
            added = data.get("rounds", {}).get(str(k), 0) if k else data["frames"]
            values = [ctx.result(job).value for job in p.trains[(driver, k)]]
            # Against the perfect assistant: the optimal stick recorded beside any demonstrator's.
            mse_text, mse = interval_text([v["splits"]["test"].get("optimal", {}).get("model_help_mse")
                                           for v in values])
            own_text, own = interval_text([v["splits"]["test"]["model"]["help_mse"] for v in values])
            watched = _burden(ctx.result(p.burden[(driver, k)]).value)
            taken = [_burden(ctx.result(job).value) for job in p.corrections.get((driver, k), [])]
            corrected = sum(b["takeover_s"] for b in taken)
            fraction_text, fraction = interval_text(watched["lap_fractions"])
            chosen = ctx.result(p.models[(driver, k)]).value
            rows.append([driver, str(k), f"{data['frames']:,}", f"{added:,}" + (" (round 0's demonstrations)"
                                                                                if not k else ""),
                         f"{corrected:.1f}" if k else "—", mse_text, own_text, fraction_text,
                         format_number(watched["per_minute"], 2), f"{watched['takeovers']} in "
                         f"{watched['driven_s']:.0f} s", f"seed {chosen['chosen'][5:]}"])
            records.append({"driver": driver, "demonstrator": o.demonstrator, "round": k,
                            "train_frames": data["frames"], "frames_added": added,
                            "correction_seconds": corrected if k else None,
                            **{f"test_mse_perfect_{key}": v for key, v in mse.items()},
                            **{f"test_mse_demonstrator_{key}": v for key, v in own.items()},
                            **{f"burden_fraction_{key}": v for key, v in fraction.items()},
                            "burden_takeover_s": watched["takeover_s"], "burden_driven_s": watched["driven_s"],
                            "burden_takeovers": watched["takeovers"],
                            "burden_per_minute": watched["per_minute"] if np.isfinite(watched["per_minute"])
                            else None, "chosen_seed_index": int(chosen["chosen"][5:])})
    return Table(f"{ctx.name}-rounds", "Rounds: data, predictive MSE and the assistant's burden on the unseen test "
                 "course", ["driver", "round", "training frames", "frames added this round",
                            "corrections recorded [s]", "test MSE vs perfect assistant (help) mean ± std [95 % CI]",
                            "test MSE vs demonstrator (help)",
                            "burden: time taken over [fraction] mean ± std [95 % CI]", "takeovers per minute",
                            "takeovers", "model (lowest validation loss)"], rows,
                 f"Round k's model: GLAD on round 0's demonstrations and the corrections of rounds 1..k "
                 f"({'warm-started from round k − 1' if o.warm_start else 'trained from scratch'}), "
                 f"{o.seeds} seed(s); test MSE over the seeds, on the test course's help samples, against the "
                 f"perfect assistant's stick (the optimal command recorded beside every demonstration) and "
                 f"against the {o.demonstrator} demonstrator's own stick (the dataset's target)"
                 + f". Burden: the {o.demonstrator} demonstrator watching round k's model assist on {o.course} "
                 f"(n = {o.laps} laps, takeover rule: |Δ angular| > {o.threshold:g} for > {o.hold:g} s, handed "
                 f"back after {o.release:g} s of agreement); 'corrections recorded' is the time taken over on the "
                 f"training courses in round k ({o.correction_laps} lap(s) per course, watching round k − 1's "
                 "model).", records)


def _choice_table(o: CorrectionsOptions, ctx: ExperimentContext, p: _Plan, laps: list[dict]) -> Table:
    rows, records = [], []
    for driver in o.drivers:
        alone = [r for r in laps if r["driver"] == driver and r["assistant"] == "none"]
        loop = ctx.result(p.choosers[(driver, "closed-loop")]).value
        for how in CHOICES:
            choice = ctx.result(p.choosers[(driver, how)]).value
            name = choice["chosen"]  # round-K-seed-SS
            k, s = int(name.split("-")[1]), int(name.split("-")[3])
            job = p.chosen[(driver, how)]
            mine = lap_records(ctx.result(job).value, job.params)
            row = [driver, how, f"round {k}, seed {s}", format_number(loop["validation"][name]),
                   format_number(loop["scores"][name])]
            record = {"driver": driver, "chosen_by": how, "round": k, "seed": s,
                      "validation_mse": loop["validation"][name], "closed_loop_score": loop["scores"][name]}
            for m in METRICS:
                text, numbers = interval_text([r[m] for r in mine])
                test = compare([r[m] for r in alone], [r[m] for r in mine], seed=derive_seed(driver, how, m) % 2**32)
                row.append(f"{text} (p {format_number(test.p_value, 2)})")
                record |= {f"{m}_{key}": v for key, v in numbers.items()}
                record[f"{m}_welch_p"] = test.p_value if test.p_value == test.p_value else None
            rows.append(row)
            records.append(record)
    return Table(f"{ctx.name}-selection", "Choosing the driving model among rounds and seeds: by validation MSE and "
                 "by a closed-loop run on the validation course", ["driver", "chosen by", "model",
                                                                    "validation MSE", "closed-loop score",
                                                                    *(f"test: {LABELS[m]}" for m in METRICS)], rows,
                 f"Candidates: every seed of every round ({(o.rounds + 1) * o.seeds} per driver). Closed-loop score: "
                 f"{o.select_laps} lap(s) on {o.select_course} with the model assisting, the mean over the four "
                 "metrics of assisted ÷ unassisted mean (lower is better; 1 = no better than the driver alone). "
                 f"Test columns: the chosen model on {o.course}, mean ± std [95 % CI] over n = {o.laps} laps; p: "
                 "one-sided Welch against the unassisted driver.", records)


def _figure(o: CorrectionsOptions, ctx: ExperimentContext, p: _Plan, laps: list[dict], driver: str) -> Figure:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rounds = list(range(o.rounds + 1))
    fig, axes = plt.subplots(1, len(METRICS) + 1, figsize=(3.4 * (len(METRICS) + 1), 3.2))
    for ax, m in zip(axes, METRICS, strict=False):
        alone = estimate([r[m] for r in laps if r["driver"] == driver and r["assistant"] == "none"])
        if alone.n:
            ax.axhline(alone.mean, color="grey", lw=1, label="unassisted")
            if alone.n > 1:
                ax.axhspan(alone.low, alone.high, color="grey", alpha=0.15)
        means, lows, highs = [], [], []
        for k in rounds:
            e = estimate([r[m] for r in laps if r["driver"] == driver and r["assistant"] == round_name(k)])
            means.append(e.mean)
            lows.append(e.mean - e.low if e.n > 1 else 0.0)
            highs.append(e.high - e.mean if e.n > 1 else 0.0)
        ax.errorbar(rounds, means, yerr=[lows, highs], marker="o", capsize=3, label="LAD, round k")
        ax.set_title(LABELS[m], fontsize=9)
        ax.set_xticks(rounds)
        ax.set_xlabel("round")
        ax.grid(alpha=0.3)
    fractions = [_burden(ctx.result(p.burden[(driver, k)]).value)["fraction"] for k in rounds]
    axes[-1].plot(rounds, fractions, marker="s", color="tab:red")
    axes[-1].set_title("burden: time taken over", fontsize=9)
    axes[-1].set_xticks(rounds)
    axes[-1].set_xlabel("round")
    axes[-1].set_ylim(bottom=0)
    axes[-1].grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{driver}, {o.demonstrator} demonstrator, on {o.course}", fontsize=10)
    fig.tight_layout()
    path = ctx.figures / f"{ctx.name}-{driver}-rounds.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Figure(path, f"{driver} across rounds", f"Mean and 95 % CI over n = {o.laps} laps per round (grey: the "
                  "unassisted driver, its mean and CI); right: the fraction of driving time the demonstrator "
                  "took over while watching each round's model.")


def report(o: CorrectionsOptions, ctx: ExperimentContext, jobs: list[Job]) -> Section:
    """Rounds (data, MSE, burden), the assistive tables with one column per round, the model choice, and one
    figure per driver across rounds."""
    p = _plan(o, ctx)
    laps = _lap_rows(o, ctx, p)
    a = o.assistive()
    tables = [Table(f"{ctx.name}-laps", "Every lap", list(laps[0]), [], "one row per lap", laps, shown=False),
              _rounds_table(o, ctx, p), summary_table(a, ctx, laps)]
    claims = []
    for driver in o.drivers:
        table, found = driver_table(a, ctx, laps, driver)
        tables.append(table)
        claims += found
    tables.append(_choice_table(o, ctx, p, laps))
    figures = [_figure(o, ctx, p, laps, driver) for driver in o.drivers]
    last = round_name(o.rounds)
    significant = {d: sum(1 for c in claims if c[0] == d and c[1] == last and c[3]) for d in o.drivers}
    optimal = ctx.result(p.laps[(OPTIMAL, "none")]).value
    where = f"goals {list(o.goals)}" if o.goals else f"track {o.track}"
    text = [f"Round 0: offline LAD on the {o.demonstrator} assistant's demonstrations ({o.collect_laps} lap(s) per "
            f"course on {', '.join(o.train_courses)}). Rounds 1..{o.rounds}: the last round's model assists "
            f"{o.correction_laps} lap(s) per training course while the {o.demonstrator} demonstrator takes over "
            f"when its angular command differs from the model's by more than {o.threshold:g} for more than "
            f"{o.hold:g} s; the takeovers (weight × {o.correction_weight:g}, {o.context:g} s of context at weight 0) "
            f"join all earlier data and GLAD is trained again "
            f"({'warm start' if o.warm_start else 'from scratch'}, {o.seeds} seed(s), at most {o.epochs} epochs).",
            f"Assistive laps: {o.laps} per driver and round on {o.course}, {where}, {cap_text(o, optimal)}. "
            f"Round {o.rounds}'s model improves " + ", ".join(f"{d}: {n} of {len(METRICS)}"
                                                              for d, n in significant.items())
            + " metrics over the unassisted driver at p < 0.05 (one-sided Welch)."]
    return Section(f"Learning from corrections, {o.demonstrator} demonstrator ({ctx.name})", text, tables, figures)


register_experiment_kind(ExperimentKind("corrections", CorrectionsOptions, plan, report,
                                        "rounds of corrections: the demonstrator takes over from the model; "
                                        "per-round MSE, assistive metrics, burden, closed-loop model choice"))


def round_jobs(o: CorrectionsOptions, ctx: ExperimentContext) -> list[tuple[str, int, list[Job], list[Job], Job]]:
    """Per driver and round: ``(driver, round, the jobs the round needs (its model's test laps, its oversight on
    the test course, its trainings), its recording oversee jobs, the oversee job on the test course)`` — what
    ``lad corrections status`` counts."""
    p = _plan(o, ctx)
    out = []
    for driver in o.drivers:
        for k in range(o.rounds + 1):
            jobs = [p.laps[(driver, round_name(k))], p.burden[(driver, k)], *p.trains[(driver, k)]]
            out.append((driver, k, jobs, p.corrections.get((driver, k), []), p.burden[(driver, k)]))
    return out
