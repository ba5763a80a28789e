"""The fast CDR serialiser gives rosbags' bytes for every message type it writes, on random values."""

from __future__ import annotations

import numpy as np
import pytest

from lad.data import cdr
from lad.data.messages import MessageFactory

SEEDS = range(5)


@pytest.fixture(scope="module")
def m():
    return MessageFactory()


def _frame(rng) -> str:
    return "".join(rng.choice(list("abcdefgh_/"), size=int(rng.integers(0, 12))))


def _stamps(rng, n):
    return rng.integers(0, 2**31 * 10**9, size=n)


def _header(m, stamp, frame):
    return m.header(int(stamp), frame)


def _rosbags(m, message, msgtype) -> bytes:
    return bytes(m.serialize(message, msgtype))


def _split(rows, layout):
    data = rows.tobytes()
    return [data[i * layout.size:(i + 1) * layout.size] for i in range(len(rows))]


@pytest.mark.parametrize("seed", SEEDS)
def test_laser_scan(m, seed):
    rng = np.random.default_rng(seed)
    frame, n, n_int = _frame(rng), int(rng.integers(0, 40)), int(rng.integers(0, 3))
    layout = cdr.laser_scan_layout(frame, n, n_int)
    rows = layout.rows(4)
    stamps = _stamps(rng, 4)
    cdr.stamp_fields(rows, stamps)
    scalars = {k: rng.normal(size=4).astype(np.float32) for k in ("angle_min", "angle_max", "angle_increment",
                                                                   "time_increment", "scan_time", "range_min",
                                                                   "range_max")}
    ranges = rng.normal(size=(4, n)).astype(np.float32)
    ranges[ranges > 1] = np.inf
    intensities = rng.normal(size=(4, n_int)).astype(np.float32)
    for k, v in scalars.items():
        rows[k] = v
    rows["ranges"] = ranges
    if n_int:
        rows["intensities"] = intensities
    for i, data in enumerate(_split(rows, layout)):
        msg = m.LaserScan(header=_header(m, stamps[i], frame), **{k: float(v[i]) for k, v in scalars.items()},
                          ranges=ranges[i], intensities=intensities[i])
        assert data == _rosbags(m, msg, "sensor_msgs/msg/LaserScan")


@pytest.mark.parametrize("seed", SEEDS)
def test_odometry(m, seed):
    rng = np.random.default_rng(seed)
    frame, child = _frame(rng), _frame(rng)
    layout = cdr.odometry_layout(frame, child)
    rows = layout.rows(3)
    stamps = _stamps(rng, 3)
    cdr.stamp_fields(rows, stamps)
    values = {name: rng.normal(size=3) for name in layout.dtype.names if name not in ("sec", "nanosec")
              and not name.endswith("covariance")}
    cov = rng.normal(size=(2, 3, 36))
    for k, v in values.items():
        rows[k] = v
    rows["pose_covariance"], rows["twist_covariance"] = cov[0], cov[1]
    for i, data in enumerate(_split(rows, layout)):
        v = {k: float(x[i]) for k, x in values.items()}
        pose = m.Pose(position=m.Point(x=v["position_x"], y=v["position_y"], z=v["position_z"]),
                      orientation=m.Quaternion(x=v["orientation_x"], y=v["orientation_y"], z=v["orientation_z"],
                                               w=v["orientation_w"]))
        twist = m.Twist(linear=m.Vector3(x=v["linear_x"], y=v["linear_y"], z=v["linear_z"]),
                        angular=m.Vector3(x=v["angular_x"], y=v["angular_y"], z=v["angular_z"]))
        msg = m.Odometry(header=_header(m, stamps[i], frame), child_frame_id=child,
                         pose=m.PoseWithCovariance(pose=pose, covariance=cov[0, i]),
                         twist=m.TwistWithCovariance(twist=twist, covariance=cov[1, i]))
        assert data == _rosbags(m, msg, "nav_msgs/msg/Odometry")


