"""Footprint collision: the numba kernels against a brute-force numpy reference over random scenes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.core.geometry import point_segment_distance, points_in_polygon, polygon_segments, transform_points
from lad.sim.collision import footprint_hits, footprint_hits_batch, min_distance, place_footprint
from lad.sim.spec import get_spec

SQUARE = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


def _orient(a, b, c):
    """Same formula as the kernel's predicate, vectorised; arrays broadcast over leading axes, last axis 2."""
    ax, ay, bx, by, cx, cy = a[..., 0], a[..., 1], b[..., 0], b[..., 1], c[..., 0], c[..., 1]
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _on_box(a, b, p):
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return np.all((lo <= p) & (p <= hi), axis=-1)


def _placed(footprint, pose):
    # The kernel's own placement, so that both sides test the very same vertices: numba's and numpy's
    # cos/sin may differ in the last bit, which decides exact-touching cases either way.
    fx, fy = np.empty(len(footprint)), np.empty(len(footprint))
    place_footprint(footprint, pose[0], pose[1], pose[2], fx, fy)
    return np.stack([fx, fy], axis=1)


def reference_hits(footprint, pose, segments) -> bool:
    """Every footprint edge against every segment (no broad phase), plus segment endpoints inside."""
    if len(segments) == 0:
        return False
    world = _placed(footprint, pose)
    a, b = np.roll(world, 1, axis=0)[:, None, :], world[:, None, :]  # edges (M, 1, 2), as the kernel walks them
    p, q = segments[None, :, 0:2], segments[None, :, 2:4]  # (1, N, 2)
    o1, o2, o3, o4 = _orient(p, q, a), _orient(p, q, b), _orient(a, b, p), _orient(a, b, q)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    touch = (((o1 == 0) & _on_box(p, q, a)) | ((o2 == 0) & _on_box(p, q, b))
             | ((o3 == 0) & _on_box(a, b, p)) | ((o4 == 0) & _on_box(a, b, q)))
    if np.any(proper | touch):
        return True
    # Crossing number of each segment start, sides from the same orientation formula as the edges.
    start = segments[None, :, 0:2]
    straddles = (a[..., 1] > start[..., 1]) != (b[..., 1] > start[..., 1])
    crossing_right = (b[..., 1] > a[..., 1]) == (_orient(a, b, start) > 0)
    return bool(np.any(np.count_nonzero(straddles & crossing_right, axis=0) % 2 == 1))


def reference_distance(footprint, pose, segments) -> float:
    if len(segments) == 0:
        return np.inf
    if reference_hits(footprint, pose, segments):
        return 0.0
    world = _placed(footprint, pose)
    edges = polygon_segments(world)
    ends = np.vstack([segments[:, 0:2], segments[:, 2:4]])
    vertex_to_segment = point_segment_distance(world, segments).min()
    return float(min(vertex_to_segment, point_segment_distance(ends, edges).min()))


@st.composite
def star_footprints(draw):
    """Random simple polygons around the origin: radii at increasing angles (star-shaped, so simple)."""
    m = draw(st.integers(3, 9))
    # Every angular gap below pi keeps the origin inside.
    gaps = np.array(draw(st.lists(st.floats(0.55, 1.0), min_size=m, max_size=m)))
    angles = np.cumsum(gaps / gaps.sum() * 2 * np.pi) + draw(st.floats(0, 6.28))
    radii = np.array(draw(st.lists(st.floats(0.2, 1.2), min_size=m, max_size=m)))
    polygon = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    return polygon


coords = st.floats(-3.0, 3.0, allow_nan=False)
segments_st = st.lists(st.tuples(coords, coords, coords, coords), min_size=0, max_size=25).map(
    lambda rows: np.array(rows, dtype=np.float64).reshape(-1, 4))
poses_st = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-np.pi, np.pi)).map(np.array)


@settings(max_examples=300, deadline=None)
@given(star_footprints(), poses_st, segments_st)
def test_hits_equal_the_brute_force_reference(footprint, pose, segments):
    assert bool(footprint_hits(footprint, pose, segments)) == reference_hits(footprint, pose, segments)


@st.composite
def grazing_scenes(draw):
    """A footprint, a pose, and segments whose endpoints lie within a few mm of the placed outline."""
    footprint, pose = draw(star_footprints()), draw(poses_st)
    world = _placed(footprint, pose)
    m = len(world)
    rows = []
    for _ in range(draw(st.integers(1, 6))):
        ends = []
        for _ in range(2):
            i, t = draw(st.integers(0, m - 1)), draw(st.floats(0, 1))
            point = world[i] + t * (world[(i + 1) % m] - world[i])
            ends.extend(point + np.array([draw(st.floats(-3e-3, 3e-3)), draw(st.floats(-3e-3, 3e-3))]))
        rows.append(ends)
    return footprint, pose, np.array(rows)


