"""Shared fixtures: one short simulated lap (with help requests, gaze and plans), recorded once as a bag."""

from __future__ import annotations

import pytest

from lad.agents.help_policy import HelpPolicy
from lad.data.bag_writer import record_trace
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course


@pytest.fixture(scope="session")
def spec():
    return get_spec("arta")


@pytest.fixture(scope="session")
def course():
    return get_course("test")


@pytest.fixture(scope="session")
def trace(course, spec):
    """Two laps side by side, cut off after 12 s (120 ticks each)."""
    seats = [Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="threshold"))] * 2
    triad = Triad(course, spec, seats, TriadConfig(max_lap_time=12.0))
    return triad.run_lap(course.tracks[1], seed=3)


@pytest.fixture(scope="session")
def bags(trace, spec, course, tmp_path_factory):
    """The trace's two laps as bags ``lap-1``, ``lap-2``."""
    return record_trace(trace, tmp_path_factory.mktemp("bags") / "run", spec=spec, course=course)