@pytest.mark.parametrize("seed", SEEDS)
def test_tf_message(m, seed):
    rng = np.random.default_rng(seed)
    frames = [(_frame(rng), _frame(rng)) for _ in range(int(rng.integers(0, 4)))]
    layout = cdr.tf_layout(frames)
    rows = layout.rows(2)
    stamps = _stamps(rng, (2, len(frames)))
    values = rng.normal(size=(2, len(frames), 7))
    for t in range(len(frames)):
        cdr.stamp_fields(rows, stamps[:, t], f"t{t}_")
        for j, name in enumerate(["translation_x", "translation_y", "translation_z", "rotation_x", "rotation_y",
                                  "rotation_z", "rotation_w"]):
            rows[f"t{t}_{name}"] = values[:, t, j]
    for i, data in enumerate(_split(rows, layout)):
        transforms = [m.TransformStamped(
            header=_header(m, stamps[i, t], parent), child_frame_id=child,
            transform=m.Transform(translation=m.Vector3(x=values[i, t, 0], y=values[i, t, 1], z=values[i, t, 2]),
                                  rotation=m.Quaternion(x=values[i, t, 3], y=values[i, t, 4], z=values[i, t, 5],
                                                        w=values[i, t, 6])))
            for t, (parent, child) in enumerate(frames)]
        assert data == _rosbags(m, m.TFMessage(transforms=transforms), "tf2_msgs/msg/TFMessage")


@pytest.mark.parametrize("seed", SEEDS)
def test_joy(m, seed):
    rng = np.random.default_rng(seed)
    frame, n_axes, n_buttons = _frame(rng), int(rng.integers(0, 6)), int(rng.integers(0, 4))
    layout = cdr.joy_layout(frame, n_axes, n_buttons)
    rows = layout.rows(3)
    stamps = _stamps(rng, 3)
    cdr.stamp_fields(rows, stamps)
    axes = rng.uniform(-1, 1, size=(3, n_axes)).astype(np.float32)
    buttons = rng.integers(-5, 5, size=(3, n_buttons)).astype(np.int32)
    if n_axes:
        rows["axes"] = axes
    if n_buttons:
        rows["buttons"] = buttons
    for i, data in enumerate(_split(rows, layout)):
        msg = m.Joy(header=_header(m, stamps[i], frame), axes=axes[i], buttons=buttons[i])
        assert data == _rosbags(m, msg, "sensor_msgs/msg/Joy")


@pytest.mark.parametrize("seed", SEEDS)
def test_twist_and_gaze(m, seed):
    rng = np.random.default_rng(seed)
    twist_layout, frame = cdr.twist_layout(), _frame(rng)
    gaze_layout = cdr.gaze_layout(frame)
    rows, gaze = twist_layout.rows(3), gaze_layout.rows(3)
    v = rng.normal(size=(3, 6))
    for j, name in enumerate(["linear_x", "linear_y", "linear_z", "angular_x", "angular_y", "angular_z"]):
        rows[name] = v[:, j]
    stamps = _stamps(rng, 3)
    cdr.stamp_fields(gaze, stamps)
    gaze["yaw"] = v[:, 0]
    for i, (data, gdata) in enumerate(zip(_split(rows, twist_layout), _split(gaze, gaze_layout), strict=True)):
        msg = m.Twist(linear=m.Vector3(x=v[i, 0], y=v[i, 1], z=v[i, 2]),
                      angular=m.Vector3(x=v[i, 3], y=v[i, 4], z=v[i, 5]))
        assert data == _rosbags(m, msg, "geometry_msgs/msg/Twist")
        assert gdata == _rosbags(m, m.Gaze(header=_header(m, stamps[i], frame), yaw=float(v[i, 0])),
                                 "lad_msgs/msg/Gaze")


@pytest.mark.parametrize("seed", SEEDS)
def test_path(m, seed):
    rng = np.random.default_rng(seed)
    frame, xy, stamp = _frame(rng), rng.normal(size=(int(rng.integers(0, 30)), 2)), int(_stamps(rng, 1)[0])
    header = _header(m, stamp, frame)
    flat = m.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    poses = [m.PoseStamped(header=header, pose=m.Pose(position=m.Point(x=x, y=y, z=0.0), orientation=flat))
             for x, y in xy.tolist()]
    assert cdr.path_message(stamp, frame, xy) == _rosbags(m, m.Path(header=header, poses=poses), "nav_msgs/msg/Path")
