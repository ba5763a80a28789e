"""The ROS 1 wrappers of the three nodes: subscribe, turn messages into plain values, call the rospy-free
cores (:mod:`.assist_core`, :mod:`.sim_core`, :mod:`.driver_core`), publish what they return.

Nothing here decides anything; a ROS 2 wrapper would be this file again with rclpy's calls.

Every node handles SIGINT and SIGTERM itself (``disable_signals=True``): on either, ``lad ros assist`` publishes
a zero command a few times, waits for it to leave, then shuts down, so a stopped node leaves no moving command
behind. Publishers are not latched (only ``/map`` and ``/tf_static`` are), so a subscriber that connects later
never receives an old moving command.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from lad.apps.ros.rosenv import import_rospy
from lad.apps.ros.scans import LaserScanValues
from lad.core.errors import LadError
from lad.data.messages import BASE_FRAME, MAP_FRAME, ODOM_FRAME, yaw_of_quaternion

FAILSAFE_PERIOD = 0.02  # [s] how often the assist node's wall-clock timer looks for stale inputs


class _Ros:
    """rospy and the message classes, imported once a node starts (rospy lives outside the venv)."""

    def __init__(self) -> None:
        self.rospy = import_rospy()
        from geometry_msgs.msg import PoseStamped, TransformStamped, Twist
        from nav_msgs.msg import OccupancyGrid, Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Joy, LaserScan
        from std_msgs.msg import String
        from tf2_msgs.msg import TFMessage

        self.Twist, self.TransformStamped, self.PoseStamped = Twist, TransformStamped, PoseStamped
        self.OccupancyGrid, self.Odometry, self.Clock = OccupancyGrid, Odometry, Clock
        self.Joy, self.LaserScan, self.String, self.TFMessage = Joy, LaserScan, String, TFMessage


def _stop_on_signals(stop: threading.Event) -> None:
    def handler(signum, frame):  # noqa: ARG001 - signal's signature
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def _init_node(ros: _Ros, name: str) -> None:
    try:
        ros.rospy.init_node(name, anonymous=False, disable_signals=True)
    except Exception as error:  # rospy raises ROSInitException, socket errors...
        raise LadError(f"cannot start the ROS node {name!r}: {error} (is roscore running at ROS_MASTER_URI?)") \
            from None


def scan_values(msg) -> LaserScanValues:
    """A ``sensor_msgs/LaserScan`` as :class:`LaserScanValues`."""
    return LaserScanValues(msg.header.frame_id, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max,
                           np.asarray(msg.ranges, dtype=np.float32), msg.header.stamp.to_sec())


def transforms_of(msg) -> list[tuple[str, str, float, float, float]]:
    """A ``tf2_msgs/TFMessage`` as ``(parent, child, x, y, yaw)`` tuples."""
    out = []
    for t in msg.transforms:
        q = t.transform.rotation
        out.append((t.header.frame_id, t.child_frame_id, t.transform.translation.x, t.transform.translation.y,
                    yaw_of_quaternion(q.z, q.w, q.x, q.y)))
    return out


def odom_values(msg) -> tuple[np.ndarray, np.ndarray]:
    """``(pose [x, y, yaw], velocity [linear, angular])`` of a ``nav_msgs/Odometry``."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return (np.array([p.x, p.y, yaw_of_quaternion(q.z, q.w, q.x, q.y)]),
            np.array([msg.twist.twist.linear.x, msg.twist.twist.angular.z]))


def _twist(ros: _Ros, command) -> object:
    msg = ros.Twist()
    msg.linear.x, msg.angular.z = float(command[0]), float(command[1])
    return msg


def _joy(ros: _Ros, stamp, stick, buttons=()) -> object:
    """A Joy with axes ``[angular, linear]`` (as lad's bags and ``teleop_twist_joy``)."""
    msg = ros.Joy()
    msg.header.stamp, msg.header.frame_id = stamp, BASE_FRAME
    msg.axes = [float(stick[1]), float(stick[0])]
    msg.buttons = [int(b) for b in buttons]
    return msg


def _transform(ros: _Ros, stamp, parent: str, child: str, x: float, y: float, yaw: float):
    t = ros.TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.translation.x, t.transform.translation.y = float(x), float(y)
    t.transform.rotation.z, t.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return t


