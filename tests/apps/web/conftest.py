"""One `lad serve` for the web tests, in its own process on a free loopback port (started once, ~10 s)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import pytest


@dataclass
class Server:
    base: str  # http://127.0.0.1:PORT
    token: str
    record: Path
    process: subprocess.Popen

    @property
    def ws(self) -> str:
        return self.base.replace("http://", "ws://")

    def status(self) -> dict:
        with urllib.request.urlopen(f"{self.base}/api/status", timeout=5) as response:
            return json.load(response)


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    record = tmp_path_factory.mktemp("serve") / "bags"
    command = [sys.executable, "-m", "lad.apps.cli", "serve", "--host", "127.0.0.1", "--port", "0", "--course",
               "test", "--driver", "person", "--assistant", "simulated", "--record", str(record),
               "--study-out", str(record.parent / "study")]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 120
    lines = []
    try:
        while time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
            found = re.search(r"start:\s+(http://127\.0\.0\.1:\d+)/\?token=(\S+)", line)
            if found:
                break
        else:
            found = None
        if not found:
            process.kill()
            pytest.fail("lad serve did not start:\n" + "".join(lines) + (process.stdout.read() or ""))
        srv = Server(found.group(1), found.group(2), record, process)
        # Keep reading what the server prints, so a full pipe never blocks it.
        threading.Thread(target=lambda: [lines.append(x) for x in process.stdout], daemon=True).start()
        for _ in range(100):  # until it answers
            try:
                srv.status()
                break
            except OSError:
                time.sleep(0.1)
        yield srv
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
