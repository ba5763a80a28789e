"""How fast GLAD learns (``lad bench train``): the reference loop against the training path of each backend,
in one run.

All train the same architecture on the same dataset and seeds for the same number of epochs, each scoring the
validation split after every epoch (as a training run does):

* **reference** (:func:`lad.learn.reference.train_reference`, torch): batches of 32 independent windows, every
  window's ``T`` frames convolved on their own — the loop the thesis describes;
* **torch** and **jax** (:func:`lad.learn.train.train_glad` with ``backend`` torch or jax): batches of runs of
  consecutive windows, each distinct frame convolved once (:mod:`lad.learn.batches`), at
  :class:`lad.learn.train.TrainConfig`'s batch and run length unless given.

Each path is timed twice, each time in fresh worker processes: **one model** on ``workers`` threads, and a
**sweep** of ``seeds`` seeds on ``workers`` processes of one thread each (how a campaign trains: one job per
worker). The aggregate rate is ``training samples x epochs x models / wall seconds`` (the per-epoch validation
included; the workers' start-up, data loading and, for jax, the compilation of its step not: a warm-up pays
them first, as a campaign worker pays them once). Each comes with two validation losses over the sweep's seeds:
the **best** over the epochs (the epoch a training run keeps: early stopping returns the best epoch's weights)
and the one after the **last** epoch; a loop that is faster but learns worse shows in the first. A path
**learns as well** as the reference when its mean best loss is at most the reference's mean plus one standard
deviation over the seeds; its speedup counts toward the target only then. Each path also reports its workers'
peak resident memory (``ru_maxrss``). ``speedup`` is path / reference.

The default of 12 epochs is the full profile's budget (``epochs: 12`` with early stopping): GLAD on this
benchmark's dataset still improves steeply at 3 epochs and overfits after about 5-8, so the loss after a few
epochs measures how fast a loop starts, not the model a campaign keeps.

With ``against`` (the ``src`` directory of another checkout of lad, e.g. the commit before a change) the jax path
is timed a second time, in the same run and on the same data and seeds, with that checkout's code: its workers
are spawned with that directory first on ``sys.path`` (they report the ``lad`` they imported), and ``speedup``
gains ``jax / against``. Its worker functions must take this module's arguments.

Without ``dataset`` the benchmark records one: ``laps`` laps side by side of random goals on each training
course and the validation course, driver-1 with the simulated assistant asking for help past a threshold.

Example:
    >>> result = bench_train(epochs=12, seeds=10)  # doctest: +SKIP
    >>> result["speedup"]["jax"]["sweep"]  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import functools
import multiprocessing
import os
import platform
import statistics
import sys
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


PATHS = ("reference", "torch", "jax")


@functools.lru_cache(maxsize=2)
def _load(root: str):
    from lad.learn.inputs import load_training_data

    return load_training_data(root)


def _start_worker(threads: int) -> None:
    """A worker's initializer: XLA's threading is set before anything imports jax (:mod:`lad.learn.backend_jax`)."""
    from lad.learn.backend_jax import ONE_THREAD_FLAGS

    if threads == 1:
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {ONE_THREAD_FLAGS}".strip()


def _peak_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB


def _warm(path: str, root: str, glad: dict, threads: int, batch_size: int, run_length: int) -> float:
    """Load the dataset and, for jax, compile the training step and the prediction (what one step and one
    scoring of the validation split need); returns the seconds it took."""
    start = time.perf_counter()
    data = _load(root)
    if path == "jax":
        from lad.learn.backend_jax import JaxLearner
        from lad.learn.batches import gather
        from lad.learn.glad_config import GladConfig

        learner = JaxLearner(GladConfig(**glad), channels=data.channels, window=data.window, seed=0,
                             threads=threads, batch_size=batch_size, run_length=run_length, learning_rate=1e-3,
                             weight_decay=0.0)
        float(learner.step(gather(data.split("train"), np.arange(batch_size))))
        learner.predict(data.split("validation"))
    time.sleep(0.5)  # hold this worker, so that each worker of a pool takes one warm-up
    return time.perf_counter() - start


def _train_one(path: str, root: str, glad: dict, seed: int, epochs: int, threads: int, max_train_samples: int,
               batch_size: int, run_length: int) -> tuple[float, float, list[float], float]:
    """Train one model on one path; ``(start, stop, validation loss after each epoch, peak RSS [MB])``,
    times from :func:`time.perf_counter` (one clock for every process of the machine)."""
    from lad.learn.glad_config import GladConfig
    from lad.learn.train import TrainConfig, train_glad, train_samples

    data, config = _load(root), GladConfig(**glad)
    samples = train_samples(len(data.split("train")), max_train_samples)
    start = time.perf_counter()
    if path == "reference":
        from lad.learn.reference import train_reference  # torch only here: a jax worker's memory holds no torch

        _, validation = train_reference(data, model_config=config, epochs=epochs, seed=seed, threads=threads,
                                        samples=samples)
    else:
        cfg = TrainConfig(max_epochs=epochs, patience=epochs, seed=seed, threads=threads, backend=path,
                          max_train_samples=max_train_samples, batch_size=batch_size, run_length=run_length)
        history = train_glad(data, None, model_config=config, train_config=cfg, score_splits=False).history
        validation = [h["validation"] for h in history]
    return start, time.perf_counter(), [float(v) for v in validation], _peak_rss_mb()


def _timed(path: str, root: str, glad: dict, seeds: list[int], epochs: int, workers: int, threads: int, *,
           max_train_samples: int, batch_size: int, run_length: int, say: Callable[[str], None], label: str,
           source: str | None = None) -> tuple[list[tuple[float, float, list[float], float]], float, list[str]]:
    """Train ``seeds`` on ``workers`` fresh processes of ``threads`` threads, after a warm-up in each; the
    runs in seed order, the warm-up's longest seconds and the ``lad`` package each worker imported.
    ``source``: a directory put first on the workers' ``sys.path`` (spawned workers take the parent's)."""
    context = multiprocessing.get_context("spawn")
    saved = list(sys.path)
    if source is not None:
        sys.path.insert(0, source)
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_start_worker,
                                 initargs=(threads,)) as pool:
            warm = [f.result() for f in [pool.submit(_warm, path, root, glad, threads, batch_size, run_length)
                                          for _ in range(workers)]]
            sys.path[:] = saved  # every worker is started: the parent's own imports stay its own
            # eval is a builtin, so a worker of another checkout can run it (its module may lack a helper)
            imported = [f.result() for f in [pool.submit(eval, "__import__('lad').__file__")
                                              for _ in range(workers)]]
            futures = [pool.submit(_train_one, path, root, glad, seed, epochs, threads, max_train_samples,
                                   batch_size, run_length) for seed in seeds]
            runs = {}
            for done, future in enumerate(as_completed(futures), 1):
                runs[futures.index(future)] = future.result()
                say(f"{label}, {done}/{len(seeds)} models")
    finally:
        sys.path[:] = saved
    return [runs[k] for k in range(len(seeds))], max(warm), sorted(set(imported))


def _spread(values: list[float]) -> tuple[float, float]:
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def _rate(samples: int, epochs: int, runs: list[tuple[float, float, list[float], float]], warm_up: float, **extra
          ) -> dict:
    models = len(runs)
    seconds = max(r[1] for r in runs) - min(r[0] for r in runs)
    best, last = [min(r[2]) for r in runs], [r[2][-1] for r in runs]
    (best_mean, best_sd), (last_mean, last_sd) = _spread(best), _spread(last)
    return {**extra, "models": models, "seconds": round(seconds, 3),
            "samples_per_s": samples * epochs * models / seconds, "validation_curves": [r[2] for r in runs],
            "validation_best": best, "validation_best_mean": best_mean, "validation_best_sd": best_sd,
            "validation": last, "validation_mean": last_mean, "validation_sd": last_sd,
            "peak_rss_mb": round(max(r[3] for r in runs), 1), "warm_up_s": round(warm_up, 2)}


def learns_as_well(path: dict, reference: dict) -> bool:
    """Whether a path's sweep ``path`` learns as well as the reference's ``reference`` (their ``sweep`` entries):
    its mean best validation loss at most the reference's mean plus one standard deviation over the seeds."""
    return path["validation_best_mean"] <= reference["validation_best_mean"] + reference["validation_best_sd"]


