"""One `lad serve` for the web tests, in its own process on a free loopback port (started once, ~10 s)."""

from __future__ import annotations

import contextlib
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


@contextlib.contextmanager
def serving(arguments: list[str], record: Path):
    """``lad serve ARGUMENTS`` on a free loopback port, until the block ends (SIGTERM: the server closes its
    bags as on Ctrl-C)."""
    command = [sys.executable, "-m", "lad.apps.cli", "serve", "--host", "127.0.0.1", "--port", "0", *arguments]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 300  # a cold numba cache on a loaded machine takes minutes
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


@pytest.fixture(scope="session")
def launch_serve():
    """:func:`serving`: ``with launch_serve(arguments, record) as server: ...``."""
    return serving


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    record = tmp_path_factory.mktemp("serve") / "bags"
    with serving(["--course", "test", "--driver", "person", "--assistant", "simulated", "--record", str(record),
                  "--study-out", str(record.parent / "study")], record) as srv:
        yield srv


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory):
    """Demonstrations of driver-1 with the simulated assistant (12 s on a training, the validation and the test
    course) and a tiny GLAD trained on them for 2 epochs: ``(bags directory, run directory)``. A model to
    correct, not a good one."""
    from lad.agents.help_policy import HelpPolicy
    from lad.data.bag_reader import read_demonstration
    from lad.data.bag_writer import record_trace
    from lad.data.dataset import build_dataset
    from lad.learn.glad_config import GladConfig
    from lad.learn.inputs import load_training_data
    from lad.learn.train import TrainConfig, train_glad
    from lad.sim.spec_yaml import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    root = tmp_path_factory.mktemp("tiny-model")
    spec = get_spec("arta")
    for k, (name, track) in enumerate([("train-apartment", (10, 1, 2)), ("validation", (1, 2)), ("test", (12, 1))]):
        course = get_course(name)
        seat = Seat(driver="driver-1", assistant="simulated", help_policy=HelpPolicy(kind="always"))
        trace = Triad(course, spec, [seat], TriadConfig(max_lap_time=12.0)).run_lap(track, seed=k)
        record_trace(trace, root / "bags" / name, spec=spec, course=course, names=["lap-1"])
    dataset = build_dataset([lambda b=b: read_demonstration(b) for b in sorted((root / "bags").glob("*/lap-1"))],
                            root / "dataset")
    tiny = GladConfig(conv_filters=(4, 4, 4), scan_hidden=8, driver_hidden=4, dense=(8,))
    train_glad(load_training_data(dataset), root / "run", model_config=tiny,
               train_config=TrainConfig(max_epochs=2, patience=2, seed=0))
    return root / "bags", root / "run"
