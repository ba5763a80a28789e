"""The remote assistant with its defaults against a variant of its config, side by side: a development harness.

Drives, in one batched run (help always, ask-for-help), every driver unassisted, with the default remote
assistant and with a variant (``--set NAME=VALUE`` of a field of ``GoalInferenceConfig`` or
``RemoteAssistantConfig``, repeatable), and prints each cell's four metrics, mean (sample std) over its laps.
Development courses only (the test course is measured with ``lad assistant compare``):

    PYTHONPATH=src python docs/investigations/remote-assistant/variant_ablation.py --course validation \
        --track 2 --drivers driver-1,driver-2,driver-3,driver-4,driver-5 --laps 3 --set memory=10
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

import numpy as np

from lad.agents.help_policy import HelpPolicy
from lad.agents.remote_assistant import RemoteAssistant, RemoteAssistantConfig
from lad.control.dwa import DriveLimits
from lad.evaluate.metrics import METRICS, lap_metrics
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course


def _configured(settings: list[str]) -> RemoteAssistantConfig:
    """inference_study.py's ``configured``: the default config with ``name=value`` settings applied."""
    spec = importlib.util.spec_from_file_location("inference_study", Path(__file__).with_name("inference_study.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.configured(settings)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="validation")
    parser.add_argument("--track", type=int, default=2)
    parser.add_argument("--drivers", default="driver-1,driver-2,driver-5")
    parser.add_argument("--laps", type=int, default=3, help="laps per cell")
    parser.add_argument("--max-lap-time", type=float, default=900.0, help="[s]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], help="NAME=VALUE of the variant (repeat)")
    args = parser.parse_args()

    course, spec = get_course(args.course), get_spec("arta")
    limits = DriveLimits.from_spec(spec)
    # One object per variant: the triad calls each object once per tick for all the seats that name it.
    variant = " ".join(args.set) or "defaults"
    variants = {"none": "none", "remote, defaults": RemoteAssistant(course, limits, spec, RemoteAssistantConfig()),
                f"remote, {variant}": RemoteAssistant(course, limits, spec, _configured(args.set))}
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
        print(f"{driver:9s} {name:26s} {values}  finished {finished}/{args.laps}")


if __name__ == "__main__":
    main()
