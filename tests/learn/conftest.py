"""A small generated dataset: driver-3 with the simulated assistant (help past a threshold) on two training
courses, the validation course and the test course, built straight from traces (no bags)."""

from __future__ import annotations

import numpy as np
import pytest

from lad.agents.help_policy import HelpPolicy
from lad.data.dataset import build_dataset
from lad.data.demonstration import demonstration_from_trace
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course

try:  # the torch backend is optional (pip install -e '.[torch]'); where installed, it trains on one thread
    import torch
except ModuleNotFoundError:
    pass
else:
    torch.set_num_threads(1)


def laps(course_name: str, n: int, seconds: float, seed: int, spec):
    """``n`` laps side by side of random goals on a course, cut off after ``seconds``."""
    course = get_course(course_name)
    goals = course.random_goal_sequence(np.random.default_rng(seed), 8)
    seats = [Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="threshold"))] * n
    trace = Triad(course, spec, seats, TriadConfig(max_lap_time=seconds, record_scans=True)).run_lap(goals, seed=seed)
    return [demonstration_from_trace(trace, b, spec) for b in range(n)]


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    """About 2,900 training, 600 validation and 300 test frames."""
    spec = get_spec("arta")
    demos = (laps("train-corridor", 3, 50.0, 1, spec) + laps("train-office", 3, 50.0, 2, spec)
             + laps("validation", 2, 30.0, 3, spec) + laps("test", 1, 30.0, 4, spec))
    return build_dataset(demos, tmp_path_factory.mktemp("learn") / "dataset")
