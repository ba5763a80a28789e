"""The campaign stages that exist today, as job kinds (see :mod:`.jobs` for how to add one):

- ``collect`` — drive and record demonstrations as bags (:func:`lad.data.campaign.run_campaign`);
- ``build_dataset`` — a LAD dataset from the bags of one or more ``collect`` jobs;
- ``evaluate`` — laps of one driver with one assistant on one course; the four assistive metrics per lap.

An ``evaluate`` job's assistant is ``none``, ``simulated``, ``remote``, or the name of an *assistant loader*
(:func:`register_assistant_loader`) that builds an :class:`~lad.agents.assistant.Assistant` from a dependency's
result, e.g. a trained model: this is how learned assistants are evaluated once ``lad.learn`` registers one.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from lad.core.errors import ConfigError, NotFoundError
from lad.evaluate.campaign.jobs import JobContext, JobResult, finite_or_none, register_job_kind

BUILTIN_ASSISTANTS = ("none", "simulated", "remote")
_LOADERS: dict[str, Callable[[JobResult, Mapping[str, Any]], Any]] = {}


def register_assistant_loader(name: str, load: Callable[[JobResult, Mapping[str, Any]], Any]) -> None:
    """Let ``evaluate`` jobs use ``assistant: name``: ``load(ctx.inputs["model"], params)`` returns the
    :class:`~lad.agents.assistant.Assistant` (e.g. a ``LearnedAssistant`` read from the model file of a ``train``
    job's directory). The job must then depend on that job under the name ``model``.

    Raises:
        ConfigError: ``name`` is a built-in assistant or is registered already.
    """
    if name in BUILTIN_ASSISTANTS or name in _LOADERS:
        raise ConfigError("assistant loaders", "name", name, "a name that is neither built in nor registered")
    _LOADERS[name] = load


def _collect_units(params: Mapping[str, Any]) -> int:
    cells = len(params.get("courses", [1])) * len(params.get("drivers", [1])) * len(params.get("assistants", [1]))
    goals = params.get("sequences", 1) if params.get("random_goals") else len(params.get("tracks", [1]))
    return cells * goals * int(params.get("laps", 1))


@register_job_kind("collect", units=_collect_units, summary="drive and record demonstrations as bags")
def collect(ctx: JobContext) -> dict:
    """Record demonstrations: the parameters are :class:`lad.data.campaign.Campaign`'s fields (its seed is the
    job's seed unless ``seed`` is given); the bags go to ``bags/`` in the job's directory."""
    from lad.data.campaign import Campaign, run_campaign

    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in ctx.params.items() if k != "replicate"}
    fields.setdefault("seed", ctx.seed % 2**32)
    manifest_path = run_campaign(Campaign(**fields), ctx.workdir / "bags", command=["lad", "campaign", "run"],
                                 lap_progress=ctx.progress)
    manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    laps = [{k: e[k] for k in ("bag", "course", "goals_name", "driver", "assistant", "lap", "seed", "ticks")}
            | {"finish_time": e["finish_time"]} for e in manifest["bags"]]
    return {"bags": laps, "manifest": str(manifest_path.relative_to(ctx.workdir))}


@register_job_kind("build_dataset", summary="a LAD dataset from the collect jobs' bags")
def build_dataset_job(ctx: JobContext) -> dict:
    """A LAD dataset (``dataset/`` in the job's directory) from the bags of every dependency that is a
    ``collect`` job. Parameters: ``channels``, ``window``, ``near_range``, ``help_weight``, ``no_help_weight``,
    ``gaze``, the splits ``train``/``validation``/``test`` (course lists; default: the catalogue's roles), and
    ``max_laps``: use only the first that many laps of each ``collect`` job (0: all) — e.g. one lap of each of
    several courses, from the same jobs that give other datasets several laps of one course. A dependency that
    is an ``oversee`` job with recorded corrections gives its takeover spans only, one episode each, tagged with
    their round (:func:`lad.data.corrections.correction_segments`)."""
    from lad.data.bag_reader import read_demonstration
    from lad.data.corrections import correction_segments, read_corrections
    from lad.data.dataset import DatasetConfig, LadDataset, SplitRule, build_dataset
    from lad.data.preprocess import PreprocessConfig

    p = ctx.params
    max_laps = int(p.get("max_laps", 0))
    sources = []
    for _, result in sorted(ctx.inputs.items()):
        # An ``oversee`` job's bags are whole overseen laps: only their takeover spans are demonstrations.
        corrections = read_corrections(result.path / "bags") if result.value.get("corrections") else None
        for lap in result.value.get("bags", []):
            if not lap.get("bag") or (max_laps and lap["lap"] > max_laps):
                continue
            bag = result.path / "bags" / lap["bag"]
            if corrections is None:
                sources.append(lambda b=bag: read_demonstration(b))
            elif corrections["bags"].get(lap["bag"]):
                sources.append(lambda b=bag, spans=corrections["bags"][lap["bag"]], c=corrections: correction_segments(
                    read_demonstration(b), spans, round_index=c["round"], weight=c["weight"], context=c["context"]))
    config = DatasetConfig(preprocess=PreprocessConfig(n_channels=p.get("channels", 72), window=p.get("window", 20),
                                                       near_range=p.get("near_range", 0.3)),
                           help_weight=p.get("help_weight", 10.0), no_help_weight=p.get("no_help_weight", 1.0),
                           gaze=p.get("gaze", "auto"))
    rule = SplitRule(train=tuple(p["train"]) if p.get("train") else None, validation=tuple(p.get("validation", ())),
                     test=tuple(p.get("test", ())))
    out = build_dataset(sources, ctx.workdir / "dataset", config=config, splits=rule)
    ds = LadDataset(out)
    splits = {}
    for split in ("train", "validation", "test"):
        episodes = [ds.episodes[i] for i in ds.episode_indices(split)]
        rounds: dict[str, int] = {}
        for e in episodes:
            rounds[str(e.get("round", 0))] = rounds.get(str(e.get("round", 0)), 0) + int(e["length"])
        splits[split] = {"episodes": len(episodes), "frames": int(sum(e["length"] for e in episodes)),
                         "courses": sorted({e["course"] for e in episodes}), "rounds": rounds}
    return {"dataset": "dataset", "frames": int(ds.info["total_frames"]), "splits": splits}


def lap_cap(reference: JobResult, factor: float) -> float:
    """[s] a lap-time cap of ``factor`` × the longest lap of a finished ``evaluate`` job (the optimal driver's
    laps on the same course and goals): every lap of that reference counts, so the cap is at least ``factor``
    times each of them.

    Raises:
        ConfigError: ``factor`` is not positive, or a reference lap did not finish (its time is unknown).
    """
    if not factor > 0:
        raise ConfigError("evaluate", "lap_cap_factor", factor, "a positive multiple of the reference lap time")
    times = [lap["lap_time"] for lap in reference.value["laps"]]
    if not times or any(t is None for t in times):
        raise ConfigError("evaluate", "lap_cap", f"{sum(t is None for t in times)} of {len(times)} reference laps "
                          "unfinished", "a reference (the optimal driver) that finishes every lap: raise its "
                          "max_lap_time")
    return float(factor) * max(times)


@register_job_kind("evaluate", units=lambda params: int(params.get("laps", 1)),
                   summary="laps of a driver with an assistant; the assistive metrics per lap")
def evaluate(ctx: JobContext) -> dict:
    """Laps of one driver with one assistant: ``course``, ``goals`` (goal ids) or ``track``, ``driver``,
    ``assistant``, ``help_policy``, ``laps`` (side by side), ``wheelchair``, ``max_lap_time`` [s],
    ``arbitration``, ``safety``. With ``lap_cap_factor`` and a dependency named ``lap_cap`` (an ``evaluate``
    job of the optimal driver on the same goals), the cap is that factor × its longest lap
    (:func:`lap_cap`) instead of ``max_lap_time``. The driver's disability is a dependency ``disability``'s (a
    ``generate_driver`` job) or a ``disability`` document in the parameters, when there is one
    (:func:`.drivers.job_disability`); else the catalogue's of that name. Returns the four assistive metrics
    per lap (``None`` where a lap did not finish), whether each lap finished, and the cap [s] it ran with."""
    from lad.agents.help_policy import HelpPolicy
    from lad.control.arbitration import ArbitrationConfig
    from lad.control.safety import SafetyConfig
    from lad.evaluate.campaign.drivers import job_disability
    from lad.evaluate.metrics import METRICS, lap_metrics
    from lad.sim.spec_yaml import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    p = ctx.params
    course = get_course(p["course"])
    spec = get_spec(p.get("wheelchair", "arta"))
    goals = tuple(p["goals"]) if p.get("goals") else course.tracks[int(p.get("track", 1))]
    assistant_name = p.get("assistant", "none")
    assistant: Any = assistant_name
    make_remote = None
    if assistant_name == "remote":
        from lad.agents.remote_assistant import remote_assistant_factory

        make_remote = remote_assistant_factory(course, spec)
    elif assistant_name not in BUILTIN_ASSISTANTS:
        if assistant_name not in _LOADERS:
            raise NotFoundError(f"assistant {assistant_name!r}: neither built in ({', '.join(BUILTIN_ASSISTANTS)}) "
                                f"nor registered with register_assistant_loader")
        assistant = _LOADERS[assistant_name](ctx.inputs["model"], p)
    laps = int(p.get("laps", 1))
    cap = (lap_cap(ctx.inputs["lap_cap"], float(p["lap_cap_factor"])) if "lap_cap_factor" in p
           else float(p.get("max_lap_time", 600.0)))
    config = TriadConfig(arbitration=ArbitrationConfig(mode=p.get("arbitration", "ask_for_help")),
                         safety=SafetyConfig(mode=p.get("safety", "collision_avoidance")),
                         max_lap_time=cap, record_scans=False)
    seat = Seat(driver=p["driver"], assistant=assistant,
                help_policy=HelpPolicy(kind=p.get("help_policy", "always")))
    own = job_disability(ctx)  # a generated driver's or a disability file's; None: the catalogue's by name
    triad = Triad(course, spec, [seat] * laps, config, make_remote=make_remote,
                  disabilities=None if own is None else {p["driver"]: own})
    segments = len(goals) - 1
    trace = triad.run_lap(goals, seed=ctx.seed, progress=lambda done, total: ctx.progress(done // segments, laps))
    metrics = lap_metrics(trace)
    return {"laps": [{"lap": b + 1, "finished": bool(np.isfinite(metrics["lap_time"][b])),
                      **{name: finite_or_none(metrics[name][b]) for name in METRICS}} for b in range(laps)],
            "ticks": int(trace.time.shape[0]), "max_lap_time": cap}