def _log(text: str) -> None:
    print(text, flush=True)


_warned: dict[str, float] = {}


def _warn(text: str, every: float = 5.0) -> None:
    """``text`` on stderr, at most once every ``every`` seconds for the same first 60 characters."""
    now = time.monotonic()
    if now - _warned.get(text[:60], -math.inf) >= every:
        _warned[text[:60]] = now
        print(text, file=sys.stderr, flush=True)


# -- lad ros assist ---------------------------------------------------------------------------------------
def run_assist(make_core: Callable[[], object], *, name: str = "lad_assist") -> None:
    """Run ``lad ros assist`` until SIGINT/SIGTERM. ``make_core`` builds the :class:`AssistCore` (after the
    node has started, so that ROS params can be read by it through :func:`ros_param_overrides`)."""
    ros = _Ros()
    rospy = ros.rospy
    stop, stopping = threading.Event(), threading.Event()
    _stop_on_signals(stop)
    _init_node(ros, name)
    core = make_core()
    cfg, tm = core.config, core.topic_map
    lock = threading.Lock()
    cmd_pub = rospy.Publisher(cfg.cmd_vel, ros.Twist, queue_size=1, tcp_nodelay=True)
    joy_pub = rospy.Publisher(cfg.assistant_joy, ros.Joy, queue_size=1, tcp_nodelay=True)
    assist_pub = rospy.Publisher(cfg.assistant_cmd_vel, ros.Twist, queue_size=1, tcp_nodelay=True)
    status_pub = rospy.Publisher(cfg.status, ros.String, queue_size=5)
    errors = {"input": 0}

    def publish(out, stamp) -> None:
        if out is None:
            return
        cmd_pub.publish(_twist(ros, out.command))
        joy_pub.publish(_joy(ros, stamp, out.assistant))
        assist_pub.publish(_twist(ros, core.spec.joystick_to_twist(out.assistant[None])[0]))
        status_pub.publish(ros.String(data=json.dumps({**out.status, "input_errors": errors["input"]})))

    def guarded(handler):
        def callback(msg, *args):
            try:
                handler(msg, *args)
            except LadError as error:  # a malformed message: refused, counted, reported; never a crash
                errors["input"] += 1
                _warn(f"lad ros assist: refused a message: {error}")
            except Exception as error:  # a bug must not pass silently inside rospy's thread
                errors["input"] += 1
                _warn(f"lad ros assist: {type(error).__name__}: {error}")
        return callback

    def on_scan(msg, topic):
        now = time.monotonic()
        with lock:
            if stopping.is_set():
                return
            out = core.on_scan(topic, scan_values(msg), now)
            if out is not None:
                publish(out, msg.header.stamp)

    def on_joy(msg, role):
        with lock:
            core.on_joy(msg.axes, msg.buttons, time.monotonic(), role=role)

    def on_help(msg):
        with lock:
            core.on_help(bool(len(msg.buttons) > tm.help.button and msg.buttons[tm.help.button]), time.monotonic())

    def on_odom(msg):
        pose, velocity = odom_values(msg)
        with lock:
            core.on_odom(pose, velocity, time.monotonic())

    def on_tf(msg):
        with lock:
            core.on_transforms(transforms_of(msg))

    subscribers = [rospy.Subscriber(s.topic, ros.LaserScan, guarded(on_scan), s.topic, queue_size=1,
                                    tcp_nodelay=True) for s in tm.scans]
    subscribers.append(rospy.Subscriber(tm.driver.topic, ros.Joy, guarded(on_joy), "driver", queue_size=1,
                                        tcp_nodelay=True))
    if tm.help is not None and tm.help.topic != tm.driver.topic:
        subscribers.append(rospy.Subscriber(tm.help.topic, ros.Joy, guarded(on_help), queue_size=1))
    if tm.intended is not None and core.assistant is not None and getattr(core.assistant, "name", "") == "simulated":
        subscribers.append(rospy.Subscriber(tm.intended.topic, ros.Joy, guarded(on_joy), "intended", queue_size=1,
                                            tcp_nodelay=True))
    subscribers.append(rospy.Subscriber(cfg.odom, ros.Odometry, guarded(on_odom), queue_size=1, tcp_nodelay=True))
    subscribers += [rospy.Subscriber(t, ros.TFMessage, guarded(on_tf), queue_size=10) for t in ("/tf_static",)]
    _log(f"lad ros assist: {core.spec.name}, assistant {cfg.assistant}, scans {', '.join(s.topic for s in tm.scans)}"
         f", joy {tm.driver.topic} -> {cfg.cmd_vel} (rate {cfg.rate:g} Hz, stale after {cfg.stale_after:g} s, "
         f"safety {cfg.safety}, {cfg.arbitration})")
    try:
        while not stop.is_set() and not rospy.is_shutdown():
            with lock:
                out = core.check(time.monotonic())
                if out is not None:
                    publish(out, rospy.Time.now())
            stop.wait(FAILSAFE_PERIOD)
    finally:
        with lock:
            stopping.set()  # no tick publishes after this (a scan may be arriving while the node stops)
        for sub in subscribers:
            sub.unregister()
        out = core.stop()
        for _ in range(3):  # not latched: said a few times, for each subscriber to receive it
            cmd_pub.publish(_twist(ros, out.command))
            time.sleep(0.01)
        publish(out, rospy.Time.now())
        time.sleep(0.1)  # the publishers' threads send it before the sockets close
        rospy.signal_shutdown("lad ros assist stopped")
        _log(f"lad ros assist: stopped after {core.ticks} ticks; zero command sent; "
             f"{core.stale_stops} failsafe stops, {core.model_failures} model failures")


