"""The live view: a drive's topics streamed to Foxglove (or Lichtblick) over the Foxglove WebSocket protocol.

:class:`LiveView` is a :class:`~lad.triad.lap.TriadLap` sink (``lad drive --live PORT``, ``lad serve
--foxglove PORT``). Each tick it publishes one wheelchair's topics with the names and types of lad's bags
(:data:`lad.data.messages.TOPICS`), CDR-encoded with ``ros2msg`` schemas — the bag's own bytes, so Foxglove's
ROS panels (3D, Map, Plot, Raw Messages) read them as they read a bag: ``/scan``, ``/map`` and ``/tf_static``
(sent again to every new subscriber, as latched topics are), ``/odom``, ``/tf``, ``/plan``, the sticks
(``/joy``, ``/joy_assist``, ``/joy_intended``, ``/cmd_vel*``), ``/gaze`` and ``/goal``.

Stamps (header and log time) are the wall clock at the start of the view plus the simulated time, so Foxglove's
timeline runs with the drive. The server binds 127.0.0.1 unless given another host, as ``lad serve`` does;
clients speak the subprotocol ``foxglove.sdk.v1``.

Open it: Foxglove (app or https://app.foxglove.dev) or Lichtblick → *Open connection* → *Foxglove WebSocket*
→ ``ws://127.0.0.1:PORT``.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np

from lad.data import cdr
from lad.data.bag_writer import N_CHANNELS, scan_range_limits
from lad.data.messages import BASE_FRAME, MAP_FRAME, ODOM_FRAME, TOPICS, MessageFactory, message_definition

LATCHED = ("/tf_static", "/map")
SUBPROTOCOL = "foxglove.sdk.v1"


class _Listener:
    """Notes which latched topics someone subscribed to, to send them again at the next tick."""

    def __init__(self, view: LiveView):
        self.view = view

    def on_subscribe(self, client, channel) -> None:  # noqa: ARG002 - the protocol's signature
        if channel.topic in LATCHED:
            with self.view._lock:
                self.view._resend.add(channel.topic)


class LiveView:
    """A Foxglove WebSocket server streaming wheelchair ``wheelchair``'s ticks of a drive.

    Args:
        course: the course (``/map``, goal poses on ``/goal``).
        spec: the wheelchair (scanner mounts on ``/tf_static``, the joystick mapping for ``/cmd_vel_*``).
        port: the TCP port (0: a free one; :attr:`port` says which).
        host: the address to bind (127.0.0.1: this machine only).
        wheelchair: which of the batch's wheelchairs is shown.
        dt: [s] the tick (the scan's ``scan_time``).

    Example:
        >>> view = LiveView(course, spec, port=8765)  # doctest: +SKIP
        >>> lap = triad.start_lap(track, seed=0, sink=view)  # doctest: +SKIP
    """

    def __init__(self, course, spec, *, port: int = 8765, host: str = "127.0.0.1", wheelchair: int = 0,
                 dt: float = 0.1, name: str = "lad"):
        try:
            import foxglove
        except ImportError:
            from lad.core.errors import LadError

            raise LadError("the live view needs foxglove-sdk: pip install 'lad-toolkit[live]' (make installs it)") \
                from None
        self.course, self.spec, self.b, self.dt = course, spec, int(wheelchair), float(dt)
        self.msg = MessageFactory()
        self._lock = threading.Lock()
        self._resend: set[str] = set(LATCHED)
        self._goal: int | None = None
        self._epoch = time.time_ns()
        self.range_min, self.range_max = scan_range_limits(spec)
        self.context = foxglove.Context()
        self.channels = {}
        for topic, msgtype in TOPICS.items():
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg",
                                     data=message_definition(msgtype)[0].encode("utf-8"))
            self.channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                                    context=self.context)
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context,
                                                server_listener=_Listener(self))
        except Exception as error:  # the SDK raises RuntimeError for a taken port or a bad address
            from lad.core.errors import InputError

            raise InputError("live view", "host/port", f"{host}:{port}", f"a free address to listen on ({error})") \
                from None

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self.server.port

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()

    def _stamp(self, time_s: float) -> int:
        return self._epoch + int(round(time_s * 1e9))

    def _log(self, topic: str, stamp: int, message) -> None:
        data = message if isinstance(message, bytes) else bytes(self.msg.serialize(message, TOPICS[topic]))
        self.channels[topic].log(data, log_time=stamp)

    def _latched(self, stamp: int) -> None:
        m = self.msg
        with self._lock:
            topics, self._resend = self._resend, set()
        if "/tf_static" in topics:
            self._log("/tf_static", stamp, m.TFMessage(transforms=[m.transform(stamp, BASE_FRAME, s.name, s.x, s.y,
                                                                               s.yaw) for s in self.spec.scanners]))
        if "/map" in topics:
            grid = self.course.grid
            h, w = grid.shape
            info = m.MapMetaData(map_load_time=m.header(stamp, MAP_FRAME).stamp, resolution=grid.resolution,
                                 width=w, height=h, origin=m.pose(grid.origin.x, grid.origin.y, grid.origin.yaw))
            self._log("/map", stamp, m.OccupancyGrid(header=m.header(stamp, MAP_FRAME), info=info,
                                                     data=np.ascontiguousarray(grid.occupancy).ravel()))

    def __call__(self, tick) -> None:
        """Publish one :class:`~lad.triad.lap.Tick` (the lap's sink)."""
        v, b, m = tick.values, self.b, self.msg
        stamp = self._stamp(tick.time)
        self._latched(stamp)
        pose, velocity = v["pose"][b], v["velocity"][b]
        step = 2 * math.pi / N_CHANNELS
        self._log("/scan", stamp, m.LaserScan(
            header=m.header(stamp, BASE_FRAME), angle_min=0.0, angle_max=step * (N_CHANNELS - 1), angle_increment=step,
            time_increment=0.0, scan_time=self.dt, range_min=self.range_min, range_max=self.range_max,
            ranges=np.asarray(v["scan"][b], dtype=np.float32), intensities=np.zeros(0, dtype=np.float32)))
        self._log("/odom", stamp, m.odometry(stamp, pose, velocity))
        self._log("/tf", stamp, m.TFMessage(transforms=[m.transform(stamp, MAP_FRAME, ODOM_FRAME, 0.0, 0.0, 0.0),
                                                        m.transform(stamp, ODOM_FRAME, BASE_FRAME, *pose)]))
        executed = v["executed"][b]
        assist = np.array([executed[0], v["assistant"][b, 0]])
        self._log("/joy", stamp, m.joy(stamp, executed, (int(bool(v["help"][b])),)))
        self._log("/joy_assist", stamp, m.joy(stamp, assist))
        self._log("/joy_intended", stamp, m.joy(stamp, v["intended"][b]))
        sticks = self.spec.joystick_to_twist(np.stack([executed, assist]))
        self._log("/cmd_vel_driver", stamp, m.twist(*sticks[0]))
        self._log("/cmd_vel_assist", stamp, m.twist(*sticks[1]))
        self._log("/cmd_vel", stamp, m.twist(*v["command"][b]))
        self._log("/gaze", stamp, m.Gaze(header=m.header(stamp, BASE_FRAME), yaw=float(v["gaze"][b])))
        goal = int(v["goal"][b])
        if goal != self._goal and goal in self.course.goals:
            g = self.course.goals[goal]
            self._log("/goal", stamp, m.PoseStamped(header=m.header(stamp, MAP_FRAME), pose=m.pose(g.x, g.y, g.yaw)))
        self._goal = goal
        for wheelchair, _, path in tick.plans:
            if wheelchair == b:
                points = np.asarray(path, dtype=np.float64).reshape(-1, 2)
                self._log("/plan", stamp, cdr.path_message(stamp, MAP_FRAME, points))
