"""Bare SLAM maps: loaded as they are, goals placed on them that the optimal driver reaches unaided, unknown grey
told apart, and a clear refusal when the wheelchair fits nowhere."""

from __future__ import annotations

import numpy as np
import pytest

from lad.core.errors import CourseError
from lad.evaluate.metrics import lap_metrics
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course
from lad.world.course import load_course, save_course
from lad.world.goal_placement import place_goals
from lad.world.mapserver import grey_free_cells, load_map
from lad.world.reachability import check_goals_reachable
from lad.world.slam_map import SlamBuildingParams, write_slam_map


@pytest.fixture(scope="module")
def slam_map(tmp_path_factory):
    """A bare map of a small SLAM-like building: 24 x 20 m, 560 x 480 pixels."""
    return write_slam_map(tmp_path_factory.mktemp("slam"), SlamBuildingParams(width=24.0, height=20.0), seed=0)


@pytest.fixture(scope="module")
def placed(slam_map):
    course = place_goals(get_course(slam_map), get_spec("arta").footprint, 5)
    path = save_course(course, slam_map.parent / "placed.yaml")
    return load_course(path)


def test_a_bare_map_loads_as_a_course_without_goals(slam_map):
    course = get_course(slam_map)
    assert course.goals == {} and course.tracks == {} and course.map_source.kind == "map_server"
    assert len(course.segments) > 100


def test_unknown_grey_counts_free_under_nav2_thresholds_and_is_told_apart(slam_map):
    grid = load_map(slam_map)
    grey = grey_free_cells(slam_map)
    assert grey.shape == grid.shape
    assert np.all(grid.occupancy[grey] == 0)  # map_server's rule: free under free_thresh 0.25
    assert grey[0, 0] and grey[-1, -1]  # the unknown outside of the building
    assert 0.1 < grey.mean() < 0.6


def test_placed_goals_are_reachable_spread_off_the_grey_and_face_free_space(placed, slam_map):
    footprint = get_spec("arta").footprint
    check_goals_reachable(placed, footprint)
    grey = grey_free_cells(slam_map)
    xy = placed.goal_array()[:, :2]
    rows, cols, inside = placed.grid.cell_of(xy)
    assert inside.all() and not grey[rows, cols].any()
    gaps = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))[np.triu_indices(len(xy), 1)]
    assert gaps.min() >= 2 * np.max(np.hypot(*footprint.T))
    assert sorted(placed.tracks) == [1, 2] and all(len(t) == 6 for t in placed.tracks.values())
    for pose in placed.goals.values():  # 1 m ahead of each goal is free
        ahead = [[pose.x + np.cos(pose.yaw), pose.y + np.sin(pose.yaw)]]
        r, c, _ = placed.grid.cell_of(ahead)
        assert placed.grid.occupancy[r[0], c[0]] == 0 and not grey[r[0], c[0]]


def test_the_optimal_driver_completes_a_placed_track_without_intervention(placed):
    triad = Triad(placed, get_spec("arta"), [Seat(driver="optimal")], TriadConfig(max_lap_time=400.0))
    trace = triad.run_lap(placed.tracks[1], seed=0)
    metrics = lap_metrics(trace)
    assert np.isfinite(metrics["lap_time"][0])
    assert metrics["interventions"][0] == 0


def test_refuses_when_the_wheelchair_fits_nowhere(slam_map):
    course = get_course(slam_map)
    with pytest.raises(CourseError, match="fits nowhere") as error:
        place_goals(course, get_spec("arta").footprint, 4, clearance=40.0)
    assert error.value.field == "--clearance"
    with pytest.raises(CourseError, match="only .* goals fit"):
        place_goals(course, get_spec("arta").footprint, 200)


def test_a_bare_map_exports_as_a_map_alone(slam_map, tmp_path):
    from lad.world.course import export_course

    paths = export_course(get_course(slam_map), tmp_path, "copy")
    assert set(paths) == {"map", "image"}
    assert np.array_equal(load_map(paths["map"]).occupancy, load_map(slam_map).occupancy)


def test_a_large_map_places_on_a_coarser_space_and_its_goals_hold_at_full_resolution(slam_map, monkeypatch):
    import lad.world.goal_placement as placement

    monkeypatch.setattr(placement, "MAX_SPACE_CELLS", 30_000)  # the example map (268,800 cells) counts as large
    built = []
    real_build = placement.ConfigurationSpace.build
    monkeypatch.setattr(placement.ConfigurationSpace, "build",
                        lambda *a, **k: built.append(k.get("resolution")) or real_build(*a, **k))
    course = place_goals(get_course(slam_map), get_spec("arta").footprint, 5)
    assert built == [pytest.approx(0.05 * 3)]
    check_goals_reachable(course, get_spec("arta").footprint)
