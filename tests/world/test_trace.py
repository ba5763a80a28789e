"""Tracing grids into outlines: lossless round trips, closed and oriented loops, merged runs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from lad.core.errors import CourseError
from lad.core.geometry import polygon_area, rotation
from lad.core.types import Pose2D
from lad.world.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from lad.world.outline import check_closed, outline_loops, trace_outlines

RES = 0.05  # [m / cell]


@st.composite
def grids(draw, max_side: int = 40) -> OccupancyGrid:
    """Random grids: cell noise or blocky rooms, with unknown cells, at a random yaw-0 origin."""
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(1, max_side))
    if draw(st.booleans()):
        occ = draw(arrays(np.int8, (h, w), elements=st.sampled_from([FREE, OCCUPIED, UNKNOWN])))
    else:  # coarse blocks make long straight runs, holes and rooms
        bh, bw = draw(st.integers(1, h)), draw(st.integers(1, w))
        coarse = draw(arrays(np.int8, (-(-h // bh), -(-w // bw)),
                             elements=st.sampled_from([FREE, FREE, OCCUPIED, UNKNOWN])))
        occ = np.kron(coarse, np.ones((bh, bw), dtype=np.int8))[:h, :w]
    x0 = draw(st.integers(-200, 200)) * RES
    y0 = draw(st.integers(-200, 200)) * RES
    return OccupancyGrid(occ, RES, Pose2D(x0, y0, 0.0))


def obstacle_mask(grid: OccupancyGrid, unknown_is_obstacle: bool) -> np.ndarray:
    occ = grid.occupancy
    return (occ == OCCUPIED) | ((occ == UNKNOWN) if unknown_is_obstacle else False)


def rasterise(segments: np.ndarray, grid: OccupancyGrid) -> np.ndarray:
    """Obstacle mask (H, W) of ``segments`` rasterised over ``grid``'s extent."""
    h, w = grid.shape
    x0, y0 = grid.origin.x, grid.origin.y
    bounds = (x0, y0, x0 + w * grid.resolution, y0 + h * grid.resolution)
    back = OccupancyGrid.from_segments(segments, grid.resolution, bounds=bounds)
    assert back.shape == grid.shape
    return back.occupancy == OCCUPIED


@settings(max_examples=150, deadline=None)
@given(grid=grids(), unknown_is_obstacle=st.booleans())
def test_trace_then_rasterise_reproduces_the_obstacle_cells(grid, unknown_is_obstacle):
    segments = trace_outlines(grid, unknown_is_obstacle=unknown_is_obstacle)
    assert segments.dtype == np.float64 and segments.shape[1] == 4
    mask = obstacle_mask(grid, unknown_is_obstacle)
    if not mask.any():
        assert segments.shape == (0, 4)
        return
    np.testing.assert_array_equal(rasterise(segments, grid), mask)


@settings(max_examples=100, deadline=None)
@given(grid=grids())
def test_loops_are_closed_simple_merged_and_in_travel_order(grid):
    segments = trace_outlines(grid)
    check_closed(segments, "traced")
    loops = outline_loops(segments)
    # The traced array is already loop by loop in travel order: regrouping keeps the order.
    np.testing.assert_array_equal(np.vstack(loops) if loops else np.zeros((0, 4)), segments)
    for loop in loops:
        starts, ends = loop[:, 0:2], loop[:, 2:4]
        np.testing.assert_allclose(np.roll(ends, 1, axis=0), starts, atol=1e-9)
        corners = np.round(starts / RES).astype(np.int64)
        assert len(np.unique(corners, axis=0)) == len(corners), "a loop visits a corner twice"
        d = ends - starts
        assert np.all((d[:, 0] == 0) != (d[:, 1] == 0)), "segments follow the cell edges"
        d_next = np.roll(d, -1, axis=0)
        cross = d[:, 0] * d_next[:, 1] - d[:, 1] * d_next[:, 0]
        assert np.all(cross != 0), "two consecutive segments of a loop are collinear (not merged)"


@settings(max_examples=100, deadline=None)
@given(grid=grids())
def test_obstacle_lies_left_and_free_space_right_of_every_segment(grid):
    segments = trace_outlines(grid)
    if len(segments) == 0:
        return
    mask = obstacle_mask(grid, True)
    d = segments[:, 2:4] - segments[:, 0:2]
    left = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.linalg.norm(d, axis=1, keepdims=True)
    mid = 0.5 * (segments[:, 0:2] + segments[:, 2:4])
    rows, cols, inside = grid.cell_of(mid + 0.25 * RES * left)
    assert np.all(inside) and np.all(mask[rows, cols])
    rows, cols, inside = grid.cell_of(mid - 0.25 * RES * left)
    assert np.all(~inside | ~mask[rows, cols])


@settings(max_examples=30, deadline=None)
@given(grid=grids(max_side=25))
def test_tracing_is_deterministic(grid):
    first = trace_outlines(grid)
    again = trace_outlines(OccupancyGrid(grid.occupancy.copy(), grid.resolution, grid.origin))
    np.testing.assert_array_equal(first, again)


def test_single_cell_is_one_counter_clockwise_square():
    grid = OccupancyGrid(np.array([[0, 0, 0], [0, 100, 0], [0, 0, 0]]), 1.0)
    segments = trace_outlines(grid)
    np.testing.assert_array_equal(segments, [[1, 1, 2, 1], [2, 1, 2, 2], [2, 2, 1, 2], [1, 2, 1, 1]])


