"""The run directory's job store: one directory per finished job, written so that a kill never leaves a
half-written result.

Layout::

    RUN/jobs/<key>/job.json      kind, parameters, dependency keys, label, seed, code version
    RUN/jobs/<key>/result.json   the job's JSON result, its wall time and the worker's host and pid
    RUN/jobs/<key>/...           files the job wrote (bags, datasets, models)
    RUN/jobs/.tmp-<key>-...      a job being run (or killed while running): ignored, removed on the next run
    RUN/jobs/.progress-<key>.json  a running job's units done, ``{"done": 3, "total": 5}``: what the progress
                                 bars read; deleted when the job commits or fails, removed on the next run
    RUN/events.jsonl             one line per job started, finished, failed or taken from the cache, per attempt

A job runs in ``.tmp-<key>-<pid>-<nonce>``; once ``result.json`` is written and flushed there, the directory is
renamed to ``<key>``, which is atomic on POSIX file systems: a job directory either is complete or does not exist.

Progress travels the same way as results, through the run directory (so it needs nothing from the executor: a
process pool and a Ray cluster whose nodes mount the run directory work alike): the worker replaces its job's
progress file by a rename whenever the job reports (:class:`ProgressFile`, at most every
:data:`PROGRESS_INTERVAL` s), and the scheduler reads the files of the jobs it has in flight
(:meth:`JobStore.running_progress`). A progress file is never a result: only ``<key>/result.json`` is.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import shutil
import socket
import time
import uuid
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

from lad.core.errors import LadError
from lad.evaluate.campaign.engine.job import JobContext, JobResult, get_job_kind

RESULT = "result.json"
JOB = "job.json"
EVENTS = "events.jsonl"
PROGRESS_PREFIX = ".progress-"
PROGRESS_SUFFIX = ".json"
PROGRESS_INTERVAL = 0.2  # [s] the shortest time between two writes of a job's progress file


def _write_json_synced(path: Path, value: Any) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        json.dump(value, handle, indent=1, sort_keys=True, allow_nan=False)
        handle.write("\n")
        handle.flush()
        os.fsync(handle.fileno())


class RunDirectoryError(LadError):
    """The run directory cannot be written (a full disk, a lost mount): the finished jobs in it are kept."""

    def __init__(self, path: Path, error: OSError):
        cause = os.strerror(error.errno) if error.errno else str(error)
        super().__init__(f"{path}: cannot be written ({cause}); free space on that disk, then run the same "
                         "command again: the finished jobs are kept")


class JobStore:
    """Finished jobs under ``root/jobs`` and the event log ``root/events.jsonl``."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.jobs = self.root / "jobs"

    def path(self, key: str) -> Path:
        """Where the finished job ``key`` lives."""
        return self.jobs / key

    def done(self, key: str) -> bool:
        """Whether job ``key`` has finished (its directory exists: it is complete by construction)."""
        return (self.jobs / key / RESULT).is_file()

    def load(self, key: str) -> JobResult:
        """The finished job ``key``."""
        path = self.jobs / key
        return JobResult(key, json.loads((path / RESULT).read_text(encoding="utf-8"))["value"], path)

    def finished_keys(self) -> set[str]:
        """Keys of every finished job."""
        if not self.jobs.is_dir():
            return set()
        return {p.name for p in self.jobs.iterdir() if not p.name.startswith(".") and (p / RESULT).is_file()}

    def remove_stale(self) -> int:
        """Delete what jobs that never finished left: working directories and progress files; returns how many.
        Only call it when no job of the run directory is running (:func:`~.executors.run_graph` does, first)."""
        if not self.jobs.is_dir():
            return 0
        stale = [p for p in self.jobs.iterdir() if p.name.startswith((".tmp-", PROGRESS_PREFIX))]
        for p in stale:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
        return len(stale)

    def progress_path(self, key: str) -> Path:
        """The progress file of job ``key`` while it runs (:class:`ProgressFile` writes it)."""
        return self.jobs / f"{PROGRESS_PREFIX}{key}{PROGRESS_SUFFIX}"

    def running_progress(self, keys: Collection[str]) -> dict[str, tuple[int, int]]:
        """``(done, total)`` of those of ``keys`` whose progress file exists and reads whole (one listing of
        ``jobs/``, then one small read per file found); the files of other keys, stale ones, are ignored."""
        wanted = set(keys)
        out: dict[str, tuple[int, int]] = {}
        try:
            entries = list(os.scandir(self.jobs))
        except OSError:
            return out
        for entry in entries:
            name = entry.name
            if not (name.startswith(PROGRESS_PREFIX) and name.endswith(PROGRESS_SUFFIX)):
                continue
            key = name[len(PROGRESS_PREFIX):-len(PROGRESS_SUFFIX)]
            if key not in wanted:
                continue
            try:
                value = json.loads(Path(entry.path).read_text(encoding="utf-8"))
                done, total = int(value["done"]), int(value["total"])
            except (OSError, ValueError, KeyError, TypeError):
                continue  # gone meanwhile (the job committed), or written by something else
            if total > 0 and done >= 0:
                out[key] = (done, total)
        return out

    def log(self, attempt: str, event: str, key: str, **extra: Any) -> None:
        """Append one event line (small appends with O_APPEND do not interleave).

        Raises:
            RunDirectoryError: the file system refused the line (a full disk).
        """
        line = json.dumps({"attempt": attempt, "event": event, "job": key, "time": round(time.time(), 3), **extra})
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            with open(self.root / EVENTS, "a", encoding="utf-8") as handle:
                handle.write(line + "\n")
        except OSError as error:
            raise RunDirectoryError(self.root / EVENTS, error) from None

    def events(self) -> list[dict]:
        """Every event logged so far (a line cut short by a kill is skipped)."""
        path = self.root / EVENTS
        if not path.exists():
            return []
        out = []
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue
        return out


