"""Live progress of running jobs: a job's laps reach run_graph's ``on_progress`` (and so the laps bar) while the
job runs, through its progress file in the store; units never go back; stale progress files never count."""

from __future__ import annotations

import json
import os
from pathlib import Path

import campaign_toys  # noqa: F401  (registers the toy kinds)
import pytest

from lad.evaluate.campaign import Job, JobFailed, JobStore, LocalExecutor, run_graph, topological
from lad.evaluate.campaign.engine.runner import campaign_status
from lad.evaluate.campaign.engine.store import PROGRESS_PREFIX, ProgressFile

TOYS = Path(__file__).resolve().parent


def _run_released_by_progress(tmp_path, executor):
    """A 3-lap job that reports lap 1 and then blocks until ``on_progress`` has seen that lap (bounded: it gives
    up after 120 s and says so), beside a 1-lap job; a stale progress file claims all 3 laps from the start."""
    release = tmp_path / "release"
    slow = Job("toy_laps", {"name": "slow", "laps": 3, "release": str(release)})
    quick = Job("toy_draw", {"name": "quick", "markers": str(tmp_path / "markers")})
    order = topological([slow, quick], "v1")
    slow_key = slow.key_with("v1")
    store = JobStore(tmp_path / "run")
    store.jobs.mkdir(parents=True)
    store.progress_path(slow_key).write_text(json.dumps({"done": 3, "total": 3}))  # left by a killed run
    events = []

    def on_progress(p):
        running = store.progress_path(slow_key).is_file()
        events.append((p.event, p.key, p.units_done, p.units_total, running))
        if p.event == "progress" and p.key == slow_key:
            release.touch()

    results = run_graph(order, store, executor, version="v1", on_progress=on_progress, poll_seconds=0.05)
    return results[slow_key].value, slow_key, quick.key_with("v1"), events, store


def _check(value, slow_key, quick_key, events, store):
    assert value["released"], "the job was not released by a progress event: its lap never reached on_progress"
    slow_events = [e for e in events if e[1] == slow_key]
    first = next(e for e in slow_events if e[0] == "progress")
    assert slow_events.index(first) < [e[0] for e in slow_events].index("done")
    assert first[4], "the progress event came while the job's progress file existed, i.e. while it ran"
    quick_done = any(e[0] == "done" and e[1] == quick_key for e in events[:events.index(first)])
    assert first[2] == 1 + quick_done  # lap 1 of the slow job (not the stale file's 3) + the quick job if done
    units = [e[2] for e in events]
    assert units == sorted(units)
    assert units[-1] == events[-1][3] == 4
    assert not [p for p in store.jobs.iterdir() if p.name.startswith((PROGRESS_PREFIX, ".tmp-"))]


def test_a_running_jobs_laps_reach_on_progress_before_it_finishes_on_the_local_executor(tmp_path):
    _check(*_run_released_by_progress(tmp_path, LocalExecutor(2)))


