"""Campaigns end to end with the real stages: the tiny built-in spec on both executors, a SIGKILL mid-way and
a resume, and the report's contents."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from lad.apps.cli import main
from lad.evaluate.campaign import JobStore, campaign_status, load_spec, parse_spec, run_campaign

KILL_SPEC = """
name: killable
seed: 3
experiments:
  assistive:
    kind: assistive
    course: test
    goals: [12, 1]
    drivers: [driver-1]
    assistants: [none, simulated]
    laps: 1
    max_lap_time: 30
"""


@pytest.fixture(scope="module")
def tiny_local(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tiny-local")
    seen = []
    summary = run_campaign(load_spec("tiny"), out, executor="local", workers=2,
                           on_progress=lambda p: seen.append((p.units_done, p.units_total)))
    assert summary.ran == summary.jobs == 5
    units = [done for done, _ in seen]
    assert units == sorted(units) and seen[-1][0] == seen[-1][1] > 0  # the laps bar never goes back, ends full
    return out


def _values(out: Path) -> dict[str, dict]:
    store = JobStore(out)
    return {key: store.load(key).value for key in store.finished_keys()}


def test_report_holds_every_table_and_figure_and_no_nan(tiny_local):
    md = (tiny_local / "report.md").read_text()
    page = (tiny_local / "report.html").read_text()
    titles = ["Demonstrations recorded", "LAD dataset: splits by physical course", "Assistive metrics on test",
              "driver-1 on test: optimal, disability and assisted", "Thesis table 5.3"]
    for title in titles:
        assert title in md and title in page
    for name in ("demonstrations-collected", "demonstrations-dataset", "assistive-laps", "assistive-summary",
                 "assistive-driver-1", "thesis-table-5.3"):
        assert pq.read_table(tiny_local / "results" / f"{name}.parquet").num_rows > 0
        assert (tiny_local / "results" / f"{name}.csv").stat().st_size > 0
    assert (tiny_local / "figures" / "assistive-laps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert page.count("data:image/png;base64,") == 1 and "src='figures/" not in page
    for text in (md, page, *(p.read_text() for p in (tiny_local / "results").glob("*.csv"))):
        assert not re.search(r"\bnan\b", text, re.IGNORECASE)
    assert "(ref.)" in md and "reference thesis' published values" in md
    assert "Welch" in md and "95 %" in md and "n = 2 laps" in md
    laps = pq.read_table(tiny_local / "results" / "assistive-laps.parquet").to_pylist()
    assert len(laps) == 3 * 2 and {r["assistant"] for r in laps} == {"none", "simulated"}


def test_the_ray_executor_gives_the_same_numbers_bit_for_bit(tiny_local, tmp_path):
    pytest.importorskip("ray")
    summary = run_campaign(load_spec("tiny"), tmp_path, executor="ray", workers=2)
    assert summary.ran == 5
    assert _values(tmp_path) == _values(tiny_local)
    name = "results/assistive-laps.parquet"
    assert pq.read_table(tmp_path / name).equals(pq.read_table(tiny_local / name))
    assert (tmp_path / "results" / "assistive-driver-1.csv").read_bytes() == \
        (tiny_local / "results" / "assistive-driver-1.csv").read_bytes()


def test_a_campaign_killed_mid_way_resumes_without_redoing_finished_jobs(tmp_path):
    spec_file = tmp_path / "killable.yaml"
    spec_file.write_text(KILL_SPEC)
    out = tmp_path / "run"
    store = JobStore(out)
    process = subprocess.Popen([sys.executable, "-m", "lad.apps.cli", "campaign", "run", str(spec_file),
                                "--out", str(out), "--workers", "1"], start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 240
    while not store.finished_keys() and process.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    before = store.finished_keys()
    assert 1 <= len(before) < 3, process.stderr.read().decode()[-2000:]
    status = campaign_status(out)
    assert sum(r[2] for r in status.rows) == len(before) and sum(r[3] for r in status.rows) == 3
    summary = run_campaign(parse_spec(KILL_SPEC, str(spec_file)), out, workers=1)
    assert summary.cached == len(before) and summary.ran == 3 - len(before)
    last = store.events()[-1]["attempt"]
    rerun = {e["job"] for e in store.events() if e["attempt"] == last and e["event"] == "started"}
    assert rerun and not rerun & before
    assert store.finished_keys() >= before and len(store.finished_keys()) == 3
    assert not [p for p in store.jobs.iterdir() if p.name.startswith((".tmp-", ".progress-"))]
    for key in store.finished_keys():
        json.loads((store.path(key) / "result.json").read_text())
    assert (out / "report.html").is_file()


def test_status_and_errors_on_the_command_line(tiny_local, capsys):
    assert main(["campaign", "status", str(tiny_local)]) == 0
    assert "complete" in capsys.readouterr().out
    assert main(["campaign", "run", "no-such-spec"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "tiny" in err and err.count("\n") == 0
    assert main(["campaign", "status", str(tiny_local / "results")]) == 2


def test_a_spec_with_an_unknown_option_says_which_ones_exist():
    from lad.core.errors import ConfigError

    with pytest.raises(ConfigError, match="laps"):
        parse_spec("experiments:\n  a:\n    kind: assistive\n    lapz: 3\n")
