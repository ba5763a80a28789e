"""Unfinished laps are censored at a cap taken from the optimal driver's lap of the same campaign, and counted in
every assistive table (never dropped); every driver table carries its power line."""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest

from lad.core.errors import ConfigError
from lad.evaluate.campaign import parse_spec, run_campaign
from lad.evaluate.campaign.engine.job import JobResult
from lad.evaluate.campaign.experiments.tables import lap_records
from lad.evaluate.campaign.jobs.laps import lap_cap

# The optimal driver needs about 33 s from goal 12 to goal 1; a cap of 1.5 × its lap leaves the slow disabled
# driver unfinished in some or all laps (unassisted it needs 95-140 s).
CAPPED = """
name: capped
seed: 2
experiments:
  assistive:
    kind: assistive
    course: test
    goals: [12, 1]
    drivers: [driver-1]
    assistants: [none, simulated]
    laps: 3
    max_lap_time: 90
    lap_cap_factor: 1.5
"""


@pytest.fixture(scope="module")
def capped_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("capped")
    run_campaign(parse_spec(CAPPED, "capped.yaml"), out, executor="local", workers=2)
    return out


def test_the_cap_is_the_factor_times_the_optimal_lap_and_unfinished_laps_count_at_the_cap(capped_run):
    laps = pq.read_table(capped_run / "results" / "assistive-laps.parquet").to_pylist()
    optimal = [r for r in laps if r["driver"] == "optimal"]
    assert len(optimal) == 3 and all(r["finished"] and r["cap"] == 90 for r in optimal)
    cap = 1.5 * max(r["lap_time"] for r in optimal)
    others = [r for r in laps if r["driver"] != "optimal"]
    assert len(others) == 6 and all(r["cap"] == pytest.approx(cap) for r in others)
    unfinished = [r for r in others if not r["finished"]]
    assert unfinished, "the cap is meant to leave some laps unfinished"
    assert all(r["censored"] and r["lap_time"] == pytest.approx(cap) for r in unfinished)
    assert all(r["lap_time"] is not None for r in laps)  # none dropped


def test_every_table_counts_the_censored_laps_and_states_its_power(capped_run):
    laps = pq.read_table(capped_run / "results" / "assistive-laps.parquet").to_pylist()
    unassisted = [r for r in laps if r["driver"] == "driver-1" and r["assistant"] == "none"]
    summary = pq.read_table(capped_run / "results" / "assistive-summary.parquet").to_pylist()
    row = next(r for r in summary if r["driver"] == "driver-1" and r["assistant"] == "none")
    assert row["laps"] == 3 and row["finished"] == sum(r["finished"] for r in unassisted)
    assert row["lap_time_n"] == 3  # the censored laps are in the mean, not left out
    table = pq.read_table(capped_run / "results" / "assistive-driver-1.parquet").to_pylist()
    lap_time = next(r for r in table if r["metric"] == "lap_time")
    assert lap_time["n_disability"] == 3 and lap_time["finished_disability"] == row["finished"]
    assert all(r["detectable_improvement"] is None or r["detectable_improvement"] >= 0 for r in table)
    md = (capped_run / "report.md").read_text()
    assert "finished (disability; assisted)" in md and f"{row['finished']}/3; " in md
    assert "Power: the smallest improvement detectable at p < 0.05" in md
    assert "laps cut at 1.5 × the optimal driver's longest lap" in md and "censored at the cap" in md


def test_a_reference_lap_that_did_not_finish_gives_no_cap(tmp_path):
    finished = JobResult("k", {"laps": [{"lap_time": 30.0}, {"lap_time": 32.0}]}, tmp_path)
    assert lap_cap(finished, 3) == pytest.approx(96.0)
    with pytest.raises(ConfigError, match="unfinished"):
        lap_cap(JobResult("k", {"laps": [{"lap_time": 30.0}, {"lap_time": None}]}, tmp_path), 3)
    with pytest.raises(ConfigError, match="optimal"):
        parse_spec(CAPPED.replace("laps: 3", "laps: 3\n    optimal: false"), "no-optimal.yaml")


def test_a_censored_lap_keeps_its_other_metrics_and_takes_the_cap_as_lap_time():
    value = {"max_lap_time": 40.0, "laps": [
        {"lap": 1, "finished": True, "lap_time": 35.0, "path_distance": 0.1, "escape_fraction": 0.0,
         "interventions": 0.0},
        {"lap": 2, "finished": False, "lap_time": None, "path_distance": 0.3, "escape_fraction": 0.2,
         "interventions": 2.0}]}
    first, second = lap_records(value, {})
    assert first["lap_time"] == 35.0 and not first["censored"]
    assert second["lap_time"] == 40.0 and second["censored"] and second["interventions"] == 2.0


def test_the_results_page_comes_from_the_run_with_its_command_machine_and_profile(capped_run, tmp_path, capsys):
    from lad.apps.cli import main

    page = tmp_path / "docs" / "results.md"
    assert main(["campaign", "report", str(capped_run), "--results", str(page)]) == 0
    text = page.read_text()
    assert "not the full profile" in text and "`capped`" in text  # labelled with the campaign it came from
    for row in ("| command |", "| run started |", "| machine |", "| code version |", "| jobs |"):
        assert row in text, row
    report = (capped_run / "report.md").read_text()
    body = report[report.index("## "):]
    assert body.replace("](figures/", "](results-figures/") in text  # the run's tables, unchanged
    assert (tmp_path / "docs" / "results-figures" / "assistive-laps.png").read_bytes()[:4] == b"\x89PNG"
    assert "Power: the smallest improvement" in text and "finished (disability; assisted)" in text


def test_a_report_of_an_unfinished_run_says_how_to_finish_it(capped_run, tmp_path, capsys):
    import shutil

    from lad.apps.cli import main

    copy = tmp_path / "run"
    shutil.copytree(capped_run, copy)
    shutil.rmtree(next(p for p in (copy / "jobs").iterdir() if p.is_dir()))
    assert main(["campaign", "report", str(copy)]) != 0
    err = capsys.readouterr().err.strip()
    assert "unfinished" in err and "lad campaign run" in err and err.count("\n") == 0
