"""The run directory's job store: one directory per finished job, written so that a kill never leaves a
half-written result.

Layout::

    RUN/jobs/<key>/job.json      kind, parameters, dependency keys, label, seed, code version
    RUN/jobs/<key>/result.json   the job's JSON result, its wall time and the worker's host and pid
    RUN/jobs/<key>/...           files the job wrote (bags, datasets, models)
    RUN/jobs/.tmp-<key>-...      a job being run (or killed while running): ignored, removed on the next run
    RUN/events.jsonl             one line per job started, finished, failed or taken from the cache, per session

A job runs in ``.tmp-<key>-<pid>-<nonce>``; once ``result.json`` is written and flushed there, the directory is
renamed to ``<key>``, which is atomic on POSIX file systems: a job directory either is complete or does not exist.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import socket
import time
import uuid
from pathlib import Path
from typing import Any

from lad.evaluate.campaign.jobs import JobContext, JobResult, get_job_kind

RESULT = "result.json"
JOB = "job.json"
EVENTS = "events.jsonl"


def _write_json_synced(path: Path, value: Any) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        json.dump(value, handle, indent=1, sort_keys=True, allow_nan=False)
        handle.write("\n")
        handle.flush()
        os.fsync(handle.fileno())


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
        """Delete the working directories of jobs that never finished; returns how many."""
        if not self.jobs.is_dir():
            return 0
        stale = [p for p in self.jobs.iterdir() if p.name.startswith(".tmp-")]
        for p in stale:
            shutil.rmtree(p, ignore_errors=True)
        return len(stale)

    def log(self, session: str, event: str, key: str, **extra: Any) -> None:
        """Append one event line (small appends with O_APPEND do not interleave)."""
        self.root.mkdir(parents=True, exist_ok=True)
        line = json.dumps({"session": session, "event": event, "job": key, "time": round(time.time(), 3), **extra})
        with open(self.root / EVENTS, "a", encoding="utf-8") as handle:
            handle.write(line + "\n")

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


def execute_job(root: str, key: str, kind: str, module: str, params: dict, inputs: dict[str, tuple[str, str]],
                seed: int, description: dict, progress: Any = None) -> tuple[str, dict, float]:
    """Run one job in this process and commit it to the store at ``root``; returns ``(key, value, seconds)``.

    This is what every executor calls in its workers: it depends only on its arguments (plain values), so a
    process pool or a Ray worker gives the same result. ``inputs`` maps names to ``(key, path)`` of finished
    dependencies; ``module`` is imported first so that the kind is registered in a fresh worker.
    """
    importlib.import_module(module)
    store = JobStore(root)
    if store.done(key):  # another worker (or an earlier session) finished it meanwhile
        return key, store.load(key).value, 0.0
    job_kind = get_job_kind(kind)
    loaded = {name: JobResult(k, json.loads((Path(p) / RESULT).read_text(encoding="utf-8"))["value"], Path(p))
              for name, (k, p) in inputs.items()}
    work = store.jobs / f".tmp-{key}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    work.mkdir(parents=True)
    try:
        started = time.perf_counter()
        context = JobContext(params=params, inputs=loaded, workdir=work, seed=seed,
                             progress=progress or (lambda done, total: None))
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
    return key, value, seconds
