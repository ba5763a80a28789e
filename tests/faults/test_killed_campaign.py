"""``kill -9`` of ``lad campaign run`` (the parent only, as a user's kill or the OOM killer does it): its worker
processes and the resource tracker end with it, and running the same command again finishes the campaign
without losing or redoing a finished job."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import suppress

import pytest
from tests.faults.processes import alive, descendants, wait_until_gone

from lad.evaluate.campaign import JobStore

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")

SPEC = """
name: orphans
seed: 5
experiments:
  assistive:
    kind: assistive
    course: test
    goals: [12, 1]
    drivers: [driver-1]
    assistants: [none, simulated, remote]
    laps: 1
    max_lap_time: 30
"""


def test_workers_die_with_a_killed_campaign_and_a_rerun_keeps_every_finished_job(tmp_path):
    spec = tmp_path / "orphans.yaml"
    spec.write_text(SPEC)
    out = tmp_path / "run"
    store = JobStore(out)
    command = [sys.executable, "-m", "lad.apps.cli", "campaign", "run", str(spec), "--out", str(out),
               "--workers", "2"]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        children: set[int] = set()
        while time.monotonic() < deadline and process.poll() is None:
            children |= descendants(process.pid)
            if store.finished_keys() and len(children) >= 3:  # two workers and the resource tracker
                break
            time.sleep(0.05)
        assert process.poll() is None, process.stderr.read().decode()[-2000:]
        assert len(alive(children)) >= 3, children
        finished = {key: (store.path(key) / "result.json").read_bytes() for key in store.finished_keys()}
        os.kill(process.pid, signal.SIGKILL)  # the parent alone
        process.wait()
        assert wait_until_gone(children, timeout=30) == set()
    finally:
        with suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
    assert finished
    rerun = subprocess.run(command, capture_output=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr.decode()[-2000:]
    last = store.events()[-1]["attempt"]
    cached = {e["job"] for e in store.events() if e["attempt"] == last and e["event"] == "cached"}
    assert set(finished) <= cached
    for key, result in finished.items():
        assert (store.path(key) / "result.json").read_bytes() == result
