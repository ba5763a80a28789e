"""Learning inside campaigns: the ``train`` and ``select_model`` job kinds and the ``learned`` assistant loader.

- ``train`` fits GLAD or a chapter-4 baseline (:mod:`lad.learn`) on a ``build_dataset`` job's dataset; the run
  directory (config, losses, checkpoint, ``model.onnx`` for GLAD, ``model.pkl`` for a baseline, summary) goes
  to ``run/`` in the job's directory, and the job's JSON holds the per-epoch history and every split's scores.
- ``select_model`` copies the run of the ``train`` dependency with the lowest validation loss (model selection
  on the validation course, never the test course): what the assistive experiments drive with.
- ``evaluate`` jobs with ``assistant: learned`` and a dependency named ``model`` (a ``train`` or
  ``select_model`` job) drive with that run's :class:`lad.learn.assistant.LearnedAssistant` (onnxruntime).

torch, scikit-learn and onnxruntime are imported only inside :mod:`lad.learn`, when a job runs.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.job import JobContext, JobResult, finite_or_none, register_job_kind
from lad.evaluate.campaign.jobs.laps import register_assistant_loader

RUN = "run"
SPLITS = ("train", "validation", "test")
EPOCHS = 40  # a GLAD train job's epochs when its parameters do not say


def dataset_path(result: JobResult) -> Path:
    """The LAD dataset directory of a finished ``build_dataset`` job."""
    return result.path / result.value["dataset"]


def _plain_scores(scores: Mapping[str, float]) -> dict[str, float | None]:
    return {name: finite_or_none(value) for name, value in scores.items()}


def _split_scores(summary: dict) -> dict[str, dict]:
    """``summary.json``'s splits as JSON-safe numbers: model and driver-input MSEs, samples, per course, and the
    help MSEs against the optimal stick where the dataset records it (``optimal``: model, target, driver input)."""
    out = {}
    for split, entry in summary["splits"].items():
        out[split] = {"samples": int(entry["samples"]), "model": _plain_scores(entry["model"]),
                      "driver_input": _plain_scores(entry["driver_input"]),
                      **({"optimal": _plain_scores(entry["optimal"])} if entry.get("optimal") else {}),
                      "courses": {c: {"model": _plain_scores(s["model"])} for c, s in entry["courses"].items()}}
    return out


def _train_samples(ctx: JobContext) -> int:
    """The cap on training samples: ``max_train_samples``, and the smallest training split among the
    ``equal_to`` dependencies (equal-size training sets, fig. 5.8); 0: no cap."""
    caps = [int(ctx.params.get("max_train_samples", 0))]
    caps += [int(ctx.inputs[name].value["splits"]["train"]["frames"]) for name in ctx.params.get("equal_to", [])]
    caps = [c for c in caps if c > 0]
    return min(caps) if caps else 0


def _monitors(ctx: JobContext, data) -> dict[str, Any]:
    """The per-epoch monitor sets (fig. 5.7): ``monitors`` maps a name to ``[dependency, split]``, each set cut
    to the size of the smallest (evenly spaced samples), so that their losses compare like for like."""
    import dataclasses

    import numpy as np

    from lad.learn.inputs import load_training_data

    spec = ctx.params.get("monitors", {})
    if not spec:
        return {}
    sets = {}
    for name, (dep, split) in spec.items():
        loaded = data if dep == "dataset" else load_training_data(dataset_path(ctx.inputs[dep]), need=(split,))
        if loaded.window != data.window or loaded.channels != data.channels:
            raise ConfigError("train", f"monitors.{name}", dep, "a dataset with the training dataset's window and "
                              f"channels ({data.window}, {data.channels})")
        sets[name] = loaded.split(split)
    size = min(len(s) for s in sets.values())
    out = {}
    for name, s in sets.items():
        keep = np.unique(np.linspace(0, len(s) - 1, size).round().astype(np.int64))
        out[name] = dataclasses.replace(s, windows=s.windows[keep])
    return out


def _units(params: Mapping[str, Any]) -> int:
    """Progress units of a ``train`` job: GLAD's epochs (early stopping ends it sooner: the rest count when it
    finishes); a baseline is one fit."""
    return int(params.get("epochs", EPOCHS)) if params.get("model", "glad") == "glad" else 1


@register_job_kind("train", version="2", units=_units, summary="fit GLAD or a baseline on a dataset job's data")
def train(ctx: JobContext) -> dict:
    """Fit a model on the ``dataset`` dependency's training split (early stopping on its validation split).

    Parameters: ``model`` (``glad`` or a baseline of :data:`lad.learn.baselines.MODELS`), ``replicate`` (the
    training seed comes from the job's seed, so replicates differ), ``epochs``, ``patience``,
    ``learning_rate``, ``batch_size``, ``run_length``, ``backend`` (:class:`lad.learn.train.TrainConfig`'s
    defaults when absent; a worker process trains on one thread), ``max_train_samples``, ``weighting`` and
    ``lupi_signal`` (GLAD's sample weights), ``equal_to`` (dependency names: cap the training samples to the
    smallest of their training splits), ``monitors`` (see :func:`_monitors`), ``glad`` (GladConfig fields), and a
    dependency named ``init`` (a ``train`` or ``select_model`` job: GLAD starts from its weights, a warm start);
    with ``init``, ``round`` (a correction round k ≥ 1): when the dataset holds no frame of round k, the job
    trains nothing and returns ``init``'s model unchanged (``carried_forward``);
    baselines: ``reducer``, ``memory``, ``max_kernel_points``, ``search_trials``.

    Returns the run's directory name, the training seed, samples used, the per-epoch history (GLAD) and the
    scores of the best model on every split (weighted and help-only MSE; the driver-input baseline).
    """
    from lad.learn.inputs import load_training_data
    from lad.learn.run import read_summary

    p = ctx.params
    if "init" in ctx.inputs and int(p.get("round", 0)) and not _frames_of_round(ctx, int(p["round"])):
        return _carried_forward(ctx)
    data = load_training_data(dataset_path(ctx.inputs["dataset"]))
    seed = ctx.seed % 2**32
    cap = _train_samples(ctx)
    run = ctx.workdir / RUN
    model = p.get("model", "glad")
    history: list[dict] = []
    monitors = _monitors(ctx, data)
    if model == "glad":
        from lad.learn.glad_config import GladConfig
        from lad.learn.train import TrainConfig, train_glad

        glad = GladConfig(**p.get("glad", {}))
        glad.check_channels(data.channels)
        epochs = int(p.get("epochs", EPOCHS))
        defaults = TrainConfig()
        config = TrainConfig(max_epochs=epochs, patience=int(p.get("patience", defaults.patience)),
                             learning_rate=float(p.get("learning_rate", defaults.learning_rate)),
                             batch_size=int(p.get("batch_size", defaults.batch_size)),
                             run_length=int(p.get("run_length", defaults.run_length)), seed=seed, threads=1,
                             max_train_samples=cap, weighting=p.get("weighting", defaults.weighting),
                             lupi_signal=p.get("lupi_signal", defaults.lupi_signal),
                             backend=p.get("backend", defaults.backend))
        start = ctx.inputs["init"].path / ctx.inputs["init"].value["run"] if "init" in ctx.inputs else None
        result = train_glad(data, run, model_config=glad, train_config=config, monitors=monitors, init_from=start,
                            progress=lambda epoch, total, row: ctx.progress(epoch, epochs),
                            extra_config={"dataset": str(dataset_path(ctx.inputs["dataset"]))})
        history = [{k: v if isinstance(v, int) else finite_or_none(v) for k, v in row.items()}
                   for row in result.history]
        best_epoch, best_validation = result.best_epoch, finite_or_none(result.best_validation)
    else:
        from lad.learn.baselines import BaselineConfig, train_baseline

        config = BaselineConfig(model=model, reducer=p.get("reducer", "full"), memory=int(p.get("memory", 1)),
                                max_kernel_points=int(p.get("max_kernel_points", 1500)),
                                search_trials=int(p.get("search_trials", 0)), max_train_samples=cap, seed=seed)
        train_baseline(data, run, config, extra_config={"dataset": str(dataset_path(ctx.inputs["dataset"]))})
        best_epoch, best_validation = 0, None
    summary = read_summary(run)
    splits = _split_scores(summary)
    if best_validation is None:
        best_validation = splits["validation"]["model"]["weighted_mse"]
    used = min(cap, len(data.split("train"))) if cap else len(data.split("train"))
    return {"run": RUN, "model": model, "seed": seed, "train_samples": used, "best_epoch": best_epoch,
            "best_validation": best_validation, "history": history, "splits": splits,
            "monitor_samples": {name: len(split) for name, split in monitors.items()}}


def _frames_of_round(ctx: JobContext, k: int) -> int:
    """Training frames the ``dataset`` dependency holds from correction round ``k``."""
    return int(ctx.inputs["dataset"].value["splits"]["train"].get("rounds", {}).get(str(k), 0))


def _carried_forward(ctx: JobContext) -> dict:
    """A correction round that recorded no correction: its dataset is the previous round's, so there is nothing
    to learn from, and the warm start's model (the ``init`` dependency) is this round's, unchanged. Training it
    further on the same data would only be more epochs of round 0, not learning from corrections."""
    from lad.learn.run import read_summary

    init = ctx.inputs["init"]
    shutil.copytree(init.path / init.value["run"], ctx.workdir / RUN)
    summary = read_summary(ctx.workdir / RUN)
    splits = _split_scores(summary)
    return {"run": RUN, "model": "glad", "seed": init.value["seed"], "train_samples": splits["train"]["samples"],
            "best_epoch": 0, "best_validation": init.value["best_validation"], "history": [], "splits": splits,
            "monitor_samples": {}, "carried_forward": True}


@register_job_kind("select_model", version="1", summary="the train dependency with the lowest validation loss")
def select_model(ctx: JobContext) -> dict:
    """Copy the run of the dependency (a ``train`` job) with the lowest ``best_validation`` (ties: the first by
    name) into ``run/``; return which one it was and every candidate's validation loss."""
    candidates = {name: result.value["best_validation"] for name, result in sorted(ctx.inputs.items())}
    if not candidates:
        raise ConfigError("select_model", "deps", candidates, "at least one train job")
    best = min(candidates, key=lambda name: (math.inf if candidates[name] is None else candidates[name], name))
    chosen = ctx.inputs[best]
    shutil.copytree(chosen.path / chosen.value["run"], ctx.workdir / RUN)
    return {"run": RUN, "chosen": best, "chosen_key": chosen.key, "seed": chosen.value["seed"],
            "best_validation": candidates[best], "candidates": candidates}


def load_learned(result: JobResult, params: Mapping[str, Any]):
    """The ``learned`` assistant: the GLAD run of a ``train`` or ``select_model`` job, run by onnxruntime."""
    from lad.learn.assistant import LearnedAssistant

    return LearnedAssistant.from_run(result.path / result.value["run"])


register_assistant_loader("learned", load_learned)