def test_ring_gives_counter_clockwise_outside_and_clockwise_hole():
    occ = np.full((4, 5), OCCUPIED, dtype=np.int8)
    occ[1:3, 1:4] = FREE
    loops = outline_loops(trace_outlines(OccupancyGrid(occ, 0.5)))
    assert len(loops) == 2 and all(len(loop) == 4 for loop in loops)
    areas = sorted(polygon_area(loop[:, 0:2]) for loop in loops)
    assert areas == pytest.approx([-(1.5 * 1.0), 2.5 * 2.0])  # hole clockwise, outside counter-clockwise


def test_cells_touching_diagonally_give_separate_simple_loops():
    occ = np.array([[100, 0], [0, 100]], dtype=np.int8)
    loops = outline_loops(trace_outlines(OccupancyGrid(occ, 1.0)))
    assert [len(loop) for loop in loops] == [4, 4]
    assert all(polygon_area(loop[:, 0:2]) == pytest.approx(1.0) for loop in loops)


def test_free_cells_touching_diagonally_inside_a_block_give_simple_hole_loops():
    occ = np.full((4, 4), OCCUPIED, dtype=np.int8)
    occ[1, 1] = occ[2, 2] = FREE
    grid = OccupancyGrid(occ, 1.0)
    loops = outline_loops(trace_outlines(grid))
    areas = sorted(polygon_area(loop[:, 0:2]) for loop in loops)
    assert areas == pytest.approx([-1.0, -1.0, 16.0])
    np.testing.assert_array_equal(rasterise(trace_outlines(grid), grid), occ == OCCUPIED)


def test_unknown_cells_follow_the_flag():
    occ = np.array([[UNKNOWN, FREE, OCCUPIED]], dtype=np.int8)
    grid = OccupancyGrid(occ, 1.0)
    assert len(trace_outlines(grid)) == 8
    np.testing.assert_array_equal(trace_outlines(grid, unknown_is_obstacle=False),
                                  [[2, 0, 3, 0], [3, 0, 3, 1], [3, 1, 2, 1], [2, 1, 2, 0]])


def test_empty_and_full_grids():
    assert trace_outlines(OccupancyGrid(np.zeros((3, 4)), 0.1)).shape == (0, 4)
    full = trace_outlines(OccupancyGrid(np.full((3, 4), OCCUPIED), 0.1, Pose2D(1.0, 2.0, 0.0)))
    np.testing.assert_allclose(full, [[1.0, 2.0, 1.4, 2.0], [1.4, 2.0, 1.4, 2.3],
                                      [1.4, 2.3, 1.0, 2.3], [1.0, 2.3, 1.0, 2.0]])


def test_origin_yaw_rotates_the_outlines_about_the_origin():
    occ = np.zeros((6, 7), dtype=np.int8)
    occ[1:3, 2:6] = OCCUPIED
    occ[4, 0] = UNKNOWN
    local = trace_outlines(OccupancyGrid(occ, 0.1))
    pose = Pose2D(3.0, -1.0, 0.7)
    rotated = trace_outlines(OccupancyGrid(occ, 0.1, pose))
    r = rotation(pose.yaw)
    expected = np.hstack([local[:, 0:2] @ r.T + [pose.x, pose.y], local[:, 2:4] @ r.T + [pose.x, pose.y]])
    np.testing.assert_allclose(rotated, expected, atol=1e-12)


# -- check_closed ----------------------------------------------------------------------------------------
SQUARE = np.array([[0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]], dtype=np.float64)


def test_closed_outlines_pass_in_any_order_and_with_rounding_noise():
    check_closed(SQUARE[[2, 0, 3, 1]], "course.yaml")
    noisy = SQUARE + np.array([0.0, 0.0, 1e-12, -1e-12])
    check_closed(np.vstack([noisy, SQUARE + 5.0]), "course.yaml")
    check_closed(np.zeros((0, 4)), "course.yaml")


def test_open_outline_names_the_segment_and_the_open_point():
    open_polyline = SQUARE[:3]
    with pytest.raises(CourseError, match=r"course\.yaml: segments\[0\].*open at its start \(0, 0\)"):
        check_closed(open_polyline, "course.yaml")
    with pytest.raises(CourseError, match=r"segments\[0\].*open at its end \(0, 1\)"):
        check_closed(open_polyline[[2, 1, 0]], "course.yaml")
    gap = SQUARE.copy()
    gap[1, 2:4] = [1.0, 0.9]  # the right side stops 0.1 m short of the top corner
    with pytest.raises(CourseError, match=r"segments\[1\].*open at its end \(1, 0.9\)"):
        check_closed(gap, "course.yaml")


def test_a_stray_segment_is_reported():
    with pytest.raises(CourseError, match=r"walls: segments\[4\].*open at its end \(3, 3.5\)"):
        check_closed(np.vstack([SQUARE, [[3, 3, 3, 3.5]]]), "walls")


@pytest.mark.parametrize("bad", [np.zeros((3, 3)), [[0, 0, 1, np.nan]], "walls", [[0, 0], [1, 1, 2, 2]]])
def test_malformed_segments_raise_course_error(bad):
    with pytest.raises(CourseError):
        check_closed(bad, "course.yaml")


def test_outline_loops_groups_shuffled_segments_into_loops():
    segments = np.vstack([SQUARE + 3.0, SQUARE[[1, 3, 0, 2]]])
    loops = outline_loops(segments)
    assert len(loops) == 2
    for loop in loops:
        np.testing.assert_array_equal(np.roll(loop[:, 2:4], 1, axis=0), loop[:, 0:2])
    with pytest.raises(CourseError):
        outline_loops(SQUARE[:3])
