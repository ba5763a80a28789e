"""``lad reproduce``'s campaigns end to end with the learning stages (collect → dataset → train → select →
evaluate with the learned assistant): both executors give the same numbers, a SIGKILL mid-way resumes without
redoing finished jobs, the reports hold every table and figure and no NaN, and cache keys follow the source."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from lad.evaluate.campaign import JobStore, code_version, load_spec, parse_spec, run_campaign

# Every learning kind at the smallest size that still trains, selects and drives: seconds of driving, 1-2 epochs.
MICRO = """
name: micro
seed: 1
experiments:
  fig-5.7:
    kind: validation_sets
    course: train-apartment
    laps: 1
    max_lap_time: 6
    help_policy: always
    epochs: 2
  lad:
    kind: lad
    drivers: [driver-1, driver-2]
    train_courses: [train-apartment]
    collect_max_lap_time: 6
    collect_help_policy: always
    seeds: 2
    epochs: 1
    patience: 1
    goals: [12, 1]
    laps: 2
    max_lap_time: 12
  table-4.2:
    kind: reducers_grid
    reducers: [pca-90]
    models: [ridge]
    train_courses: [train-apartment]
    max_lap_time: 6
    help_policy: always
    channels: 72
"""


def _values(out: Path) -> dict[str, dict]:
    store = JobStore(out)
    return {key: store.load(key).value for key in store.finished_keys()}


def _kinds(out: Path) -> dict[str, str]:
    return {job["key"]: job["kind"] for job in json.loads((out / "campaign.json").read_text())["jobs"]}


def _assert_complete_report(out: Path, tables: list[str], figures: list[str]) -> None:
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    for name in tables:
        assert pq.read_table(out / "results" / f"{name}.parquet").num_rows > 0, name
        assert (out / "results" / f"{name}.csv").stat().st_size > 0, name
    for name in figures:
        assert (out / "figures" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert page.count("data:image/png;base64,") == len(figures)
    for text in (md, page, *(p.read_text() for p in (out / "results").glob("*.csv"))):
        assert not re.search(r"\bnan\b", text, re.IGNORECASE)
    assert "(ref.)" in md and "Welch" in md and "95 %" in md


@pytest.fixture(scope="module")
def micro_local(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("micro-local")
    summary = run_campaign(parse_spec(MICRO, "micro.yaml"), out, executor="local", workers=2)
    assert summary.ran == summary.jobs and summary.cached == 0
    return out


def test_a_learning_campaign_trains_selects_and_drives_with_the_learned_model(micro_local):
    store, kinds = JobStore(micro_local), _kinds(micro_local)
    values = _values(micro_local)
    trains = [k for k, kind in kinds.items() if kind == "train"]
    assert len(trains) == 1 + 2 * 2 + 1  # fig. 5.7, two drivers × two seeds, one grid cell
    for key in trains:
        run = store.path(key) / values[key]["run"]
        assert (run / "summary.json").is_file() and (run / "config.yaml").is_file()
        assert (run / "model.onnx").is_file() or (run / "model.pkl").is_file()
    (fig57,) = [k for k in trains if values[k]["monitor_samples"]]
    sizes = values[fig57]["monitor_samples"]
    assert len(sizes) == 3 and len(set(sizes.values())) == 1  # three validation sets of equal size
    assert len(values[fig57]["history"]) == 2 and all(f"monitor:{n}" in values[fig57]["history"][0] for n in sizes)
    for key in (k for k, kind in kinds.items() if kind == "select_model"):
        candidates = values[key]["candidates"]
        assert values[key]["best_validation"] == min(candidates.values())
        assert (store.path(key) / "run" / "model.onnx").is_file()
    learned = [v for k, v in values.items() if kinds[k] == "evaluate" and json.loads(
        (store.path(k) / "job.json").read_text())["params"]["assistant"] == "learned"]
    assert len(learned) == 4 and all(len(v["laps"]) == 2 for v in learned)  # own model and swapped, per driver


def test_the_micro_report_holds_every_table_and_figure_and_no_nan(micro_local):
    _assert_complete_report(micro_local, ["fig-5.7-summary", "fig-5.7-epochs", "lad-predictive", "lad-summary",
                                          "lad-driver-1", "lad-driver-2", "lad-personalisation", "lad-laps",
                                          "table-4.2-validation", "table-4.2-test", "thesis-table-4.2"],
                            ["fig-5.7-curves", "lad-laps"])
    md = (micro_local / "report.md").read_text()
    assert "Table 5.3 style" in md and "thesis: model 1 (ref.)" in md and "Thesis table 4.2" in md
    assert "seeds scored (n)" in md and "2 of 2" in md


def test_the_results_page_carries_the_report_its_provenance_and_its_figures(micro_local, tmp_path):
    """``lad campaign report RUN --results PAGE``: every table of the run's report, the run's command, machine and
    code version, a banner for a profile that is not the full one, and the figures copied beside the page and
    linked relative to it (so the page works where it is committed)."""
    from lad.evaluate.campaign.engine.results import write_results
    from lad.evaluate.campaign.engine.runner import report_campaign

    _, sections = report_campaign(micro_local)
    page = write_results(micro_local, tmp_path / "docs" / "results.md", sections)
    text, report = page.read_text(), (micro_local / "report.md").read_text()
    assert "not the full profile" in text and code_version() in text
    rules = [len(re.findall(r"^\|---", t, re.MULTILINE)) for t in (text, report)]
    assert rules[0] == rules[1] + 1  # the report's tables and the provenance table
    links = re.findall(r"\]\((results-figures/[^)]+\.png)\)", text)
    assert links and len(links) == len(list((micro_local / "figures").glob("*.png")))
    for link in links:
        assert (page.parent / link).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not re.search(r"\bnan\b", text, re.IGNORECASE)


def test_a_rerun_takes_every_job_from_the_cache(micro_local):
    before = _values(micro_local)
    summary = run_campaign(parse_spec(MICRO, "micro.yaml"), micro_local, workers=1)
    assert summary.ran == 0 and summary.cached == summary.jobs
    assert _values(micro_local) == before


def test_the_ray_executor_gives_the_same_numbers_with_train_jobs(micro_local, tmp_path):
    pytest.importorskip("ray")
    summary = run_campaign(parse_spec(MICRO, "micro.yaml"), tmp_path, executor="ray", workers=2)
    assert summary.ran == summary.jobs
    assert _values(tmp_path) == _values(micro_local)
    for name in ("lad-predictive-seeds", "lad-laps", "fig-5.7-epochs", "table-4.2-fits"):
        assert pq.read_table(tmp_path / "results" / f"{name}.parquet").equals(
            pq.read_table(micro_local / "results" / f"{name}.parquet")), name


def test_cache_keys_follow_the_package_source_not_docs_or_tests(tmp_path):
    package = Path(__import__("lad").__file__).resolve().parent
    copy = tmp_path / "lad"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__", "*.nb*"))
    original = code_version(copy)
    assert original == code_version(package) and "+src." in original
    (tmp_path / "README.md").write_text("docs change")
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_new.py").write_text("def test(): pass\n")
    (copy / "apps" / "new_cli.py").write_text("# the command line is not part of any job\n")
    (copy / "evaluate" / "campaign" / "specs" / "mine.yaml").write_text("name: mine\n")
    report = copy / "evaluate" / "campaign" / "engine" / "report.py"
    report.write_text(report.read_text() + "\n# a report-only module: finished jobs stay valid\n")
    assert code_version.__wrapped__(copy) == original
    stage = copy / "evaluate" / "campaign" / "jobs" / "laps.py"
    stage.write_text(stage.read_text() + "\n# a job kind's module\n")
    assert code_version.__wrapped__(copy) != original
    stage.write_text(stage.read_text().replace("\n# a job kind's module\n", ""))
    assert code_version.__wrapped__(copy) == original
    (copy / "control" / "dwa.py").write_text((copy / "control" / "dwa.py").read_text() + "\n# changed\n")
    assert code_version.__wrapped__(copy) != original


@pytest.mark.slow
def test_the_tiny_profile_on_both_executors_gives_the_same_numbers_and_a_complete_report(tmp_path):
    pytest.importorskip("ray")
    local, ray = tmp_path / "local", tmp_path / "ray"
    run_campaign(load_spec("reproduce-tiny"), local, executor="local", workers=2)
    run_campaign(load_spec("reproduce-tiny"), ray, executor="ray", workers=2)
    assert _values(local) == _values(ray)
    _assert_complete_report(local, ["fig-5.7-summary", "fig-5.8-summary", "fig-5.8-seeds", "lad-predictive",
                                    "lad-summary", "lad-driver-1", "lad-driver-2", "lad-personalisation",
                                    "lad-remote-predictive", "lad-remote-driver-1", "lad-remote-personalisation",
                                    "lad-demonstrations", "lad-remote-lupi-predictive", "lad-remote-lupi-driver-1",
                                    "table-4.2-validation", "thesis-table-4.2"],
                            ["fig-5.7-curves", "fig-5.8-sets", "lad-laps", "lad-remote-laps", "lad-remote-lupi-laps"])
    assert (local / "report.md").read_text() == (ray / "report.md").read_text()


@pytest.mark.slow
def test_the_tiny_profile_killed_after_its_first_training_resumes_without_redoing_a_finished_job(tmp_path):
    out = tmp_path / "run"
    store = JobStore(out)
    process = subprocess.Popen([sys.executable, "-m", "lad.apps.cli", "reproduce", "--profile", "tiny", "--out",
                                str(out), "--workers", "2"], start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE)
    deadline = time.time() + 600

    def trained() -> bool:
        return (out / "campaign.json").is_file() and any(
            _kinds(out).get(k) == "train" for k in store.finished_keys())

    while not trained() and process.poll() is None and time.time() < deadline:
        time.sleep(0.1)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    before = store.finished_keys()
    total = len(_kinds(out))
    assert trained() and len(before) < total, process.stderr.read().decode()[-2000:]
    summary = run_campaign(load_spec("reproduce-tiny"), out, workers=2)
    assert summary.cached == len(before) and summary.ran == total - len(before)
    last = store.events()[-1]["attempt"]
    rerun = {e["job"] for e in store.events() if e["attempt"] == last and e["event"] == "started"}
    assert rerun and not rerun & before and len(store.finished_keys()) == total
    assert not [p for p in store.jobs.iterdir() if p.name.startswith(".tmp-")]
    assert (out / "report.html").is_file()


def test_reproduce_on_the_command_line_names_its_profiles(capsys):
    from lad.apps.cli import main

    assert main(["reproduce", "--profile", "huge"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "quick" in err and "full" in err and err.count("\n") == 0
    assert main(["reproduce", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--profile" in out and "--ray-address" in out and "lad reproduce --profile full" in out
    assert "--dry-run" in out and "--results" in out
    for profile in ("quick", "full", "tiny"):
        spec = load_spec(f"reproduce-{profile}")
        kinds = {e.kind.name for e in spec.experiments}
        corrections = {"corrections"} if profile != "tiny" else set()  # tiny: the corrections-tiny spec's
        assert kinds == {"validation_sets", "training_courses", "lad", "reducers_grid", *corrections}, profile
        assert {e.options.demonstrator for e in spec.experiments if e.kind.name == "lad"} == {"simulated", "remote"}
        assert {e.options.weighting for e in spec.experiments if e.kind.name == "lad"} == {"dataset", "lupi"}


def test_the_investigation_specs_in_the_docs_load_and_plan(tmp_path):
    """The README's investigations of figs. 5.7 and 5.8 are runnable specs (docs/investigations)."""
    from lad.evaluate.campaign.engine.runner import plan_campaign

    specs = sorted((Path(__file__).parents[2] / "docs" / "investigations").glob("*.yaml"))
    assert len(specs) == 2
    for path in specs:
        spec = load_spec(path)
        assert {e.kind.name for e in spec.experiments} <= {"validation_sets", "training_courses"}
        assert plan_campaign(spec, tmp_path / spec.name, code_version())
