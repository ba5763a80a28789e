"""A development check of the takeover rule: how often the demonstrator takes over a model, and how far its
takeover commands are from what the driver meant, with and without the driver's stick consulted.

Seats a trained model (a ``train`` or ``select_model`` job's ``run/``) with the remote demonstrator watching, on
one course, for each ``driver_margin`` (``none``: the demonstrator's own judgement), and prints per margin the
fraction of time taken over, the takeovers, and the mean squared angular difference between the demonstrator's
command and the driver's intended one on taken-over ticks (what a round would record as corrections).

    python docs/investigations/corrections/takeover_check.py MODEL_RUN DRIVER [COURSE] [LAPS] [MARGIN ...]

e.g. ``python docs/investigations/corrections/takeover_check.py RUN/jobs/<select_model>/run driver-2 validation 4
none 0 0.1 0.2``.
"""

from __future__ import annotations

import sys

import numpy as np

from lad.agents.help_policy import HelpPolicy
from lad.agents.remote_assistant import remote_assistant_factory
from lad.control.arbitration import ArbitrationConfig
from lad.learn.assistant import LearnedAssistant
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.triad.overseer import Overseer, TakeoverRule
from lad.world.catalogue import get_course


def main() -> None:
    run, driver = sys.argv[1], sys.argv[2]
    course_name = sys.argv[3] if len(sys.argv) > 3 else "validation"
    laps = int(sys.argv[4]) if len(sys.argv) > 4 else 4
    margins = [None if m == "none" else float(m) for m in (sys.argv[5:] or ["none", "0.1"])]
    course, spec = get_course(course_name), get_spec("arta")
    print("| driver | driver_margin | taken over [fraction] | takeovers | MSE demonstrator vs intended, angular "
          "(taken over) | (model leads) |")
    print("|---|---:|---:|---:|---:|---:|")
    for margin in margins:
        config = TriadConfig(arbitration=ArbitrationConfig(mode="takeover"), max_lap_time=300.0)
        overseer = Overseer(LearnedAssistant.from_run(run), remote_assistant_factory(course, spec)(),
                            TakeoverRule(driver_margin=margin, dt=config.sim.dt))
        seat = Seat(driver=driver, assistant=overseer, help_policy=HelpPolicy(kind="always"))
        trace = Triad(course, spec, [seat] * laps, config).run_lap(course.tracks[1], seed=1)
        log = overseer.takeover_log()
        active = trace.arrays["active"]
        taken = log & active
        error = (trace.arrays["arbitrated"][..., 1] - trace.arrays["intended"][..., 1]) ** 2
        starts = int(np.count_nonzero(np.diff(taken.astype(np.int8), axis=0) == 1) + taken[0].sum())
        led = active & ~log
        print(f"| {driver} | {margin} | {taken.sum() / active.sum():.3f} | {starts} | "
              f"{error[taken].mean() if taken.any() else float('nan'):.3f} | {error[led].mean():.3f} |")


if __name__ == "__main__":
    main()
