"""The ROS messages of a recording: one typestore (ROS 2 Humble plus ``lad_msgs/msg/Gaze``), the topics and
their types, and small constructors that stamp messages with simulation time.

Topics (DESIGN.md, REP 105 frames ``map -> odom -> base_link -> <scanner>``):

=================== ============================= ===================================================
topic               type                          content
=================== ============================= ===================================================
``/scan``           sensor_msgs/msg/LaserScan     merged 720-channel scan in base_link, inf/nan kept
``/odom``           nav_msgs/msg/Odometry         pose in odom, twist in base_link [m/s, rad/s]
``/tf``             tf2_msgs/msg/TFMessage        map -> odom (identity), odom -> base_link
``/tf_static``      tf2_msgs/msg/TFMessage        base_link -> each scanner (once, latched)
``/map``            nav_msgs/msg/OccupancyGrid    the course's grid (once, latched)
``/joy``            sensor_msgs/msg/Joy           driver's stick: axes [angular, linear] in [-1, 1],
                                                  buttons [help]
``/joy_assist``     sensor_msgs/msg/Joy           assistant's stick: axes [angular, linear] in [-1, 1]
``/joy_intended``   sensor_msgs/msg/Joy           driver's intended stick before the disability, axes [angular,
                                                  linear]: in simulation the optimal, goal-aware command (LUPI's
                                                  privileged signal); optional when importing
``/cmd_vel_driver`` geometry_msgs/msg/Twist       driver's stick as a velocity [m/s, rad/s]
``/cmd_vel_assist`` geometry_msgs/msg/Twist       assistant's stick as a velocity [m/s, rad/s]
``/cmd_vel``        geometry_msgs/msg/Twist       sent to the wheelchair, after arbitration and safety
``/plan``           nav_msgs/msg/Path             each global plan when it is made (map frame)
``/goal``           geometry_msgs/msg/PoseStamped the goal being driven to, when it changes
``/gaze``           lad_msgs/msg/Gaze             the driver's gaze yaw in base_link [rad]
=================== ============================= ===================================================

The sticks travel on ``/joy`` and ``/joy_assist`` because the dataset's inputs and target are joystick
deflections (what the :class:`~lad.agents.assistant.Assistant` protocol speaks); the ``Twist`` topics carry the
same commands in SI units through the wheelchair's joystick mapping, for ROS tools. Axis order follows
``teleop_twist_joy``'s defaults (axis 0 left/right, left positive; axis 1 forward).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

GAZE_TYPE = "lad_msgs/msg/Gaze"
GAZE_MSG = """\
# The driver's gaze direction, as a gaze tracker or the simulated driver reports it.
std_msgs/Header header
float64 yaw  # [rad] gaze yaw in the header's frame (base_link), counter-clockwise from straight ahead
"""

#: topic -> message type of everything a lad recording writes.
TOPICS: dict[str, str] = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/joy": "sensor_msgs/msg/Joy",
    "/joy_assist": "sensor_msgs/msg/Joy",
    "/joy_intended": "sensor_msgs/msg/Joy",
    "/cmd_vel_driver": "geometry_msgs/msg/Twist",
    "/cmd_vel_assist": "geometry_msgs/msg/Twist",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/plan": "nav_msgs/msg/Path",
    "/goal": "geometry_msgs/msg/PoseStamped",
    "/gaze": GAZE_TYPE,
}
LATCHED_TOPICS = ("/tf_static", "/map")

MAP_FRAME, ODOM_FRAME, BASE_FRAME = "map", "odom", "base_link"

_ZERO = QosTime(sec=0, nsec=0)
#: QoS of a latched topic (what ``ros2 bag play`` needs to deliver /map and /tf_static to late subscribers).
LATCHED_QOS = Qos(history=QosHistory.KEEP_LAST, depth=1, reliability=QosReliability.RELIABLE,
                  durability=QosDurability.TRANSIENT_LOCAL, deadline=_ZERO, lifespan=_ZERO,
                  liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_ZERO,
                  avoid_ros_namespace_conventions=False)


@cache
def typestore() -> Typestore:
    """ROS 2 Humble's message types plus ``lad_msgs/msg/Gaze`` (built once; treat as read-only)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(GAZE_MSG, GAZE_TYPE))
    return store


@cache
def message_definition(msgtype: str) -> tuple[str, str]:
    """``(definition in ros2msg format, RIHS01 hash)`` of a type of :func:`typestore`, what a bag embeds."""
    store = typestore()
    msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
    return msgdef, store.hash_rihs01(msgtype)


