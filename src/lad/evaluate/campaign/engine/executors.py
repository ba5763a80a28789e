"""Executors run a campaign's jobs: :class:`LocalExecutor` (a process pool; the default) and
:class:`RayExecutor` (a Ray cluster, or a local Ray started on demand). Both call
:func:`~lad.evaluate.campaign.engine.store.execute_job` with the same plain arguments, and a job's seed comes from
its parameters, so both give the same numbers bit for bit.

:func:`run_graph` schedules: a job is submitted once all its dependencies are done; a failed job's dependents
are skipped and the failure is raised once everything else has finished. Between events it reads the progress
files of the jobs in flight (see :mod:`.store`), so the laps bar moves while jobs run, on either executor.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, as_completed, wait
from dataclasses import dataclass
from typing import Any, Protocol

from lad.core.errors import ConfigError, LadError
from lad.evaluate.campaign.engine.job import Job, JobResult, get_job_kind
from lad.evaluate.campaign.engine.store import JobStore, execute_job


class Executor(Protocol):
    """Runs ``execute_job(*args)`` somewhere; ``wait`` returns the finished handles with their outcome, at least
    one, or none once ``timeout`` seconds have passed (``None``: no limit); ``capacity`` is how many jobs it runs
    at once (the scheduler keeps that many in flight, no more)."""

    name: str
    capacity: int

    def submit(self, args: tuple) -> Any: ...

    def wait(self, handles: list, timeout: float | None = None) -> list[tuple[Any, Any, BaseException | None]]: ...

    def close(self) -> None: ...

    # Optional: ``warm()`` compiles the closed loop's kernels in parts across the workers (see LocalExecutor).


# One job per core: without these, the libraries' own thread pools (OpenMP in scikit-learn's gradient boosting
# and in torch, the BLAS under numpy, numba's parallel kernels) start a thread per core in every worker and
# oversubscribe the machine (measured: a 1,500-sample gradient-boosting fit took 70-110 s instead of seconds on two
# busy cores; an ``evaluate`` job of 10 laps side by side, whose lidar runs threaded from 4 wheelchairs on, 28.5
# CPU s with numba's two threads against 6.3 with one, the same laps). A value set in the environment already is
# kept.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                     "NUMBA_NUM_THREADS": "1"}


PR_SET_PDEATHSIG = 1  # prctl(2) option: the signal a process gets when its parent dies (Linux)
WATCHDOG_SECONDS = 1.0  # [s] how often a worker without PR_SET_PDEATHSIG checks that its parent lives


def die_with_parent(parent: int) -> None:
    """Make this worker process end when ``parent`` does, however it ends (``kill -9`` included): on Linux
    ``PR_SET_PDEATHSIG`` has the kernel send SIGKILL; elsewhere a daemon thread polls ``os.getppid()``. A parent
    that died before this call is caught by the same check. Without it, a killed ``lad campaign run`` leaves
    its workers (hundreds of MB each) and the resource tracker running under init. (The kernel ties the signal
    to the thread that started the worker: :class:`LocalExecutor`'s pool starts them from the thread that
    submits, which is the one that runs :func:`run_graph` and closes the pool.)"""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
                if os.getppid() != parent:  # the parent died before prctl took effect
                    os._exit(1)
                return
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(WATCHDOG_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="lad-parent-watchdog", daemon=True).start()


def single_threaded_worker(parent: int | None = None) -> None:
    """A pool worker's initializer: set :data:`SINGLE_THREAD_ENV` before any job imports torch or scikit-learn,
    numba's thread count to its ``NUMBA_NUM_THREADS`` and the loaded BLAS pools' to ``OPENBLAS_NUM_THREADS``, and
    :func:`die_with_parent` (``parent``: the pool's process
    id, default this worker's parent)."""
    for name, value in SINGLE_THREAD_ENV.items():
        os.environ.setdefault(name, value)
    # numba is imported already (this module's imports reach the job kinds) and read its thread count then: it
    # reads it again here, before its thread pool starts, and its parallel kernels use that many.
    import numba
    from numba.core import config

    config.reload_config()
    numba.set_num_threads(config.NUMBA_NUM_THREADS)
    # numpy's and scipy's OpenBLAS were loaded with them and started a thread per core: limit them here (a table
    # 4.2 GP fit, the same model, took 8.2 CPU s with two BLAS threads against 2.6 with one).
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # scikit-learn's dependency: without lad's learn extra no job leans on BLAS
        pass
    else:
        threadpool_limits(int(os.environ["OPENBLAS_NUM_THREADS"]), user_api="blas")
    die_with_parent(os.getppid() if parent is None else parent)


def map_in_processes(run: Callable[..., Any], jobs: Sequence[tuple], *, workers: int,
                     progress: Callable[[int, int], None] | None = None, units: Sequence[int] | None = None) -> list:
    """``run(*job)`` for every job, results in job order: here when ``workers`` is 1 or there is at most one job,
    else in a ``spawn`` pool of ``min(workers, len(jobs))`` single-threaded processes (:func:`single_threaded_worker`;
    ``run`` and the jobs must pickle). For work outside a campaign's graph: severity and driver sweeps.

    Args:
        progress: called as ``progress(units_done, units_total)`` as each job finishes.
        units: each job's progress units (e.g. laps; default 1 each).
    """
    units = [1] * len(jobs) if units is None else list(units)
    results: dict[int, Any] = {}
    total, done = sum(units), 0
    if workers == 1 or len(jobs) <= 1:
        for k, job in enumerate(jobs):
            results[k] = run(*job)
            done += units[k]
            if progress is not None:
                progress(done, total)
    else:
        import multiprocessing

        with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=multiprocessing.get_context("spawn"),
                                 initializer=single_threaded_worker) as pool:
            futures = {pool.submit(run, *job): k for k, job in enumerate(jobs)}
            for future in as_completed(futures):
                k = futures[future]
                results[k] = future.result()
                done += units[k]
                if progress is not None:
                    progress(done, total)
    return [results[k] for k in range(len(jobs))]


