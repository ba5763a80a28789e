"""The remote assistant planning both axes against choosing its angular for the driver's linear: a development
harness.

Drives, in one batched run (help always, ask-for-help), every driver unassisted and with two remote assistants
that differ only in ``RemoteAssistantConfig.given_linear``, and prints each cell's four metrics, mean (sample
std) over its laps. Development courses only (the test course is measured with ``lad assistant compare``):

    PYTHONPATH=src python docs/investigations/remote-assistant/linear_ablation.py --course validation \
        --track 1 --drivers driver-2,driver-3,driver-5 --laps 2
"""

from __future__ import annotations

import argparse

import numpy as np

from lad.agents.help_policy import HelpPolicy
from lad.agents.remote_assistant import RemoteAssistant, RemoteAssistantConfig
from lad.control.dwa import DriveLimits
from lad.evaluate.metrics import METRICS, lap_metrics
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="validation")
    parser.add_argument("--track", type=int, default=1)
    parser.add_argument("--drivers", default="driver-2,driver-3,driver-5")
    parser.add_argument("--laps", type=int, default=2, help="laps per cell")
    parser.add_argument("--max-lap-time", type=float, default=900.0, help="[s]")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    course, spec = get_course(args.course), get_spec("arta")
    limits = DriveLimits.from_spec(spec)
    # One object per variant: the triad calls each object once per tick for all the seats that name it.
    variants = {"none": "none",
                "remote, both axes planned": RemoteAssistant(course, limits, spec,
                                                             RemoteAssistantConfig(given_linear=False)),
                "remote, driver's linear given": RemoteAssistant(course, limits, spec,
                                                                 RemoteAssistantConfig(given_linear=True))}
    cells = [(d, name) for d in args.drivers.split(",") for name in variants]
    seats = [Seat(driver=d, assistant=variants[name], help_policy=HelpPolicy(kind="always"))
             for d, name in cells for _ in range(args.laps)]
    triad = Triad(course, spec, seats, TriadConfig(max_lap_time=args.max_lap_time, record_scans=False))
    trace = triad.run_lap(tuple(course.tracks[args.track]), seed=args.seed)
    metrics = lap_metrics(trace)
    print(f"{args.course} track {args.track}, {args.laps} laps per cell, seed {args.seed}, cap {args.max_lap_time} s")
    for k, (driver, name) in enumerate(cells):
        rows = slice(k * args.laps, (k + 1) * args.laps)
        finished = int(np.isfinite(trace.finish_time[rows]).sum())
        values = "  ".join(f"{m} {np.nanmean(metrics[m][rows]):.3g} ({np.nanstd(metrics[m][rows], ddof=1):.2g})"
                           for m in METRICS)
        print(f"{driver:9s} {name:30s} {values}  finished {finished}/{args.laps}")


if __name__ == "__main__":
    main()