def seconds_to_ns(time: float) -> int:
    """Simulation time [s] to a bag timestamp [ns] (rounded, so 0.1 s is 100_000_000 ns exactly)."""
    return int(round(float(time) * 1e9))


class MessageFactory:
    """Builds the messages of a recording with the typestore's classes (one instance per writer)."""

    def __init__(self, store: Typestore | None = None):
        self.store = store or typestore()
        t = self.store.types
        self.Time, self.Header = t["builtin_interfaces/msg/Time"], t["std_msgs/msg/Header"]
        self.Vector3, self.Quaternion = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
        self.Point, self.Pose = t["geometry_msgs/msg/Point"], t["geometry_msgs/msg/Pose"]
        self.Twist, self.Transform = t["geometry_msgs/msg/Twist"], t["geometry_msgs/msg/Transform"]
        self.TransformStamped, self.TFMessage = t["geometry_msgs/msg/TransformStamped"], t["tf2_msgs/msg/TFMessage"]
        self.PoseStamped, self.Path = t["geometry_msgs/msg/PoseStamped"], t["nav_msgs/msg/Path"]
        self.LaserScan, self.Joy, self.Odometry = (t["sensor_msgs/msg/LaserScan"], t["sensor_msgs/msg/Joy"],
                                                   t["nav_msgs/msg/Odometry"])
        self.PoseWithCovariance = t["geometry_msgs/msg/PoseWithCovariance"]
        self.TwistWithCovariance = t["geometry_msgs/msg/TwistWithCovariance"]
        self.OccupancyGrid, self.MapMetaData = t["nav_msgs/msg/OccupancyGrid"], t["nav_msgs/msg/MapMetaData"]
        self.Gaze = t[GAZE_TYPE]
        self._covariance = np.zeros(36)

    def serialize(self, message, msgtype: str) -> bytes:
        """CDR bytes of ``message``."""
        return self.store.serialize_cdr(message, msgtype)

    def header(self, stamp_ns: int, frame: str):
        """``std_msgs/Header`` at ``stamp_ns`` [ns] in ``frame``."""
        return self.Header(stamp=self.Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000),
                           frame_id=frame)

    def pose(self, x: float, y: float, yaw: float):
        """``geometry_msgs/Pose`` of a planar pose [m, m, rad]."""
        return self.Pose(position=self.Point(x=float(x), y=float(y), z=0.0),
                         orientation=self.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))

    def transform(self, stamp_ns: int, parent: str, child: str, x: float, y: float, yaw: float):
        """``geometry_msgs/TransformStamped`` of ``child`` in ``parent``."""
        return self.TransformStamped(
            header=self.header(stamp_ns, parent), child_frame_id=child,
            transform=self.Transform(translation=self.Vector3(x=float(x), y=float(y), z=0.0),
                                     rotation=self.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                              w=math.cos(yaw / 2))))

    def twist(self, linear: float, angular: float):
        """``geometry_msgs/Twist`` [m/s, rad/s]."""
        return self.Twist(linear=self.Vector3(x=float(linear), y=0.0, z=0.0),
                          angular=self.Vector3(x=0.0, y=0.0, z=float(angular)))

    def odometry(self, stamp_ns: int, pose: np.ndarray, velocity: np.ndarray):
        """``nav_msgs/Odometry``: ``pose`` (3,) in odom, ``velocity`` (2,) [m/s, rad/s] in base_link."""
        return self.Odometry(header=self.header(stamp_ns, ODOM_FRAME), child_frame_id=BASE_FRAME,
                             pose=self.PoseWithCovariance(pose=self.pose(*pose), covariance=self._covariance),
                             twist=self.TwistWithCovariance(twist=self.twist(*velocity), covariance=self._covariance))

    def joy(self, stamp_ns: int, stick: np.ndarray, buttons: tuple[int, ...] = ()):
        """``sensor_msgs/Joy``: ``stick`` (2,) ``[linear, angular]`` in [-1, 1] as axes ``[angular, linear]``."""
        return self.Joy(header=self.header(stamp_ns, BASE_FRAME),
                        axes=np.array([stick[1], stick[0]], dtype=np.float32),
                        buttons=np.array(buttons, dtype=np.int32))


def yaw_of_quaternion(z: float, w: float, x: float = 0.0, y: float = 0.0) -> float:
    """Yaw [rad] of a quaternion (rotation about z, in (-pi, pi])."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
