"""How fast GLAD learns (``lad bench train``): the reference loop against the training path, in one run.

Both train the same architecture on the same dataset for the same number of epochs, each scoring the
validation split after every epoch (as a training run does):

* **reference** (:func:`lad.learn.reference.train_reference`): batches of 32 independent windows, every window's
  ``T`` frames convolved on their own — the loop ``train_glad`` ran before frame sharing;
* **new** (:func:`lad.learn.train.train_glad`): batches of runs of consecutive windows, each distinct frame
  convolved once (:mod:`lad.learn.batches`), with :class:`lad.learn.train.TrainConfig`'s defaults.

Each path is timed twice: **one model** on ``workers`` torch threads, and a **sweep** of ``seeds`` seeds on
``workers`` processes of one thread each (how a campaign trains: one job per worker). The aggregate rate is
``training samples x epochs x models / wall seconds`` (the per-epoch validation included, the workers'
start-up and data loading not); each comes with the validation loss after the last epoch, so a loop that is
faster but learns worse shows. ``speedup`` is new / reference.

Without ``dataset`` the benchmark records one: ``laps`` laps side by side of random goals on each training
course and the validation course, driver-1 with the simulated assistant asking for help past a threshold.

Example:
    >>> result = bench_train(epochs=3, seeds=10)  # doctest: +SKIP
    >>> result["speedup"]["sweep"]  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import functools
import multiprocessing
import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from lad.core.errors import InputError
from lad.learn.inference_bench import cpu_name

COURSES = ("train-corridor", "train-office", "train-apartment", "validation")
DRIVER = "driver-1"
TARGET_SPEEDUP = 3.0  # issue 15: the 10-seed sweep at least 3x the reference loop's aggregate


def record_dataset(out: str | Path, *, laps: int = 2, lap_time: float = 120.0, seed: int = 0,
                   progress: Callable[[str], None] | None = None) -> Path:
    """Record the benchmark's dataset at ``out``: ``laps`` laps (side by side) of random goals on each course
    of :data:`COURSES`, each cut off after ``lap_time`` seconds; splits by the catalogue's course roles."""
    from lad.agents.help_policy import HelpPolicy
    from lad.data.dataset import build_dataset
    from lad.data.demonstration import demonstration_from_trace
    from lad.sim.spec_yaml import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    spec = get_spec("arta")
    demos = []
    for k, name in enumerate(COURSES):
        if progress is not None:
            progress(f"recording {laps} lap(s) of {lap_time:g} s on {name} ({k + 1}/{len(COURSES)})")
        course = get_course(name)
        goals = course.random_goal_sequence(np.random.default_rng([seed, k]), 12)
        seats = [Seat(driver=DRIVER, assistant="simulated", help_policy=HelpPolicy(kind="threshold"))] * laps
        config = TriadConfig(max_lap_time=lap_time, record_scans=True)
        trace = Triad(course, spec, seats, config).run_lap(goals, seed=seed + k)
        demos += [demonstration_from_trace(trace, b, spec) for b in range(laps)]
    return build_dataset(demos, out)


@functools.lru_cache(maxsize=2)
def _load(root: str):
    from lad.learn.inputs import load_training_data

    return load_training_data(root)


def _train_one(path: str, root: str, glad: dict, seed: int, epochs: int, threads: int, max_train_samples: int
               ) -> tuple[float, float, float]:
    """Train one model on one path; ``(start, stop, validation loss after the last epoch)``, times from
    :func:`time.perf_counter` (one clock for every process of the machine)."""
    from lad.learn.glad_config import GladConfig
    from lad.learn.reference import train_reference
    from lad.learn.train import TrainConfig, train_glad, train_samples

    data, config = _load(root), GladConfig(**glad)
    samples = train_samples(len(data.split("train")), max_train_samples)
    start = time.perf_counter()
    if path == "reference":
        _, validation = train_reference(data, model_config=config, epochs=epochs, seed=seed, threads=threads,
                                        samples=samples)
        last = validation[-1]
    else:
        cfg = TrainConfig(max_epochs=epochs, patience=epochs, seed=seed, threads=threads,
                          max_train_samples=max_train_samples)
        last = train_glad(data, None, model_config=config, train_config=cfg, score_splits=False).history[-1][
            "validation"]
    return start, time.perf_counter(), float(last)


def _rate(samples: int, epochs: int, seconds: float, validation: list[float], **extra) -> dict:
    models = len(validation)
    return {**extra, "models": models, "seconds": round(seconds, 3),
            "samples_per_s": samples * epochs * models / seconds, "validation": validation,
            "validation_mean": statistics.fmean(validation),
            "validation_sd": statistics.stdev(validation) if models > 1 else 0.0}


