"""The ``corrections`` experiment: learning from corrections, round by round (interactive imitation, HG-DAgger).

Round 0 is the offline LAD of the ``lad`` experiment, with the same jobs (the same ``collect``, ``build_dataset``,
``train`` and ``select_model`` parameters, so a campaign running both shares them), except that round 0 drives
with the seed that assists best in the closed-loop run on the validation course (the lad experiment's
lowest-validation-loss seed drives beside it in the selection table). In round k ≥ 1 the model of
round k − 1 assists the driver on every training course while the demonstrator watches and takes over where the
takeover rule says so (``oversee`` jobs, :mod:`lad.evaluate.campaign.jobs.oversee`); the takeover spans are the
round's corrections, aggregated with all earlier data (round 0's demonstrations and the corrections of rounds
1..k) into round k's dataset, on which GLAD is trained again (warm-started from round k − 1's model by default,
or from scratch). Round k keeps the retrained model only if it assists better than round k − 1's in a short
closed-loop run on the validation course; else round k − 1's model stays (the per-round acceptance).

Per round and driver it reports, on the unseen test course: the predictive MSE (help samples, the test course's
demonstrations), the four assistive metrics of the round's model assisting alone (the ``lad`` experiment's
tables), and the assistant's burden while it watches that model (fraction of driving time taken over,
takeovers per minute); one figure per driver across rounds. Closed-loop model selection: every (round, seed)
model also drives a few laps on the validation course, and the one with the best assistive score there drives
on the test course beside the one with the lowest validation MSE; and a table against the issue's targets.

This module is the report and the registration; the settings and the jobs are :mod:`.corrections_plan`'s.
"""

from __future__ import annotations

import numpy as np

from lad.evaluate.campaign.engine.experiment import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.engine.job import Job, derive_seed
from lad.evaluate.campaign.engine.report import Figure, Section, Table, format_number, format_percent
from lad.evaluate.campaign.experiments.corrections_plan import (
    CHOICES,
    ROUND_0_CHOICES,
    CorrectionsOptions,
    RoundsPlan,
    plan,
    plan_rounds,
    round_name,
    seeds_text,
)
from lad.evaluate.campaign.experiments.stats import compare, estimate
from lad.evaluate.campaign.experiments.tables import (
    LABELS,
    OPTIMAL,
    cap_text,
    driver_table,
    interval_text,
    lap_records,
    metric_values,
    summary_table,
)
from lad.evaluate.campaign.jobs.oversee import PREVIOUS
from lad.evaluate.metrics import METRICS


def _burden(value: dict) -> dict:
    driven = sum(lap["driven_s"] for lap in value["laps"])
    taken = sum(lap["takeover_s"] for lap in value["laps"])
    count = sum(lap["takeovers"] for lap in value["laps"])
    return {"driven_s": driven, "takeover_s": taken, "takeovers": count,
            "fraction": taken / driven if driven else float("nan"),
            "per_minute": count / (driven / 60) if driven else float("nan"),
            "lap_fractions": [lap["takeover_s"] / lap["driven_s"] if lap["driven_s"] else None
                              for lap in value["laps"]]}


def _lap_rows(o: CorrectionsOptions, ctx: ExperimentContext, p: RoundsPlan) -> list[dict]:
    rows = []
    for (driver, assistant), job in p.laps.items():
        for lap in lap_records(ctx.result(job).value, job.params):
            rows.append({"experiment": ctx.name, "demonstrator": o.demonstrator, "course": o.course,
                         "driver": driver, "assistant": assistant, "seed": 0, **lap})
    return rows


def accepted_models(o: CorrectionsOptions, ctx: ExperimentContext, p: RoundsPlan, driver: str) -> list[dict]:
    """Per round, the model the round kept and why: ``round`` and ``seed`` of the training it comes from (a
    model kept from an earlier round names that round), ``kept`` (round k − 1's model stayed), and for rounds
    k ≥ 1 the closed-loop scores on the validation course of round k − 1's model (``previous_score``) and of
    each retrained seed (``seed_scores``; lower is better)."""
    first = ctx.result(p.models[(driver, 0)]).value
    out = [{"round": 0, "seed": int(first["chosen"][5:]), "kept": False, "previous_score": None,
            "seed_scores": [first["scores"][f"seed-{s:02d}"] for s in range(o.seeds_of(0))]}]
    for k in range(1, o.rounds + 1):
        value = ctx.result(p.models[(driver, k)]).value
        kept = value["chosen"] == PREVIOUS
        origin = out[-1] if kept else {"round": k, "seed": int(value["chosen"][5:])}
        out.append({"round": origin["round"], "seed": origin["seed"], "kept": kept,
                    "previous_score": value["scores"][PREVIOUS],
                    "seed_scores": [value["scores"][f"seed-{s:02d}"] for s in range(o.seeds_of(k))]})
    return out