def ros_param_overrides(keys) -> dict:
    """The node's private ROS params among ``keys`` (``~rate``, ``~assistant``, ...)."""
    rospy = import_rospy()
    return {k: rospy.get_param("~" + k) for k in keys if rospy.has_param("~" + k)}


# -- lad ros sim ------------------------------------------------------------------------------------------
def set_use_sim_time(value: bool, master_uri: str | None = None) -> None:
    """Set ``/use_sim_time`` on the master (``ROS_MASTER_URI`` unless given) before any node of the run starts
    (nodes read it once, when they start)."""
    import_rospy()
    import rosgraph

    uri = master_uri or rosgraph.get_master_uri()
    try:
        rosgraph.Master("/lad_ros_sim", master_uri=uri).setParam("/use_sim_time", bool(value))
    except Exception as error:
        raise LadError(f"cannot reach the ROS master at {uri} ({error}): start roscore first") from None


def run_sim(core, *, use_sim_time: bool = True, log: Path | None = None, max_time: float | None = None,
            name: str = "lad_sim") -> None:
    """Run ``lad ros sim``: the robot's topics each tick, paced to the wall clock, until SIGINT/SIGTERM or
    ``max_time`` [s] of simulation. ``log``: a JSON-lines file of every tick and every command received
    (wall times [s, monotonic], for ``lad bench ros``)."""
    ros = _Ros()
    rospy = ros.rospy
    stop = threading.Event()
    _stop_on_signals(stop)
    set_use_sim_time(use_sim_time)
    _init_node(ros, name)
    lock = threading.Lock()
    logfile = None if log is None else open(log, "w", encoding="utf-8", buffering=1)  # noqa: SIM115 - line-buffered
    last_scan_wall = [-math.inf, True]  # when the last scans went out, and whether a command answered them

    def write(record: dict) -> None:
        if logfile is not None and not logfile.closed:
            logfile.write(json.dumps(record) + "\n")

    def on_cmd(msg):
        now = time.monotonic()
        with lock:
            try:
                core.on_cmd_vel(msg.linear.x, msg.angular.z, now)
            except LadError as error:
                _warn(f"lad ros sim: refused a command: {error}")
                return
            record = {"event": "cmd", "wall": now, "cmd": [msg.linear.x, msg.angular.z]}
            if not last_scan_wall[1]:
                record["latency"] = now - last_scan_wall[0]
                last_scan_wall[1] = True
            write(record)

    clock_pub = rospy.Publisher("/clock", ros.Clock, queue_size=1)
    tf_pub = rospy.Publisher("/tf", ros.TFMessage, queue_size=5)
    static_pub = rospy.Publisher("/tf_static", ros.TFMessage, queue_size=1, latch=True)
    map_pub = rospy.Publisher("/map", ros.OccupancyGrid, queue_size=1, latch=True)
    odom_pub = rospy.Publisher("/odom", ros.Odometry, queue_size=5, tcp_nodelay=True)
    scan_pubs = {s.name: rospy.Publisher(f"/{s.name}/scan", ros.LaserScan, queue_size=1, tcp_nodelay=True)
                 for s in core.spec.scanners}
    rospy.Subscriber("/cmd_vel", ros.Twist, on_cmd, queue_size=1, tcp_nodelay=True)
    zero = rospy.Time(0, 0) if not use_sim_time else rospy.Time.from_sec(0.0)
    static = ros.TFMessage(transforms=[_transform(ros, zero, BASE_FRAME, s.name, s.x, s.y, s.yaw)
                                       for s in core.spec.scanners])
    static_pub.publish(static)
    map_pub.publish(_occupancy(ros, core.course, zero))

    def stamp_of(t: float):
        return rospy.Time.from_sec(t) if use_sim_time else rospy.Time.now()

    def publish(tick) -> None:
        stamp = stamp_of(tick.time)
        if use_sim_time:
            clock_pub.publish(ros.Clock(clock=stamp))
        x, y, yaw = (float(v) for v in tick.pose)
        tf_pub.publish(ros.TFMessage(transforms=[_transform(ros, stamp, MAP_FRAME, ODOM_FRAME, 0, 0, 0),
                                                 _transform(ros, stamp, ODOM_FRAME, BASE_FRAME, x, y, yaw)]))
        odom = ros.Odometry()
        odom.header.stamp, odom.header.frame_id, odom.child_frame_id = stamp, ODOM_FRAME, BASE_FRAME
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = float(tick.velocity[0]), float(tick.velocity[1])
        odom_pub.publish(odom)
        with lock:
            last_scan_wall[:] = [time.monotonic(), False]
        for scanner, ranges in tick.scans:
            msg = ros.LaserScan()
            msg.header.stamp, msg.header.frame_id = stamp, scanner.name
            msg.angle_min = scanner.angle_min
            msg.angle_increment = scanner.angle_increment
            msg.angle_max = scanner.angle_min + (scanner.n_beams - 1) * scanner.angle_increment
            msg.scan_time, msg.time_increment = core.dt, 0.0
            msg.range_min, msg.range_max = scanner.range_min, scanner.range_max
            msg.ranges = ranges.tolist()
            scan_pubs[scanner.name].publish(msg)

    time.sleep(0.5)  # subscribers of a node started just before connect (rospy needs a moment)
    if use_sim_time:
        clock_pub.publish(ros.Clock(clock=stamp_of(0.0)))
    _log(f"lad ros sim: {core.course.name}, {core.spec.name}, scans "
         f"{', '.join(f'/{s.name}/scan' for s in core.spec.scanners)}; ready")
    period, start = core.dt, time.monotonic()
    k = 0
    try:
        publish(core.initial())
        while not stop.is_set() and not rospy.is_shutdown():
            k += 1
            deadline = start + k * period
            delay = deadline - time.monotonic()
            if delay > 0 and stop.wait(delay):
                break
            if time.monotonic() - deadline > 1.0:  # a long stall: restart the schedule, no burst of ticks
                start, k = time.monotonic(), 0
            now = time.monotonic()
            with lock:
                tick = core.step(now)
                arrival = core.command_arrival
            publish(tick)
            with lock:
                write({"event": "tick", "wall": now, "time": tick.time,
                       "pose": [round(float(v), 4) for v in tick.pose],
                       "velocity": [round(float(v), 4) for v in tick.velocity], "command": tick.command.tolist(),
                       "command_age": None if not math.isfinite(arrival) else now - arrival,
                       "contact": tick.contact})
            if max_time is not None and tick.time >= max_time:
                break
    finally:
        if logfile is not None:
            with lock:
                logfile.close()
        rospy.signal_shutdown("lad ros sim stopped")
        _log("lad ros sim: stopped")