class LocalExecutor:
    """A pool of ``workers`` processes (default: the CPU count), started with ``spawn`` so that no thread
    state (progress bars, Ray, numba) is forked; each single-threaded (:data:`SINGLE_THREAD_ENV`), and each ends
    with this process (:func:`die_with_parent`)."""

    name = "local"

    def __init__(self, workers: int | None = None):
        import multiprocessing

        self.workers = workers or os.cpu_count() or 1
        if self.workers < 1:
            raise ConfigError("LocalExecutor", "workers", workers, "a positive number of processes")
        self.capacity = self.workers
        self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=single_threaded_worker, initargs=(os.getpid(),))

    def submit(self, args: tuple) -> Future:
        return self._pool.submit(execute_job, *args)

    def warm(self) -> None:
        """Compile the closed loop's numba kernels once, a share in each worker at the same time
        (:func:`lad.triad.warmup.warm`), before the first lap: otherwise every worker's first lap compiles all of
        them, the same work once per worker. Nothing to share with one worker."""
        if self.workers < 2:
            return
        from lad.triad.warmup import warm

        for future in [self._pool.submit(warm, part, self.workers) for part in range(self.workers)]:
            future.result()

    def wait(self, handles: list[Future], timeout: float | None = None
             ) -> list[tuple[Future, Any, BaseException | None]]:
        done, _ = wait(handles, timeout=timeout, return_when=FIRST_COMPLETED)
        return [(f, f.result() if f.exception() is None else None, f.exception()) for f in done]

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class RayExecutor:
    """Jobs as Ray tasks (one CPU each). ``address``: a cluster (``ray://host:10001`` or ``auto``); without one,
    an already initialised Ray, else a local Ray with ``num_cpus`` started here and shut down by :meth:`close`.

    On a cluster, the run directory must be on a file system that every node mounts at the same path: the
    workers write the jobs' results there.
    """

    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None):
        try:
            import ray
        except ImportError:
            raise ConfigError("executor", "ray", "not installed", "pip install 'lad-toolkit[ray]'") from None
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=num_cpus or os.cpu_count() or 1, include_dashboard=False, log_to_driver=False,
                         object_store_memory=100 * 1024**2)
            self._started = True
        # Every ready job goes to Ray at once (Ray queues them by CPU and keeps its workers busy); holding them
        # back to the cluster's CPU count made the test suite's campaign 9x slower here.
        self.capacity = 1 << 20
        self._task = ray.remote(num_cpus=1, max_retries=0)(execute_job)

    def submit(self, args: tuple) -> Any:
        return self._task.remote(*args)

    def wait(self, handles: list, timeout: float | None = None) -> list[tuple[Any, Any, BaseException | None]]:
        ready, _ = self._ray.wait(handles, num_returns=1, timeout=timeout)
        out = []
        for ref in ready:
            try:
                out.append((ref, self._ray.get(ref), None))
            except self._ray.exceptions.RayTaskError as error:
                cause = getattr(error, "cause", None)
                out.append((ref, None, cause if isinstance(cause, BaseException) else error))
        return out

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()


