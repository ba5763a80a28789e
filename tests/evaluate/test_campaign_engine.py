"""The campaign engine on toy jobs: keys, seeds, caching, resumption and failures (no simulation)."""

from __future__ import annotations

import json

import campaign_toys  # noqa: F401  (registers the toy kinds)
import numpy as np
import pytest

from lad.evaluate.campaign import Job, JobFailed, JobStore, LocalExecutor, run_graph, topological


def _graph(markers, fail=False):
    a = Job("toy_draw", {"name": "a", "markers": str(markers)})
    b = Job("toy_draw", {"name": "b", "markers": str(markers)})
    top = Job("toy_fail" if fail else "toy_draw", {"name": "top", "markers": str(markers)}, {"a": a, "b": b})
    after = Job("toy_draw", {"name": "after", "markers": str(markers)}, {"top": top})
    return [after, Job("toy_draw", {"name": "a", "markers": str(markers)})]  # a twice: one job


def _runs(markers) -> dict[str, int]:
    counts: dict[str, int] = {}
    for p in markers.iterdir() if markers.exists() else []:
        counts[p.name.split(".")[0]] = counts.get(p.name.split(".")[0], 0) + 1
    return counts


def test_key_changes_with_code_params_and_dependencies_but_the_seed_only_with_params():
    a = Job("toy_draw", {"name": "a", "markers": "m"})
    same = Job("toy_draw", {"markers": "m", "name": "a"})
    other = Job("toy_draw", {"name": "a2", "markers": "m"})
    assert a.key_with("v1") == same.key_with("v1") and a.seed == same.seed
    assert a.key_with("v1") != a.key_with("v2") and a.seed == Job("toy_draw", dict(a.params)).seed
    assert a.key_with("v1") != other.key_with("v1") and a.seed != other.seed
    top_a = Job("toy_draw", {"name": "t", "markers": "m"}, {"x": a})
    top_other = Job("toy_draw", {"name": "t", "markers": "m"}, {"x": other})
    assert top_a.key_with("v1") != top_other.key_with("v1")


def test_a_graph_runs_dependencies_first_once_and_a_rerun_takes_everything_from_the_cache(tmp_path):
    markers = tmp_path / "markers"
    order = topological(_graph(markers), "v1")
    assert [job.params["name"] for _, job in order] == ["a", "b", "top", "after"]
    first = run_graph(order, JobStore(tmp_path / "run"), LocalExecutor(2), version="v1")
    assert _runs(markers) == {"a": 1, "b": 1, "top": 1, "after": 1}
    (a_key, _), (b_key, _), (top_key, top) = order[:3]
    own = float(np.random.default_rng(top.seed).normal())
    assert first[top_key].value["x"] == own + (first[a_key].value["x"] + first[b_key].value["x"])  # the kind's order
    assert (first[top_key].path / "note.txt").read_text() == "top"
    again = run_graph(topological(_graph(markers), "v1"), JobStore(tmp_path / "run"), LocalExecutor(1), version="v1")
    assert _runs(markers) == {"a": 1, "b": 1, "top": 1, "after": 1}
    assert {k: r.value for k, r in again.items()} == {k: r.value for k, r in first.items()}
    events = JobStore(tmp_path / "run").events()
    assert sum(e["event"] == "cached" for e in events) == 4 and sum(e["event"] == "started" for e in events) == 4


def test_numbers_come_from_the_parameters_not_the_schedule(tmp_path):
    one = run_graph(topological(_graph(tmp_path / "m1"), "v1"), JobStore(tmp_path / "r1"), LocalExecutor(1),
                    version="v1")
    two = run_graph(topological(_graph(tmp_path / "m1"), "v1"), JobStore(tmp_path / "r2"), LocalExecutor(2),
                    version="v1")
    assert {k: r.value for k, r in one.items()} == {k: r.value for k, r in two.items()}


def test_a_failed_job_skips_its_dependents_keeps_the_rest_and_leaves_no_partial_result(tmp_path):
    markers = tmp_path / "markers"
    store = JobStore(tmp_path / "run")
    with pytest.raises(JobFailed, match="toy failure"):
        run_graph(topological(_graph(markers, fail=True), "v1"), store, LocalExecutor(2), version="v1")
    assert _runs(markers) == {"a": 1, "b": 1, "top": 1}  # "after" was skipped
    assert len(store.finished_keys()) == 2
    assert not [p for p in store.jobs.iterdir() if p.name.startswith(".tmp-")]
    for key in store.finished_keys():
        assert json.loads((store.path(key) / "result.json").read_text())["value"]["x"] == store.load(key).value["x"]


def test_a_worker_runs_numbas_parallel_kernels_on_one_thread(tmp_path, monkeypatch):
    # Two workers on two cores: a job whose kernels also start a thread per core waits for the one the other
    # worker's job holds (an evaluate job of 10 laps took 4.5x the CPU time).
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    jobs = [Job("toy_threads", {"name": name}) for name in ("a", "b")]
    results = run_graph(topological(jobs, "v1"), JobStore(tmp_path / "run"), LocalExecutor(2), version="v1")
    assert [result.value["numba_threads"] for result in results.values()] == [1, 1]


def test_a_worker_runs_the_blas_already_loaded_on_one_thread(tmp_path, monkeypatch):
    # numpy and scipy load OpenBLAS (a thread per core) before the pool's initializer sets OPENBLAS_NUM_THREADS.
    pytest.importorskip("threadpoolctl")
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    jobs = [Job("toy_blas", {"name": name}) for name in ("a", "b")]
    results = run_graph(topological(jobs, "v1"), JobStore(tmp_path / "run"), LocalExecutor(2), version="v1")
    assert [result.value["blas_threads"] for result in results.values()] == [[1], [1]]


def test_the_closed_loop_is_compiled_in_parts_before_the_first_job_that_drives_and_only_then(tmp_path):
    markers = tmp_path / "m"
    drives = [Job("toy_drive", {"name": "d", "markers": str(markers)})]
    run_graph(topological(drives, "v1"), JobStore(tmp_path / "drive"), LocalExecutor(2), version="v1")
    events = [json.loads(line) for line in (tmp_path / "drive" / "events.jsonl").read_text().splitlines()]
    kinds = [e["event"] for e in events]
    assert kinds.index("warmed") < kinds.index("started")
    assert kinds.count("warmed") == 1

    run_graph(topological(_graph(markers), "v1"), JobStore(tmp_path / "draw"), LocalExecutor(2), version="v1")
    events = (tmp_path / "draw" / "events.jsonl").read_text()
    assert '"warmed"' not in events  # nothing drives: nothing to compile