def _occupancy(ros: _Ros, course, stamp):
    grid = course.grid
    h, w = grid.occupancy.shape
    msg = ros.OccupancyGrid()
    msg.header.stamp, msg.header.frame_id = stamp, MAP_FRAME
    msg.info.map_load_time, msg.info.resolution, msg.info.width, msg.info.height = stamp, grid.resolution, w, h
    msg.info.origin.position.x, msg.info.origin.position.y = grid.origin.x, grid.origin.y
    msg.info.origin.orientation.z = math.sin(grid.origin.yaw / 2)
    msg.info.origin.orientation.w = math.cos(grid.origin.yaw / 2)
    msg.data = np.ascontiguousarray(grid.occupancy, dtype=np.int8).ravel().tolist()
    return msg


# -- lad ros driver ---------------------------------------------------------------------------------------
def run_driver(core, topic_map, *, name: str = "lad_driver") -> None:
    """Run ``lad ros driver`` until SIGINT/SIGTERM: each complete set of scans, one tick of the simulated
    driver; publishes the driver's Joy (axes ``[angular, linear]``, buttons ``[help]``), ``/joy_intended`` and
    ``/goal``. Prints ``reached goal N`` and ``track done`` as they happen."""
    from lad.apps.ros.scans import ScanSet

    ros = _Ros()
    rospy = ros.rospy
    stop = threading.Event()
    _stop_on_signals(stop)
    _init_node(ros, name)
    scans = ScanSet(topic_map.scans, topic_map.mounts)
    lock = threading.Lock()
    odom: list = []  # [pose, velocity] once the first Odometry arrived
    joy_pub = rospy.Publisher(topic_map.driver.topic, ros.Joy, queue_size=1, tcp_nodelay=True)
    intended_topic = topic_map.intended.topic if topic_map.intended is not None else "/joy_intended"
    intended_pub = rospy.Publisher(intended_topic, ros.Joy, queue_size=1, tcp_nodelay=True)
    goal_pub = rospy.Publisher("/goal", ros.PoseStamped, queue_size=1, latch=True)
    last_goal = [None]

    def publish_goal(goal: int, stamp) -> None:
        if goal == last_goal[0] or goal == 0:
            return
        last_goal[0] = goal
        g = core.course.goals[goal]
        msg = ros.PoseStamped()
        msg.header.stamp, msg.header.frame_id = stamp, MAP_FRAME
        msg.pose.position.x, msg.pose.position.y = g.x, g.y
        msg.pose.orientation.z, msg.pose.orientation.w = math.sin(g.yaw / 2), math.cos(g.yaw / 2)
        goal_pub.publish(msg)

    def on_scan(msg, topic):
        with lock:
            merged = scans.add(topic, scan_values(msg), time.monotonic())
            if merged is None or not odom:  # the driver needs to know where the chair is
                return
            was_done = core.track_done
            try:
                out = core.step(msg.header.stamp.to_sec(), odom[0], odom[1], merged)
            except Exception as error:  # the tick is skipped (no Joy: the assistant's failsafe stops the chair)
                _warn(f"lad ros driver: a tick failed: {type(error).__name__}: {error}")
                return
        stamp = msg.header.stamp
        help_button = 1 if out.help else 0
        joy_pub.publish(_joy(ros, stamp, out.executed, [help_button]))
        intended_pub.publish(_joy(ros, stamp, out.intended))
        publish_goal(out.goal, stamp)
        if out.reached is not None:
            _log(f"lad ros driver: reached goal {out.reached} at {stamp.to_sec():.1f} s")
        if core.track_done and not was_done:
            _log(f"lad ros driver: track done at {stamp.to_sec():.1f} s")

    def on_odom(msg):
        pose, velocity = odom_values(msg)
        with lock:
            odom[:] = [pose, velocity]

    def on_tf(msg):
        with lock:
            scans.add_transforms(transforms_of(msg))

    for s in topic_map.scans:
        rospy.Subscriber(s.topic, ros.LaserScan, on_scan, s.topic, queue_size=1, tcp_nodelay=True)
    rospy.Subscriber("/odom", ros.Odometry, on_odom, queue_size=1, tcp_nodelay=True)
    rospy.Subscriber("/tf_static", ros.TFMessage, on_tf, queue_size=10)
    _log(f"lad ros driver: {core.course.name}, track {list(core.track)}, "
         f"{'optimal' if core.disability is None else 'disability ' + core.disability.name} -> "
         f"{topic_map.driver.topic}")
    try:
        while not stop.is_set() and not rospy.is_shutdown():
            stop.wait(0.1)
    finally:
        rospy.signal_shutdown("lad ros driver stopped")
        _log("lad ros driver: stopped")
    sys.stdout.flush()
