"""The remote demonstrator's LUPI variant: its GLAD models are trained with LUPI weights on the privileged
intended stick, on the same demonstrations as the plain variant, and its report says so."""

from __future__ import annotations

import json

from lad.evaluate.campaign import JobStore, parse_spec, run_campaign

REMOTE = """
name: lupi
seed: 4
experiments:
  plain:
    kind: lad
    demonstrator: remote
    drivers: [driver-1]
    train_courses: [train-apartment]
    collect_max_lap_time: 6
    collect_help_policy: always
    seeds: 1
    epochs: 1
    patience: 1
    goals: [12, 1]
    laps: 1
    max_lap_time: 12
  lupi:
    kind: lad
    demonstrator: remote
    weighting: lupi
    drivers: [driver-1]
    train_courses: [train-apartment]
    collect_max_lap_time: 6
    collect_help_policy: always
    seeds: 1
    epochs: 1
    patience: 1
    goals: [12, 1]
    laps: 1
    max_lap_time: 12
"""


def test_the_lupi_variant_trains_with_lupi_weights_on_the_same_demonstrations(tmp_path):
    run_campaign(parse_spec(REMOTE, "lupi.yaml"), tmp_path, workers=2)
    store = JobStore(tmp_path)
    jobs = json.loads((tmp_path / "campaign.json").read_text())["jobs"]
    trains = [j for j in jobs if j["kind"] == "train"]
    assert len(trains) == 2 and len([j for j in jobs if j["kind"] == "build_dataset"]) == 1  # data shared
    weightings = {}
    for job in trains:
        params = json.loads((store.path(job["key"]) / "job.json").read_text())["params"]
        summary = json.loads((store.path(job["key"]) / "run" / "summary.json").read_text())
        weightings[params.get("weighting", "dataset")] = summary["weighting"]
    assert weightings == {"dataset": "dataset", "lupi": "lupi"}
    md = (tmp_path / "report.md").read_text()
    assert "with LUPI weights (privileged signal privileged.intended)" in md
    assert "Demonstrations recorded per driver and course" in md
