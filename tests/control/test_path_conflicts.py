"""A plan's footprint conflicts: where the footprint, on the plan and facing along it, meets a wall."""

from __future__ import annotations

import math

import numpy as np
from conftest import ARTA, corridor, grid_of

from lad.control.maneuver import ManeuverPlanner
from lad.control.path_conflicts import first_conflict, poses_along_path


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