def make_executor(name: str, *, workers: int | None = None, ray_address: str | None = None) -> Executor:
    """``local`` or ``ray``.

    Raises:
        ConfigError: another name, or ``ray`` without Ray installed.
    """
    if name == "local":
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(ray_address, workers)
    raise ConfigError("campaign", "executor", name, "'local' or 'ray'")


class JobFailed(LadError):
    """One or more jobs of a campaign failed; the others finished and are kept."""


@dataclass(frozen=True)
class Progress:
    """What :func:`run_graph` reports after each event: jobs and laps (units) done of the total.

    ``units_done`` counts every unit of the finished jobs plus the units that running jobs have reported so far
    (each capped at its job's units); it never decreases (a failed job's reported units stay counted: those laps
    were driven) and ends at ``units_total`` when every job finishes. A ``progress`` event is a running job
    (``job``) that reported more units; no job started or finished. A ``warming`` event comes before the first
    job that drives laps (``job``), while the executor compiles the closed loop's kernels (``Executor.warm``).
    """

    event: str  # "cached" | "warming" | "started" | "progress" | "done" | "failed" | "skipped"
    job: Job
    key: str
    jobs_done: int
    jobs_total: int
    units_done: int
    units_total: int


def _description(key: str, job: Job, version: str) -> dict:
    return {"key": key, "kind": job.kind, "label": job.label, "params": job.params, "seed": job.seed,
            "deps": {name: dep.key_with(version) for name, dep in job.deps.items()}, "code_version": version}


def _dependents(order: list[tuple[str, Job]], version: str) -> dict[str, int]:
    """How many jobs depend on each job, directly or not (a collect job under a dataset under ten trainings
    counts eleven and more)."""
    below: dict[str, set[str]] = {key: set() for key, _ in order}
    for key, job in reversed(order):  # dependents come after their dependencies in ``order``
        for dep in job.deps.values():
            below[dep.key_with(version)] |= below[key] | {key}
    return {key: len(keys) for key, keys in below.items()}


