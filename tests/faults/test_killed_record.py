"""``kill -9`` of ``lad record`` while it records, then the recovery its docs give (the same command again):
every bag the manifest listed at the kill is kept byte for byte, and the campaign completes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from contextlib import suppress

import numpy as np
import pytest

from lad.data.bag_reader import bag_info

LAPS = 6  # enough bags after the kill point that the run cannot finish between the poll and the kill
ARGS = ["record", "--courses", "test", "--random-goals", "3", "--laps", str(LAPS), "--max-lap-time", "20",
        "--drivers", "driver-3,optimal"]


def _files(bag):
    return {p.name: p.read_bytes() for p in bag.iterdir()}


@pytest.mark.parametrize("listed", [1, LAPS + 2])  # within the first cell's bags, within the second cell's
def test_a_killed_record_resumes_and_keeps_every_finished_bag(tmp_path, listed):
    out = tmp_path / "rec"
    command = [sys.executable, "-m", "lad.apps.cli", *ARGS, "--out", str(out)]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    manifest = out / "manifest.json"
    extra = float(np.random.default_rng(listed).uniform(0.0, 0.05))  # [s] a point inside the next bag
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and process.poll() is None:
            with suppress(OSError, ValueError):
                if len(json.loads(manifest.read_text())["bags"]) >= listed:
                    break
            time.sleep(0.01)
        time.sleep(extra)
        assert process.poll() is None, process.stderr.read().decode()[-2000:]
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    finally:
        with suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
    before = json.loads(manifest.read_text())
    assert not before["complete"] and len(before["bags"]) >= listed
    finished = {e["bag"]: _files(out / e["bag"]) for e in before["bags"]}
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    after = json.loads(manifest.read_text())
    assert after["complete"] and len(after["bags"]) == 2 * LAPS
    assert after["bags"][:len(before["bags"])] == before["bags"]
    for bag, files in finished.items():
        assert _files(out / bag) == files
    for entry in after["bags"]:
        assert bag_info(out / entry["bag"]).custom["lad.complete"] == "true"
