"""Run finished jobs of a campaign's store again, as ``lad reproduce`` runs them: in a ``LocalExecutor`` of
``--workers`` processes (their initializer, the closed loop compiled in parts first), into a fresh store. Reports
each job's seconds (what ``events.jsonl`` records) and whether its value equals the stored one, then the total.

    PYTHONPATH=src python docs/investigations/closed-loop/run_pool.py STORE KEY [KEY ...] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

from lad.evaluate.campaign.engine.executors import LocalExecutor
from lad.evaluate.campaign.engine.store import JobStore


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store")
    parser.add_argument("keys", nargs="+")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    source = JobStore(args.store)
    executor = LocalExecutor(args.workers)
    with tempfile.TemporaryDirectory() as root:
        started = time.perf_counter()
        executor.warm()
        warmed = time.perf_counter() - started
        handles = {}
        for key in args.keys:
            job = json.loads((source.path(key) / "job.json").read_text())
            inputs = {name: (dep, str(source.path(dep))) for name, dep in job["deps"].items()}
            handles[executor.submit((root, key, job["kind"], "lad.evaluate.campaign.jobs", job["params"], inputs,
                                     job["seed"], job))] = (key, job)
        pending = list(handles)
        rows = []
        while pending:
            for handle, value, error in executor.wait(pending):
                pending.remove(handle)
                key, job = handles[handle]
                if error is not None:
                    raise error
                _, result, seconds = value
                same = json.dumps(result, sort_keys=True) == json.dumps(source.load(key).value, sort_keys=True)
                rows.append({"key": key, "kind": job["kind"], "label": job["label"], "seconds": round(seconds, 2),
                             "same": same})
                print(json.dumps(rows[-1]), flush=True)
        total = time.perf_counter() - started
    executor.close()
    print(json.dumps({"jobs": len(rows), "job_seconds": round(sum(r["seconds"] for r in rows), 2),
                      "warm_seconds": round(warmed, 2), "elapsed": round(total, 2)}))


if __name__ == "__main__":
    main()
