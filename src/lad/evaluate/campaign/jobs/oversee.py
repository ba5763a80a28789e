"""The ``oversee`` job kind: laps of a driver assisted by a model while a demonstrator watches and takes over
(:class:`lad.triad.overseer.Overseer`), the rounds of learning from corrections (``corrections`` experiment,
:mod:`lad.evaluate.campaign.experiments.corrections`).

An ``oversee`` job drives ``laps`` laps side by side on one course with the ``model`` dependency's GLAD run
assisting, seated with the ``takeover`` arbitration (the model's angular with the driver's linear stick while
it leads, the demonstrator's whole stick while it has taken over). It returns per lap the four assistive
metrics and the assistant's *burden* (seconds driven, seconds taken over, takeovers); with ``record`` it also
writes every lap as a bag into ``bags/`` and the takeover spans into ``bags/corrections.json``
(:mod:`lad.data.corrections`), which a ``build_dataset`` job cuts into correction episodes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.job import JobContext, finite_or_none, register_job_kind
from lad.evaluate.campaign.jobs.laps import lap_cap

DEMONSTRATORS = ("simulated", "remote")


def _laps(params: Mapping[str, Any]) -> int:
    return int(params.get("laps", 1))


@register_job_kind("oversee", units=_laps, drives=True,
                   summary="laps assisted by a model, a demonstrator taking over")
def oversee(ctx: JobContext) -> dict:
    """Overseen laps: ``course``, ``goals`` or ``track``, ``driver``, ``demonstrator`` (``simulated`` or
    ``remote``), ``laps``, ``wheelchair``, ``help_policy``, ``max_lap_time`` [s] (or ``lap_cap_factor`` with a
    ``lap_cap`` dependency), the takeover rule's ``threshold``, ``hold`` [s], ``release`` [s], ``driver_margin``
    (null: the driver's stick is not consulted); ``record``
    (write bags and ``corrections.json``), ``round`` and ``weight`` (of the corrections), ``context`` [s].
    The ``model`` dependency is a ``train`` or ``select_model`` job."""
    from lad.agents.assistant import SimulatedAssistant
    from lad.agents.help_policy import HelpPolicy
    from lad.control.arbitration import ArbitrationConfig
    from lad.control.safety import SafetyConfig
    from lad.evaluate.campaign.jobs.train import load_learned
    from lad.evaluate.metrics import METRICS, lap_metrics
    from lad.sim.spec_yaml import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.triad.overseer import Overseer, TakeoverRule
    from lad.world.catalogue import get_course

    p = ctx.params
    course = get_course(p["course"])
    spec = get_spec(p.get("wheelchair", "arta"))
    goals = tuple(p["goals"]) if p.get("goals") else course.tracks[int(p.get("track", 1))]
    name = p.get("demonstrator", "simulated")
    if name == "simulated":
        demonstrator = SimulatedAssistant()
    elif name == "remote":
        from lad.agents.remote_assistant import remote_assistant_factory

        demonstrator = remote_assistant_factory(course, spec)()
    else:
        raise ConfigError("oversee", "demonstrator", name, " or ".join(DEMONSTRATORS))
    laps, record = int(p.get("laps", 1)), bool(p.get("record", False))
    cap = (lap_cap(ctx.inputs["lap_cap"], float(p["lap_cap_factor"])) if "lap_cap_factor" in p
           else float(p.get("max_lap_time", 600.0)))
    config = TriadConfig(arbitration=ArbitrationConfig(mode="takeover"),
                         safety=SafetyConfig(mode=p.get("safety", "collision_avoidance")),
                         max_lap_time=cap, record_scans=record)
    margin = p.get("driver_margin", TakeoverRule.driver_margin)
    rule = TakeoverRule(threshold=float(p.get("threshold", 0.4)), hold=float(p.get("hold", 1.0)),
                        release=float(p.get("release", 1.0)),
                        driver_margin=None if margin is None else float(margin), dt=config.sim.dt)
    overseer = Overseer(load_learned(ctx.inputs["model"], p), demonstrator, rule)
    seat = Seat(driver=p["driver"], assistant=overseer, help_policy=HelpPolicy(kind=p.get("help_policy", "always")))
    triad = Triad(course, spec, [seat] * laps, config)
    segments = len(goals) - 1
    trace = triad.run_lap(goals, seed=ctx.seed, progress=lambda done, total: ctx.progress(done // segments, laps))
    log = overseer.takeover_log()  # (ticks, B): who led each tick
    metrics = lap_metrics(trace)
    spans: dict[str, list[list[float]]] = {}
    names = [f"lap-{b + 1}" for b in range(laps)]
    if record:
        from lad.data.bag_writer import record_trace
        from lad.data.corrections import takeover_spans, write_corrections

        record_trace(trace, ctx.workdir / "bags", spec=spec, course=course, names=names,
                     metadata={"lad.round": str(int(p.get("round", 1))), "lad.demonstrator": name})
        for b, bag in enumerate(names):
            ticks = np.flatnonzero(trace.lap_ticks(b))
            spans[bag] = takeover_spans(log[ticks, b], trace.time[ticks])
        write_corrections(ctx.workdir / "bags", spans, round_index=int(p.get("round", 1)),
                          weight=float(p.get("weight", 1.0)), context=float(p.get("context", 1.9)))
    out = []
    for b in range(laps):
        ticks = np.flatnonzero(trace.lap_ticks(b))
        taken = log[ticks, b]
        starts = int(np.count_nonzero(np.diff(np.concatenate([[False], taken]).astype(np.int8)) == 1))
        out.append({"lap": b + 1, "finished": bool(np.isfinite(metrics["lap_time"][b])),
                    **{m: finite_or_none(metrics[m][b]) for m in METRICS},
                    "driven_s": float(len(ticks) * trace.dt), "takeover_s": float(np.count_nonzero(taken) * trace.dt),
                    "takeovers": starts, "bag": names[b] if record else None,
                    "corrections": len(spans.get(names[b], []))})
    return {"laps": out, "ticks": int(trace.time.shape[0]), "max_lap_time": cap, "recorded": record,
            "corrections": record, "bags": [{"bag": lap["bag"], "lap": lap["lap"]} for lap in out if record]}


def closed_loop_score(helped: list[dict], alone: list[dict], cap: float, alone_cap: float) -> float:
    """The assistive score of a model on a few laps (lower is better): the mean over the four metrics of the
    assisted mean ÷ the unassisted mean (1: no better than the driver alone; a metric that is 0 unassisted
    counts 1 if it stays 0, else 2). Laps are ``evaluate`` results; an unfinished lap's lap time is its cap
    (censored, as the assistive tables count it)."""
    from lad.evaluate.metrics import METRICS

    def mean(laps: list[dict], metric: str, lap_cap: float) -> float:
        values = [lap_cap if metric == "lap_time" and not lap["finished"] else lap[metric] for lap in laps]
        values = [v for v in values if v is not None and np.isfinite(v)]
        return float(np.mean(values)) if values else float("nan")

    ratios = []
    for m in METRICS:
        a, u = mean(helped, m, cap), mean(alone, m, alone_cap)
        if not (np.isfinite(a) and np.isfinite(u)):
            ratios.append(2.0)
        elif u > 0:
            ratios.append(a / u)
        else:
            ratios.append(1.0 if a <= 0 else 2.0)
    return float(np.mean(ratios))


PREVIOUS = "previous"  # select_closed_loop's candidate that the others must beat (the model in use)


@register_job_kind("select_closed_loop", drives=True,
                   summary="the model whose laps on the validation course assist best")
def select_closed_loop(ctx: JobContext) -> dict:
    """Choose among models by driving: dependencies ``model-<name>`` (a ``train``, ``select_model`` or
    ``select_closed_loop`` job) and ``laps-<name>`` (its ``evaluate`` job on the validation course), and
    ``none`` (the driver unassisted there). The one with the lowest :func:`closed_loop_score` is copied into
    ``run/``; ties go to the candidate named ``previous`` (:data:`PREVIOUS`: the model in use, which a
    correction round's retrained models must beat to replace it), else to the first by name. Every candidate's
    score and validation loss come back."""
    import math
    import shutil

    alone = ctx.inputs["none"].value
    names = sorted(name[len("model-"):] for name in ctx.inputs if name.startswith("model-"))
    if not names:
        raise ConfigError("select_closed_loop", "deps", sorted(ctx.inputs), "model-<name> and laps-<name> jobs")
    scores = {}
    for name in names:
        laps = ctx.inputs[f"laps-{name}"].value
        scores[name] = closed_loop_score(laps["laps"], alone["laps"], laps["max_lap_time"], alone["max_lap_time"])
    best = min(names, key=lambda n: (scores[n] if math.isfinite(scores[n]) else math.inf, n != PREVIOUS, n))
    chosen = ctx.inputs[f"model-{best}"]
    shutil.copytree(chosen.path / chosen.value["run"], ctx.workdir / "run")
    return {"run": "run", "chosen": best, "chosen_key": chosen.key, "seed": chosen.value["seed"],
            "best_validation": chosen.value["best_validation"], "scores": scores,
            "validation": {n: ctx.inputs[f"model-{n}"].value["best_validation"] for n in names}}
