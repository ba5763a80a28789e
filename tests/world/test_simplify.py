"""Simplified outlines (``simplify: TOL``): fewer segments, obstacles only grow, no gap opens through a wall."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.core.errors import CourseError
from lad.core.intersect import segments_touch
from lad.sim.collision import footprint_hits
from lad.sim.spec_yaml import get_spec
from lad.world.course_yaml import load_course
from lad.world.grid import OccupancyGrid, winding_numbers
from lad.world.mapserver import save_map
from lad.world.outline import check_closed, simplify_outlines, trace_outlines

RES = 0.05
ARTA = get_spec("arta").footprint


def noisy_grid(rng: np.random.Generator, size: int) -> OccupancyGrid:
    """Walls with ragged faces, speckles and unknown blobs, as a SLAM map has them (``size`` x ``size`` cells)."""
    occ = np.zeros((size, size), np.int8)
    occ[:3], occ[-3:], occ[:, :3], occ[:, -3:] = 100, 100, 100, 100
    for _ in range(3):  # internal walls, 1-3 cells thick, with a door
        if rng.random() < 0.5:
            c = int(rng.integers(8, size - 8))
            occ[:, c:c + int(rng.integers(1, 4))] = 100
            d = int(rng.integers(4, size - 12))
            occ[d:d + 8, c:c + 4] = 0
        else:
            r = int(rng.integers(8, size - 8))
            occ[r:r + int(rng.integers(1, 4)), :] = 100
            d = int(rng.integers(4, size - 12))
            occ[r:r + 4, d:d + 8] = 0
    walls = occ == 100
    face = np.zeros_like(walls)
    face[1:] |= walls[:-1]
    face[:-1] |= walls[1:]
    face[:, 1:] |= walls[:, :-1]
    face[:, :-1] |= walls[:, 1:]
    occ[face & ~walls & (rng.random(occ.shape) < 0.3)] = 100  # ragged faces
    occ[(occ == 0) & (rng.random(occ.shape) < 0.01)] = 100  # speckles
    occ[(occ == 0) & (rng.random(occ.shape) < 0.005)] = -1  # unknown spots
    return OccupancyGrid(occ, RES)


def free_points(segments: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Which points ``(P, 2)`` have winding number 0 around the outlines (free space), ``(P,)`` bool."""
    return np.array([winding_numbers(segments, p[:1], p[1:])[0, 0] == 0 for p in points])


def blocked(segments: np.ndarray, p, q) -> bool:
    """Does the straight path from p to q touch an outline?"""
    return any(segments_touch(p[0], p[1], q[0], q[1], *row) for row in segments)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), tolerance=st.sampled_from([0.5 * RES, 0.75 * RES, RES]))
def test_simplified_outlines_never_open_a_gap(seed, tolerance):
    rng = np.random.default_rng(seed)
    grid = noisy_grid(rng, 48)
    exact = trace_outlines(grid)
    simple = simplify_outlines(exact, tolerance)
    check_closed(simple, "simplified")
    assert len(simple) <= len(exact)
    # Cells: every obstacle cell of the exact outline is still one.
    centres_x = (np.arange(48) + 0.5) * RES
    before = winding_numbers(exact, centres_x, centres_x) != 0
    after = winding_numbers(simple, centres_x, centres_x) != 0
    assert not np.any(before & ~after)
    # Rays between points free after simplifying: one that met a wall before still meets one.
    points = rng.uniform(0.0, 48 * RES, (120, 2))
    points = points[free_points(simple, points)]
    for k in range(0, len(points) - 1, 2):
        p, q = points[k], points[k + 1]
        if blocked(exact, p, q):
            assert blocked(simple, p, q)
    # Footprints centred in free space: one that touched an obstacle before still touches one.
    poses = np.column_stack([points, rng.uniform(-np.pi, np.pi, len(points))])
    for pose in poses:
        if footprint_hits(ARTA * 0.3, pose, exact):
            assert footprint_hits(ARTA * 0.3, pose, simple)


def test_one_cell_of_tolerance_merges_ragged_walls():
    grid = noisy_grid(np.random.default_rng(5), 120)
    exact = trace_outlines(grid)
    assert len(simplify_outlines(exact, RES)) < 0.8 * len(exact)
    np.testing.assert_array_equal(simplify_outlines(exact, 0.0), exact)  # no tolerance: the exact outline


def test_course_file_simplify_option(tmp_path):
    grid = noisy_grid(np.random.default_rng(2), 120)
    save_map(grid, tmp_path / "map.yaml")
    course = tmp_path / "course.yaml"
    text = "name: noisy\nmap: {{map_server: map.yaml{}}}\ngoals: {{1: [1.0, 1.0, 0.0]}}\n"
    course.write_text(text.format(""))
    exact = load_course(course)
    course.write_text(text.format(", simplify: 0.05"))
    simple = load_course(course)
    assert len(simple.segments) < len(exact.segments) and simple.map_source.simplify == 0.05
    course.write_text(text.format(", simplify: 0.2"))
    with pytest.raises(CourseError, match=r"map\.simplify.*one cell"):
        load_course(course)