def bench_train(dataset: str | Path | None = None, *, epochs: int = 12, seeds: int = 10, workers: int = 2,
                max_train_samples: int = 0, laps: int = 2, lap_time: float = 120.0, batch_size: int | None = None,
                run_length: int | None = None, paths: tuple[str, ...] = PATHS, against: str | Path | None = None,
                progress: Callable[[str], None] | None = None) -> dict:
    """Time the reference loop and each backend's training path side by side (see the module's docstring).

    Args:
        dataset: a LAD dataset with train and validation splits; None: record one (:func:`record_dataset`).
        epochs: epochs of every model.
        seeds: models of the sweep (seeds 0 to ``seeds - 1``).
        workers: threads of the one-model runs and processes of the sweep.
        max_train_samples: train on at most this many samples (evenly spaced; 0: all).
        laps: laps per course of a recorded dataset.
        lap_time: [s] length of each recorded lap.
        batch_size: the training paths' batch (None: ``TrainConfig``'s); the reference loop's stays 32.
        run_length: the training paths' run length (None: ``TrainConfig``'s).
        paths: which of :data:`PATHS` to time (``reference`` always, as the yardstick).
        against: the ``src`` directory of another checkout whose jax path is timed too (path ``against``; see
            the module's docstring); None: none.
        progress: called with a short message as the benchmark advances.

    Returns:
        The JSON-ready result: ``machine``, ``dataset``, one entry per path (each with ``one_model`` and
        ``sweep``: seconds, samples/s, validation losses, peak memory) and ``speedup[path][kind]``.
    """
    from lad.learn.glad_config import GladConfig
    from lad.learn.reference import BATCH_SIZE, LEARNING_RATE
    from lad.learn.train import TrainConfig, train_samples

    defaults = TrainConfig()
    batch_size = defaults.batch_size if batch_size is None else batch_size
    run_length = defaults.run_length if run_length is None else run_length
    for name, value, least in (("epochs", epochs, 1), ("seeds", seeds, 1), ("workers", workers, 1),
                               ("max_train_samples", max_train_samples, 0), ("laps", laps, 1),
                               ("batch_size", batch_size, 1), ("run_length", run_length, 1)):
        if isinstance(value, bool) or int(value) != value or value < least:
            raise InputError("lad bench train", f"--{name.replace('_', '-')}", value, f"an integer >= {least}")
    unknown = [p for p in paths if p not in PATHS]
    if unknown:
        raise InputError("lad bench train", "--paths", unknown[0], f"some of {', '.join(PATHS)}")
    paths = ("reference", *(p for p in PATHS[1:] if p in paths))
    if against is not None:
        against = str(Path(against).resolve())
        if not (Path(against) / "lad" / "__init__.py").is_file():
            raise InputError("lad bench train", "--against", against, "the src directory of another checkout of "
                             "lad (the directory holding lad/__init__.py)")
        paths = (*paths, "against")
    say = progress or (lambda _message: None)
    loads = [round(os.getloadavg()[0], 2)]
    with tempfile.TemporaryDirectory(prefix="lad-bench-train-") as tmp:
        recorded = dataset is None
        root = record_dataset(Path(tmp) / "dataset", laps=laps, lap_time=lap_time, progress=say) if recorded \
            else Path(dataset)
        data = _load(str(root))
        n = len(train_samples(len(data.split("train")), max_train_samples))
        glad = dataclasses.asdict(GladConfig())
        result = {"epochs": epochs, "seeds": seeds, "workers": workers, "model": glad, "paths": list(paths)}
        for path in paths:
            label = f"{path}: one model, {epochs} epoch(s) on {workers} thread(s)"
            say(label)
            backend, source = ("jax", against) if path == "against" else (path, None)
            runs, warm, imported = _timed(backend, str(root), glad, [0], epochs, 1, workers,
                                          max_train_samples=max_train_samples, batch_size=batch_size,
                                          run_length=run_length, say=say, label=label, source=source)
            result[path] = {"one_model": _rate(n, epochs, runs, warm, threads=workers), "lad": imported}
            label = f"{path}: {seeds}-seed sweep on {workers} worker(s)"
            say(label)
            runs, warm, imported = _timed(backend, str(root), glad, list(range(seeds)), epochs, workers, 1,
                                          max_train_samples=max_train_samples, batch_size=batch_size,
                                          run_length=run_length, say=say, label=label, source=source)
            if path == "against" and any(not f.startswith(against) for f in imported):
                raise InputError("lad bench train", "--against", against, "a source tree the workers import lad "
                                 f"from (they imported {imported[0]}: is lad installed non-editable?)")
            result[path]["sweep"] = _rate(n, epochs, runs, warm, workers=workers, threads_per_worker=1)
        loads.append(round(os.getloadavg()[0], 2))
        result["reference"].update(batch_size=BATCH_SIZE, learning_rate=LEARNING_RATE, run_length=1)
        step = TrainConfig(batch_size=batch_size, run_length=run_length).step_size
        for path in paths[1:]:
            result[path].update(batch_size=batch_size, learning_rate=step, run_length=run_length)
        result["speedup"] = {path: {kind: result[path][kind]["samples_per_s"]
                                    / result["reference"][kind]["samples_per_s"] for kind in ("one_model", "sweep")}
                             for path in paths[1:]}
        if against is not None:
            result["against"]["source"] = against
            result["speedup"]["jax_vs_against"] = {kind: result["jax"][kind]["samples_per_s"]
                                                   / result["against"][kind]["samples_per_s"]
                                                   for kind in ("one_model", "sweep")} if "jax" in paths else {}
        result["target_speedup"] = TARGET_SPEEDUP
        result["learns_as_well"] = {path: learns_as_well(result[path]["sweep"], result["reference"]["sweep"])
                                    for path in paths[1:]}
        train, val = data.split("train"), data.split("validation")
        result["dataset"] = {"path": None if recorded else str(root), "recorded": recorded,
                             "laps": laps if recorded else None, "lap_time": lap_time if recorded else None,
                             "train_samples": n, "train_frames": len(train), "validation_samples": len(val),
                             "courses": train.courses() + val.courses()}
        _load.cache_clear()
    from importlib.metadata import PackageNotFoundError, version

    def _version(name: str) -> str | None:
        try:
            return version(name)
        except PackageNotFoundError:
            return None

    result["machine"] = {"cpu": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(),
                         "torch": _version("torch"), "jax": _version("jax"), "load_average": loads}
    return result


