"""The segment index changes no result: the lidar through it equals the brute-force caster bit for bit, and the
dynamics' contacts through it equal those of a single cell holding every segment (the brute force)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.core.geometry import rectangle, solid_outline
from lad.core.segment_index import build_segment_index, count_near, segments_near
from lad.evaluate.wander import wander_twist
from lad.sim.dynamics import step_dynamics
from lad.sim.lidar import LidarRig
from lad.sim.lidar_reference import reference_scans
from lad.sim.lidar_sweep import beam_bins, beam_unit_vectors, cast_scans, sweep_beams
from lad.sim.simulator import Simulator
from lad.sim.spec import get_spec

TWO_PI = 2.0 * math.pi
ARTA = get_spec("arta")
ONE_CELL = 1e6  # [m] a cell that holds every segment: the index then selects them all


def brute_force_scans(segments, origins, angle_min, increment, n_beams, range_max, cull):
    """Every beam of every origin against every segment (:func:`sweep_beams`), (B, n_beams)."""
    beam_cos, beam_sin = beam_unit_vectors(angle_min, increment, n_beams, range_max)
    out = np.full((len(origins), n_beams), np.inf)
    for b, (x, y, yaw) in enumerate(origins):
        c, s = math.cos(yaw), math.sin(yaw)
        sweep_beams(segments, x, y, math.cos(yaw + angle_min), math.sin(yaw + angle_min),
                    beam_bins(increment, n_beams), c * beam_cos - s * beam_sin, s * beam_cos + c * beam_sin,
                    range_max, cull, 0, n_beams - 1, out[b])
    return out


def box_rooms(rng, n_boxes):
    """Walls of a 30 x 30 m room (seen from inside) with ``n_boxes`` random boxes in it, (N, 4)."""
    parts = [solid_outline(rectangle(-15, -15, 15, 15)[::-1])]
    for _ in range(n_boxes):
        x, y = rng.uniform(-14, 13, 2)
        w, h = rng.uniform(0.05, 2.0, 2)
        parts.append(solid_outline(rectangle(x, y, x + w, y + h)))
    return np.vstack(parts)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), cell=st.sampled_from([0.05, 0.3, 1.0, 2.5, 40.0]),
       n_beams=st.integers(1, 720), range_max=st.floats(0.5, 40.0), soup=st.booleans())
def test_indexed_lidar_equals_brute_force_on_random_scenes(seed, cell, n_beams, range_max, soup):
    rng = np.random.default_rng(seed)
    if soup:  # any segments at all, no culling: origins anywhere, even outside the index's grid
        segments = rng.uniform(-8, 8, size=(int(rng.integers(1, 200)), 4))
        origins = np.column_stack([rng.uniform(-12, 12, (8, 2)), rng.uniform(-7, 7, 8)])
    else:  # closed outlines, back faces culled, origins in the free space
        segments = box_rooms(rng, int(rng.integers(0, 60)))
        origins = np.column_stack([rng.uniform(-14.9, 14.9, (8, 2)), rng.uniform(-7, 7, 8)])
    angle_min = float(rng.uniform(-TWO_PI, TWO_PI))
    increment = TWO_PI / n_beams * float(rng.choice([1.0, rng.uniform(0.05, 1.0)]))
    index = build_segment_index(segments, cell)
    fast = cast_scans(index, origins, angle_min, increment, n_beams, range_max, cull_back_faces=not soup)
    slow = brute_force_scans(segments, origins, angle_min, increment, n_beams, range_max, not soup)
    np.testing.assert_array_equal(fast, slow)


def test_indexed_rig_equals_brute_force_on_a_big_traced_map(slam_course):
    course = slam_course
    segments = course.segments
    assert len(segments) >= 40_000
    rig = LidarRig.from_wheelchair(ARTA)
    rng = np.random.default_rng(0)
    goals = np.array([g.as_array() for g in course.goals.values()])
    poses = goals[rng.integers(0, len(goals), 24)] + np.column_stack(
        [rng.normal(0, 0.05, (24, 2)), rng.uniform(-math.pi, math.pi, 24)])
    indexed = rig.scan(build_segment_index(segments), poses)
    brute = rig.scan(build_segment_index(segments, ONE_CELL), poses)  # one cell: every segment tested
    np.testing.assert_array_equal(indexed, brute)
    for scanner, (x, y, yaw) in zip(rig.scanners, rig.scanner_poses(poses[:1])[0], strict=True):
        ranges = brute_force_scans(segments, [[x, y, yaw]], scanner.angle_min, scanner.angle_increment,
                                   scanner.n_beams, scanner.range_max, True)
        fast = cast_scans(segments, [x, y, yaw], scanner.angle_min, scanner.angle_increment, scanner.n_beams,
                          scanner.range_max)
        np.testing.assert_array_equal(fast, ranges)
        assert np.isfinite(ranges).mean() > 0.3  # the scanner sees walls


def test_every_scanner_at_random_free_poses_of_the_building_equals_the_brute_force(slam_course):
    # Cells are culled by what their beams have already hit, nearest first: anywhere in the free space of the
    # building (rooms, corridors and the unknown sea outside, which nav2's thresholds read as free), each
    # scanner reads what every beam against every segment reads, to the last bit.
    segments = slam_course.segments
    grid = slam_course.grid
    index = build_segment_index(segments)
    rng = np.random.default_rng(7)
    centres = grid.cell_centers()[grid.distance_field > 0.1]  # (F, 2) cells at least 10 cm from obstacles
    picked = centres[rng.choice(len(centres), 48, replace=False)]
    for scanner in ARTA.scanners:
        layout = (scanner.angle_min, scanner.angle_increment, scanner.n_beams, scanner.range_max)
        origins = np.column_stack([picked + rng.uniform(-0.02, 0.02, picked.shape),
                                   rng.uniform(-math.pi, math.pi, len(picked))])
        fast = cast_scans(index, origins, *layout)
        slow = brute_force_scans(segments, origins, *layout, True)
        np.testing.assert_array_equal(fast, slow)
        assert np.isfinite(fast).mean() > 0.2  # the scanners see walls


def wandering_poses(course, n_runs: int, ticks: int) -> np.ndarray:
    """Poses ``(n_runs * ticks, 3)`` of ARTA wandering from the course's first goals (lad bench sim's rule)."""
    sim = Simulator(course.segments, ARTA)
    angles = TWO_PI * np.arange(sim.rig.n_channels) / sim.rig.n_channels
    starts = np.array([g.as_array() for g in course.goals.values()])[:n_runs]
    obs, poses = sim.reset(starts, seed=0), []
    for _ in range(ticks):
        obs = sim.step(wander_twist(obs.scan, angles, ARTA.circumscribed_radius, sim.range_max))
        poses.append(obs.poses)
    return np.concatenate(poses)


def test_every_scanner_on_the_big_traced_map_equals_the_numpy_reference(slam_course):
    # The caster picks beams by pseudo-angles, cells by their silhouettes: at the poses a wandering chair
    # drives through on the building, every scanner reads what every beam against every segment in reach reads.
    segments = slam_course.segments
    rig = LidarRig.from_wheelchair(ARTA)
    index = build_segment_index(segments)
    poses = wandering_poses(slam_course, 4, 40)[::4]  # (40, 3)
    for scanner, scanner_poses in zip(rig.scanners, np.moveaxis(rig.scanner_poses(poses), 1, 0), strict=True):
        layout = (scanner.angle_min, scanner.angle_increment, scanner.n_beams, scanner.range_max)
        fast = cast_scans(index, scanner_poses, *layout)
        for (x, y, yaw), ranges in zip(scanner_poses, fast, strict=True):
            reach = scanner.range_max + 1.0  # every segment that can be hit, and some more
            near = ((np.minimum(segments[:, 0], segments[:, 2]) <= x + reach)
                    & (np.maximum(segments[:, 0], segments[:, 2]) >= x - reach)
                    & (np.minimum(segments[:, 1], segments[:, 3]) <= y + reach)
                    & (np.maximum(segments[:, 1], segments[:, 3]) >= y - reach))
            slow = reference_scans(segments[near], [x, y, yaw], *layout, cull_back_faces=True)[0]
            np.testing.assert_array_equal(ranges, slow)
        assert np.isfinite(fast).mean() > 0.3  # the scanners see walls


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), cell=st.sampled_from([0.1, 0.5, 1.0, 3.0]))
def test_dynamics_through_the_index_equal_the_brute_force(seed, cell):
    rng = np.random.default_rng(seed)
    segments = box_rooms(rng, 80)
    n = 64
    poses = np.column_stack([rng.uniform(-14, 14, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    velocities = np.column_stack([rng.uniform(-0.5, 1.0, n), rng.uniform(-1, 1, n)])
    commands = np.column_stack([rng.uniform(-0.5, 1.0, n), rng.uniform(-1, 1, n)])
    fast = step_dynamics(poses, velocities, commands, ARTA, build_segment_index(segments, cell))
    slow = step_dynamics(poses, velocities, commands, ARTA, build_segment_index(segments, ONE_CELL))
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a, b)
    assert fast[2].any()  # some wheelchairs meet a box: the contact path is exercised


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), cell=st.floats(0.05, 5.0), reach=st.floats(0.0, 6.0))
def test_segments_near_selects_exactly_the_segments_within_reach(seed, cell, reach):
    rng = np.random.default_rng(seed)
    segments = rng.uniform(-10, 10, size=(300, 4))
    x, y = rng.uniform(-13, 13, 2)
    index = build_segment_index(segments, cell)
    out = np.empty(count_near(index, x, y, reach), dtype=np.int64)
    found = set(out[:segments_near(index, x, y, reach, out)].tolist())
    dx = np.maximum.reduce([segments[:, [0, 2]].min(axis=1) - x, np.zeros(300), x - segments[:, [0, 2]].max(axis=1)])
    dy = np.maximum.reduce([segments[:, [1, 3]].min(axis=1) - y, np.zeros(300), y - segments[:, [1, 3]].max(axis=1)])
    assert found == set(np.flatnonzero(dx * dx + dy * dy <= reach * reach).tolist())


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), cell=st.floats(0.05, 5.0))
def test_each_cell_keeps_its_own_copy_of_its_segments_for_the_caster(seed, cell):
    """The caster's first pass reads a cell's segments from ``listed``; it must be the segments themselves, as
    first points and directions computed as the per-segment test computes them, for every cell listing them."""
    rng = np.random.default_rng(seed)
    segments = rng.uniform(-10, 10, size=(int(rng.integers(1, 300)), 4))
    index = build_segment_index(segments, cell)
    chosen = segments[index.items]  # (M, 4) each entry's segment, in cell order
    expected = np.stack([chosen[:, 0], chosen[:, 1], chosen[:, 2] - chosen[:, 0], chosen[:, 3] - chosen[:, 1]])
    assert index.listed.shape == (4, len(index.items)) and index.listed.flags.c_contiguous
    assert np.array_equal(index.listed, expected)
    assert index.frame[6] == np.diff(index.starts).max()  # the scratch a cell's two passes need
