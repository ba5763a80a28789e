"""A SLAM-like course of more than 40,000 segments, drawn once per test run (lad.world.slam_map), with
goals placed as ``lad world slam-building --goals`` places them."""

from __future__ import annotations

import pytest

from lad.sim.spec import get_spec
from lad.world.course_yaml import course_from_map
from lad.world.goal_placement import place_goals
from lad.world.slam_map import SlamBuildingParams, write_slam_map


@pytest.fixture(scope="session")
def slam_course(tmp_path_factory):
    """The traced course of a 50 x 50 m building drawn grey and noisy (seed 0), with 12 goals."""
    directory = tmp_path_factory.mktemp("slam")
    map_yaml = write_slam_map(directory, SlamBuildingParams(width=50.0, height=50.0), seed=0)
    return place_goals(course_from_map(map_yaml), get_spec("arta").footprint, 12)