def test_a_running_jobs_laps_reach_on_progress_before_it_finishes_on_ray(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    import ray

    if ray.is_initialized():
        pytest.skip("a Ray started elsewhere would not see the toy job kinds' module")
    from lad.evaluate.campaign import RayExecutor

    # Ray's workers are fresh interpreters: they find the toy kinds' module through PYTHONPATH, which the local
    # Ray started here inherits.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(TOYS), os.environ.get("PYTHONPATH")])))
    _check(*_run_released_by_progress(tmp_path, RayExecutor(num_cpus=2)))


def test_a_failed_job_leaves_no_progress_file_and_its_laps_never_go_back(tmp_path):
    release = tmp_path / "release"
    release.touch()
    failing = Job("toy_laps", {"name": "failing", "laps": 2, "release": str(release), "fail": True})
    fine = Job("toy_laps", {"name": "fine", "laps": 2, "release": str(release)})
    store = JobStore(tmp_path / "run")
    units = []
    with pytest.raises(JobFailed, match="toy failure after a lap"):
        run_graph(topological([failing, fine], "v1"), store, LocalExecutor(2), version="v1",
                  on_progress=lambda p: units.append(p.units_done), poll_seconds=0.01)
    assert units == sorted(units) and units[-1] >= 2  # the fine job's 2 laps, plus any lap the failed one reported
    assert store.finished_keys() == {fine.key_with("v1")}
    assert not [p for p in store.jobs.iterdir() if p.name.startswith((PROGRESS_PREFIX, ".tmp-"))]


def test_stale_progress_files_are_removed_and_never_count_as_results_or_running_jobs(tmp_path):
    store = JobStore(tmp_path)
    (store.jobs / "abc").mkdir(parents=True)
    (store.jobs / "abc" / "result.json").write_text(json.dumps({"value": {"x": 1}}))
    store.progress_path("abc").write_text(json.dumps({"done": 1, "total": 2}))
    store.progress_path("def").write_text(json.dumps({"done": 2, "total": 5}))
    store.progress_path("bad").write_text("{not json")
    (store.jobs / f"{PROGRESS_PREFIX}def.json.123-abcd.tmp").write_text("{")  # a write cut short by a kill
    (store.jobs / ".tmp-def-123-abcd").mkdir()
    (tmp_path / "campaign.json").write_text(json.dumps({"name": "t", "code_version": "v", "jobs": []}))

    assert store.finished_keys() == {"abc"}
    assert campaign_status(tmp_path).running_or_killed == 1  # the .tmp- work directory, not the progress files
    assert store.running_progress(["def", "bad"]) == {"def": (2, 5)}  # only the keys asked for, only whole files
    assert store.remove_stale() == 5
    assert sorted(p.name for p in store.jobs.iterdir()) == ["abc"]
    assert store.running_progress(["abc", "def"]) == {}


def test_the_progress_file_holds_the_last_written_value_and_goes_when_closed(tmp_path):
    store = JobStore(tmp_path)
    store.jobs.mkdir()
    seen = []
    every = ProgressFile(store, "k", also=lambda done, total: seen.append((done, total)), interval=0.0)
    every(1, 4)
    every(2, 4)
    assert store.running_progress(["k"]) == {"k": (2, 4)}
    assert seen == [(1, 4), (2, 4)]
    every.close()
    assert not list(store.jobs.iterdir())

    throttled = ProgressFile(store, "k", interval=3600.0)
    throttled(1, 4)
    throttled(3, 4)  # within the interval: kept for the next report after it, not written now
    assert store.running_progress(["k"]) == {"k": (1, 4)}
    throttled.close()
    assert not list(store.jobs.iterdir())


@pytest.mark.parametrize("job", [
    Job("evaluate", {"course": "test", "goals": [12, 1], "driver": "optimal", "assistant": "none", "laps": 2,
                     "max_lap_time": 40, "wheelchair": "arta", "campaign_seed": 0, "replicate": 0}),
    Job("collect", {"courses": ["test"], "random_goals": 2, "drivers": ["optimal"], "assistants": ["none"],
                    "laps": 2, "max_lap_time": 40, "wheelchair": "arta", "replicate": 0, "help_policy": "never"}),
], ids=["evaluate", "collect"])
def test_the_lap_stages_report_their_laps_in_the_units_they_count_for(tmp_path, job):
    from lad.evaluate.campaign.engine.job import get_job_kind
    from lad.evaluate.campaign.engine.store import execute_job

    reports = []
    key = job.key_with("v1")
    execute_job(str(tmp_path), key, job.kind, get_job_kind(job.kind).run.__module__, job.params, {}, job.seed, {},
                progress=lambda done, total: reports.append((done, total)))
    assert reports, "the job reported no lap while it ran"
    assert {total for _, total in reports} == {job.units} == {2}
    assert [done for done, _ in reports] == sorted(done for done, _ in reports)
    assert reports[-1][0] == job.units  # both laps finish: the optimal driver on a short lap
    assert JobStore(tmp_path).finished_keys() == {key}
    assert not [p for p in JobStore(tmp_path).jobs.iterdir() if p.name.startswith(PROGRESS_PREFIX)]
