"""A trace written as a bag reads back equal, within the dtype of each message field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lad.core.errors import BagError
from lad.data.bag_reader import bag_info, open_bag, read_demonstration
from lad.data.bag_writer import BagRecorder
from lad.data.messages import TOPICS, yaw_of_quaternion


def _messages(path, topic):
    with open_bag(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]


def test_bag_has_every_topic_with_its_type_and_one_message_per_tick(bags, trace):
    info = bag_info(bags[0])
    ticks = int(trace.lap_ticks(0).sum())
    assert info.storage == "mcap"
    assert {name: t.msgtype for name, t in info.topics.items()} == TOPICS
    for topic in ("/scan", "/odom", "/tf", "/joy", "/joy_assist", "/joy_intended", "/cmd_vel_driver",
                  "/cmd_vel_assist", "/cmd_vel", "/gaze"):
        assert info.topics[topic].count == ticks, topic
    assert info.topics["/map"].count == info.topics["/tf_static"].count == 1
    assert info.topics["/plan"].count == sum(p.wheelchair == 0 for p in trace.plans)
    assert info.custom["lad.course"] == "test" and info.custom["lad.complete"] == "true"
    assert info.custom["lad.driver"] == "driver-3"


def test_stamps_are_simulation_time(bags, trace):
    stamps = [t for t, _ in _messages(bags[0], "/scan")]
    ticks = np.flatnonzero(trace.lap_ticks(0))
    assert stamps == [round(t * 1e9) for t in trace.time[ticks]]
    header = _messages(bags[0], "/odom")[5][1].header.stamp
    assert header.sec * 10**9 + header.nanosec == stamps[5]


def test_signals_read_back_equal_within_dtype(bags, trace):
    ticks = np.flatnonzero(trace.lap_ticks(1))
    demo = read_demonstration(bags[1])
    a = trace.arrays
    np.testing.assert_array_equal(demo.scans[0].signal.values, a["scan"][ticks, 1])  # float32, inf/nan kept
    np.testing.assert_array_equal(demo.driver.values, a["executed"][ticks, 1].astype(np.float32))
    np.testing.assert_array_equal(demo.assistant.values, a["assistant"][ticks, 1, 0].astype(np.float32))
    np.testing.assert_array_equal(demo.intended.values, a["intended"][ticks, 1].astype(np.float32))
    np.testing.assert_array_equal(demo.help.values, a["help"][ticks, 1])
    np.testing.assert_array_equal(demo.gaze.values, a["gaze"][ticks, 1])  # float64
    assert np.isnan(demo.scans[0].signal.values).any() and np.isinf(demo.scans[0].signal.values).any()
    odom = [m for _, m in _messages(bags[1], "/odom")]
    poses = np.array([[m.pose.pose.position.x, m.pose.pose.position.y,
                       yaw_of_quaternion(m.pose.pose.orientation.z, m.pose.pose.orientation.w)] for m in odom])
    np.testing.assert_array_equal(poses[:, :2], a["pose"][ticks, 1, :2])
    yaw_error = (poses[:, 2] - a["pose"][ticks, 1, 2] + math.pi) % (2 * math.pi) - math.pi
    assert np.abs(yaw_error).max() < 1e-12
    sent = np.array([[m.linear.x, m.angular.z] for _, m in _messages(bags[1], "/cmd_vel")])
    np.testing.assert_array_equal(sent, a["command"][ticks, 1])


def test_static_frames_and_map(bags, spec, course):
    (_, tf_static), = _messages(bags[0], "/tf_static")
    mounts = {t.child_frame_id: (t.header.frame_id, t.transform.translation.x, t.transform.translation.y,
                                 yaw_of_quaternion(t.transform.rotation.z, t.transform.rotation.w))
              for t in tf_static.transforms}
    for s in spec.scanners:
        parent, x, y, yaw = mounts[s.name]
        assert parent == "base_link" and (x, y) == (s.x, s.y) and abs(yaw - s.yaw) < 1e-12
    (_, grid), = _messages(bags[0], "/map")
    assert (grid.info.height, grid.info.width) == course.grid.shape
    np.testing.assert_array_equal(grid.data.reshape(course.grid.shape), course.grid.occupancy)
    tf = _messages(bags[0], "/tf")[0][1]
    assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == [("map", "odom"), ("odom", "base_link")]


def test_an_interrupted_recording_is_closed_readable_and_marked_incomplete(tmp_path, spec, course, trace):
    path = tmp_path / "interrupted"
    with pytest.raises(KeyboardInterrupt), BagRecorder(path, spec=spec, course=course) as recorder:
        for k in range(5):
            a = {n: v[k, 0] for n, v in trace.arrays.items()}
            recorder.write_tick(trace.time[k], pose=a["pose"], velocity=a["velocity"], scan=a["scan"],
                                intended=a["intended"], executed=a["executed"], assistant=a["assistant"][0],
                                help=a["help"], command=a["command"], gaze=a["gaze"], goal=a["goal"])
        raise KeyboardInterrupt
    info = bag_info(path)
    assert info.custom["lad.complete"] == "false" and info.topics["/scan"].count == 5


def test_recording_over_an_existing_bag_is_refused(bags, spec):
    with pytest.raises(BagError, match="exists already"):
        BagRecorder(bags[0], spec=spec)


def test_a_plan_without_points_is_recorded_as_an_empty_path(tmp_path, spec, course, trace):
    path = tmp_path / "no-plan"
    with BagRecorder(path, spec=spec, course=course) as recorder:
        a = {n: v[0, 0] for n, v in trace.arrays.items()}
        recorder.write_tick(trace.time[0], pose=a["pose"], velocity=a["velocity"], scan=a["scan"],
                            intended=a["intended"], executed=a["executed"], assistant=a["assistant"][0], help=a["help"],
                            command=a["command"], gaze=a["gaze"], goal=a["goal"])
        recorder.write_plan(trace.time[0], np.asarray(None, dtype=np.float64))  # what a failed planner leaves
        recorder.write_plan(trace.time[0], np.array([[1.0, 2.0], [3.0, 4.0]]))
    plans = [m for _, m in _messages(path, "/plan")]
    assert [len(p.poses) for p in plans] == [0, 2]
    assert (plans[1].poses[1].pose.position.x, plans[1].poses[1].pose.position.y) == (3.0, 4.0)


def test_every_recorded_message_is_what_rosbags_serialises(bags):
    """The block serialiser's bytes re-serialise to themselves through rosbags (deserialise, serialize_cdr)."""
    from lad.data.messages import typestore

    store = typestore()
    seen = set()
    with open_bag(bags[0]) as reader:
        for connection, _, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            assert bytes(store.serialize_cdr(message, connection.msgtype)) == bytes(raw), connection.topic
            seen.add(connection.topic)
    assert seen == set(TOPICS)
