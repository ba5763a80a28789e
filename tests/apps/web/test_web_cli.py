"""`lad serve --host`: a loopback address other than 127.0.0.1 is this machine only (no warning), and the pages
answer under it."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
import urllib.request


def test_every_address_of_127_0_0_0_8_is_loopback():
    from lad.apps.web.security import AllowedHosts, is_loopback

    assert all(is_loopback(h) for h in ("127.0.0.1", "127.0.0.2", "127.255.255.254", "::1", "[::1]", "localhost",
                                        "LOCALHOST."))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "::", "10.0.0.1", "128.0.0.1", "localhost.evil.example",
                                            "127.0.0.1.nip.io", ""))
    wildcard = AllowedHosts.for_listening("0.0.0.0", ["192.168.1.20"])
    assert wildcard.allows("192.168.1.20:8000") and not wildcard.allows("0.0.0.0:8000")
    assert not wildcard.allows("192.168.1.21:8000")


def test_lad_serve_on_127_0_0_2_gives_no_warning_and_answers_there(tmp_path):
    command = [sys.executable, "-m", "lad.apps.cli", "serve", "--host", "127.0.0.2", "--port", "0", "--driver",
               "optimal", "--study-out", str(tmp_path / "study")]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines = []
    try:
        for _ in range(200):
            line = process.stdout.readline()
            lines.append(line)
            if line.lstrip().startswith("study:") or not line:
                break
        base = re.search(r"(http://127\.0\.0\.2:\d+)/study", lines[-1]).group(1)
        for _ in range(100):
            try:
                with urllib.request.urlopen(f"{base}/api/status", timeout=5) as reply:
                    assert json.load(reply)["tick"] >= -1
                break
            except OSError:
                time.sleep(0.1)
    finally:
        process.terminate()
        process.wait(timeout=20)
    text = "".join(lines) + process.stdout.read()  # what readline had buffered, and the rest
    assert "warning" not in text, text
