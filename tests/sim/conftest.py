"""A SLAM-like course of more than 40,000 segments, drawn once per test session (lad.world.slam_map)."""

from __future__ import annotations

import pytest

from lad.sim.spec import get_spec
from lad.world.course_yaml import load_course
from lad.world.slam_map import SlamBuildingParams, write_slam_course


@pytest.fixture(scope="session")
def slam_course(tmp_path_factory):
    """The traced course of a 50 x 50 m building drawn grey and noisy (seed 0)."""
    directory = tmp_path_factory.mktemp("slam")
    path = write_slam_course(directory, get_spec("arta").footprint, seed=0,
                             params=SlamBuildingParams(width=50.0, height=50.0))
    return load_course(path)
