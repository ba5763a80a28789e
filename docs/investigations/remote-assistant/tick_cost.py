"""The remote assistant's CPU time per tick, variants side by side on one recorded stream of observations.

Records what the remote assistant sees in one closed-loop lap (the robot's sensing, the driver's stick, the help
button; help always), then replays that stream into a fresh assistant of each variant, in alternating rounds,
timing every ``command`` call, and the goal inference's ``update`` within it. The variants: the goal inference
of ``--before`` (a git revision; its ``lad/agents/goal_inference.py`` loaded beside this tree's: its
``GoalInference`` and its ``CandidateFields``, whose way ahead to each goal the hand-over reads too) against
this tree's, the rest of the assistant (its optimal driver, foresight, hand-over) the same. A replay is open loop
(the chair moves as it did in the recorded lap), so it times the same work for every variant.

    PYTHONPATH=src python docs/investigations/remote-assistant/tick_cost.py --course validation --track 2 \
        --legs 2 --driver driver-3 --rounds 3
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from lad.agents.help_policy import HelpPolicy
from lad.agents.observation import AssistantObservation, RobotObservation
from lad.agents.remote_assistant import RemoteAssistant, RemoteAssistantConfig
from lad.control.dwa import DriveLimits
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course


class _Recording:
    """The remote assistant, recording every observation it is given."""

    name = "remote"

    def __init__(self, inner: RemoteAssistant):
        self.inner, self.observations = inner, []

    def reset(self, batch_size, rng):
        self.inner.reset(batch_size, rng)

    def command(self, observation):
        robot = observation.robot  # copied: the triad may reuse its buffers from tick to tick
        self.observations.append(AssistantObservation(
            RobotObservation(robot.time, robot.poses.copy(), robot.velocities.copy(), robot.scans.copy(),
                             robot.contact.copy()), observation.driver.copy(), None,
            None if observation.help is None else np.array(observation.help)))
        return self.inner.command(observation)

    def act(self, observation):
        return self.command(observation)[:, 1]


def _inference_at(revision: str):
    """The ``lad.agents.goal_inference`` module of git ``revision``, imported under another name."""
    source = subprocess.run(["git", "show", f"{revision}:src/lad/agents/goal_inference.py"], check=True,
                            capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "goal_inference_before.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("goal_inference_before", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="validation")
    parser.add_argument("--track", type=int, default=2)
    parser.add_argument("--legs", type=int, default=2, help="the track's first LEGS legs")
    parser.add_argument("--driver", default="driver-3")
    parser.add_argument("--max-lap-time", type=float, default=120.0, help="[s] of the recorded lap")
    parser.add_argument("--before", default="main", help="git revision of the goal inference before")
    parser.add_argument("--rounds", type=int, default=3, help="replays of each variant, alternating")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    course, spec = get_course(args.course), get_spec("arta")
    limits = DriveLimits.from_spec(spec)
    recording = _Recording(RemoteAssistant(course, limits, spec))
    seat = Seat(driver=args.driver, assistant=recording, help_policy=HelpPolicy(kind="always"))
    Triad(course, spec, [seat], TriadConfig(max_lap_time=args.max_lap_time, record_scans=False)).run_lap(
        tuple(course.tracks[args.track][:args.legs + 1]), seed=args.seed)
    stream = recording.observations
    before = _inference_at(args.before)
    before_fields = before.CandidateFields(course, sorted(course.goals), limits.footprint)

    def make(inference: str) -> RemoteAssistant:
        config = RemoteAssistantConfig()
        assistant = RemoteAssistant(course, limits, spec, config)
        if inference == args.before:  # its candidate fields too (the way ahead to each goal is theirs)
            assistant.inference = before.GoalInference(before_fields, before.GoalInferenceConfig(), config.dt)
        return assistant

    variants = (args.before, "this tree")
    times = {v: ([], []) for v in variants}  # (whole command, inference update) per tick [s]
    for _ in range(args.rounds):
        for variant in variants:
            assistant = make(variant)
            assistant.reset(1, np.random.default_rng(args.seed))
            update, spent = assistant.inference.update, []

            def timed_update(*a, update=update, spent=spent):
                start = time.perf_counter()
                out = update(*a)
                spent.append(time.perf_counter() - start)
                return out

            assistant.inference.update = timed_update
            for observation in stream:
                start = time.perf_counter()
                assistant.command(observation)
                times[variant][0].append(time.perf_counter() - start)
            times[variant][1].extend(spent)
    print(f"{args.course} track {args.track}, {args.legs} legs, {args.driver}: {len(stream)} ticks replayed "
          f"{args.rounds} times per variant, alternating")
    print("| goal inference | command: median [ms/tick] | mean | p90 | of which the inference: median | mean |")
    print("|---|---:|---:|---:|---:|---:|")
    for variant, (whole, inference) in times.items():
        whole, inference = 1e3 * np.array(whole), 1e3 * np.array(inference)
        print(f"| {variant} | {np.median(whole):.3f} | {whole.mean():.3f} | {np.percentile(whole, 90):.3f} | "
              f"{np.median(inference):.3f} | {inference.mean():.3f} |")


if __name__ == "__main__":
    main()
