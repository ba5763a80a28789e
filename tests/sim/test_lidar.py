"""The exact lidar: the angular sweep equals the brute-force reference, and the rig's occlusion, noise,
validity and merge rules hold.

The numba kernels compile on first use (tens of seconds) and are cached on disk (``cache=True``) after that.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from lad.core.errors import InputError, SpecError
from lad.core.geometry import (
    point_segment_distance,
    points_in_polygon,
    polygon_area,
    polygon_segments,
    rectangle,
    solid_outline,
)
from lad.sim.lidar import LidarRig, all_finite, cast_scans, channel_of
from lad.sim.lidar_bench import corridor_scene, free_poses
from lad.sim.lidar_reference import reference_body_mask, reference_merge, reference_rig_scan, reference_scans
from lad.sim.lidar_sweep import (
    ATAN2_APPROX_ERROR,
    beam_bins,
    beam_unit_vectors,
    fast_atan2,
    pseudo_angle,
    sweep_beams,
)
from lad.sim.scanner import ScannerSpec

TWO_PI = 2.0 * math.pi
FAST = settings(max_examples=60, deadline=None)


def assert_same_ranges(fast: np.ndarray, slow: np.ndarray, atol: float = 1e-9) -> None:
    """Equal to ``atol`` [m] where finite, and the same +inf / nan pattern."""
    assert fast.shape == slow.shape
    np.testing.assert_array_equal(np.isnan(fast), np.isnan(slow))
    np.testing.assert_array_equal(np.isposinf(fast), np.isposinf(slow))
    finite = np.isfinite(slow)
    np.testing.assert_allclose(fast[finite], slow[finite], rtol=0, atol=atol)


# --- strategies ---------------------------------------------------------------------------------------------

@st.composite
def layouts(draw):
    """A beam layout ``(angle_min, angle_increment, n_beams, range_max)``: full circles and partial fans."""
    n = draw(st.integers(1, 400))
    angle_min = draw(st.one_of(st.sampled_from([0.0, -math.pi, math.pi / 4, -3 * math.pi / 4]),
                               st.floats(-2 * TWO_PI, 2 * TWO_PI)))
    if draw(st.booleans()):
        increment = TWO_PI / n
    else:
        increment = draw(st.floats(1e-4, 1.0)) * TWO_PI / n
    range_max = draw(st.floats(0.1, 20.0))
    return angle_min, increment, n, range_max


@st.composite
def solids(draw, grid: bool):
    """Closed counter-clockwise solids: rectangles and star-shaped polygons, in [-5, 5]^2 [m]."""
    coord = (st.integers(-10, 10).map(lambda v: v / 2) if grid else st.floats(-5, 5))
    shapes = []
    for _ in range(draw(st.integers(1, 8))):
        if grid or draw(st.booleans()):
            x0, y0, x1, y1 = draw(coord), draw(coord), draw(coord), draw(coord)
            if x0 == x1 or y0 == y1:
                continue
            shapes.append(rectangle(x0, y0, x1, y1))
        else:
            m = draw(st.integers(3, 9))
            cx, cy = draw(coord), draw(coord)
            angles = np.sort(draw(st.lists(st.floats(0, TWO_PI), min_size=m, max_size=m, unique=True)))
            if np.max(np.diff(angles, append=angles[0] + TWO_PI)) >= 0.9 * math.pi:
                continue  # the centre must see every edge from inside, or the outline crosses itself
            radii = np.array(draw(st.lists(st.floats(0.1, 2.0), min_size=m, max_size=m)))
            shapes.append(np.stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)], axis=1))
    return [s for s in shapes if polygon_area(s) > 1e-3]


def outside_all(point: np.ndarray, shapes, margin: float = 1e-6) -> bool:
    for s in shapes:
        if points_in_polygon(point[None], s)[0]:
            return False
        if point_segment_distance(point[None], polygon_segments(s)).min() < margin:
            return False
    return True


# --- the caster against the reference ------------------------------------------------------------------

@FAST
@given(grid=st.booleans(), data=st.data(), layout=layouts())
def test_sweep_equals_reference_on_closed_solids(grid, data, layout):
    shapes = data.draw(solids(grid))
    segments = np.vstack([solid_outline(s) for s in shapes]) if shapes else np.zeros((0, 4))
    coord = st.integers(-12, 12).map(lambda v: v / 2) if grid else st.floats(-6, 6)
    yaw = st.sampled_from([0.0, math.pi / 4, -math.pi / 2, math.pi]) if grid else st.floats(-10, 10)
    origins = []
    for _ in range(data.draw(st.integers(1, 5))):
        o = np.array([data.draw(coord), data.draw(coord), data.draw(yaw)])
        if outside_all(o[:2], shapes):
            origins.append(o)
    if not origins:
        return
    origins = np.array(origins)
    fast = cast_scans(segments, origins, *layout)
    assert_same_ranges(fast, reference_scans(segments, origins, *layout, cull_back_faces=True))
    # Culling back faces is exact from outside the solids: the reference that sees every segment agrees,
    # except where a ray grazes a vertex exactly at range_max (the back face there may read range_max while
    # the front face reads it an ulp beyond).
    seen_all = reference_scans(segments, origins, *layout, cull_back_faces=False)
    generic = ~(np.abs(seen_all - layout[3]) < 1e-9)
    assert_same_ranges(fast[generic], seen_all[generic])


@FAST
@given(seed=st.integers(0, 2**32 - 1), n_segments=st.integers(0, 40), layout=layouts(), cull=st.booleans())
def test_sweep_equals_reference_on_segment_soups(seed, n_segments, layout, cull):
    rng = np.random.default_rng(seed)
    segments = rng.uniform(-5, 5, size=(n_segments, 4))
    if n_segments > 2:  # degenerate and shared-endpoint segments too
        segments[0, 2:] = segments[0, :2]
        segments[1, :2] = segments[2, 2:]
    origins = np.hstack([rng.uniform(-6, 6, size=(7, 2)), rng.uniform(-10, 10, size=(7, 1))])
    fast = cast_scans(segments, origins, *layout, cull_back_faces=cull)
    assert_same_ranges(fast, reference_scans(segments, origins, *layout, cull_back_faces=cull))


@FAST
@given(seed=st.integers(0, 2**32 - 1), layout=layouts(), data=st.data())
def test_sweeping_some_beams_gives_them_the_whole_scans_values(seed, layout, data):
    # The rig casts only the beams its chair's body does not block; the others must not change.
    rng = np.random.default_rng(seed)
    segments = rng.uniform(-5, 5, size=(30, 4))
    origin = np.hstack([rng.uniform(-6, 6, 2), rng.uniform(-10, 10, 1)])
    angle_min, increment, n_beams, range_max = layout
    first = data.draw(st.integers(0, n_beams - 1))
    last = data.draw(st.integers(first, n_beams - 1))
    whole = cast_scans(segments, origin, *layout, cull_back_faces=False)[0]
    beam_cos, beam_sin = beam_unit_vectors(angle_min, increment, n_beams)
    c, s = np.cos(origin[2]), np.sin(origin[2])  # as cast_scans rotates the beams
    some = np.full(n_beams, np.inf)
    base = origin[2] + angle_min  # the first beam's direction, as cast_scans gives it
    sweep_beams(segments, origin[0], origin[1], math.cos(base), math.sin(base), beam_bins(increment, n_beams),
                c * beam_cos - s * beam_sin, s * beam_cos + c * beam_sin, range_max, False, first, last, some)
    np.testing.assert_array_equal(some[first:last + 1], whole[first:last + 1])
    assert np.isposinf(some[:first]).all() and np.isposinf(some[last + 1:]).all()


def test_sweep_equals_reference_in_the_benchmark_scene():
    segments, shapes = corridor_scene()
    origins = free_poses(shapes, 64, np.random.default_rng(3))
    fast = cast_scans(segments, origins, 0.0, TWO_PI / 720, 720, 10.0)
    assert_same_ranges(fast, reference_scans(segments, origins, 0.0, TWO_PI / 720, 720, 10.0))
    assert np.isfinite(fast).mean() > 0.9  # a closed floor: nearly every beam hits a wall


@settings(max_examples=40, deadline=None)
@given(half_width=st.floats(0.5, 8.0), yaw=st.floats(-math.pi, math.pi),
       n=st.sampled_from([4, 360, 720, 1001]))
def test_centre_of_a_square_room_reads_half_width_over_cos(half_width, yaw, n):
    h = half_width
    room = polygon_segments(rectangle(-h, -h, h, h)[::-1])  # clockwise: the walls' solid side is outside
    ranges = cast_scans(room, [0.0, 0.0, yaw], 0.0, TWO_PI / n, n, 20.0)[0]
    theta = yaw + TWO_PI * np.arange(n) / n
    expected = half_width / np.maximum(np.abs(np.cos(theta)), np.abs(np.sin(theta)))
    np.testing.assert_allclose(ranges, expected, rtol=1e-12)


def test_nothing_within_range_reads_inf_and_range_max_is_inclusive():
    wall = np.array([[2.0, 1.0, 2.0, -1.0]])  # the origin is on its right: the free side
    ranges = cast_scans(wall, [[0.0, 0.0, 0.0], [0.0, 0.0, math.pi]], -0.1, 0.1, 3, 1.9)
    assert np.isposinf(ranges).all()
    ahead = cast_scans(wall, [0.0, 0.0, 0.0], 0.0, 0.1, 1, 2.0)
    assert ahead[0, 0] == 2.0  # exactly at range_max: a hit
    assert np.isposinf(cast_scans(wall, [4.0, 0.0, math.pi], 0.0, 0.1, 1, 5.0))[0, 0]  # back face culled
    assert cast_scans(wall, [4.0, 0.0, math.pi], 0.0, 0.1, 1, 5.0, cull_back_faces=False)[0, 0] == 2.0


def test_partial_fan_across_the_wrap_sees_both_sides():
    # A fan from 170° to 190° (through ±180°) in front of a wall at x = -1.
    wall = np.array([[-1.0, -1.0, -1.0, 1.0]])  # the origin is on its right: the free side
    n = 21
    ranges = cast_scans(wall, [0.0, 0.0, 0.0], math.radians(170), math.radians(1), n, 5.0)[0]
    expected = 1.0 / np.abs(np.cos(np.radians(170 + np.arange(n))))
    np.testing.assert_allclose(ranges, expected, rtol=1e-12)


def test_fast_atan2_is_within_its_stated_error():
    angles = np.linspace(-math.pi, math.pi, 20001)
    for radius in (1e-3, 1.0, 37.0):
        worst = max(abs(fast_atan2(radius * math.sin(a), radius * math.cos(a)) - math.atan2(
            radius * math.sin(a), radius * math.cos(a))) for a in angles[:-1])
        assert worst < ATAN2_APPROX_ERROR


def test_pseudo_angle_grows_with_the_angle_no_faster_than_it():
    # The caster widens a segment's pseudo-angle interval by a slack meant in radians: that holds only if a
    # pseudo-angle never changes faster than the angle, and picking beams by it needs it increasing.
    angles = np.linspace(0.0, TWO_PI, 200001)[:-1]
    for radius in (1e-3, 1.0, 37.0):
        p = np.array([pseudo_angle(radius * math.cos(a), radius * math.sin(a)) for a in angles])
        assert p[0] == 0.0 and (p >= 0.0).all() and (p < 4.0).all()
        step, dp = angles[1] - angles[0], np.diff(p)
        assert (dp > 0.0).all()
        assert dp.max() <= step * (1 + 1e-6) and dp.min() >= 0.5 * step * (1 - 1e-3)
    assert [pseudo_angle(0.0, 1.0), pseudo_angle(-2.0, 0.0), pseudo_angle(0.0, -3.0)] == [1.0, 2.0, 3.0]


@FAST
@given(layout=layouts(), lo=st.floats(0.0, 4.0), width=st.floats(0.0, 4.0))
def test_beam_bins_hold_every_beam_of_a_pseudo_angle_interval(layout, lo, width):
    angle_min, increment, n_beams, _ = layout
    hi = min(lo + width, 4.0)
    bins = beam_bins(increment, n_beams)
    n_bins = len(bins) - 1
    relative = np.arange(n_beams) * increment  # [rad] from the first beam
    p = np.array([pseudo_angle(math.cos(a), math.sin(a)) for a in relative])
    inside = np.flatnonzero((p >= lo) & (p <= hi))
    j0 = bins[min(int(lo * n_bins / 4), n_bins - 1)]
    j1 = bins[min(int(hi * n_bins / 4), n_bins - 1) + 1] - 1
    assert all(j0 <= j <= j1 for j in inside)
    assert j1 - j0 + 1 <= len(inside) + 4  # at most two beams more at each end (two bins a beam)


@pytest.mark.parametrize("kwargs, field", [
    ({"segments": np.zeros((3, 3))}, "segments"),
    ({"segments": np.full((1, 4), np.nan)}, "segments"),
    ({"origins": np.zeros((2, 2))}, "origins"),
    ({"angle_increment": 0.0}, "angle_increment"),
    ({"angle_increment": 0.1, "n_beams": 100}, "angle_increment"),
    ({"n_beams": 0}, "n_beams"),
    ({"range_max": -1.0}, "range_max"),
])
def test_bad_input_raises_input_error(kwargs, field):
    args = {"segments": np.zeros((1, 4)), "origins": np.zeros((1, 3)), "angle_min": 0.0,
            "angle_increment": 0.01, "n_beams": 10, "range_max": 1.0} | kwargs
    with pytest.raises(InputError, match=field):
        cast_scans(**args)


# --- the rig ------------------------------------------------------------------------------------------------

CHAIR = rectangle(-0.3, -0.34, 0.8, 0.34)  # (4, 2) [m] an ARTA-sized footprint
CENTRED = ScannerSpec(name="lidar", x=0.0, y=0.0, yaw=0.0, angle_min=0.0, angle_increment=TWO_PI / 720,
                      n_beams=720, range_min=0.0, range_max=10.0, noise_std=0.02)


@st.composite
def scanners(draw, index: int):
    """A scanner mounted around the chair: on its outline, just inside or outside it; any fan."""
    full = draw(st.booleans())
    n = draw(st.integers(8, 500))
    increment = TWO_PI / n if full else draw(st.floats(0.05, 1.0)) * TWO_PI / n
    edge = polygon_segments(CHAIR)[draw(st.integers(0, 3))]
    along, out = draw(st.floats(0.0, 1.0)), draw(st.sampled_from([0.0, -0.04, 0.1]) | st.floats(-0.05, 0.3))
    normal = np.array([edge[3] - edge[1], edge[0] - edge[2]]) / np.hypot(edge[2] - edge[0], edge[3] - edge[1])
    x, y = edge[:2] + along * (edge[2:] - edge[:2]) + out * normal  # CHAIR is counter-clockwise: points out
    return ScannerSpec(name=f"s{index}", x=float(x), y=float(y),
                       yaw=draw(st.floats(-math.pi, math.pi)), angle_min=draw(st.floats(-math.pi, math.pi)),
                       angle_increment=increment, n_beams=n, range_min=draw(st.floats(0.0, 0.2)),
                       range_max=draw(st.floats(1.0, 12.0)), noise_std=draw(st.sampled_from([0.0, 0.01])))


@settings(max_examples=40, deadline=None)
@given(data=st.data(), seed=st.integers(0, 2**32 - 1), n_channels=st.sampled_from([720, 360, 97]))
def test_rig_equals_reference_rig(data, seed, n_channels):
    specs = [data.draw(scanners(i)) for i in range(data.draw(st.integers(1, 3)))]
    segments, shapes = corridor_scene()
    poses = free_poses(shapes, 3, np.random.default_rng(seed), margin=1.2)  # every scanner in free space
    try:
        rig = LidarRig(specs, CHAIR, n_channels=n_channels)
    except SpecError:  # a scanner buried in the chair: refused (tested below)
        event("refused")
        return
    merged, raw = rig.scan_and_raw(segments, poses, np.random.default_rng(seed))
    ref_merged, ref_raw = reference_rig_scan(specs, CHAIR, segments, poses, np.random.default_rng(seed),
                                             n_channels, cull_back_faces=False)
    for fast, slow in zip(raw, ref_raw, strict=True):
        assert_same_ranges(fast, slow)
    assert_same_ranges(merged, ref_merged)
    assert_same_ranges(rig.scan(segments, poses, np.random.default_rng(seed)), merged, atol=0)
    for fast, again in zip(raw, rig.raw_scans(segments, poses, np.random.default_rng(seed)), strict=True):
        assert_same_ranges(fast, again, atol=0)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), batch=st.sampled_from([1, 5, 64]))
def test_centred_full_circle_scanner_merges_to_its_raw_scan_exactly(seed, batch):
    segments, shapes = corridor_scene()
    poses = free_poses(shapes, batch, np.random.default_rng(seed))
    rig = LidarRig((CENTRED,), None)
    merged, (raw,) = rig.scan_and_raw(segments, poses, np.random.default_rng(seed))
    assert rig.identity_merge
    np.testing.assert_array_equal(merged, raw)
    # ... and binning would agree with it.
    assert_same_ranges(merged, reference_merge([raw], (CENTRED,)))


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_body_mask_matches_reference_and_is_nan_in_every_scan(data):
    spec = data.draw(scanners(0))
    try:
        rig = LidarRig((spec,), CHAIR)
    except SpecError:
        assert reference_body_mask(spec, CHAIR).all()
        return
    np.testing.assert_array_equal(rig.blocked, reference_body_mask(spec, CHAIR))
    segments, shapes = corridor_scene()
    poses = free_poses(shapes, 8, np.random.default_rng(0), margin=1.2)
    (raw,) = rig.raw_scans(segments, poses)
    assert np.isnan(raw[:, rig.blocked]).all()  # the same beams in every pose and scene


def test_scanner_behind_the_chair_loses_the_beams_that_cross_the_body():
    spec = ScannerSpec(name="rear_mast", x=-1.0, y=0.0, yaw=0.0, angle_min=-math.pi / 2,
                       angle_increment=math.radians(1), n_beams=181, range_min=0.0, range_max=5.0)
    rig = LidarRig((spec,), CHAIR)
    angles = spec.beam_angles()
    # The chair's back edge x = -0.3, |y| <= 0.34, seen from (-1, 0): within atan(0.34 / 0.7) of ahead.
    expected = np.abs(angles) <= math.atan2(0.34, 0.7) + 1e-12
    np.testing.assert_array_equal(rig.blocked, expected)


def test_corner_scanner_inside_the_outline_keeps_the_beams_leaving_within_range_min():
    # ARTA's front-left scanner: 4 cm inside both edges; range_min 5 cm reaches out of the body only
    # where cos(heading) > 0.8 (through the front edge) or sin(heading) > 0.8 (through the left edge).
    spec = ScannerSpec.from_fov(name="front_left", x=0.76, y=0.30, yaw=math.pi / 4, fov=math.radians(240),
                                resolution=math.radians(0.5), range_min=0.05, range_max=4.0)
    rig = LidarRig((spec,), CHAIR)
    heading = spec.yaw + spec.beam_angles()
    clear = (np.cos(heading) > 0.8) | (np.sin(heading) > 0.8)
    ambiguous = np.abs(np.maximum(np.cos(heading), np.sin(heading)) - 0.8) < 1e-9
    np.testing.assert_array_equal(rig.blocked[~ambiguous], ~clear[~ambiguous])


def test_scanner_buried_in_the_chair_is_refused():
    buried = ScannerSpec(name="buried", x=0.2, y=0.0, yaw=0.0, angle_min=0.0, angle_increment=TWO_PI / 360,
                         n_beams=360, range_min=0.05, range_max=4.0)
    with pytest.raises(SpecError, match="footprint=None"):
        LidarRig((buried,), CHAIR)
    assert not LidarRig((buried,), None).blocked.any()  # on a mast above the body it sees everything


def test_readings_below_range_min_are_nan_and_beyond_range_max_inf():
    wall = polygon_segments(rectangle(-0.5, -0.5, 0.5, 0.5)[::-1])  # a 1 m box around the scanner
    spec = ScannerSpec(name="s", x=0.0, y=0.0, yaw=0.0, angle_min=0.0, angle_increment=TWO_PI / 8, n_beams=8,
                       range_min=0.6, range_max=4.0)
    (raw,) = LidarRig((spec,)).raw_scans(wall, [0.0, 0.0, 0.0])
    # Edge midpoints at 0.5 m are too close; corners at 0.707 m are valid.
    np.testing.assert_array_equal(np.isnan(raw[0]), np.arange(8) % 2 == 0)
    np.testing.assert_allclose(raw[0, 1::2], math.sqrt(0.5), rtol=1e-12)


def test_scanner_inside_a_wall_sees_through_it_with_culling_and_its_inside_without():
    # Definition: a scanner inside a convex solid sees that solid only from behind. With back-face culling
    # (the default) the solid is invisible and the scan is that of the scene without it; without culling
    # every beam reads the distance to where it leaves the solid.
    segments, shapes = corridor_scene()
    table = next(i for i, s in enumerate(shapes) if np.allclose(s.max(axis=0) - s.min(axis=0), 0.8))
    centre = shapes[table].mean(axis=0)
    others = np.vstack([solid_outline(s) for i, s in enumerate(shapes) if i != table])
    origins = np.array([[centre[0] + 0.1, centre[1] - 0.2, 0.3]])
    layout = (0.0, TWO_PI / 720, 720, 10.0)
    without_table = cast_scans(others, origins, *layout)
    np.testing.assert_array_equal(cast_scans(segments, origins, *layout), without_table)
    inside = cast_scans(segments, origins, *layout, cull_back_faces=False)
    farthest_corner = np.max(np.hypot(*(shapes[table] - origins[0, :2]).T))
    assert np.all(inside <= farthest_corner + 1e-12)
    assert_same_ranges(inside, reference_scans(segments, origins, *layout))


def test_noise_is_seeded_unbiased_and_has_the_scanners_std():
    room = polygon_segments(rectangle(-3, -3, 3, 3)[::-1])
    rig = LidarRig((CENTRED,))
    poses = np.zeros((200, 3))
    clean = rig.scan(room, poses)
    a = rig.scan(room, poses, np.random.default_rng(7))
    np.testing.assert_array_equal(a, rig.scan(room, poses, np.random.default_rng(7)))
    assert not np.array_equal(a, rig.scan(room, poses, np.random.default_rng(8)))
    np.testing.assert_array_equal(clean, rig.scan(room, poses, None))
    error = a - clean  # (200, 720)
    assert abs(error.mean()) < 0.001
    assert error.std() == pytest.approx(CENTRED.noise_std, rel=0.02)
    quiet = ScannerSpec(name="quiet", x=0.0, y=0.0, yaw=0.0, angle_min=0.0, angle_increment=TWO_PI / 720,
                        n_beams=720, range_max=10.0)
    np.testing.assert_array_equal(LidarRig((quiet,)).scan(room, poses, np.random.default_rng(7)), clean)


def test_merge_keeps_the_nearest_hit_marks_free_channels_inf_and_unseen_nan():
    # Two 90° fans on the chair's sides, 0.2 m off centre, looking left and right; a wall only on the left.
    wall = np.array([[-5.0, 2.0, 5.0, 2.0]])  # its free side (the right of the segment) faces the chair
    left = ScannerSpec(name="left", x=0.0, y=0.2, yaw=math.pi / 2, angle_min=-math.pi / 4,
                       angle_increment=math.radians(0.25), n_beams=361, range_max=8.0)
    right = ScannerSpec(name="right", x=0.0, y=-0.2, yaw=-math.pi / 2, angle_min=-math.pi / 4,
                        angle_increment=math.radians(0.25), n_beams=361, range_max=8.0)
    rig = LidarRig((left, right))
    merged = rig.scan(wall, [0.0, 0.0, 0.0])[0]
    channel_angles = TWO_PI * np.arange(720) / 720
    left_hits = (channel_angles > math.radians(50)) & (channel_angles < math.radians(130))
    np.testing.assert_allclose(merged[left_hits], 2.0 / np.sin(channel_angles[left_hits]), rtol=5e-3)
    right_side = (channel_angles > math.radians(235)) & (channel_angles < math.radians(305))
    assert np.isposinf(merged[right_side]).all()
    behind = (channel_angles > math.radians(150)) & (channel_angles < math.radians(210))
    assert np.isnan(merged[behind]).all()
    assert_same_ranges(merged[None], reference_merge(rig.raw_scans(wall, [0.0, 0.0, 0.0]), (left, right)))


@settings(max_examples=50, deadline=None)
@given(n_channels=st.sampled_from([720, 360, 97, 1]), seed=st.integers(0, 2**32 - 1))
def test_channel_binning_is_exactly_round_atan2(n_channels, seed):
    rng = np.random.default_rng(seed)
    delta = TWO_PI / n_channels
    # Points on (and an ulp around) channel boundaries, on the axes and at random.
    boundary = (np.arange(n_channels) + 0.5) * delta
    angles = np.concatenate([boundary, np.nextafter(boundary, 0), np.nextafter(boundary, 10),
                             np.arange(4) * math.pi / 2, rng.uniform(-math.pi, math.pi, 500)])
    radii = rng.uniform(0.01, 30.0, angles.size)
    points = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    points = np.vstack([points, [[-1.0, 0.0], [-1.0, -0.0], [0.0, 0.0]]])
    for x, y in points:
        assert channel_of(x, y, n_channels) == (int(np.rint(math.atan2(y, x) / delta)) + n_channels) % n_channels


def test_noise_stream_does_not_depend_on_the_scene():
    # One standard-normal draw per unblocked beam, whether it returns or not: a beam that hits in two scenes
    # gets the same noise in both.
    near = polygon_segments(rectangle(-2, -2, 2, 2)[::-1])
    half = near[:2]  # two of the four walls: the other beams read +inf
    rig = LidarRig((CENTRED,))
    pose = np.zeros((1, 3))
    with np.errstate(invalid="ignore"):  # inf - inf where nothing returns
        noise_near = rig.scan(near, pose, np.random.default_rng(3)) - rig.scan(near, pose)
        noise_half = rig.scan(half, pose, np.random.default_rng(3)) - rig.scan(half, pose)
    both = np.isfinite(noise_half)
    assert 0 < both.sum() < both.size
    np.testing.assert_array_equal(noise_near[both], noise_half[both])


@pytest.mark.parametrize("segments, poses, field", [
    (np.zeros((2, 3)), np.zeros((1, 3)), "segments"),
    (np.array([[0.0, 0.0, np.inf, 1.0]]), np.zeros((1, 3)), "segments"),
    (np.zeros((1, 4)), np.zeros((5, 2)), "poses_map"),
    (np.zeros((1, 4)), np.full((5, 3), np.nan), "poses_map"),
])
def test_rig_rejects_bad_input(segments, poses, field):
    with pytest.raises(InputError, match=field):
        LidarRig((CENTRED,)).scan(segments, poses)


def test_rig_rejects_bad_configuration():
    with pytest.raises(SpecError, match="scanners"):
        LidarRig(())
    with pytest.raises(SpecError, match="footprint"):
        LidarRig((CENTRED,), np.zeros((2, 2)))
    with pytest.raises(SpecError, match="n_channels"):
        LidarRig((CENTRED,), n_channels=0)


def test_arta_rear_scanner_is_blocked_by_the_chair_only_where_it_looks_forward():
    from lad.sim.spec_yaml import get_spec

    arta = get_spec("arta")
    rig = LidarRig.from_wheelchair(arta)
    rear_index = [s.name for s in arta.scanners].index("rear")
    rear = arta.scanners[rear_index]
    blocked = rig.blocked[rig.offsets[rear_index]:rig.offsets[rear_index + 1]]
    direction = (rear.beam_angles() + rear.yaw + math.pi) % (2 * math.pi) - math.pi  # base_link [rad]
    assert blocked.any() and not blocked.all()
    assert np.all(np.abs(direction[blocked]) < math.pi / 2), "only beams looking forward cross the chair"
    assert not blocked[np.abs(direction) > math.radians(100)].any(), "beams looking back see the room"


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_all_finite_is_numpys_isfinite_all(bad):
    rng = np.random.default_rng(0)
    for shape in [(0, 4), (1, 3), (124, 4), (7,)]:
        a = rng.uniform(-1e300, 1e300, size=shape)
        assert all_finite(a) and np.isfinite(a).all()
        if a.size:
            a.flat[rng.integers(a.size)] = bad
            assert not all_finite(a)
            assert not all_finite(a.T) and all_finite(a[:0])  # any layout


def test_merge_settles_hits_on_channel_boundaries_like_the_reference():
    # A centred scanner whose beams all point at boundaries between channels: every hit takes the merge's
    # libm path, and rounds (atan2 to the last bit) the way the reference's does.
    lidar = ScannerSpec(name="lidar", x=0.0, y=0.0, yaw=0.0, angle_min=TWO_PI / 1440,
                        angle_increment=TWO_PI / 720, n_beams=720, range_max=10.0)
    rig = LidarRig((lidar,))
    assert not rig.identity_merge
    room = polygon_segments(rectangle(-2, -3, 4, 3)[::-1])
    poses = np.array([[0.0, 0.0, 0.0], [0.5, -0.25, 0.0]])
    merged = rig.scan(room, poses)
    np.testing.assert_array_equal(merged, reference_merge(rig.raw_scans(room, poses), (lidar,)))
    assert np.isfinite(merged).sum() > 600
