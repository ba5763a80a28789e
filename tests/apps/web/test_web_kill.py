"""`lad serve --record` killed outright (SIGKILL) at a random moment, then `lad bag repair`: the run that had
finished is untouched and readable, and the run that was interrupted keeps every tick flushed before the kill."""

from __future__ import annotations

import hashlib
import json
import os
import random
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

FLUSH = 100  # ticks per chunk of a recording (BagRecorder's flush_every): what a crash can lose at most


def digest(directory: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(directory.iterdir())}


@pytest.mark.slow
def test_sigkill_of_lad_serve_record_then_bag_repair_loses_nothing_finished(tmp_path):
    from websockets.sync.client import connect

    from lad.data.bag_reader import read_demonstration

    record = tmp_path / "bags"
    command = [sys.executable, "-m", "lad.apps.cli", "serve", "--port", "0", "--course", "test", "--driver",
               "driver-3", "--assistant", "simulated", "--record", str(record), "--study-out", str(tmp_path / "s")]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        for _ in range(200):  # the lines lad serve prints before it listens
            line = process.stdout.readline()
            found = re.search(r"start:\s+(http://127\.0\.0\.1:\d+)/\?token=(\S+)", line)
            if found or not line:
                break
        assert found, "lad serve did not start"
        base, token = found.groups()

        def status() -> dict:
            with urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=5) as reply:
                return json.load(reply)

        def wait_ticks(n: int) -> None:
            start = status()["tick"]
            deadline = time.monotonic() + 3 * n / 10 + 30
            while status()["tick"] < start + n and time.monotonic() < deadline:
                time.sleep(0.2)
            assert status()["tick"] >= start + n, "lad serve stopped ticking"

        wait_ticks(30)
        with connect(f"{base.replace('http', 'ws')}/ws/driver?token={token}", open_timeout=10) as ws:
            ws.send(json.dumps({"type": "new_run"}))  # closes the first run's bag: finished
            for _ in range(100):
                if status()["bags"] == 2:
                    break
                time.sleep(0.1)
        finished, interrupted = map(Path, status()["bag_paths"])
        before = digest(finished)
        kill_after = FLUSH + random.randint(5, 60)  # ticks into the second run: past its first flush
        print(f"SIGKILL {kill_after} ticks into {interrupted.name}")
        wait_ticks(kill_after)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)
    finished_demo = read_demonstration(finished)
    assert finished_demo.metadata["lad.complete"] == "true" and len(finished_demo.driver) >= 25
    repaired = subprocess.run([sys.executable, "-m", "lad.apps.cli", "bag", "repair", str(interrupted)],
                              capture_output=True, text=True, timeout=120)
    assert repaired.returncode == 0, repaired.stdout + repaired.stderr
    assert "Traceback" not in repaired.stdout + repaired.stderr
    assert digest(finished) == before  # the finished run is untouched
    demo = read_demonstration(interrupted)
    assert len(demo.driver) >= FLUSH  # every flushed chunk came back
    assert demo.metadata["lad.source"] == "lad serve"