@settings(max_examples=300, deadline=None)
@given(grazing_scenes())
def test_grazing_contacts_equal_the_brute_force_reference(scene):
    footprint, pose, segments = scene
    assert bool(footprint_hits(footprint, pose, segments)) == reference_hits(footprint, pose, segments)
    want = reference_distance(footprint, pose, segments)
    assert min_distance(footprint, pose, segments) == pytest.approx(want, abs=1e-12)


@settings(max_examples=150, deadline=None)
@given(star_footprints(), st.lists(poses_st, min_size=1, max_size=6), segments_st)
def test_batch_equals_single(footprint, poses, segments):
    poses = np.array(poses)
    expected = [reference_hits(footprint, p, segments) for p in poses]
    assert footprint_hits_batch(footprint, poses, segments).tolist() == expected


@settings(max_examples=200, deadline=None)
@given(star_footprints(), poses_st, segments_st)
def test_min_distance_equals_the_brute_force_reference(footprint, pose, segments):
    got = min_distance(footprint, pose, segments)
    want = reference_distance(footprint, pose, segments)
    if np.isinf(want):
        assert np.isinf(got)
    else:
        assert got == pytest.approx(want, abs=1e-12)
    assert (got == 0.0) == bool(footprint_hits(footprint, pose, segments))


@pytest.mark.parametrize(("segment", "hit"), [
    ([1.0, -5.0, 1.0, 5.0], True),  # lies along an edge: touching is contact
    ([1.0, 1.0, 3.0, 3.0], True),  # touches a corner with its endpoint
    ([-0.5, 0.0, 0.5, 0.2], True),  # entirely inside
    ([1.0 + 1e-9, -5.0, 1.0 + 1e-9, 5.0], False),  # just outside
    ([2.0, 0.0, 2.0, 0.0], False),  # a point outside
    ([0.0, 0.0, 0.0, 0.0], True),  # a point inside
    ([-3.0, 0.0, 3.0, 0.0], True),  # crosses straight through
])
def test_hand_made_contacts(segment, hit):
    assert bool(footprint_hits(SQUARE, np.zeros(3), np.array([segment]))) is hit


def test_pose_moves_and_turns_the_footprint():
    wall = np.array([[1.2, -5.0, 1.2, 5.0]])
    assert not footprint_hits(SQUARE, np.zeros(3), wall)
    assert footprint_hits(SQUARE, np.array([0.0, 0.0, np.pi / 4]), wall)  # corner at sqrt(2)
    assert footprint_hits(SQUARE, np.array([0.3, 0.0, 0.0]), wall)
    assert min_distance(SQUARE, np.zeros(3), wall) == pytest.approx(0.2)
    assert min_distance(SQUARE, np.zeros(3), np.empty((0, 4))) == np.inf


def test_wheelchair_footprint_far_segments_are_skipped_but_long_ones_are_not():
    footprint = np.ascontiguousarray(get_spec("arta").footprint)
    # A long wall whose endpoints are far away but which passes under the chair must still hit.
    assert footprint_hits(footprint, np.zeros(3), np.array([[-100.0, 0.1, 100.0, 0.1]]))
    assert not footprint_hits(footprint, np.zeros(3), np.array([[-100.0, 5.0, 100.0, 5.0]]))


@settings(max_examples=100, deadline=None)
@given(star_footprints(), poses_st)
def test_placement_is_the_rigid_transform(footprint, pose):
    np.testing.assert_allclose(_placed(footprint, pose), transform_points(footprint, pose), atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(star_footprints(), poses_st, st.lists(st.tuples(coords, coords), min_size=1, max_size=20))
def test_points_clear_of_the_outline_agree_with_the_geometry_module(footprint, pose, points):
    """A segment shrunk to a point hits exactly when the point is inside (an independent even-odd test)."""
    points = np.array(points)
    world = _placed(footprint, pose)
    clear = point_segment_distance(points, polygon_segments(world)).min(axis=1) > 1e-9
    inside = points_in_polygon(points, world)
    for point, expected in zip(points[clear], inside[clear], strict=True):
        assert bool(footprint_hits(footprint, pose, np.array([[*point, *point]]))) == expected