class ProgressFile:
    """A running job's ``progress(done, total)``, in the worker: writes ``{"done": ..., "total": ...}`` to the
    job's progress file in the store (a temporary file renamed over it, so a reader sees one whole value), at most
    once every ``interval`` seconds (a value reported sooner is written with the next report after that);
    :meth:`close` deletes it. Writing never fails the job: a file system error only loses the bar's update.

    Args:
        store: the run directory's store.
        key: the job's key.
        also: called with every report as well (e.g. an in-process caller's own callback).
        interval: [s] the shortest time between two writes.
    """

    def __init__(self, store: JobStore, key: str, *, also: Callable[[int, int], None] | None = None,
                 interval: float = PROGRESS_INTERVAL):
        self.path = store.progress_path(key)
        self._tmp = self.path.with_name(f"{self.path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp")
        self._also, self._interval = also, interval
        self._last = -math.inf

    def __call__(self, done: int, total: int) -> None:
        if self._also is not None:
            self._also(done, total)
        now = time.monotonic()
        if now - self._last < self._interval:
            return
        self._last = now
        try:
            self._tmp.write_text(json.dumps({"done": int(done), "total": int(total)}), encoding="utf-8")
            os.replace(self._tmp, self.path)
        except OSError:
            self._tmp.unlink(missing_ok=True)

    def close(self) -> None:
        """Delete the progress file (the job has committed or failed)."""
        for path in (self._tmp, self.path):
            try:
                path.unlink(missing_ok=True)
            except OSError:
                pass


def execute_job(root: str, key: str, kind: str, module: str, params: dict, inputs: dict[str, tuple[str, str]],
                seed: int, description: dict, progress: Callable[[int, int], None] | None = None
                ) -> tuple[str, dict, float]:
    """Run one job in this process and commit it to the store at ``root``; returns ``(key, value, seconds)``.

    This is what every executor calls in its workers: it depends only on its arguments (plain values), so a
    process pool or a Ray worker gives the same result. ``inputs`` maps names to ``(key, path)`` of finished
    dependencies; ``module`` is imported first so that the kind is registered in a fresh worker. The job's
    ``ctx.progress`` reports go to its progress file (:class:`ProgressFile`), and to ``progress`` if given.
    """
    importlib.import_module(module)
    store = JobStore(root)
    if store.done(key):  # another worker (or an earlier attempt) finished it meanwhile
        return key, store.load(key).value, 0.0
    job_kind = get_job_kind(kind)
    loaded = {name: JobResult(k, json.loads((Path(p) / RESULT).read_text(encoding="utf-8"))["value"], Path(p))
              for name, (k, p) in inputs.items()}
    work = store.jobs / f".tmp-{key}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    work.mkdir(parents=True)
    reporter = ProgressFile(store, key, also=progress)
    try:
        started = time.perf_counter()
        context = JobContext(params=params, inputs=loaded, workdir=work, seed=seed, progress=reporter)
        value = job_kind.run(context)
        seconds = time.perf_counter() - started
        if not isinstance(value, dict):
            raise TypeError(f"job kind {kind!r} returned {type(value).__name__}, not a dict")
        _write_json_synced(work / JOB, description)
        _write_json_synced(work / RESULT, {"value": value, "seconds": round(seconds, 3),
                                           "host": socket.gethostname(), "pid": os.getpid()})
        try:
            work.rename(store.jobs / key)
        except OSError:  # finished by someone else in the meantime: theirs is as good as ours
            shutil.rmtree(work, ignore_errors=True)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    finally:
        reporter.close()
    return key, value, seconds
