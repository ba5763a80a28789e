"""The remote assistant's goal inference on the study's drives, drive by drive: a development harness.

Runs the remote participant (`lad study simulate --participant remote`) on the cached drives of one course and
prints, under the gaze-less "map + haptic" condition, the analysed trials' accuracy and fraction of the drive
(the numbers `lad study simulate` prints) and every drive's goal, answer and take-over fraction. ``--set``
changes a field of the inference's config (``GoalInferenceConfig``) or of ``RemoteAssistantConfig``:

    PYTHONPATH=src python docs/investigations/remote-assistant/inference_study.py --course validation \
        --start 19 --goals 1,3,5,7,9,11,13,15,17 --cache out/stim-validation --set approach_kappa=0
"""

from __future__ import annotations

import argparse
from dataclasses import fields, replace
from pathlib import Path

from lad.agents.goal_inference import GoalInferenceConfig
from lad.agents.remote_assistant import RemoteAssistantConfig
from lad.apps.study_cli import load_stimuli
from lad.evaluate.study.protocol import COMBINATIONS
from lad.evaluate.study.remote_participant import RemoteParticipant
from lad.evaluate.study.scores import summarise
from lad.evaluate.study.simulate import StudyContext, every_drive, simulate_study
from lad.sim.spec_yaml import get_spec


def configured(settings: list[str]) -> RemoteAssistantConfig:
    """The default config with ``name=value`` settings applied to the inference's or the assistant's fields."""
    inference, assistant = {}, {}
    names = {f.name for f in fields(GoalInferenceConfig)}
    for setting in settings:
        name, value = setting.split("=", 1)
        parsed = {"true": True, "false": False}.get(value.lower(), None)
        (inference if name in names else assistant)[name] = float(value) if parsed is None else parsed
    config = RemoteAssistantConfig(**assistant)
    return replace(config, inference=replace(config.inference, **inference))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="validation")
    parser.add_argument("--start", type=int, default=19)
    parser.add_argument("--goals", default="1,3,5,7,9,11,13,15,17")
    parser.add_argument("--drives", type=int, default=2)
    parser.add_argument("--driver", default="driver-4")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache", type=Path, default=Path("out/stim-validation"))
    parser.add_argument("--set", action="append", default=[], help="NAME=VALUE of a config field (repeat)")
    parser.add_argument("--quiet", action="store_true", help="the summary only")
    args = parser.parse_args()

    found = load_stimuli(args.course, args.start, args.goals, args.drives, args.driver, args.seed, args.cache, None)
    context = StudyContext.build(found.course, found.drives, "arta", found.goals)
    participant = RemoteParticipant(found.course, context.fields.goals, get_spec("arta"), configured(args.set))
    combinations = ["map", "haptic"]
    trials = simulate_study(context, participants=12, seed=args.seed, participant=participant,
                            combinations=tuple(COMBINATIONS))
    every = every_drive(context, participant=participant, combinations=combinations)
    for label, results in (("analysed trials", trials), ("every drive once", every)):
        for s in summarise(results, combinations):
            print(f"{label:17s} {s.combination:7s} accuracy {s.accuracy.mean:.3f} ({s.accuracy.std:.2f}) "
                  f"fraction {s.fraction_of_time.mean:.3f} ({s.fraction_of_time.std:.2f}) n {s.n}")
    if not args.quiet:
        for r in every:
            if r.combination == "haptic":
                mark = "" if r.picked == r.goal else "  WRONG"
                print(f"  {r.drive:8s} goal {r.goal:2d} picked {r.picked:2d} at {r.takeover_time / r.duration:.2f} "
                      f"of {r.duration:.0f} s{mark}")


if __name__ == "__main__":
    main()
