"""Tuning GLAD with Optuna (thesis §5.3.2: Hyperband, then Bayesian optimisation — here both at once: the TPE
sampler proposes configurations, a Hyperband pruner stops the poor ones from their per-epoch validation loss).

Each trial trains GLAD (:func:`lad.learn.train.train_glad`) with the sampled architecture and learning rate,
reporting the validation loss after every epoch; its value is the best validation loss (early stopping as in
any run). Studies live in a storage that many workers can share:

* default: SQLite, ``sqlite:///OUT/study.db``;
* any SQLAlchemy database URL (``postgresql://...``, ``mysql://...``) for workers on many machines;
* a journal file (``journal:PATH`` or a path ending in ``.log``/``.journal``) for many processes on one
  machine or a shared file system without a database server.

Start the same command in as many processes as you like: they join the study by name. The best configuration
is written as ``OUT/best.yaml`` in the format of a run's ``config.yaml``, so ``lad train DATASET --config
OUT/best.yaml --out RUN`` retrains it; ``optuna-dashboard sqlite:///OUT/study.db`` shows the study.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import yaml

from lad.core.errors import ConfigError
from lad.learn.glad_config import GladConfig
from lad.learn.inputs import TrainingData
from lad.learn.run import to_plain
from lad.learn.train import Pruned, TrainConfig, train_glad

BEST = "best.yaml"


def open_storage(storage: str | None, out: Path):
    """An Optuna storage from a URL, a journal file, or None (SQLite in ``out``)."""
    from optuna.storages import journal

    if storage is None:
        out.mkdir(parents=True, exist_ok=True)
        return f"sqlite:///{(out / 'study.db').resolve()}"
    if storage.startswith("journal:") or storage.endswith((".log", ".journal")):
        path = Path(storage.removeprefix("journal:"))
        path.parent.mkdir(parents=True, exist_ok=True)
        return journal.JournalStorage(journal.JournalFileBackend(str(path)))
    if "://" not in storage:
        raise ConfigError("lad tune", "--storage", storage, "a database URL such as sqlite:///study.db, or a "
                          "journal file journal:PATH")
    return storage


def suggest(trial, base: GladConfig, train: TrainConfig) -> tuple[GladConfig, TrainConfig]:
    """A trial's GLAD architecture and learning rate (pools stay those of ``base``, which fit the dataset's K)."""
    width = trial.suggest_categorical("base_filters", [4, 8, 16])
    first_kernel = trial.suggest_categorical("first_kernel", [5, 9, 15, 21])
    kernels = (first_kernel,) + tuple(max(3, k) for k in base.conv_kernels[1:])
    filters = tuple(width * 2 ** min(i, 2) for i in range(len(base.pools)))
    layers = trial.suggest_int("dense_layers", 1, 3)
    units = trial.suggest_categorical("dense_units", [16, 32, 64, 128])
    glad = dataclasses.replace(
        base, conv_filters=filters, conv_kernels=kernels[:len(base.pools)],
        scan_hidden=trial.suggest_categorical("scan_hidden", [16, 32, 64]),
        driver_hidden=trial.suggest_categorical("driver_hidden", [8, 16, 32]),
        dense=tuple(max(8, units // 2 ** i) for i in range(layers)),
        dropout=trial.suggest_float("dropout", 0.0, 0.5))
    return glad, dataclasses.replace(train, learning_rate=trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True))


def tune_glad(data: TrainingData, out: str | Path, *, trials: int, storage: str | None = None,
              study_name: str = "glad", base: GladConfig | None = None, train: TrainConfig | None = None,
              seed: int = 0, progress: Callable[[int, int, float | None], None] | None = None,
              extra_config: dict | None = None) -> dict:
    """Run ``trials`` trials (joining the study if it exists); write ``OUT/best.yaml``; return a summary."""
    import optuna

    out = Path(out)
    base, train = base or GladConfig(), train or TrainConfig()
    base.check_channels(data.channels)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name=study_name, storage=open_storage(storage, out), load_if_exists=True, direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=seed),
        pruner=optuna.pruners.HyperbandPruner(min_resource=1, max_resource=train.max_epochs, reduction_factor=3))

    def objective(trial) -> float:
        glad, cfg = suggest(trial, base, train)
        trial.set_user_attr("glad", dataclasses.asdict(glad))
        trial.set_user_attr("learning_rate", cfg.learning_rate)

        def report(epoch: int, loss: float) -> None:
            trial.report(loss, epoch)
            if trial.should_prune():
                raise Pruned(epoch)

        try:
            return train_glad(data, None, model_config=glad, train_config=cfg, on_epoch=report,
                              score_splits=False).best_validation
        except Pruned:
            raise optuna.TrialPruned() from None

    done = 0

    def callback(study, trial) -> None:
        nonlocal done
        done += 1
        if progress is not None:
            best = study.best_value if any(t.state.name == "COMPLETE" for t in study.trials) else None
            progress(done, trials, best)

    study.optimize(objective, n_trials=trials, callbacks=[callback])
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not complete:
        raise ConfigError("lad tune", "--trials", trials, "more trials: every trial was pruned or failed")
    best = study.best_trial
    glad = GladConfig(**best.user_attrs["glad"])
    cfg = dataclasses.replace(train, learning_rate=best.user_attrs["learning_rate"])
    out.mkdir(parents=True, exist_ok=True)
    config = {"model": "glad", "glad": glad, "train": cfg,
              "tuned": {"study": study_name, "trial": best.number, "validation": best.value, **(extra_config or {})}}
    (out / BEST).write_text(yaml.safe_dump(to_plain(config), sort_keys=False), encoding="utf-8")
    states = [t.state.name for t in study.trials]
    return {"best_value": best.value, "best_trial": best.number, "trials": len(study.trials),
            "complete": states.count("COMPLETE"), "pruned": states.count("PRUNED"), "best": str(out / BEST)}