def _partial_units(units: int, done: int, total: int) -> int:
    """A running job's reported ``done`` of ``total`` in its own units (laps or epochs), capped at ``units``."""
    return max(0, min(units, units * done // total))


POLL_SECONDS = 0.5  # [s] how often run_graph reads the running jobs' progress files while it waits


def run_graph(order: list[tuple[str, Job]], store: JobStore, executor: Executor, *, version: str,
              on_progress: Callable[[Progress], None] | None = None,
              poll_seconds: float = POLL_SECONDS) -> dict[str, JobResult]:
    """Run every job of ``order`` (dependencies first, see :func:`~.job.topological`) that is not in ``store``.

    At most ``executor.capacity`` jobs are in flight; when a slot frees, the ready job with the most dependents
    goes first (collect and dataset jobs before the leaves of the graph, so that a long campaign keeps every
    worker busy to the end instead of queueing a dataset behind a hundred trainings). Scheduling never changes
    a result: seeds come from the jobs' parameters.

    ``on_progress`` gets a :class:`Progress` after every job event and, every ``poll_seconds`` while jobs run,
    one per running job whose progress file (:class:`~.store.ProgressFile`) shows more units than before.

    Returns every job's result by key. Raises:
        JobFailed: a job raised; its message names the job and the first error.
    """
    attempt = uuid.uuid4().hex[:12]
    store.jobs.mkdir(parents=True, exist_ok=True)
    store.remove_stale()
    by_key = dict(order)
    units_total = sum(job.units for _, job in order)
    done: set[str] = set()
    failed: dict[str, str] = {}
    counts = {"jobs": 0, "units": 0}
    partial: dict[str, int] = {}  # units reported by running (and failed) jobs, not yet in counts["units"]
    last_read = time.monotonic()

    def report(event: str, key: str) -> None:
        if event in ("cached", "done"):
            counts["jobs"] += 1
            counts["units"] += by_key[key].units
            partial.pop(key, None)
        if on_progress is not None:
            on_progress(Progress(event, by_key[key], key, counts["jobs"], len(order),
                                 counts["units"] + sum(partial.values()), units_total))

    def read_progress(keys: list[str]) -> None:
        for key, (reported, total) in store.running_progress(keys).items():
            units = _partial_units(by_key[key].units, reported, total)
            if units > partial.get(key, 0):
                partial[key] = units
                report("progress", key)

    for key, _job in order:
        if store.done(key):
            done.add(key)
            store.log(attempt, "cached", key)
            report("cached", key)
    weight = _dependents(order, version)
    position = {key: i for i, (key, _) in enumerate(order)}
    pending = sorted((key for key, _ in order if key not in done), key=lambda k: (-weight[k], position[k]))
    driving = [key for key in pending if get_job_kind(by_key[key].kind).drives]
    if driving and hasattr(executor, "warm"):
        started = time.monotonic()
        report("warming", driving[0])
        executor.warm()
        store.log(attempt, "warmed", "", seconds=round(time.monotonic() - started, 3))
    running: dict[Any, str] = {}
    capacity = max(1, int(getattr(executor, "capacity", 1)))
    try:
        while pending or running:
            for key in list(pending):
                if len(running) >= capacity:
                    break
                deps = [d.key_with(version) for d in by_key[key].deps.values()]
                if any(d in failed for d in deps):
                    failed[key] = f"skipped: a dependency failed ({failed[next(d for d in deps if d in failed)]})"
                    pending.remove(key)
                    store.log(attempt, "skipped", key)
                    report("skipped", key)
                elif all(d in done for d in deps):
                    job = by_key[key]
                    inputs = {name: (d.key_with(version), str(store.path(d.key_with(version))))
                              for name, d in job.deps.items()}
                    args = (str(store.root), key, job.kind, get_job_kind(job.kind).run.__module__, job.params,
                            inputs, job.seed, _description(key, job, version))
                    running[executor.submit(args)] = key
                    pending.remove(key)
                    store.log(attempt, "started", key, kind=job.kind, label=job.label, executor=executor.name)
                    report("started", key)
            if not running:
                break
            finished = executor.wait(list(running), timeout=poll_seconds)
            if on_progress is not None and time.monotonic() - last_read >= poll_seconds:
                last_read = time.monotonic()
                read_progress(list(running.values()))
            for handle, outcome, error in finished:
                key = running.pop(handle)
                if error is None:
                    done.add(key)
                    store.log(attempt, "done", key, seconds=round(outcome[2], 3))
                    report("done", key)
                else:
                    failed[key] = f"{type(error).__name__}: {error}"
                    store.progress_path(key).unlink(missing_ok=True)  # a worker that died could not delete it
                    store.log(attempt, "failed", key, error=failed[key][:500])
                    report("failed", key)
    finally:
        executor.close()
    errors = {k: v for k, v in failed.items() if not v.startswith("skipped")}
    if errors:
        key, message = next(iter(errors.items()))
        raise JobFailed(f"{len(errors)} job(s) failed; first: {by_key[key].describe()} ({key}): {message} — "
                        "finished jobs are kept; fix the cause and run again to resume")
    return {key: store.load(key) for key, _ in order}