def _accepted_text(k: int, accepted: dict, carried: bool) -> str:
    """The rounds table's model cell: which model round ``k`` drives with, and the validation scores that chose
    it (``kept 0.52 vs 0.61, 0.58``: round k − 1's score against each retrained seed's)."""
    if not k:
        seeds = ", ".join(format_number(v, 3) for v in accepted["seed_scores"])
        return f"round 0's seed {accepted['seed']}: best of seeds {seeds}"
    if carried:
        return f"round {accepted['round']}'s seed {accepted['seed']} (no corrections)"
    seeds = ", ".join(format_number(v, 3) for v in accepted["seed_scores"])
    previous = format_number(accepted["previous_score"], 3)
    if accepted["kept"]:
        return f"round {accepted['round']}'s seed {accepted['seed']}, kept: {previous} against seeds {seeds}"
    return f"round {k}'s seed {accepted['seed']}: seeds {seeds} against round {k - 1}'s {previous}"


def _rounds_table(o: CorrectionsOptions, ctx: ExperimentContext, p: RoundsPlan) -> Table:
    rows, records = [], []
    for driver in o.drivers:
        accepted = accepted_models(o, ctx, p, driver)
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
            carried = bool(values) and all(v.get("carried_forward") for v in values)
            rows.append([driver, str(k), f"{data['frames']:,}", f"{added:,}" + (" (round 0's demonstrations)"
                                                                                if not k else ""),
                         f"{corrected:.1f}" if k else "—", mse_text, own_text, fraction_text,
                         format_number(watched["per_minute"], 2), f"{watched['takeovers']} in "
                         f"{watched['driven_s']:.0f} s",
                         _accepted_text(k, accepted[k], carried)])
            records.append({"driver": driver, "demonstrator": o.demonstrator, "round": k,
                            "train_frames": data["frames"], "frames_added": added,
                            "correction_seconds": corrected if k else None,
                            **{f"test_mse_perfect_{key}": v for key, v in mse.items()},
                            **{f"test_mse_demonstrator_{key}": v for key, v in own.items()},
                            **{f"burden_fraction_{key}": v for key, v in fraction.items()},
                            "burden_takeover_s": watched["takeover_s"], "burden_driven_s": watched["driven_s"],
                            "burden_takeovers": watched["takeovers"],
                            "burden_per_minute": watched["per_minute"] if np.isfinite(watched["per_minute"])
                            else None, "model_round": accepted[k]["round"], "model_seed": accepted[k]["seed"],
                            "kept_previous": accepted[k]["kept"], "validation_score_previous":
                            accepted[k]["previous_score"], "validation_score_best_retrained":
                            min(accepted[k]["seed_scores"], default=None), "carried_forward": carried})
    how = ("warm-started from round k − 1; a round that recorded no correction keeps round k − 1's model"
           if o.warm_start else "trained from scratch")
    return Table(f"{ctx.name}-rounds", "Rounds: data, predictive MSE and the assistant's burden on the unseen test "
                 "course", ["driver", "round", "training frames", "frames added this round",
                            "corrections recorded [s]", "test MSE vs perfect assistant (help) mean ± std [95 % CI]",
                            "test MSE vs demonstrator (help)",
                            "burden: time taken over [fraction] mean ± std [95 % CI]", "takeovers per minute",
                            "takeovers", "model the round drives with (closed-loop score on "
                            f"{o.select_course})"], rows,
                 f"Round k's model: GLAD on round 0's demonstrations and the corrections of rounds 1..k "
                 f"({how}), "
                 f"{seeds_text(o)}; test MSE over round k's trained seeds (whichever model the round keeps), on "
                 "the test course's help samples, against the "
                 f"perfect assistant's stick (the optimal command recorded beside every demonstration) and "
                 f"against the {o.demonstrator} demonstrator's own stick (the dataset's target)"
                 + f". Burden: the {o.demonstrator} demonstrator watching round k's model assist on {o.course} "
                 f"(n = {o.laps} laps, takeover rule: |Δ angular| > {o.threshold:g}{_driver_text(o)} for > "
                 f"{o.hold:g} s, handed back after {o.release:g} s without); "
                 f"'corrections recorded' is the time taken over on the "
                 f"training courses in round k ({o.correction_laps} lap(s) per course, watching round k − 1's "
                 "model). Model: the one with the best closed-loop score on "
                 f"{o.select_course} ({_select_text(o)}) among round 0's seeds in round 0, among round k − 1's "
                 "model and round k's retrained seeds in round k (ties keep round k − 1's): the model the next "
                 "round's "
                 "overseen laps and this row's test laps use.", records)


