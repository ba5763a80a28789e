"""Importing bags written by rosbags' own writers: a ROS 1 bag of another lab (other topic names, Joy axes, a
Twist assistant, three scanners merged through their transforms), a ROS 2 sqlite3 bag, and missing topics."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from lad.core.errors import BagError
from lad.data.bag_reader import bag_info, read_demonstration
from lad.data.dataset import LadDataset, build_dataset
from lad.data.demonstration import synchronise
from lad.data.topic_map import load_topic_map
from lad.sim.lidar import LidarRig

LAB_MAP = """\
course: lab-corridor
scans:
  - /lab/front_left/scan
  - /lab/front_right/scan
  - {{topic: /lab/rear/scan, frame: rear_laser}}
mounts:
  rear_laser: [{x}, {y}, {yaw}]
driver: {{topic: /lab/joystick, linear_axis: 0, angular_axis: 1}}
assistant: {{topic: /lab/assistant/cmd_vel, scale: {scale}}}
help: {{topic: /lab/joystick, button: 2}}
gaze: null
"""


def _stamp(store, ns):
    return store.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _lab_messages(store, trace, spec, course, ros1: bool):
    """(topic, msgtype, stamp, message) of a lab's recording of the trace's first lap."""
    t = store.types
    ticks = np.flatnonzero(trace.lap_ticks(0))
    rig = LidarRig.from_wheelchair(spec)
    raw = rig.raw_scans(course.segments, trace.pose[ticks, 0])
    extra = {"seq": 0} if ros1 else {}

    def header(ns, frame):
        return t["std_msgs/msg/Header"](**extra, stamp=_stamp(store, ns), frame_id=frame)

    out = []
    mounts = []
    for s in spec.scanners[:2]:  # front scanners from /tf_static; the rear one from the topic map
        q = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=np.sin(s.yaw / 2), w=np.cos(s.yaw / 2))
        mounts.append(t["geometry_msgs/msg/TransformStamped"](
            header=header(0, "base_link"), child_frame_id=s.name,
            transform=t["geometry_msgs/msg/Transform"](translation=t["geometry_msgs/msg/Vector3"](x=s.x, y=s.y, z=0.0),
                                                       rotation=q)))
    out.append(("/tf_static", "tf2_msgs/msg/TFMessage", 0, t["tf2_msgs/msg/TFMessage"](transforms=mounts)))
    for i, k in enumerate(ticks):
        ns = int(round(trace.time[k] * 1e9))
        for s, scans in zip(spec.scanners, raw, strict=True):
            frame = "rear_laser" if s.name == "rear" else s.name
            late = ns + 3_000_000  # scans arrive 3 ms after the tick
            out.append((f"/lab/{s.name}/scan", "sensor_msgs/msg/LaserScan", late, t["sensor_msgs/msg/LaserScan"](
                header=header(late, frame), angle_min=s.angle_min,
                angle_max=s.angle_min + s.angle_increment * (s.n_beams - 1), angle_increment=s.angle_increment,
                time_increment=0.0, scan_time=0.1, range_min=s.range_min, range_max=s.range_max,
                ranges=scans[i].astype(np.float32), intensities=np.zeros(0, np.float32))))
        stick = trace.executed[k, 0]
        out.append(("/lab/joystick", "sensor_msgs/msg/Joy", ns, t["sensor_msgs/msg/Joy"](
            header=header(ns, ""), axes=np.array([stick[0], stick[1], 0.0], np.float32),
            buttons=np.array([0, 0, int(trace.help[k, 0])], np.int32))))
        twist = t["geometry_msgs/msg/Twist"](linear=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                             angular=t["geometry_msgs/msg/Vector3"](
                                                 x=0.0, y=0.0, z=float(trace.assistant[k, 0, 0]) * 0.8))
        out.append(("/lab/assistant/cmd_vel", "geometry_msgs/msg/Twist", ns, twist))
    return out


def _topic_map(tmp_path, spec):
    rear = spec.scanners[2]
    path = tmp_path / "lab-map.yaml"
    path.write_text(LAB_MAP.format(x=rear.x, y=rear.y, yaw=repr(rear.yaw), scale=1 / 0.8))
    return load_topic_map(path)


@pytest.fixture(scope="module")
def ros1_bag(trace, spec, course, tmp_path_factory):
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    path = tmp_path_factory.mktemp("ros1") / "lab.bag"
    with Writer1(path) as writer:
        connections = {}
        for topic, msgtype, ns, message in _lab_messages(store, trace, spec, course, ros1=True):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], ns, store.serialize_ros1(message, msgtype))
    return path


def test_a_ros1_bag_with_other_topic_names_imports_through_a_topic_map(ros1_bag, tmp_path, trace, spec, course):
    demo = read_demonstration(ros1_bag, _topic_map(tmp_path, spec))
    assert demo.course == "lab-corridor" and demo.gaze is None and len(demo.scans) == 3
    frames = synchronise(demo)
    ticks = np.flatnonzero(trace.lap_ticks(0))
    assert len(frames) == len(ticks)
    np.testing.assert_array_equal(frames.driver, trace.executed[ticks, 0].astype(np.float32))
    np.testing.assert_array_equal(frames.help, trace.help[ticks, 0])
    np.testing.assert_allclose(frames.assistant, trace.assistant[ticks, 0, 0], atol=1e-6)
    # Merged through the transforms, the three scans are the simulator's own merged scan.
    expected = LidarRig.from_wheelchair(spec).scan(course.segments, trace.pose[ticks, 0])
    # Readings travel as float32, so a hit within float32 rounding of a channel boundary may change channel.
    kind = lambda scan: np.where(np.isnan(scan), 0, np.where(np.isinf(scan), 1, 2))  # noqa: E731
    assert (kind(frames.scan) == kind(expected)).mean() > 0.995
    close = np.isfinite(expected) & np.isfinite(frames.scan)
    error = np.abs(frames.scan[close] - expected[close])
    assert np.mean(error < 1e-5) > 0.995
    assert demo.range_max == 30.0


def test_merging_recorded_scans_is_the_simulators_merge(trace, spec, course):
    from lad.data.scan_merge import merge_scans

    rig = LidarRig.from_wheelchair(spec)
    poses = trace.pose[:60, 0]
    merged, raw = rig.scan_and_raw(course.segments, poses)
    ours = merge_scans(raw, spec.scanners)
    np.testing.assert_array_equal(ours, merged.astype(np.float32))


def test_the_imported_bag_builds_a_dataset(ros1_bag, tmp_path, spec):
    from lad.data.dataset import SplitRule

    root = build_dataset([read_demonstration(ros1_bag, _topic_map(tmp_path, spec))], tmp_path / "ds",
                         splits=SplitRule(train=("lab-corridor",)))
    ds = LadDataset(root)
    assert "observation.gaze" not in ds.info["features"] and ds.info["splits"] == {"train": "0:1"}


def test_a_ros2_sqlite3_bag_imports_with_the_default_topic_map(tmp_path, bags, trace):
    # Re-write lad's own bag with rosbags' sqlite3 storage plugin.
    from lad.data.bag_reader import open_bag

    target = tmp_path / "sqlite"
    with open_bag(bags[0]) as reader, Writer2(target, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connections = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=reader.typestore)
                       for c in reader.connections}
        writer.set_custom_data("lad.course", "test")
        for c, ns, raw in reader.messages():
            writer.write(connections[c.id], ns, raw)
    assert bag_info(target).storage == "sqlite3"
    a, b = synchronise(read_demonstration(target)), synchronise(read_demonstration(bags[0]))
    np.testing.assert_array_equal(a.scan, b.scan)
    np.testing.assert_array_equal(a.assistant, b.assistant)


def test_missing_topics_are_an_error_that_lists_what_the_bag_has(ros1_bag):
    with pytest.raises(BagError) as error:
        read_demonstration(ros1_bag)
    message = str(error.value)
    assert str(ros1_bag) in message and "missing topic(s) /scan, /joy, /joy_assist" in message
    assert "/lab/joystick (sensor_msgs/msg/Joy" in message and "topic map" in message


def test_a_bag_that_does_not_exist_is_named(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        bag_info(tmp_path / "nowhere.bag")


def _lab_map(tmp_path, spec, **changes) -> str:
    rear = spec.scanners[2]
    text = LAB_MAP.format(x=rear.x, y=rear.y, yaw=repr(rear.yaw), scale=1 / 0.8)
    for key, value in changes.items():
        text = "\n".join(f"{key}: {value}" if line.startswith(f"{key}:") else line for line in text.splitlines())
    path = tmp_path / "lab-map.yaml"
    path.write_text(text + "\n")
    return str(path)


def test_a_scale_that_is_not_a_number_names_the_field(ros1_bag, tmp_path, spec, capsys):
    from lad.apps.cli import main
    from lad.core.errors import InputError

    path = _lab_map(tmp_path, spec, assistant="{topic: /lab/assistant/cmd_vel, scale: fast}")
    with pytest.raises(InputError, match=r"assistant\.scale = 'fast'"):
        load_topic_map(path)
    assert main(["dataset", "build", str(ros1_bag), "--topic-map", path, "--out", str(tmp_path / "ds")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "assistant.scale" in err[0]


def test_a_wrong_scale_is_refused_with_the_count_and_the_largest_value(ros1_bag, tmp_path, trace, spec):
    path = _lab_map(tmp_path, spec, assistant="{topic: /lab/assistant/cmd_vel, scale: 5.0}")
    ticks = np.flatnonzero(trace.lap_ticks(0))
    values = np.abs(trace.assistant[ticks, 0, 0].astype(np.float32) * np.float32(0.8)) * 5.0
    assert (values > 1.001).any()
    with pytest.raises(BagError) as caught:
        read_demonstration(ros1_bag, load_topic_map(path))
    message = str(caught.value)
    assert f"{int((values > 1.001).sum())} of {len(ticks)} samples leave the stick range [-1, 1]" in message
    assert f"largest |value| {values.max():.3g}" in message and "assistant.scale" in message


def test_a_driver_only_teleop_bag_imports_in_one_command(ros1_bag, tmp_path, spec, capsys):
    from lad.apps.cli import main

    path = _lab_map(tmp_path, spec, assistant="null", help="null")
    ds = tmp_path / "ds"
    assert main(["dataset", "build", str(ros1_bag), "--topic-map", path, "--out", str(ds), "--window", "5"]) == 0
    shown = capsys.readouterr().out
    assert "driver-only" in shown and "not for training an assistant" in shown
    assert "lab-corridor is not a built-in course" in shown and "training split" in shown
    data = LadDataset(ds)
    assert not data.has_action and "action" not in data.info["features"]
    assert data.info["lad"]["assistant"] is False
    assert data.column("observation.driver").shape[1] == 2 and not data.column("help").any()
    assert main(["train", str(ds), "--model", "glad", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "action" in err[0]
