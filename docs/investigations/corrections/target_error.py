"""How far a corrections run's training targets are from the driver's intended command, by round.

For every ``build_dataset`` job of a corrections experiment's last round in a finished campaign run, prints per
round the training frames (weight > 0) and the mean squared difference between the dataset's target (the
demonstrator's stick, ``action``) and the driver's intended stick (``privileged.intended``), over all axes and
over the angular axis alone, on help frames. Round 0 is the offline demonstrations, rounds >= 1 the takeovers.

    python docs/investigations/corrections/target_error.py RUN [EXPERIMENT]

e.g. ``python docs/investigations/corrections/target_error.py out/reproduce/full corrections-remote``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from lad.data.dataset import LadDataset


def last_round_datasets(run: Path, experiment: str) -> dict[str, Path]:
    """``{label: dataset directory}`` of each driver's dataset of the experiment's last round."""
    found: dict[str, tuple[int, Path]] = {}
    for job in sorted((run / "jobs").glob("*/job.json")):
        spec = json.loads(job.read_text())
        label = spec.get("label", "")
        if spec["kind"] != "build_dataset" or not label.startswith(f"{experiment}: dataset of "):
            continue
        driver = label.split("dataset of ")[1].split(",")[0]
        k = int(label.rsplit("round ", 1)[1]) if "round " in label else 0
        if driver not in found or k > found[driver][0]:
            found[driver] = (k, job.parent / "dataset")
    return {driver: path for driver, (_, path) in sorted(found.items())}


def main() -> None:
    run = Path(sys.argv[1])
    experiment = sys.argv[2] if len(sys.argv) > 2 else "corrections-remote"
    print("| driver | round | training frames | help frames | MSE target vs intended (help) | angular only (help) |")
    print("|---|---:|---:|---:|---:|---:|")
    for driver, path in last_round_datasets(run, experiment).items():
        ds = LadDataset(path)
        target = np.stack(ds.column("action"))
        intended = np.stack(ds.column("privileged.intended"))
        weight = np.asarray(ds.column("weight"))
        helped = np.asarray(ds.column("help")) > 0.5
        episode = np.asarray(ds.column("episode_index"))
        rounds = np.array([ds.episodes[e].get("round", 0) for e in episode])
        train = np.array([ds.episodes[e]["split"] == "train" for e in episode])
        squared = (target - intended) ** 2
        for k in sorted(set(rounds.tolist())):
            used = (rounds == k) & train & (weight > 0)
            both = used & helped
            print(f"| {driver} | {k} | {used.sum():,} | {both.sum():,} | {squared[both].mean():.3f} | "
                  f"{squared[both][:, 1].mean():.3f} |")


if __name__ == "__main__":
    main()
