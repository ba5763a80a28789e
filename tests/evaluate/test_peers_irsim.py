"""IR-SIM, the peer of ``lad bench sim``, sees exactly our walls (skipped unless ``ir-sim`` is installed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("irsim")

from lad.core.geometry import polygon_segments, rectangle, solid_outline  # noqa: E402
from lad.evaluate.peers.irsim import (  # noqa: E402
    irsim_beam_angles,
    irsim_world_config,
    make_irsim_env,
    measure_irsim_steps_per_second,
    quick_indoor_scene,
    segment_chains,
)

ROOM = polygon_segments(rectangle(0.0, 0.0, 10.0, 10.0)[::-1])  # clockwise: free space inside


def reference_scan(segments: np.ndarray, pose: np.ndarray, angles: np.ndarray, range_max: float):
    """Exact first hit [m] of each beam against every segment (inf when nothing within ``range_max``)."""
    d = np.stack([np.cos(pose[2] + angles), np.sin(pose[2] + angles)], axis=1)[:, None, :]
    a, e = segments[None, :, 0:2], segments[None, :, 2:4] - segments[None, :, 0:2]
    w = a - pose[:2]
    den = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / den
        u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / den
    hit = (t > 0) & (u >= 0) & (u <= 1) & (t <= range_max)
    return np.where(hit, t, np.inf).min(axis=1)


def irsim_scan(segments, pose, tmp_path, beam_layout="lad"):
    env = make_irsim_env(segments, pose, str(tmp_path), beam_layout=beam_layout)
    try:
        scan = env.get_lidar_scan()  # IR-SIM scans once when it builds the scene
        return np.array(scan["ranges"], dtype=float), np.array(scan["valid"], dtype=bool), scan
    finally:
        env.end(ending_time=0.0)


def test_walls_become_polygons_and_linestrings_with_our_vertices():
    segments, pose = quick_indoor_scene()
    assert 190 <= len(segments) <= 220
    obstacles = irsim_world_config(segments, pose)["obstacle"]
    assert all(o["shape"]["name"] == "polygon" for o in obstacles)  # solid boxes stay solid
    assert sum(len(o["shape"]["vertices"]) for o in obstacles) == len(segments)
    room = irsim_world_config(ROOM, [3, 4, 0])["obstacle"]
    assert [o["shape"]["name"] for o in room] == ["linestring"]  # a ring around free space is not solid
    assert np.array_equal(np.array(room[0]["shape"]["vertices"])[:-1], ROOM[:, 0:2])


def test_segment_chains_keep_every_segment_once():
    segments, _ = quick_indoor_scene()
    chains = segment_chains(segments)
    assert all(closed and len(v) == 4 for v, closed in chains)
    rebuilt = np.vstack([polygon_segments(v) for v, _ in chains])
    assert sorted(map(tuple, rebuilt)) == sorted(map(tuple, segments))
    open_wall = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 1.0, 1.0]])
    [(vertices, closed)] = segment_chains(open_wall)
    assert not closed and np.array_equal(vertices, [[0, 0], [1, 0], [1, 1]])


def test_lad_beam_layout_is_our_full_circle_grid():
    angles = irsim_beam_angles(720, "lad")
    k = angles / (2 * math.pi / 720)
    assert np.allclose(k, np.round(k), atol=1e-9)
    assert sorted(np.round(k).astype(int) % 720) == list(range(720))
    irsim_angles = irsim_beam_angles(720, "irsim")
    assert irsim_angles[0] == pytest.approx(-math.pi) and irsim_angles[-1] == pytest.approx(math.pi)


def test_forward_beam_reads_the_wall_distance_in_a_square_room(tmp_path):
    pose = np.array([3.0, 4.0, 0.3])
    ranges, valid, scan = irsim_scan(ROOM, pose, tmp_path)
    assert scan["range_max"] == 10.0 and len(ranges) == 720 and valid.all()
    angles = irsim_beam_angles(720, "lad")
    forward = int(np.argmin(np.abs(angles)))
    assert angles[forward] == pytest.approx(0.0, abs=1e-12)
    assert ranges[forward] == pytest.approx((10.0 - 3.0) / math.cos(0.3), abs=1e-9)  # hits x = 10 at y = 6.2
    backward = int(np.argmin(np.abs(np.abs(angles) - math.pi)))
    assert ranges[backward] == pytest.approx(3.0 / math.cos(0.3), abs=1e-9)


@pytest.mark.parametrize("beam_layout", ["lad", "irsim"])
@pytest.mark.parametrize("pose", [None, (7.3, 2.2, 2.0), (12.5, 17.0, -2.5)])
def test_every_beam_matches_exact_casting_on_our_segments(tmp_path, beam_layout, pose):
    segments, start = quick_indoor_scene()
    pose = start if pose is None else np.array(pose)
    ranges, valid, _ = irsim_scan(segments, pose, tmp_path, beam_layout)
    expected = reference_scan(segments, pose, irsim_beam_angles(720, beam_layout), 10.0)
    hit = np.isfinite(expected)
    assert hit.sum() > 600  # the lidar does cast against the walls: finite readings all around
    assert np.array_equal(valid, hit)
    np.testing.assert_allclose(ranges[hit], expected[hit], atol=1e-9)
    assert np.all(ranges[~hit] == 10.0)  # IR-SIM reports a miss as range_max with valid = False


def test_measure_steps_a_moving_robot_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    segments, pose = quick_indoor_scene()
    result = measure_irsim_steps_per_second(segments, pose, n_steps=30, seconds=10.0)
    assert result["steps"] == 30 and result["steps_per_second"] > 0
    assert result["irsim_version"].startswith("2.")
    assert result["n_obstacles"] == 50 and result["n_segments"] == len(segments)
    assert not result["collided"] and result["distance"] > 0.5
    assert list(tmp_path.iterdir()) == []
    short = measure_irsim_steps_per_second(solid_outline(rectangle(4, 4, 5, 5)), [0, 0, 0], n_steps=10 ** 6,
                                           seconds=0.3)
    assert 0 < short["steps"] < 10 ** 6 and short["seconds"] >= 0.3