def _select_text(o: CorrectionsOptions) -> str:
    """The closed-loop selection's laps in words."""
    where = f"goals {list(o.select_goals)}" if o.select_goals else f"track {o.select_track}"
    return f"{o.select_laps} lap(s) of {where}, the mean over the four metrics of assisted ÷ unassisted mean"


def _driver_text(o: CorrectionsOptions) -> str:
    """The takeover rule's condition on the driver's stick in words ("" when it is not consulted)."""
    if o.driver_margin is None:
        return ""
    return (f" and the driver's angular stick is nearer the demonstrator's than the model's by more than "
            f"{o.driver_margin:g} (mean over the last {o.hold:g} s)")


def _choice_table(o: CorrectionsOptions, ctx: ExperimentContext, p: RoundsPlan, laps: list[dict]) -> Table:
    rows, records = [], []
    for driver in o.drivers:
        alone = [r for r in laps if r["driver"] == driver and r["assistant"] == "none"]
        loop = ctx.result(p.choosers[(driver, "closed-loop")]).value
        for how in (*ROUND_0_CHOICES, *CHOICES):
            choice = ctx.result(p.choosers[(driver, how)]).value
            name = choice["chosen"]  # round-K-seed-SS, or seed-SS among round 0's seeds
            name = name if name.startswith("round-") else f"round-0-{name}"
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
    candidates = sum(o.seeds_of(k) for k in range(o.rounds + 1))
    where = f"goals {list(o.select_goals)}" if o.select_goals else f"track {o.select_track}"
    return Table(f"{ctx.name}-selection", "Choosing the driving model among rounds and seeds: by validation MSE and "
                 "by a closed-loop run on the validation course", ["driver", "chosen by", "model",
                                                                    "validation MSE", "closed-loop score",
                                                                    *(f"test: {LABELS[m]}" for m in METRICS)], rows,
                 f"Candidates: round 0's seeds ({o.seeds_of(0)} per driver; its closed-loop choice is round 0's "
                 f"model, the lowest validation MSE the lad experiment's), or every seed of every round "
                 f"({candidates} per driver). Closed-loop score ({where}): "
                 f"{o.select_laps} lap(s) on {o.select_course} with the model assisting, the mean over the four "
                 "metrics of assisted ÷ unassisted mean (lower is better; 1 = no better than the driver alone). "
                 f"Test columns: the chosen model on {o.course}, mean ± std [95 % CI] over n = {o.laps} laps; p: "
                 "one-sided Welch against the unassisted driver.", records)


