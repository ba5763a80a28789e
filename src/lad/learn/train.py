"""Training GLAD (thesis §5.3.3): Adam on the MSE weighted by the sample weights, early stopping on the
validation course, explicit seeds, deterministic on CPU.

Batches are runs of consecutive windows (:mod:`lad.learn.batches`): each frame of a batch is convolved once
however many of its windows hold it, which makes an epoch several times cheaper than convolving every window's
20 frames (``lad bench train`` measures it against :mod:`lad.learn.reference`, the loop of batches of 32
independent windows, whose loss and gradients on a batch it equals).

One epoch is one pass over the training samples in an order drawn from the run's seed; after each epoch the
model is scored on the validation split (all its courses together, which decides early stopping, and each
course on its own, for the curves). The best epoch's weights are kept; training stops after ``patience``
epochs without an improvement of at least ``min_delta``. With the same seed, data and ``threads`` a run gives
the same weights, bit for bit.

Two backends train it (``TrainConfig.backend``), with the same batches, objective, Adam, early stopping and
run directory: ``"jax"`` (:mod:`lad.learn.backend_jax`, one compiled XLA step) and ``"torch"``
(:mod:`lad.learn.backend_torch`). Each writes the best epoch's weights as ``model.npz`` under the torch
network's parameter names (``lad.learn.glad_config.param_shapes``) and exports ``model.onnx`` from them; torch
runs also write ``checkpoint.pt`` (with the optimiser's state).

Example:
    >>> from lad.learn.inputs import load_training_data  # doctest: +SKIP
    >>> result = train_glad(load_training_data("out/dataset"), "out/runs/glad")  # doctest: +SKIP
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lad.core.errors import ConfigError, NotFoundError
from lad.learn.batches import epoch_batches, gather
from lad.learn.glad_config import GladConfig, param_shapes
from lad.learn.inputs import SplitData, TrainingData, help_mse, weighted_mse
from lad.learn.run import CHECKPOINT, write_config, write_losses, write_losses_csv, write_params, write_summary

LR_BATCH = 32  # the batch that TrainConfig.learning_rate is given for (the thesis')
BACKENDS = ("jax", "torch")


@dataclass(frozen=True, kw_only=True)
class TrainConfig:
    """How a network is trained.

    Args:
        learning_rate: Adam's step size for a batch of ``LR_BATCH`` (32, the thesis' batch); the step used is
            ``learning_rate * batch_size / 32`` (:attr:`step_size`), the same step per sample whatever the
            batch (the linear scaling rule, as timm's ``--lr-base``). ``lad bench train`` gives the validation
            loss it reaches beside batch 32's after equal epochs.
        batch_size: samples per step (the thesis drew 32 independent windows; here 32 as 4 runs of 8, see
            ``run_length``).
        run_length: consecutive windows per run of a batch (:func:`lad.learn.batches.epoch_batches`); 1 gives
            batches of independent windows, as the thesis drew them.
        max_epochs: upper bound on epochs.
        patience: epochs without a better validation loss before stopping.
        min_delta: how much lower a validation loss must be to count as better.
        weight_decay: Adam's L2 penalty.
        seed: initial weights, dropout and the order of samples.
        threads: CPU threads while training (results are bit-for-bit repeatable for a fixed value). torch:
            ``torch.set_num_threads`` for the run. jax: XLA's threading is fixed when jax is first imported in
            a process, so it is set then (1: one thread; more: XLA's pool over all cores; see
            :mod:`lad.learn.backend_jax`); a campaign's workers are processes of one thread each.
        max_train_samples: use at most this many training samples (an evenly spaced subset; 0: all).
        weighting: ``"dataset"`` (the dataset's help : no-help weights) or ``"lupi"`` (those times
            :func:`lad.learn.lupi.lupi_weights`, see ``lupi_*``).
        lupi_signal: with ``weighting="lupi"``, a dataset column holding the privileged (optimal) angular signal.
        lupi_scale: [stick units] agreement scale of the LUPI weights.
        pretrain_epochs: epochs of multimodal-autoencoder pre-training of the scan path (0: none).
        backend: ``"jax"`` or ``"torch"``: which library trains (the same network, objective and Adam).
    """

    learning_rate: float = 1e-3
    batch_size: int = 32
    run_length: int = 8
    max_epochs: int = 40
    patience: int = 5
    min_delta: float = 0.0
    weight_decay: float = 0.0
    seed: int = 0
    threads: int = 1
    max_train_samples: int = 0
    weighting: str = "dataset"
    lupi_signal: str = "privileged.intended"
    lupi_scale: float = 0.2
    pretrain_epochs: int = 0
    backend: str = "jax"

    @property
    def step_size(self) -> float:
        """Adam's step size for ``batch_size``: ``learning_rate`` scaled from a batch of ``LR_BATCH``."""
        return self.learning_rate * self.batch_size / LR_BATCH

    def __post_init__(self) -> None:
        if not (np.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ConfigError("TrainConfig", "learning_rate", self.learning_rate, "a positive step size")
        for name in ("batch_size", "run_length", "max_epochs", "patience", "threads"):
            if getattr(self, name) < 1:
                raise ConfigError("TrainConfig", name, getattr(self, name), "a positive integer")
        for name in ("min_delta", "weight_decay", "max_train_samples", "pretrain_epochs"):
            if getattr(self, name) < 0:
                raise ConfigError("TrainConfig", name, getattr(self, name), "a non-negative number")
        if self.weighting not in ("dataset", "lupi"):
            raise ConfigError("TrainConfig", "weighting", self.weighting, "'dataset' or 'lupi'")
        if self.backend not in BACKENDS:
            raise ConfigError("TrainConfig", "backend", self.backend, "'jax' or 'torch'")
        if not self.lupi_scale > 0:
            raise ConfigError("TrainConfig", "lupi_scale", self.lupi_scale, "a positive scale [stick units]")


@dataclass
class TrainResult:
    """What :func:`train_glad` returns (and writes to ``summary.json``).

    ``model`` is the trained network with the best epoch's weights: a :class:`lad.learn.glad.GladNet` (torch)
    or a :class:`lad.learn.backend_jax.JaxLearner` (jax); ``params`` the same weights as numpy arrays under
    the torch names, whichever the backend.
    """

    model: Any
    params: dict[str, np.ndarray] = field(default_factory=dict)
    history: list[dict[str, float]] = field(default_factory=list)
    best_epoch: int = 0
    best_validation: float = float("inf")
    seconds: float = 0.0
    summary: dict = field(default_factory=dict)


class Pruned(Exception):  # noqa: N818 -- raised by a tuner's per-epoch callback to stop a trial early
    """Raised by an ``on_epoch`` callback to stop training (e.g. an Optuna pruner)."""


def predict(model: Any, data: SplitData, samples: np.ndarray | None = None) -> np.ndarray:
    """The angular stick ``(N,)`` of a trained model (a :attr:`TrainResult.model` of either backend) for samples
    of a split (all when ``samples`` is None)."""
    if getattr(model, "backend", None) == "jax":
        return model.predict(data, samples)
    from lad.learn.backend_torch import predict as torch_predict

    return torch_predict(model, data, samples)


def train_samples(n: int, cap: int) -> np.ndarray:
    """The training samples used of ``n``: all, or ``cap`` evenly spaced ones (``TrainConfig.max_train_samples``)."""
    if cap and n > cap:
        return np.unique(np.linspace(0, n - 1, cap).round().astype(np.int64))
    return np.arange(n)


def make_learner(config: GladConfig, cfg: TrainConfig, *, channels: int, window: int):
    """The learner of ``cfg.backend``, with fresh weights from ``cfg.seed``."""
    kwargs = dict(channels=channels, window=window, seed=cfg.seed, threads=cfg.threads, batch_size=cfg.batch_size,
                  run_length=cfg.run_length, learning_rate=cfg.step_size, weight_decay=cfg.weight_decay)
    if cfg.backend == "jax":
        from lad.learn.backend_jax import JaxLearner

        return JaxLearner(config, **kwargs)
    try:
        from lad.learn.backend_torch import TorchLearner
    except ImportError as error:
        raise ConfigError("TrainConfig", "backend", "torch", f"'jax', or install torch (pip install "
                          f"'lad[torch]'): {error}") from None
    return TorchLearner(config, **kwargs)


def driver_baseline(data: SplitData) -> np.ndarray:
    """The driver's own angular stick as the prediction ``(N,)`` (the baseline every model must beat)."""
    return data.driver[data.last, 1]


def score(prediction: np.ndarray, data: SplitData, samples: np.ndarray | None = None) -> dict[str, float]:
    """``weighted_mse`` (the training objective) and ``help_mse`` (the thesis' predictive score)."""
    samples = np.arange(len(data)) if samples is None else samples
    last = data.last[samples]
    y, w, h = data.target[last], data.weight[last], data.help[last]
    return {"weighted_mse": weighted_mse(prediction, y, w), "help_mse": help_mse(prediction, y, h)}


def optimal_scores(prediction: np.ndarray, data: SplitData, samples: np.ndarray | None = None
                   ) -> dict[str, float] | None:
    """Help MSE against the optimal stick (``None`` without one): of the model, of the target itself (how far
    the demonstrating assistant was from optimal) and of the driver's input."""
    if data.optimal is None:
        return None
    samples = np.arange(len(data)) if samples is None else samples
    last = data.last[samples]
    optimal, h = data.optimal[last], data.help[last]
    return {"model_help_mse": help_mse(prediction, optimal, h),
            "target_help_mse": help_mse(data.target[last], optimal, h),
            "driver_input_help_mse": help_mse(data.driver[last, 1], optimal, h)}


def _epoch_scores(learner, data: TrainingData, monitors: Mapping[str, SplitData] | None = None
                  ) -> dict[str, float]:
    val = data.split("validation")
    prediction = learner.predict(val)
    row = {"validation": score(prediction, val)["weighted_mse"]}
    courses = val.courses()
    if len(courses) > 1:
        for course in courses:
            idx = val.of_course(course)
            row[f"validation:{course}"] = score(prediction[idx], val, idx)["weighted_mse"]
    for name, split in (monitors or {}).items():
        scores = score(learner.predict(split), split)
        row[f"monitor:{name}"], row[f"monitor_help:{name}"] = scores["weighted_mse"], scores["help_mse"]
    return row


def train_glad(data: TrainingData, out: str | Path | None, *, model_config: GladConfig | None = None,
               train_config: TrainConfig | None = None, weights: np.ndarray | None = None,
               progress: Callable[[int, int, dict], None] | None = None,
               on_epoch: Callable[[int, float], None] | None = None, extra_config: dict | None = None,
               score_splits: bool = True, monitors: Mapping[str, SplitData] | None = None,
               init_from: str | Path | None = None) -> TrainResult:
    """Train GLAD on ``data``; write the run to ``out`` (None: keep nothing on disk).

    Args:
        data: checked dataset (:func:`lad.learn.inputs.load_training_data`).
        out: the run directory.
        model_config: the architecture.
        train_config: the optimisation.
        weights: ``(F,)`` per-frame sample weights replacing the dataset's (e.g. LUPI's); None: the dataset's.
        progress: called after each epoch as ``progress(epoch, max_epochs, row)``.
        on_epoch: called after each epoch with the validation loss; may raise :class:`Pruned` to stop.
        extra_config: more entries for ``config.yaml`` (e.g. the dataset path).
        score_splits: score the best model on every split afterwards (``summary``); a tuner's trials skip it.
        monitors: more sample sets scored after every epoch, never used for early stopping (e.g. the thesis'
            fig. 5.7 validation sets); each adds the columns ``monitor:NAME`` (weighted MSE) and
            ``monitor_help:NAME`` (MSE on help samples) to the history. They must share the dataset's window
            and channels.
        init_from: a GLAD run directory (or a file in it) whose weights start the training (a warm start,
            e.g. from the last round's model); its architecture must be ``model_config``'s. None: weights drawn
            from the seed.
    """
    model_config = model_config or GladConfig()
    cfg = train_config or TrainConfig()
    train = data.split("train")
    data.split("validation")
    started = time.perf_counter()
    rng = np.random.default_rng(cfg.seed)
    learner = make_learner(model_config, cfg, channels=data.channels, window=data.window)
    try:
        if init_from is not None:
            from lad.learn.run import read_params

            start = Path(init_from)
            run_dir = start.parent if start.is_file() else start
            try:
                arrays, _ = read_params(run_dir)
                shapes = param_shapes(model_config, data.channels)
                if {k: tuple(np.shape(v)) for k, v in arrays.items()} != shapes:
                    raise ValueError("its parameters' names or shapes differ from this GladConfig's")
                learner.load(arrays)
            except (OSError, KeyError, ValueError, NotFoundError) as error:
                raise ConfigError("train_glad", "init_from", str(start), "a GLAD run (model.npz or checkpoint.pt) "
                                  "with this architecture and channels", str(error).splitlines()[0]) from None
        samples = train_samples(len(train), cfg.max_train_samples)
        pretrain_losses: list[float] = []
        if cfg.pretrain_epochs:
            pretrain_losses = learner.pretrain(train, epochs=cfg.pretrain_epochs, batch_size=cfg.batch_size,
                                               learning_rate=cfg.step_size, samples=samples)
        frame_weight = train.weight if weights is None else np.asarray(weights, dtype=np.float32)
        result = TrainResult(model=learner.model)
        best, stale = learner.arrays(), 0
        for epoch in range(1, cfg.max_epochs + 1):
            losses = []
            for chunk in epoch_batches(samples, rng, batch_size=cfg.batch_size, run_length=cfg.run_length):
                b = gather(train, chunk, frame_weight)
                batch_weight = float(b.weight.sum())
                if batch_weight <= 0:
                    continue
                losses.append((learner.step(b), batch_weight))
            total, total_weight = 0.0, 0.0
            for loss, batch_weight in losses:  # read after the epoch: a backend may run steps ahead of the host
                total += float(loss) * batch_weight
                total_weight += batch_weight
            row = {"epoch": epoch, "train": total / max(total_weight, 1e-12), **_epoch_scores(learner, data, monitors)}
            result.history.append(row)
            if out is not None:
                write_losses_csv(Path(out), result.history)
            if row["validation"] < result.best_validation - cfg.min_delta:
                result.best_validation, result.best_epoch = row["validation"], epoch
                best, stale = learner.arrays(), 0
            else:
                stale += 1
            if progress is not None:
                progress(epoch, cfg.max_epochs, row)
            if on_epoch is not None:
                on_epoch(epoch, row["validation"])
            if stale >= cfg.patience:
                break
        learner.load(best)
        result.params = best
        result.seconds = time.perf_counter() - started
        if score_splits or out is not None:
            result.summary = summarise(learner.model, data, result, predictor=learner.predict)
        result.summary.update(weighting=cfg.weighting, pretrain_losses=pretrain_losses, **learner.state())
        if out is not None:
            out = Path(out)
            write_config(out, {"model": "glad", "glad": model_config, "train": cfg, **(extra_config or {})})
            write_params(out, best, epoch=result.best_epoch, channels=data.channels, window=data.window)
            if cfg.backend == "torch":
                import torch

                torch.save({"state_dict": learner.model.state_dict(), "epoch": result.best_epoch,
                            "channels": data.channels, "window": data.window,
                            "optimizer": learner.optimiser.state_dict()}, out / CHECKPOINT)
            write_losses(out, result.history)
            from lad.learn.export import export_onnx_arrays

            export_onnx_arrays(best, model_config, out, channels=data.channels, window=data.window)
            write_summary(out, result.summary)
        return result
    finally:
        if hasattr(learner, "close"):
            learner.close()


def summarise(model: object, data: TrainingData, result: TrainResult | None, *,
              predictor: Callable[[SplitData], np.ndarray]) -> dict:
    """Scores of the model and of the driver-input baseline on every split, per course; against the optimal
    stick too when the dataset records it (``optimal``)."""
    splits = {}
    for name, split in data.splits.items():
        prediction, baseline = predictor(split), driver_baseline(split)
        entry = {"samples": len(split), "model": score(prediction, split), "driver_input": score(baseline, split),
                 "courses": {}}
        if split.optimal is not None:
            entry["optimal"] = optimal_scores(prediction, split)
        for course in split.courses():
            idx = split.of_course(course)
            entry["courses"][course] = {"model": score(prediction[idx], split, idx),
                                        "driver_input": score(baseline[idx], split, idx)}
        splits[name] = entry
    summary = {"dataset": str(data.root), "window": data.window, "channels": data.channels,
               "range_max": data.range_max, "preprocess": data.preprocess, "splits": splits}
    if result is not None:
        summary.update(best_epoch=result.best_epoch, epochs=len(result.history), seconds=round(result.seconds, 2),
                       best_validation=result.best_validation)
    return summary
