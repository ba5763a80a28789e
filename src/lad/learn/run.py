"""A training run's directory: what was trained, on what, how it went, and the model itself.

::

    RUN/
      config.yaml      model kind, the model's and the training's configs, the dataset and its preprocessing
      losses.csv       per epoch: training loss, validation loss (all validation courses, then each)
      losses.png       the same as curves
      model.npz        GLAD: the best epoch's weights, one array per torch state_dict name (either backend)
      checkpoint.pt    GLAD trained by torch: the same weights as a torch checkpoint, with the optimiser's state
      model.onnx       GLAD: the exported network, what :class:`lad.learn.assistant.LearnedAssistant` runs
      model.pkl        baselines: the fitted reducer and regressor (pickle)
      summary.json     best epoch, losses, the driver-input baseline, timings

``config.yaml`` is also what ``lad tune`` writes as its best configuration and what ``lad train --config``
reads, so a tuned configuration trains again with the same command.
"""

from __future__ import annotations

import csv
import json
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lad.core.errors import ConfigError, NotFoundError

CONFIG, LOSSES_CSV, LOSSES_PNG, CHECKPOINT, ONNX, PICKLE, SUMMARY, PARAMS = (
    "config.yaml", "losses.csv", "losses.png", "checkpoint.pt", "model.onnx", "model.pkl", "summary.json",
    "model.npz")
PARAMS_META = "__meta__"  # model.npz's entry of the epoch, channels and window (the rest are parameters)


def to_plain(value: Any) -> Any:
    """Dataclasses and tuples as YAML-friendly dicts and lists."""
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: to_plain(v) for k, v in value.items()}
    return value


def from_plain(cls: type, values: dict | None, source: str) -> Any:
    """``cls(**values)`` with unknown keys reported as a :class:`ConfigError` naming ``source``."""
    values = dict(values or {})
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(source, f"{cls.__name__}.{unknown[0]}", values[unknown[0]],
                          f"one of the keys {', '.join(sorted(known))}")
    return cls(**values)


def write_config(run: Path, config: dict) -> Path:
    """``RUN/config.yaml``."""
    run.mkdir(parents=True, exist_ok=True)
    path = run / CONFIG
    path.write_text(yaml.safe_dump(to_plain(config), sort_keys=False), encoding="utf-8")
    return path


def read_config(path: str | Path) -> dict:
    """A run's ``config.yaml`` (give the run directory or the file)."""
    path = Path(path)
    if path.is_dir():
        path = path / CONFIG
    if not path.exists():
        raise NotFoundError(f"{path} does not exist: give a run directory written by `lad train` (or its "
                            "config.yaml, or a `lad tune` best.yaml)")
    try:
        config = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as error:
        raise ConfigError(path, "", problem=f"is not valid YAML ({error})") from None
    if not isinstance(config, dict):
        raise ConfigError(path, "", config, "a mapping with keys model, train, ...")
    return config


def write_losses_csv(run: Path, history: list[dict[str, float]]) -> Path:
    """``losses.csv`` from one dict per epoch (written after every epoch, so a run can be watched)."""
    run.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(k for row in history for k in row))
    csv_path = run / LOSSES_CSV
    with csv_path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(history)
    return csv_path


def write_losses(run: Path, history: list[dict[str, float]]) -> tuple[Path, Path]:
    """``losses.csv`` and ``losses.png`` from one dict per epoch (``epoch``, ``train``, ``validation``, ...)."""
    columns = list(dict.fromkeys(k for row in history for k in row))
    csv_path = write_losses_csv(run, history)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    epochs = [row["epoch"] for row in history]
    for name in columns:
        if name == "epoch":
            continue
        ax.plot(epochs, [row.get(name, float("nan")) for row in history], marker=".", label=name,
                linewidth=2.0 if name in ("train", "validation") else 1.0)
    ax.set_xlabel("epoch")
    ax.set_ylabel("weighted MSE")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{run.name}: losses per epoch")
    fig.tight_layout()
    png_path = run / LOSSES_PNG
    fig.savefig(png_path)
    plt.close(fig)
    return csv_path, png_path


def write_summary(run: Path, summary: dict) -> Path:
    """``summary.json``."""
    path = run / SUMMARY
    path.write_text(json.dumps(to_plain(summary), indent=2) + "\n", encoding="utf-8")
    return path


def read_summary(run: str | Path) -> dict:
    """``summary.json`` of a run."""
    path = Path(run) / SUMMARY
    if not path.exists():
        raise NotFoundError(f"{run} has no {SUMMARY}: is it a run directory written by `lad train`?")
    return json.loads(path.read_text(encoding="utf-8"))




def write_params(run: Path, params: dict, *, epoch: int, channels: int, window: int) -> Path:
    """``RUN/model.npz``: GLAD's parameters ``{torch state_dict name: array}`` and ``[epoch, channels, window]``."""
    run.mkdir(parents=True, exist_ok=True)
    path = run / PARAMS
    np.savez(path, **{k: np.asarray(v, dtype=np.float32) for k, v in params.items()},
             **{PARAMS_META: np.array([epoch, channels, window], dtype=np.int64)})
    return path


def read_params(run: str | Path) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    """A GLAD run's weights ``{torch state_dict name: float32 array}`` and ``{"epoch", "channels", "window"}``,
    from ``model.npz`` (written by either backend) or, for runs that have none, torch's ``checkpoint.pt``."""
    run = Path(run)
    if (run / PARAMS).exists():
        with np.load(run / PARAMS) as stored:
            params = {k: stored[k] for k in stored.files if k != PARAMS_META}
            epoch, channels, window = (int(v) for v in stored[PARAMS_META])
        return params, {"epoch": epoch, "channels": channels, "window": window}
    if (run / CHECKPOINT).exists():
        import torch

        checkpoint = torch.load(run / CHECKPOINT, weights_only=False)
        params = {k: v.detach().numpy() for k, v in checkpoint["state_dict"].items()}
        return params, {k: int(checkpoint[k]) for k in ("epoch", "channels", "window")}
    raise NotFoundError(f"{run} holds no GLAD weights ({PARAMS} or {CHECKPOINT}): train one with "
                        "`lad train DATASET --model glad --out RUN`")