NAMES = {"reference": "reference loop (torch, batch 32 independent windows)", "torch": "torch training path",
         "jax": "jax training path", "against": "jax training path of"}


def format_train_report(result: dict) -> list[tuple[str, str, str, str, str]]:
    """The benchmark's rows: ``(measure, unit, value, target, verdict)``."""
    e, w, s = result["epochs"], result["workers"], result["seeds"]
    paths = result["paths"]
    rows = []

    def name(path: str) -> str:
        entry = result[path]
        source = f" `{entry['source']}`" if path == "against" else ""
        return NAMES[path] if path == "reference" else \
            f"{NAMES[path]}{source} (batch {entry['batch_size']} = runs of {entry['run_length']})"

    for kind, label in (("one_model", f"one model, {w} thread(s)"),
                        ("sweep", f"{s}-seed sweep, {w} worker(s) x 1 thread")):
        for path in paths:
            rows.append((f"{name(path)}, {label}", "samples/s", f"{result[path][kind]['samples_per_s']:,.0f}", "", ""))
        for path in paths[1:]:
            target = result["target_speedup"] if kind == "sweep" else None
            value = result["speedup"][path][kind]
            verdict = "" if target is None else (
                "missed" if value < target else "met" if result["learns_as_well"][path] else "missed (learns worse)")
            rows.append((f"speedup {path} / reference, {label}", "x", f"{value:.2f}",
                         "" if target is None else f">= {target:g}", verdict))
        if result["speedup"].get("jax_vs_against"):
            rows.append((f"speedup jax / against, {label}", "x", f"{result['speedup']['jax_vs_against'][kind]:.2f}",
                         "", ""))
    reference = result["reference"]["sweep"]
    for path in paths:
        sweep = result[path]["sweep"]
        target = "" if path == "reference" else \
            f"<= {reference['validation_best_mean'] + reference['validation_best_sd']:.4f}"
        verdict = "" if path == "reference" else ("met" if result["learns_as_well"][path] else "missed")
        rows.append((f"best validation loss over {e} epoch(s) (the epoch a run keeps), {name(path)}", "weighted MSE",
                     f"{sweep['validation_best_mean']:.4f} ± {sweep['validation_best_sd']:.4f} (n = {sweep['models']})",
                     target, verdict))
    for path in paths:
        sweep = result[path]["sweep"]
        rows.append((f"validation loss after epoch {e}, {name(path)}", "weighted MSE",
                     f"{sweep['validation_mean']:.4f} ± {sweep['validation_sd']:.4f} (n = {sweep['models']})", "", ""))
    for path in paths:
        rows.append((f"peak memory of a sweep worker, {name(path)}", "MB",
                     f"{result[path]['sweep']['peak_rss_mb']:,.0f}", "", ""))
    return rows
