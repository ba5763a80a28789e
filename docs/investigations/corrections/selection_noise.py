"""How noisy is the closed-loop model choice? Drives trained models (``train`` or ``select_model`` jobs of a
campaign run) on the validation course's selection goals, ``LAPS`` laps each side by side with one seed for all
(as the campaign's ``evaluate`` jobs of one experiment share their draws), beside the unassisted driver, and prints
per model the closed-loop score (:func:`lad.evaluate.campaign.jobs.oversee.closed_loop_score`) of each lap alone,
of the first n laps (n = 1, 2, 4, ...), and the spread of the n-lap score over disjoint blocks of n laps.

    python docs/investigations/corrections/selection_noise.py RUN DRIVER LAPS JOB_KEY[=NAME] ...

e.g. ``python docs/investigations/corrections/selection_noise.py /work/runs/takeover3/out driver-1 8
5b8a7fdffe1edd1943a9=r0 212d4851a5dafd274371=r1s0``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from lad.agents.help_policy import HelpPolicy
from lad.control.arbitration import ArbitrationConfig
from lad.evaluate.campaign.jobs.oversee import closed_loop_score
from lad.evaluate.metrics import METRICS, lap_metrics
from lad.learn.assistant import LearnedAssistant
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course

GOALS = (19, 5, 3, 14, 18)  # the full profile's select_goals
CAP = 400.0  # [s] the full profile's max_lap_time


def drive(driver: str, assistant, laps: int) -> list[dict]:
    course, spec = get_course("validation"), get_spec("arta")
    config = TriadConfig(arbitration=ArbitrationConfig(mode="ask_for_help"), max_lap_time=CAP, record_scans=False)
    seat = Seat(driver=driver, assistant=assistant, help_policy=HelpPolicy(kind="always"))
    trace = Triad(course, spec, [seat] * laps, config).run_lap(GOALS, seed=7)
    m = lap_metrics(trace)
    return [{"finished": bool(np.isfinite(m["lap_time"][b])),
             **{k: float(m[k][b]) if np.isfinite(m[k][b]) else None for k in METRICS}} for b in range(laps)]


def main() -> None:
    run, driver, laps = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    models = [arg.split("=") if "=" in arg else (arg, arg) for arg in sys.argv[4:]]
    alone = drive(driver, "none", laps)
    sizes = [n for n in (1, 2, 4, 8, 16) if n <= laps]
    print("| model | per-lap scores | " + " | ".join(f"first {n}" for n in sizes)
          + " | " + " | ".join(f"std of {n}-lap blocks" for n in sizes if laps // n > 1) + " |")
    scores = {}
    for key, name in models:
        result = json.loads((run / "jobs" / key / "result.json").read_text())
        value = result.get("value", result)
        helped = drive(driver, LearnedAssistant.from_run(run / "jobs" / key / value["run"]), laps)
        per_lap = [closed_loop_score([lap], alone, CAP, CAP) for lap in helped]
        scores[name] = per_lap
        first = [closed_loop_score(helped[:n], alone, CAP, CAP) for n in sizes]
        blocks = [np.std([closed_loop_score(helped[i:i + n], alone, CAP, CAP) for i in range(0, laps - n + 1, n)],
                         ddof=1) for n in sizes if laps // n > 1]
        print(f"| {name} | {' '.join(f'{s:.2f}' for s in per_lap)} | " + " | ".join(f"{s:.3f}" for s in first)
              + " | " + " | ".join(f"{s:.3f}" for s in blocks) + " |", flush=True)
    names = list(scores)
    print("\npaired per-lap differences (row − column): mean ± std over laps")
    for a in names:
        cells = []
        for b in names:
            d = np.subtract(scores[a], scores[b])
            cells.append(f"{d.mean():+.3f} ± {d.std(ddof=1):.3f}" if a != b else "—")
        print(f"| {a} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
