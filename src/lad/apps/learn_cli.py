"""``lad train`` and ``lad tune``: models that learn the assistant's angular command from a LAD dataset."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

_COLUMNS = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())


def _score_table(summary: dict, title: str) -> Table:
    table = Table(title=title, title_justify="left")
    with_optimal = any("optimal" in entry for entry in summary["splits"].values())
    columns = ["split", "course", "samples", "model MSE (w)", "driver input MSE (w)", "model MSE (help)",
               "driver input MSE (help)"] + (["model vs optimal (help)", "target vs optimal (help)"] if with_optimal
                                             else [])
    for column in columns:
        table.add_column(escape(column), justify="left" if column in ("split", "course") else "right")
    for split, entry in summary["splits"].items():
        for course, scores in {"(all)": entry, **entry["courses"]}.items():
            if course != "(all)" and len(entry["courses"]) == 1:
                continue
            row = [split, course, str(entry["samples"]) if course == "(all)" else "",
                   f"{scores['model']['weighted_mse']:.4f}", f"{scores['driver_input']['weighted_mse']:.4f}",
                   f"{scores['model']['help_mse']:.4f}", f"{scores['driver_input']['help_mse']:.4f}"]
            if with_optimal:
                optimal = scores.get("optimal")
                row += ([f"{optimal['model_help_mse']:.4f}", f"{optimal['target_help_mse']:.4f}"] if optimal
                        else ["", ""])
            table.add_row(*row)
    return table


def train(
    *,
    dataset: Path = typer.Argument(None, help="A LAD dataset directory (lad dataset build)."),
    out: Path = typer.Option(None, help="The run directory to write (config, losses, checkpoint, model)."),
    model: str = typer.Option("glad", help="glad, or a baseline (lad train --list shows them)."),
    reducer: str = typer.Option("full", help="Baselines: the scan reducer (full, none, subsample-N, pca-P, "
                                "autoencoder-N, valid-average-N)."),
    config: Path = typer.Option(None, help="A YAML config (a run's config.yaml or `lad tune`'s best.yaml)."),
    epochs: int = typer.Option(None, help="GLAD: maximum epochs (overrides the config)."),
    patience: int = typer.Option(None, help="GLAD: early-stopping patience in epochs."),
    seed: int = typer.Option(None, help="Seed of weights, dropout and sample order."),
    learning_rate: float = typer.Option(None, help="GLAD: Adam's step size for a batch of 32 (scaled with "
                                       "the batch: 4x at the default 128)."),
    max_train_samples: int = typer.Option(None, help="Use at most this many training samples (0: all)."),
    memory: int = typer.Option(None, help="Baselines: frames of the window fed, flattened (1: the last)."),
    search: int = typer.Option(None, help="Baselines: trials of cross-validated hyperparameter search (0: none)."),
    lupi: str = typer.Option(None, help="GLAD: LUPI importance weights from the agreement between the target "
                             "and this column's privileged signal (privileged.intended: the optimal command, "
                             "recorded by every simulated lap)."),
    pretrain_epochs: int = typer.Option(None, help="GLAD: epochs of multimodal-autoencoder pre-training."),
    threads: int = typer.Option(None, help="GLAD: CPU threads while training (default 1: repeatable; jax: more "
                                "than 1 uses all cores)."),
    backend: str = typer.Option(None, help="GLAD: the learning library, jax or torch (the same network and "
                                "training; overrides the config)."),
    overwrite: bool = typer.Option(False, help="Replace an existing run directory."),
    list_models: bool = typer.Option(False, "--list", help="List the models and reducers, then exit."),
) -> None:
    """Train a model on the training split, stopping early on the validation course; score every split.

    Example: lad train out/dataset --model glad --out out/runs/glad

    With torch: lad train out/dataset --model glad --backend torch --out out/runs/glad-torch

    Baseline: lad train out/dataset --model gradient-boosting --reducer pca-90 --out out/runs/gb-pca90
    """
    import dataclasses

    from lad.core.errors import DatasetError, InputError
    from lad.learn.baselines import MODELS, REDUCERS, BaselineConfig, train_baseline
    from lad.learn.glad_config import GladConfig
    from lad.learn.inputs import load_training_data
    from lad.learn.run import from_plain, read_config
    from lad.learn.train import TrainConfig, train_glad

    console = Console()
    if list_models:
        console.print("models: glad, " + ", ".join(MODELS))
        console.print("reducers: " + ", ".join(REDUCERS))
        return
    if dataset is None or out is None:
        raise InputError("lad train", "DATASET and --out", expected="a dataset directory and a run directory, e.g. "
                         "lad train out/dataset --model glad --out out/runs/glad")
    if model != "glad" and model not in MODELS:
        raise InputError("lad train", "--model", model, "glad or one of " + ", ".join(MODELS))
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise DatasetError(out, "exists already", "choose a new --out or pass --overwrite")
    loaded = read_config(config) if config is not None else {}
    data = load_training_data(dataset)  # every check before any training
    if overwrite and out.exists():
        import shutil

        shutil.rmtree(out)  # nothing of an older run may look like part of this one
    extra = {"dataset": str(dataset)}
    with Progress(*_COLUMNS, console=console, transient=True) as bar:
        if model == "glad":
            glad = from_plain(GladConfig, loaded.get("glad"), str(config))
            cfg = from_plain(TrainConfig, loaded.get("train"), str(config))
            overrides = {"max_epochs": epochs, "patience": patience, "seed": seed, "learning_rate": learning_rate,
                         "max_train_samples": max_train_samples, "pretrain_epochs": pretrain_epochs,
                         "threads": threads, "backend": backend}
            if lupi is not None:
                overrides.update(weighting="lupi", lupi_signal=lupi)
            cfg = dataclasses.replace(cfg, **{k: v for k, v in overrides.items() if v is not None})
            glad.check_channels(data.channels)
            weights = None
            if cfg.weighting == "lupi":
                from lad.learn.lupi import lupi_weights_for

                weights = lupi_weights_for(data, cfg.lupi_signal, cfg.lupi_scale)
            task = bar.add_task("training GLAD: epochs", total=cfg.max_epochs)

            def progress(epoch: int, total: int, row: dict) -> None:
                bar.update(task, completed=epoch, description=f"training GLAD: epoch {epoch}, train "
                           f"{row['train']:.4f}, validation {row['validation']:.4f}")

            result = train_glad(data, out, model_config=glad, train_config=cfg, weights=weights, progress=progress,
                                extra_config=extra)
            summary = result.summary
            console.print(f"{len(result.history)} epochs in {result.seconds:.1f} s ({cfg.backend}); best epoch "
                          f"{result.best_epoch}")
        else:
            base = from_plain(BaselineConfig, loaded.get("baseline"), str(config))
            overrides = {"model": model, "reducer": reducer, "memory": memory, "search_trials": search,
                         "seed": seed, "max_train_samples": max_train_samples}
            base = dataclasses.replace(base, **{k: v for k, v in overrides.items() if v is not None})
            task = bar.add_task(f"training {model} on {reducer}", total=None)
            summary = train_baseline(data, out, base, progress=lambda msg: bar.update(task, description=msg),
                                     extra_config=extra).summary
    console.print(_score_table(summary, f"{out}: MSE on every split (w: sample-weighted; help: help samples only)"))
    console.print(f"run: {out}")


def tune(
    dataset: Path = typer.Argument(..., help="A LAD dataset directory (lad dataset build)."),
    model: str = typer.Option("glad", help="The model to tune (glad; baselines search with lad train --search)."),
    trials: int = typer.Option(20, min=1, help="Trials for this process (others may join the same study)."),
    out: Path = typer.Option(Path("out/tune"), help="Directory for best.yaml (and study.db by default)."),
    storage: str = typer.Option(None, help="Optuna storage: a database URL (sqlite:///..., postgresql://...) or a "
                                "journal file (journal:PATH) for many workers; default sqlite:///OUT/study.db."),
    study: str = typer.Option("glad", help="Study name: workers with the same storage and name share a study."),
    epochs: int = typer.Option(20, help="Maximum epochs per trial (the Hyperband pruner's largest budget)."),
    patience: int = typer.Option(4, help="Early-stopping patience per trial."),
    max_train_samples: int = typer.Option(0, help="Use at most this many training samples per trial (0: all)."),
    seed: int = typer.Option(0, help="The sampler's and every trial's training seed."),
    backend: str = typer.Option(None, help="The learning library of every trial: jax or torch (default: "
                                "TrainConfig's)."),
) -> None:
    """Search GLAD's architecture and learning rate with Optuna (TPE sampler, Hyperband pruner on the per-epoch
    validation loss); write the best configuration to OUT/best.yaml.

    Example: lad tune out/dataset --model glad --trials 30 --out out/tune

    Many workers: lad tune out/dataset --trials 10 --storage journal:out/tune/journal.log  (in several shells)
    Retrain the best: lad train out/dataset --config out/tune/best.yaml --out out/runs/tuned
    """
    from lad.core.errors import InputError
    from lad.learn.inputs import load_training_data
    from lad.learn.train import TrainConfig
    from lad.learn.tune import tune_glad

    if model != "glad":
        raise InputError("lad tune", "--model", model, "glad (baselines: lad train --model M --search N)")
    data = load_training_data(dataset)
    console = Console()
    train_config = TrainConfig(max_epochs=epochs, patience=patience, max_train_samples=max_train_samples, seed=seed,
                               **({"backend": backend} if backend is not None else {}))
    with Progress(*_COLUMNS, console=console, transient=True) as bar:
        task = bar.add_task("tuning GLAD: trials", total=trials)

        def progress(done: int, total: int, best: float | None) -> None:
            shown = f", best validation {best:.4f}" if best is not None else ""
            bar.update(task, completed=done, description=f"tuning GLAD: trials{shown}")

        result = tune_glad(data, out, trials=trials, storage=storage, study_name=study, train=train_config,
                           seed=seed, progress=progress, extra_config={"dataset": str(dataset)})
    console.print(f"study {study!r}: {result['trials']} trials ({result['complete']} complete, {result['pruned']} "
                  f"pruned); best trial {result['best_trial']}: validation {result['best_value']:.4f}")
    console.print(f"best configuration: {result['best']}")
