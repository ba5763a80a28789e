"""Job builders shared by the learning experiments (figs. 5.7, 5.8, tables 5.1–5.3, 4.2): one ``collect`` job
per course and driver, a ``build_dataset`` job over them, ``train`` jobs per seed, a ``select_model`` job.

Jobs with equal parameters are one job, so experiments of one campaign that record the same demonstrations (the
same course, driver, assistant, laps and replicate) share them: e.g. table 4.2's baselines train on the data
that driver 1's GLAD models of table 5.1 train on, recorded once.
"""

from __future__ import annotations

from lad.evaluate.campaign.engine.experiment import ExperimentContext
from lad.evaluate.campaign.engine.job import Job


def collect_job(ctx: ExperimentContext, course: str, *, driver: str, assistant: str, track: int = 1,
                random_goals: int = 0, laps: int = 1, max_lap_time: float = 600.0,
                help_policy: str = "threshold", replicate: int = 0) -> Job:
    """Demonstrations of ``driver`` with ``assistant`` on ``course``: ``laps`` laps of ``track`` (or of
    ``random_goals`` random goals), side by side, recorded as bags. ``replicate`` gives other laps."""
    goals = {"random_goals": random_goals, "tracks": [track]} if random_goals else {"tracks": [track]}
    return Job("collect", {"courses": [course], **goals, "drivers": [driver], "assistants": [assistant],
                           "help_policy": help_policy, "laps": laps, "max_lap_time": max_lap_time,
                           "wheelchair": ctx.wheelchair, "replicate": [ctx.seed, replicate]},
               label=f"collect {driver}+{assistant} on {course} track {track} ×{laps} (r{replicate})")


def dataset_job(collects: dict[str, Job], *, train: list[str], validation: list[str] = (), test: list[str] = (),
                channels: int = 72, window: int = 20, max_laps: int = 0, label: str = "") -> Job:
    """A LAD dataset from ``collects`` (dependency name -> collect job) with splits by course."""
    return Job("build_dataset", {"channels": channels, "window": window, "train": list(train),
                                 "validation": list(validation), "test": list(test), "max_laps": max_laps},
               collects, label=label or f"dataset: train {', '.join(train)}")


def glad_job(dataset: Job, *, replicate: int, epochs: int, patience: int, learning_rate: float = 1e-3,
             max_train_samples: int = 0, label: str = "", extra: dict | None = None,
             deps: dict[str, Job] | None = None) -> Job:
    """A GLAD ``train`` job on ``dataset`` (seed from ``replicate`` and the rest of the parameters)."""
    params = {"model": "glad", "replicate": replicate, "epochs": epochs, "patience": patience,
              "learning_rate": learning_rate, "max_train_samples": max_train_samples, **(extra or {})}
    return Job("train", params, {"dataset": dataset, **(deps or {})}, label=label or f"train GLAD r{replicate}")


def select_job(trains: list[Job], label: str = "") -> Job:
    """The ``select_model`` job over ``trains``: the one with the lowest validation loss."""
    return Job("select_model", {}, {f"seed-{i:02d}": job for i, job in enumerate(trains)},
               label=label or "select the model with the lowest validation loss")
