"""Rounds of learning from corrections as a campaign (the built-in ``corrections-tiny`` spec): both executors
give the same numbers, round 1's dataset holds round 0's demonstrations and the round-1 corrections tagged
with their round, the report has every round, and a run killed during round 1 resumes without losing a job."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from lad.data.dataset import LadDataset
from lad.evaluate.campaign import JobStore, load_spec, run_campaign
from lad.evaluate.metrics import METRICS


@pytest.fixture(scope="module")
def rounds_local(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("corrections-local")
    run_campaign(load_spec("corrections-tiny"), out, executor="local", workers=2)
    return out


def _values(out: Path) -> dict[str, dict]:
    store = JobStore(out)
    return {key: store.load(key).value for key in store.finished_keys()}


def _jobs_of(out: Path, kind: str) -> list:
    store = JobStore(out)
    found = []
    for key in store.finished_keys():
        job = json.loads((store.path(key) / "job.json").read_text())
        if job["kind"] == kind:
            found.append((key, job, store.load(key)))
    return found


def test_round_one_aggregates_round_zero_and_its_corrections_tagged_by_round(rounds_local):
    recorded = [r for _, job, r in _jobs_of(rounds_local, "oversee") if job["params"].get("record")]
    assert recorded and all(job.value["corrections"] for job in recorded)
    taken = sum(lap["takeover_s"] for r in recorded for lap in r.value["laps"])
    datasets = {len(job["deps"]): result for _, job, result in _jobs_of(rounds_local, "build_dataset")}
    round0, round1 = datasets[min(datasets)], datasets[max(datasets)]
    assert set(round0.value["splits"]["train"]["rounds"]) == {"0"}
    ds = LadDataset(round1.path / round1.value["dataset"])
    rounds = [e["round"] for e in ds.episodes if e["split"] == "train"]
    assert rounds.count(0) == round0.value["splits"]["train"]["episodes"]
    # Every takeover tick of round 1 became a weighted training frame of round 1 (tiny laps may hold none).
    assert taken > 0
    weights = ds.column("weight")
    episodes = ds.column("episode_index")
    corrected = [i for i, e in enumerate(ds.episodes) if e["round"] == 1]
    assert corrected and all(e["split"] == "train" for e in ds.episodes if e["round"] == 1)
    # Each takeover tick is one weighted frame (the context before it weighs 0).
    assert sum(int((weights[episodes == i] > 0).sum()) for i in corrected) == pytest.approx(taken / 0.1)
    assert round1.value["splits"]["train"]["frames"] >= round0.value["splits"]["train"]["frames"]


def test_the_report_has_every_round_the_burden_and_both_choices(rounds_local):
    md = (rounds_local / "report.md").read_text()
    for title in ("Rounds: data, predictive MSE and the assistant's burden", "Choosing the driving model"):
        assert title in md
    rounds = pq.read_table(rounds_local / "results" / "corrections-rounds.parquet").to_pylist()
    assert [r["round"] for r in rounds] == [0, 1]
    assert all(0.0 <= r["burden_takeover_s"] <= r["burden_driven_s"] for r in rounds)
    selection = pq.read_table(rounds_local / "results" / "corrections-selection.parquet").to_pylist()
    assert {r["chosen_by"] for r in selection} == {"validation MSE, round 0", "closed-loop, round 0",
                                                    "validation MSE", "closed-loop"}
    # Round 0 drives with its closed-loop choice; the lowest validation MSE among its seeds is beside it.
    first = next(r for r in selection if r["chosen_by"] == "closed-loop, round 0")
    assert (first["round"], first["seed"]) == (0, rounds[0]["model_seed"])
    lowest = next(r for r in selection if r["chosen_by"] == "validation MSE, round 0")
    assert lowest["validation_mse"] == min(r["validation_mse"] for r in selection if r["round"] == 0)
    assert (rounds_local / "figures" / "corrections-driver-1-rounds.png").read_bytes()[:4] == b"\x89PNG"
    laps = pq.read_table(rounds_local / "results" / "corrections-laps.parquet").to_pylist()
    assert {r["assistant"] for r in laps} == {"none", "LAD r0", "LAD r1"}


def test_the_targets_table_agrees_with_the_driver_tables_and_the_burden(rounds_local):
    """The targets table's counts are the driver tables' significant claims, its burden the rounds table's, and
    'round K worse than round 0' is its one-sided p below 0.05."""
    targets = pq.read_table(rounds_local / "results" / "corrections-targets.parquet").to_pylist()
    claims = pq.read_table(rounds_local / "results" / "corrections-driver-1.parquet").to_pylist()
    rounds = {r["round"]: r for r in pq.read_table(rounds_local / "results" / "corrections-rounds.parquet")
              .to_pylist()}
    assert sorted(r["metric"] for r in targets) == sorted(METRICS)  # one driver: one row per metric
    for row in targets:
        for k in (0, 1):
            claim = next(c for c in claims if c["assistant"] == f"LAD r{k}" and c["metric"] == row["metric"])
            assert row[f"improved_round_{k}"] == claim["significant"]
        assert row["last_worse"] == (row["last_worse_welch_p"] is not None and row["last_worse_welch_p"] < 0.05)
        burden = rounds[1]["burden_takeover_s"] / rounds[1]["burden_driven_s"]
        assert row["burden_fraction_round_1"] == pytest.approx(burden)
    md = (rounds_local / "report.md").read_text()
    assert "Round by round against the targets" in md


def test_a_run_that_reuses_a_finished_one_takes_its_jobs_and_runs_none(rounds_local, tmp_path):
    from lad.apps.cli import main

    out = tmp_path / "again"
    assert main(["corrections", "run", "corrections-tiny", "--out", str(out), "--reuse", str(rounds_local),
                 "--workers", "1"]) == 0
    events = JobStore(out).events()
    assert events and not [e for e in events if e["event"] == "started"]
    assert _values(out) == _values(rounds_local)
    assert main(["corrections", "run", "corrections-tiny", "--out", str(out), "--reuse", str(tmp_path / "none")]) == 2


def test_status_shows_every_round_finished(rounds_local, capsys):
    from lad.apps.cli import main

    assert main(["corrections", "status", str(rounds_local)]) == 0
    out = capsys.readouterr().out
    finished = [line for line in out.splitlines() if "driver-1" in line]
    assert len(finished) == 2
    for line in finished:
        done, total = line.split("│")[4].strip().split("/")
        assert done == total


def test_the_ray_executor_gives_the_same_numbers(rounds_local, tmp_path):
    pytest.importorskip("ray")
    run_campaign(load_spec("corrections-tiny"), tmp_path, executor="ray", workers=2)
    assert _values(tmp_path) == _values(rounds_local)
    for name in ("corrections-rounds", "corrections-laps", "corrections-selection"):
        assert pq.read_table(tmp_path / "results" / f"{name}.parquet").equals(
            pq.read_table(rounds_local / "results" / f"{name}.parquet"))


def test_a_run_killed_in_round_one_resumes_and_loses_nothing(rounds_local, tmp_path):
    out = tmp_path / "run"
    store = JobStore(out)
    process = subprocess.Popen([sys.executable, "-m", "lad.apps.cli", "corrections", "run", "corrections-tiny",
                                "--out", str(out), "--workers", "2"], start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 1200

    def round_one_started() -> bool:
        if not (out / "events.jsonl").exists():
            return False
        return any(e["event"] == "started" and e.get("kind") == "oversee" for e in store.events())

    while not round_one_started() and process.poll() is None and time.time() < deadline:
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    before = {key: (store.path(key) / "result.json").read_bytes() for key in store.finished_keys()}
    assert before, process.stderr.read().decode()[-2000:]
    summary = run_campaign(load_spec("corrections-tiny"), out, workers=2)
    assert summary.cached == len(before) and summary.ran == summary.jobs - len(before)
    for key, result in before.items():  # nothing finished was redone or changed
        assert (store.path(key) / "result.json").read_bytes() == result
    assert _values(out) == _values(rounds_local)  # and the resumed rounds are the uninterrupted ones
    assert not [p for p in store.jobs.iterdir() if p.name.startswith((".tmp-", ".progress-"))]


def test_a_round_without_corrections_keeps_the_previous_model_and_one_with_them_trains(rounds_local, tmp_path):
    from lad.evaluate.campaign.engine.job import JobContext, JobResult
    from lad.evaluate.campaign.jobs.train import train

    trains = _jobs_of(rounds_local, "train")
    later = [r for _, job, r in trains if job["params"].get("round")]
    # The tiny round recorded corrections, so its trainings really trained.
    assert later and all(not r.value.get("carried_forward") and r.value["history"] for r in later)
    first = {key for key, job, _ in trains if not job["params"].get("round")}
    selects = [(job, r) for _, job, r in _jobs_of(rounds_local, "select_model")
               if set(job["deps"].values()) <= first]
    datasets = {len(job["deps"]): r for _, job, r in _jobs_of(rounds_local, "build_dataset")}
    round0 = datasets[min(datasets)]
    init = selects[0][1]
    ctx = JobContext(params={"model": "glad", "replicate": 0, "epochs": 1, "patience": 1, "round": 1},
                     inputs={"dataset": round0, "init": init}, workdir=tmp_path, seed=7)
    value = train(ctx)
    assert value["carried_forward"] and value["history"] == []
    assert value["best_validation"] == init.value["best_validation"]
    model = next((init.path / init.value["run"]).glob("*.npz"))
    assert (tmp_path / value["run"] / model.name).read_bytes() == model.read_bytes()
    # The same rule with a dataset that holds round 1's frames would train: it looks at the frames of its round.
    round1 = datasets[max(datasets)]
    assert isinstance(round1, JobResult) and round1.value["splits"]["train"]["rounds"].get("1", 0) > 0
