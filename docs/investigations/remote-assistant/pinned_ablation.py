"""The remote assistant with its belief pinned to the driver's current goal: what its hand costs without the guess.

An ablation, not a tool: the harness reads the lap's goal and pins the assistant to it every tick (the
assistant itself never reads it). One assistant object serves every seat (the triad calls one object once per
tick for all the seats that name it; an object per seat would be called once per seat per tick, each call
advancing the one assistant's latency queue and controller clocks).

    PYTHONPATH=src python docs/investigations/remote-assistant/pinned_ablation.py \
        --course validation --track 2 --legs 1 --latency 0.3 --drivers driver-2,driver-3
"""

from __future__ import annotations

import argparse

import numpy as np

from lad.agents.help_policy import HelpPolicy
from lad.agents.remote_assistant import RemoteAssistant, RemoteAssistantConfig
from lad.control.dwa import DriveLimits
from lad.evaluate.metrics import lap_metrics
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="validation")
    parser.add_argument("--track", type=int, default=2)
    parser.add_argument("--legs", type=int, default=1, help="the track's first LEGS legs")
    parser.add_argument("--latency", type=float, default=0.3, help="[s]")
    parser.add_argument("--noise", type=float, default=0.0, help="noise_std of the assistant's angular stick")
    parser.add_argument("--drivers", default="driver-2,driver-3")
    parser.add_argument("--laps", type=int, default=1, help="laps per driver (one batch)")
    parser.add_argument("--max-lap-time", type=float, default=900.0, help="[s]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--infer", action="store_true", help="do not pin: the assistant infers the goal (the "
                        "same laps with the goal inference's cost)")
    args = parser.parse_args()

    course, spec = get_course(args.course), get_spec("arta")
    remote = RemoteAssistant(course, DriveLimits.from_spec(spec), spec,
                             RemoteAssistantConfig(latency=args.latency, noise_std=args.noise))
    state = {}

    class Pinned:
        name = "remote"

        def reset(self, batch_size, rng):
            remote.reset(batch_size, rng)

        def command(self, observation):
            if not args.infer:
                remote.pin(state["lap"].goals)  # the goal the lap drives each chair to
            return remote.command(observation)

        def act(self, observation):
            return self.command(observation)[:, 1]

    pinned = Pinned()  # one object for every seat: one call per tick
    drivers = args.drivers.split(",")
    seats = [Seat(driver=d, assistant=pinned, help_policy=HelpPolicy(kind="always"))
             for d in drivers for _ in range(args.laps)]
    triad = Triad(course, spec, seats, TriadConfig(max_lap_time=args.max_lap_time, record_scans=False))
    lap = state["lap"] = triad.start_lap(course.tracks[args.track][:args.legs + 1], seed=args.seed)
    while not lap.done:
        lap.step()
    metrics = lap_metrics(lap.trace())
    for b, seat in enumerate(seats):
        print(seat.driver, {name: round(float(np.asarray(values)[b]), 3) for name, values in metrics.items()})


if __name__ == "__main__":
    main()