def _targets_table(o: CorrectionsOptions, ctx: ExperimentContext, p: RoundsPlan, laps: list[dict],
                   claims: list[tuple]) -> Table:
    """The issue's three targets per driver: metrics improved over the unassisted driver per round, the burden of
    round 1 against the last round, and the last round against round 0 (is it worse on any metric?)."""
    last, rows, records = o.rounds, [], []
    for driver in o.drivers:
        improved = {k: [c[2] for c in claims if c[0] == driver and c[1] == round_name(k) and c[3]]
                    for k in range(last + 1)}
        first, final = (_burden(ctx.result(p.burden[(driver, k)]).value) for k in (min(1, last), last))
        worse, cells = [], []
        for m in METRICS:
            r0 = metric_values(laps, driver, round_name(0), m)
            rk = metric_values(laps, driver, round_name(last), m)
            # One-sided: is round K's mean above round 0's (every metric is better lower)?
            test = compare(rk, r0, seed=derive_seed(driver, "round 0 vs last", m) % 2**32)
            if test.significant():
                worse.append(m)
            cells.append(f"{format_number(estimate(r0).mean)} → {format_number(estimate(rk).mean)} "
                         f"(p {format_number(test.p_value, 2)})")
            records.append({"driver": driver, "demonstrator": o.demonstrator, "metric": m,
                            "round_0_mean": estimate(r0).mean, f"round_{last}_mean": estimate(rk).mean,
                            "last_worse_welch_p": test.p_value if test.p_value == test.p_value else None,
                            "last_worse": test.significant(),
                            **{f"improved_round_{k}": m in found for k, found in improved.items()},
                            "burden_fraction_round_1": first["fraction"], f"burden_fraction_round_{last}":
                            final["fraction"], "burden_per_minute_round_1": first["per_minute"],
                            f"burden_per_minute_round_{last}": final["per_minute"]})
        rows.append([driver, ", ".join(f"r{k}: {len(found)}/{len(METRICS)}" for k, found in improved.items()),
                     f"{format_percent(first['fraction'])} → {format_percent(final['fraction'])}; "
                     f"{format_number(first['per_minute'], 2)} → {format_number(final['per_minute'], 2)} per min",
                     *cells, ", ".join(LABELS[m] for m in worse) or "none"])
    return Table(f"{ctx.name}-targets", f"Round by round against the targets ({o.demonstrator} demonstrator)",
                 ["driver", "metrics improved over unassisted (p < 0.05)", f"burden round {min(1, last)} → "
                  f"round {last}: time taken over; takeovers", *(f"{LABELS[m]}: round 0 → round {last} "
                                                                 "(p worse)" for m in METRICS),
                  f"round {last} worse than round 0 (p < 0.05)"], rows,
                 f"Improved: the metrics on which round k's model beats the unassisted driver in a one-sided Welch "
                 f"test at p < 0.05 (n = {o.laps} laps each; the driver tables give every p). Burden: the "
                 f"{o.demonstrator} demonstrator watching the round's model on {o.course}. Round {last} against "
                 f"round 0: mean of the {o.laps} laps each, p of a one-sided Welch test that round {last} is "
                 "higher (worse).", records)


def _figure(o: CorrectionsOptions, ctx: ExperimentContext, p: RoundsPlan, laps: list[dict], driver: str) -> Figure:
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
    p = plan_rounds(o, ctx)
    laps = _lap_rows(o, ctx, p)
    a = o.assistive()
    tables = [Table(f"{ctx.name}-laps", "Every lap", list(laps[0]), [], "one row per lap", laps, shown=False),
              _rounds_table(o, ctx, p), summary_table(a, ctx, laps)]
    claims = []
    for driver in o.drivers:
        table, found = driver_table(a, ctx, laps, driver)
        tables.append(table)
        claims += found
    tables += [_targets_table(o, ctx, p, laps, claims), _choice_table(o, ctx, p, laps)]
    figures = [_figure(o, ctx, p, laps, driver) for driver in o.drivers]
    last = round_name(o.rounds)
    significant = {d: sum(1 for c in claims if c[0] == d and c[1] == last and c[3]) for d in o.drivers}
    optimal = ctx.result(p.laps[(OPTIMAL, "none")]).value
    where = f"goals {list(o.goals)}" if o.goals else f"track {o.track}"
    text = [f"Round 0: offline LAD on the {o.demonstrator} assistant's demonstrations ({o.collect_laps} lap(s) per "
            f"course on {', '.join(o.train_courses)}). Rounds 1..{o.rounds}: the last round's model assists "
            f"{o.correction_laps} lap(s) per training course while the {o.demonstrator} demonstrator takes over "
            f"when its angular command differs from the model's by more than {o.threshold:g}"
            f"{_driver_text(o)} for more than {o.hold:g} s; the takeovers "
            f"(weight × {o.correction_weight:g}, {o.context:g} s of context at weight 0) "
            f"join all earlier data and GLAD is trained again "
            f"({'warm start' if o.warm_start else 'from scratch'}, {seeds_text(o)}, at most {o.epochs} epochs); "
            f"round 0's model is the one of its seeds that assists best on {o.select_course}, and "
            f"round k keeps the one of round k − 1's model and its retrained seeds that assists best on "
            f"{o.select_course} ({_select_text(o)}).",
            f"Assistive laps: {o.laps} per driver and round on {o.course}, {where}, {cap_text(o, optimal)}. "
            f"Round {o.rounds}'s model improves " + ", ".join(f"{d}: {n} of {len(METRICS)}"
                                                              for d, n in significant.items())
            + " metrics over the unassisted driver at p < 0.05 (one-sided Welch)."]
    return Section(f"Learning from corrections, {o.demonstrator} demonstrator ({ctx.name})", text, tables, figures)


register_experiment_kind(ExperimentKind("corrections", CorrectionsOptions, plan, report,
                                        "rounds of corrections: the demonstrator takes over from the model; "
                                        "per-round MSE, assistive metrics, burden, closed-loop model choice"))
