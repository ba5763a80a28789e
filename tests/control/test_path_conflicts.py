"""A plan's footprint conflicts: where the footprint, on the plan and facing along it, meets a wall."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from conftest import ARTA, corridor, grid_of
from lad.control.maneuver import ManeuverPlanner
from lad.control.path_conflicts import HEADING_BASE, _poses_and_chords, first_conflict, poses_along_path
from lad.control.path_geometry import cumulative_length


def _planner():
    return ManeuverPlanner(grid_of(corridor(length=12.0, width=2.0)), ARTA.footprint)  # x in [-1, 11]


def test_poses_along_a_path_face_along_it():
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    poses = poses_along_path(path, np.array([1.0, 3.0, 9.0]))
    assert np.allclose(poses[:, :2], [[1.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    assert np.allclose(poses[:, 2], [0.0, math.pi / 2, math.pi / 2])


def test_a_plan_down_the_middle_of_a_corridor_has_no_conflict():
    assert first_conflict(_planner(), np.array([[0.0, 0.0], [6.0, 0.0]]), length=6.0) is None


def test_the_front_meeting_the_end_wall_is_a_conflict_up_to_the_plan_end():
    # base_link stops 0.5 m short of the wall at x = 11, but the front reaches 0.8 m ahead of it
    planner = _planner()
    path = np.array([[7.0, 0.0], [10.5, 0.0]])
    begin, end = first_conflict(planner, path, length=4.0)
    front = float(np.max(planner.circles[:, 0] + planner.circles[:, 2]))
    assert abs((7.0 + begin) + front - 11.0) <= 0.15
    assert end == 3.5


def test_a_conflict_beyond_the_lookahead_is_not_reported():
    path = np.array([[7.0, 0.0], [10.5, 0.0]])
    assert first_conflict(_planner(), path, length=2.5) is None
    assert first_conflict(_planner(), path, start=2.5, length=1.0) is not None


def _eager_conflict(planner, path, *, start, length, spacing=0.1, threshold=0.0, depth=0.0):
    """first_conflict's definition, every pose of the rest of the plan checked at once."""
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    arcs = np.arange(start, along[-1] + 1e-9, spacing)
    clear = planner.clearances(poses_along_path(path, arcs))
    edges = np.flatnonzero(np.diff(np.concatenate([[False], clear < threshold, [False]]).astype(np.int8)))
    for first, past in zip(edges[::2], edges[1::2], strict=True):
        if arcs[first] > start + length + 1e-9:
            break
        if np.min(clear[first:past]) < min(depth, threshold):
            return round(float(arcs[first]), 9), round(float(arcs[past - 1]), 9)
    return None


def test_poses_along_a_path_are_numpy_interp_bit_for_bit():
    rng = np.random.default_rng(3)
    for _ in range(200):
        path = np.cumsum(rng.normal(0.0, 0.3, (int(rng.integers(2, 40)), 2)), axis=0)
        path[1] = path[0]  # a repeated vertex: a zero-length segment
        if rng.random() < 0.3:
            path[-1] = path[-2]  # one at the end too
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
        arcs = rng.uniform(-1.0, 15.0, int(rng.integers(1, 50)))
        arcs[::3] = along[rng.integers(0, len(along), len(arcs[::3]))]  # exactly at vertices
        arcs[1::7] = np.round(arcs[1::7], 1)  # a plan's 0.1 m steps
        s = np.clip(arcs, 0.0, along[-1])

        def at(x, along=along, path=path):
            return np.stack([np.interp(x, along, path[:, 0]), np.interp(x, along, path[:, 1])], axis=-1)

        before, after = at(np.maximum(s - 0.2, 0.0)), at(np.minimum(s + 0.2, along[-1]))
        expected = np.column_stack([at(s), np.arctan2(after[:, 1] - before[:, 1], after[:, 0] - before[:, 0])])
        assert np.array_equal(poses_along_path(path, arcs), expected)


def test_the_lazy_search_finds_what_checking_every_pose_finds():
    planner = _planner()
    rng = np.random.default_rng(5)
    found = 0
    for _ in range(60):  # wandering plans down the 2 m corridor, some grazing or crossing its walls
        xs = np.linspace(-0.5, 10.5, int(rng.integers(3, 30)))
        path = np.column_stack([xs, rng.normal(0.0, 0.5, len(xs))])
        start, length = float(rng.uniform(0.0, 3.0)), float(rng.uniform(0.5, 6.0))
        depth = float(rng.choice([0.0, -0.05, -0.2]))
        expected = _eager_conflict(planner, path, start=start, length=length, depth=depth)
        assert first_conflict(planner, path, start=start, length=length, depth=depth) == expected
        found += expected is not None
    assert 5 < found < 55  # both outcomes were exercised


@nb.njit(cache=True)
def _poses_and_chords_with_np_interp(path, along, arcs, base):
    """What ``_poses_and_chords`` replaced: numba's ``np.interp``, six calls a pose."""
    n = arcs.shape[0]
    poses, chords = np.zeros((n, 3)), np.empty((n, 2))
    end = along[-1]
    for i in range(n):
        s = min(max(arcs[i], 0.0), end)
        before, after = max(s - base, 0.0), min(s + base, end)
        poses[i, 0], poses[i, 1] = np.interp(s, along, path[:, 0]), np.interp(s, along, path[:, 1])
        chords[i, 0] = np.interp(after, along, path[:, 0]) - np.interp(before, along, path[:, 0])
        chords[i, 1] = np.interp(after, along, path[:, 1]) - np.interp(before, along, path[:, 1])
    return poses, chords


def test_poses_and_chords_equal_numbas_np_interp_with_odd_values_too():
    rng = np.random.default_rng(8)
    for trial in range(300):
        k = int(rng.integers(1, 60))
        path = np.cumsum(rng.normal(0.0, float(rng.choice([1e-3, 0.3, 1e150])), (k, 2)), axis=0)
        path[rng.random(k) < 0.2] = path[0]
        if trial % 10 == 0:
            path[int(rng.integers(k))] = rng.choice([np.inf, -np.inf, np.nan])
        with np.errstate(invalid="ignore", over="ignore"):
            along = cumulative_length(path)
        end = float(along[-1]) if np.isfinite(along[-1]) and along[-1] < 1e300 else 10.0
        arcs = np.concatenate([rng.uniform(-1.0, 1.2 * max(end, 1.0), 30), along, [np.nan, np.inf]])
        if trial % 2:
            arcs = np.sort(arcs)
        got = _poses_and_chords(path, along, arcs, HEADING_BASE)
        expected = _poses_and_chords_with_np_interp(path, along, arcs, HEADING_BASE)
        for a, b in zip(got, expected, strict=True):
            assert a.tobytes() == b.tobytes()
