"""Run one finished job of a campaign's store again in this process, as a campaign worker runs it, and report
its process CPU time; optionally under cProfile (timed in process CPU time), and compare its result with the stored one.

    PYTHONPATH=src python docs/investigations/closed-loop/run_job.py STORE KEY [--profile OUT.prof] [--cap S]

With ``--worker`` the process is first set up as a campaign's pool worker is (``single_threaded_worker``),
so the job runs as it does in ``lad reproduce``. ``STORE`` is a campaign's ``--out`` directory
(``STORE/jobs/KEY/job.json`` holds the job's kind, parameters, seed and dependencies); ``--cap S`` replaces the
lap cap by ``S`` seconds (a shorter job, for profiling: its result then differs from the stored one). Prints one
JSON line: key, kind, label, cpu_s, wall_s, ticks, same (whether the value equals the stored result's).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import tempfile
import time
from pathlib import Path

from lad.evaluate.campaign.engine.job import JobContext, get_job_kind
from lad.evaluate.campaign.engine.store import JobStore


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store")
    parser.add_argument("key")
    parser.add_argument("--profile", help="write cProfile's stats here")
    parser.add_argument("--cap", type=float, help="[s] lap cap instead of the job's")
    parser.add_argument("--worker", action="store_true",
                        help="set the process up as a campaign worker first (single_threaded_worker)")
    parser.add_argument("--dump", action="store_true", help="print the job's value too")
    parser.add_argument("--warm", action="store_true", help="first run the job once with a 5 s cap (untimed)")
    args = parser.parse_args()
    if args.worker:
        from lad.evaluate.campaign.engine.executors import single_threaded_worker

        single_threaded_worker()
    import lad.evaluate.campaign.jobs  # noqa: F401  (registers the job kinds)
    import lad.evaluate.campaign.jobs.oversee  # noqa: F401
    import lad.evaluate.campaign.jobs.train  # noqa: F401  (registers the learned assistant)

    store = JobStore(args.store)
    description = json.loads((store.path(args.key) / "job.json").read_text())
    stored = store.load(args.key).value
    inputs = {name: store.load(key) for name, key in description["deps"].items()}
    params = dict(description["params"])
    if args.cap is not None:
        params.pop("lap_cap_factor", None)
        params["max_lap_time"] = args.cap
    kind = get_job_kind(description["kind"])

    def run(p) -> dict:
        with tempfile.TemporaryDirectory() as work:
            ctx = JobContext(params=p, inputs=inputs, workdir=Path(work), seed=description["seed"])
            return kind.run(ctx)

    if args.warm:
        run({**{k: v for k, v in params.items() if k != "lap_cap_factor"}, "max_lap_time": 5.0})
    # The profiler's clock is the process's CPU time: on a shared machine its wall clock counts other processes.
    profiler = cProfile.Profile(time.process_time) if args.profile else None
    cpu, wall = time.process_time(), time.perf_counter()
    if profiler:
        profiler.enable()
    value = run(params)
    if profiler:
        profiler.disable()
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    if profiler:
        profiler.dump_stats(args.profile)
    same = json.dumps(value, sort_keys=True) == json.dumps(stored, sort_keys=True)
    print(json.dumps({"key": args.key, "kind": description["kind"], "label": description["label"],
                      "cpu_s": round(cpu, 3), "wall_s": round(wall, 3), "ticks": value.get("ticks"), "same": same}))
    if args.dump:
        print(json.dumps(value, sort_keys=True))


if __name__ == "__main__":
    main()
