"""Recording demonstrations and building a LAD dataset from them, as job kinds (see
:mod:`lad.evaluate.campaign.engine.job` for how to add one):

- ``collect`` — drive and record demonstrations as bags (:func:`lad.data.recording.run_campaign`);
- ``build_dataset`` — a LAD dataset from the bags of one or more ``collect`` jobs.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from lad.evaluate.campaign.engine.job import JobContext, register_job_kind


def _collect_units(params: Mapping[str, Any]) -> int:
    cells = len(params.get("courses", [1])) * len(params.get("drivers", [1])) * len(params.get("assistants", [1]))
    goals = params.get("sequences", 1) if params.get("random_goals") else len(params.get("tracks", [1]))
    return cells * goals * int(params.get("laps", 1))


@register_job_kind("collect", units=_collect_units, drives=True,
                   summary="drive and record demonstrations as bags")
def collect(ctx: JobContext) -> dict:
    """Record demonstrations: the parameters are :class:`lad.data.recording.Campaign`'s fields (its seed is the
    job's seed unless ``seed`` is given); the bags go to ``bags/`` in the job's directory."""
    from lad.data.recording import Campaign, run_campaign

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