def bench_train(dataset: str | Path | None = None, *, epochs: int = 3, seeds: int = 10, workers: int = 2,
                max_train_samples: int = 0, laps: int = 2, lap_time: float = 120.0,
                progress: Callable[[str], None] | None = None) -> dict:
    """Time the reference loop and the training path side by side (see the module's docstring).

    Args:
        dataset: a LAD dataset with train and validation splits; None: record one (:func:`record_dataset`).
        epochs: epochs of every model.
        seeds: models of the sweep (seeds 0 to ``seeds - 1``).
        workers: torch threads of the one-model runs and processes of the sweep.
        max_train_samples: train on at most this many samples (evenly spaced; 0: all).
        laps: laps per course of a recorded dataset.
        lap_time: [s] length of each recorded lap.
        progress: called with a short message as the benchmark advances.

    Returns:
        The JSON-ready result: ``machine``, ``dataset``, ``reference`` and ``new`` (each with ``one_model`` and
        ``sweep``: seconds, samples/s, validation losses) and ``speedup``.
    """
    from lad.learn.glad_config import GladConfig
    from lad.learn.reference import BATCH_SIZE, LEARNING_RATE
    from lad.learn.train import TrainConfig, train_samples

    for name, value, least in (("epochs", epochs, 1), ("seeds", seeds, 1), ("workers", workers, 1),
                               ("max_train_samples", max_train_samples, 0), ("laps", laps, 1)):
        if isinstance(value, bool) or int(value) != value or value < least:
            raise InputError("lad bench train", f"--{name.replace('_', '-')}", value, f"an integer >= {least}")
    say = progress or (lambda _message: None)
    loads = [round(os.getloadavg()[0], 2)]
    with tempfile.TemporaryDirectory(prefix="lad-bench-train-") as tmp:
        recorded = dataset is None
        root = record_dataset(Path(tmp) / "dataset", laps=laps, lap_time=lap_time, progress=say) if recorded \
            else Path(dataset)
        data = _load(str(root))
        n = len(train_samples(len(data.split("train")), max_train_samples))
        glad = dataclasses.asdict(GladConfig())
        result = {"epochs": epochs, "seeds": seeds, "workers": workers, "model": glad}
        for path in ("reference", "new"):
            say(f"{path}: one model, {epochs} epoch(s) on {workers} thread(s)")
            start, stop, validation = _train_one(path, str(root), glad, 0, epochs, workers, max_train_samples)
            result[path] = {"one_model": _rate(n, epochs, stop - start, [validation], threads=workers)}
        # Both sweeps in one pool, so the workers' start-up and imports are paid before either is timed.
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            list(pool.map(_load, [str(root)] * workers))
            for path in ("reference", "new"):
                say(f"{path}: {seeds}-seed sweep on {workers} worker(s)")
                futures = [pool.submit(_train_one, path, str(root), glad, seed, epochs, 1, max_train_samples)
                           for seed in range(seeds)]
                runs = {}
                for done, future in enumerate(as_completed(futures), 1):
                    runs[futures.index(future)] = future.result()
                    say(f"{path}: {seeds}-seed sweep on {workers} worker(s), {done}/{seeds} models")
                ordered = [runs[k] for k in range(seeds)]
                seconds = max(r[1] for r in ordered) - min(r[0] for r in ordered)
                result[path]["sweep"] = _rate(n, epochs, seconds, [r[2] for r in ordered], workers=workers,
                                              threads_per_worker=1)
        loads.append(round(os.getloadavg()[0], 2))
        cfg = TrainConfig()
        result["reference"].update(batch_size=BATCH_SIZE, learning_rate=LEARNING_RATE, run_length=1)
        result["new"].update(batch_size=cfg.batch_size, learning_rate=cfg.step_size, run_length=cfg.run_length)
        result["speedup"] = {kind: result["new"][kind]["samples_per_s"] / result["reference"][kind]["samples_per_s"]
                             for kind in ("one_model", "sweep")}
        result["target_speedup"] = TARGET_SPEEDUP
        train, val = data.split("train"), data.split("validation")
        result["dataset"] = {"path": None if recorded else str(root), "recorded": recorded,
                             "laps": laps if recorded else None, "lap_time": lap_time if recorded else None,
                             "train_samples": n, "train_frames": len(train), "validation_samples": len(val),
                             "courses": train.courses() + val.courses()}
        _load.cache_clear()
    import torch

    result["machine"] = {"cpu": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(),
                         "torch": torch.__version__, "load_average": loads}
    return result


def format_train_report(result: dict) -> list[tuple[str, str, str, str, str]]:
    """The benchmark's rows: ``(measure, unit, value, target, verdict)``."""
    e, w, s = result["epochs"], result["workers"], result["seeds"]
    ref, new = result["reference"], result["new"]
    rows = []
    for kind, label in (("one_model", f"one model, {w} thread(s)"),
                        ("sweep", f"{s}-seed sweep, {w} worker(s) x 1 thread")):
        rows.append((f"reference loop (batch {ref['batch_size']}), {label}", "samples/s",
                     f"{ref[kind]['samples_per_s']:,.0f}", "", ""))
        rows.append((f"training path (batch {new['batch_size']} = runs of {new['run_length']}), {label}", "samples/s",
                     f"{new[kind]['samples_per_s']:,.0f}", "", ""))
        target = result["target_speedup"] if kind == "sweep" else None
        verdict = "" if target is None else ("met" if result["speedup"][kind] >= target else "missed")
        rows.append((f"speedup, {label}", "x", f"{result['speedup'][kind]:.2f}",
                     "" if target is None else f">= {target:g}", verdict))
    for name, entry in (("reference loop", ref), ("training path", new)):
        sweep = entry["sweep"]
        rows.append((f"validation loss after {e} epoch(s), {name}", "weighted MSE",
                     f"{sweep['validation_mean']:.4f} ± {sweep['validation_sd']:.4f} (n = {sweep['models']})", "", ""))
    return rows

