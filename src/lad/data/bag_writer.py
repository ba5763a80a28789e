"""Recording: a wheelchair's lap written as a rosbag2 directory with MCAP storage, tick by tick.

:class:`BagRecorder` streams: each :meth:`~BagRecorder.write_tick` serialises that tick's messages and hands
them to rosbags' MCAP writer, which flushes a chunk to disk every MiB, so memory stays bounded however long
the recording runs. Leaving the recorder's ``with`` block by an exception (Ctrl-C included) still closes the
bag — it is readable, and its ``custom_data`` says ``lad.complete: 'false'``. A process killed outright leaves
an MCAP file without its summary and no ``metadata.yaml``: ``lad bag repair`` recovers every complete chunk.

Every message is stamped with simulation time (header stamp and bag log time alike, [ns] since the start of
the run). Topics and types: :mod:`lad.data.messages`.

Example:
    >>> from lad.data.bag_writer import record_trace
    >>> paths = record_trace(trace, "out/bags/lap", spec=get_spec("arta"), course=course)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer

from lad import __version__
from lad.core.errors import BagError
from lad.data.messages import (
    BASE_FRAME,
    LATCHED_QOS,
    LATCHED_TOPICS,
    MAP_FRAME,
    ODOM_FRAME,
    TOPICS,
    MessageFactory,
    seconds_to_ns,
)
from lad.sim.spec import WheelchairSpec
from lad.triad.trace import Trace
from lad.world.course import Course

N_CHANNELS = 720  # channels of the merged scan (DESIGN.md)
SIDECAR = "lad-recording.yaml"  # what was run, written when the bag is opened
BAG_VERSION = 9  # rosbag2 metadata version (Jazzy and later; rosbags writes 8 or 9)


def scan_range_limits(spec: WheelchairSpec) -> tuple[float, float]:
    """``(range_min, range_max)`` [m] of a wheelchair's merged scan: the nearest and farthest of its scanners."""
    if not spec.scanners:
        return 0.0, math.inf
    return min(s.range_min for s in spec.scanners), max(s.range_max for s in spec.scanners)


class BagRecorder:
    """Writes one wheelchair's run into a new rosbag2 (MCAP) directory, one tick at a time.

    Args:
        path: the bag directory to create (it must not exist).
        spec: the wheelchair (scanner mounts for ``/tf_static``, joystick mapping for the ``Twist`` topics,
            range limits for ``/scan``).
        course: the course (``/map`` and the goal poses on ``/goal``); ``None`` writes neither.
        metadata: ``custom_data`` of the bag (strings), e.g. ``{"lad.course": "test"}``.
        dt: [s] tick period, the ``scan_time`` of ``/scan``.
        flush_every: ticks between chunk flushes (100 = 10 s of driving is what a crash can lose at most).

    Use it as a context manager; ``write_tick`` once per tick in time order, ``write_plan`` when a plan is made.
    """

    def __init__(self, path: str | Path, *, spec: WheelchairSpec, course: Course | None = None,
                 metadata: Mapping[str, str] | None = None, dt: float = 0.1, flush_every: int = 100):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(self.path, "exists already", "choose a new bag path or delete the old bag")
        self.spec, self.course, self.dt, self.flush_every = spec, course, float(dt), int(flush_every)
        self.metadata = {"lad.version": __version__, "lad.wheelchair": spec.name,
                         "lad.course": course.name if course is not None else "", **dict(metadata or {})}
        self.msg = MessageFactory()
        self._writer: Writer | None = None
        self._connections: dict[str, object] = {}
        self._goal = None
        self._started = False
        self.n_ticks = 0
        self.range_min, self.range_max = scan_range_limits(spec)

    # -- lifecycle --------------------------------------------------------------------------------------
    def open(self) -> BagRecorder:
        """Create the bag directory and its topics."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        store = self.msg.store
        for topic, msgtype in TOPICS.items():
            if topic == "/map" and self.course is None:
                continue
            qos = (LATCHED_QOS,) if topic in LATCHED_TOPICS else ()
            self._connections[topic] = writer.add_connection(topic, msgtype, typestore=store,
                                                             offered_qos_profiles=qos)
        self._writer = writer
        # What was run, beside the bag: metadata.yaml is written only at close, so a repair reads it from here.
        (self.path / SIDECAR).write_text(yaml.safe_dump(self.metadata, sort_keys=True), encoding="utf-8")
        return self

    def flush(self) -> None:
        """Close the pending MCAP chunk and push it to disk (what a repair can recover after a crash)."""
        storage = getattr(self._writer, "storage", None)
        chunk = getattr(storage, "chunk", None)
        if chunk is not None and chunk.bio.tell() and hasattr(storage, "close_chunk"):
            storage.close_chunk()
            storage.bio.flush()

    def close(self, *, complete: bool = True) -> Path:
        """Finish the bag (MCAP summary and ``metadata.yaml``); returns its path."""
        if self._writer is not None:
            for key, value in {**self.metadata, "lad.complete": "true" if complete else "false",
                               "lad.ticks": str(self.n_ticks)}.items():
                self._writer.set_custom_data(key, str(value))
            writer, self._writer = self._writer, None
            writer.close()
        return self.path

    def __enter__(self) -> BagRecorder:
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> None:
        # An interrupted recording is closed too: the bag stays readable, marked incomplete.
        self.close(complete=exc_type is None)

    # -- writing ----------------------------------------------------------------------------------------
    def _write(self, topic: str, stamp_ns: int, message) -> None:
        self._writer.write(self._connections[topic], stamp_ns, self.msg.serialize(message, TOPICS[topic]))

    def _write_static(self, stamp_ns: int) -> None:
        m = self.msg
        mounts = [m.transform(stamp_ns, BASE_FRAME, s.name, s.x, s.y, s.yaw) for s in self.spec.scanners]
        self._write("/tf_static", stamp_ns, m.TFMessage(transforms=mounts))
        if self.course is not None:
            grid = self.course.grid
            h, w = grid.shape
            info = m.MapMetaData(map_load_time=m.header(stamp_ns, MAP_FRAME).stamp, resolution=grid.resolution,
                                 width=w, height=h, origin=m.pose(grid.origin.x, grid.origin.y, grid.origin.yaw))
            # nav_msgs/OccupancyGrid is row-major from the bottom row, as the grid itself (map_server semantics).
            self._write("/map", stamp_ns, m.OccupancyGrid(header=m.header(stamp_ns, MAP_FRAME), info=info,
                                                          data=np.ascontiguousarray(grid.occupancy).ravel()))

    def write_tick(self, time: float, *, pose, velocity, scan, executed, assistant: float, help: bool,
                   command, gaze: float, goal: int) -> None:
        """One tick of one wheelchair, in the units of :data:`lad.triad.trace.TICK_FIELDS`.

        Args:
            time: [s] simulation time of the tick.
            pose: (3,) [m, m, rad] base_link in the map frame.
            velocity: (2,) [m/s, rad/s] odometry.
            scan: (720,) [m] merged scan, inf/nan kept.
            executed: (2,) [-1, 1] the driver's stick ``[linear, angular]``.
            assistant: [-1, 1] the assistant's angular stick.
            help: the help button.
            command: (2,) [m/s, rad/s] sent to the wheelchair.
            gaze: [rad] the driver's gaze yaw in base_link.
            goal: the goal id being driven to (0: none).
        """
        if self._writer is None:
            raise BagError(self.path, "write_tick on a recorder that is not open", "use it in a with block")
        stamp = seconds_to_ns(time)
        m = self.msg
        if not self._started:
            self._write_static(stamp)
            self.flush()  # schemas, channels, /map and /tf_static survive any crash from here on
            self._started = True
        pose = np.asarray(pose, dtype=np.float64)
        executed = np.asarray(executed, dtype=np.float64)
        scan_msg = m.LaserScan(header=m.header(stamp, BASE_FRAME), angle_min=0.0,
                               angle_max=2 * math.pi * (N_CHANNELS - 1) / N_CHANNELS,
                               angle_increment=2 * math.pi / N_CHANNELS, time_increment=0.0, scan_time=self.dt,
                               range_min=self.range_min, range_max=self.range_max,
                               ranges=np.asarray(scan, dtype=np.float32), intensities=np.zeros(0, np.float32))
        self._write("/scan", stamp, scan_msg)
        self._write("/odom", stamp, m.odometry(stamp, pose, velocity))
        self._write("/tf", stamp, m.TFMessage(transforms=[
            m.transform(stamp, MAP_FRAME, ODOM_FRAME, 0.0, 0.0, 0.0),
            m.transform(stamp, ODOM_FRAME, BASE_FRAME, *pose)]))
        assist_stick = np.array([executed[0], float(assistant)])
        self._write("/joy", stamp, m.joy(stamp, executed, (int(bool(help)),)))
        self._write("/joy_assist", stamp, m.joy(stamp, assist_stick))
        sticks = self.spec.joystick_to_twist(np.stack([executed, assist_stick]))  # (2, 2) [m/s, rad/s]
        self._write("/cmd_vel_driver", stamp, m.twist(*sticks[0]))
        self._write("/cmd_vel_assist", stamp, m.twist(*sticks[1]))
        self._write("/cmd_vel", stamp, m.twist(*command))
        self._write("/gaze", stamp, m.Gaze(header=m.header(stamp, BASE_FRAME), yaw=float(gaze)))
        goal = int(goal)
        if goal != self._goal and goal != 0 and self.course is not None and goal in self.course.goals:
            g = self.course.goals[goal]
            self._write("/goal", stamp, m.PoseStamped(header=m.header(stamp, MAP_FRAME), pose=m.pose(g.x, g.y, g.yaw)))
        self._goal = goal
        self.n_ticks += 1
        if self.flush_every and self.n_ticks % self.flush_every == 0:
            self.flush()

    def write_plan(self, time: float, path: np.ndarray) -> None:
        """A global plan ``(K, 2)`` [m] in the map frame, made at ``time`` [s]."""
        stamp = seconds_to_ns(time)
        m = self.msg
        header = m.header(stamp, MAP_FRAME)  # one header serves the path and its poses (same stamp and frame)
        flat = m.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
        poses = [m.PoseStamped(header=header, pose=m.Pose(position=m.Point(x=x, y=y, z=0.0), orientation=flat))
                 for x, y in np.asarray(path, dtype=np.float64).tolist()]
        self._write("/plan", stamp, m.Path(header=header, poses=poses))


def lap_metadata(trace: Trace, b: int, extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """The ``custom_data`` of wheelchair ``b``'s lap: what was run."""
    return {"lad.course": trace.course, "lad.track": " ".join(str(g) for g in trace.track),
            "lad.driver": trace.drivers[b], "lad.assistant": trace.assistants[b],
            "lad.finish_time": repr(float(trace.finish_time[b])), "lad.dt": repr(float(trace.dt)),
            **dict(extra or {})}


def record_lap(trace: Trace, b: int, path: str | Path, *, spec: WheelchairSpec, course: Course | None = None,
               metadata: Mapping[str, str] | None = None) -> Path:
    """Write wheelchair ``b``'s lap of ``trace`` (its active ticks and plans) as a bag at ``path``."""
    if not 0 <= b < trace.batch_size:
        raise BagError(path, f"no wheelchair {b} in a trace of {trace.batch_size}", f"0 <= b < {trace.batch_size}")
    ticks = np.flatnonzero(trace.lap_ticks(b))
    plans: dict[int, list[np.ndarray]] = {}
    for plan in trace.plans:
        if plan.wheelchair == b:
            plans.setdefault(plan.tick, []).append(plan.path)
    a = trace.arrays
    with BagRecorder(path, spec=spec, course=course, metadata=lap_metadata(trace, b, metadata),
                     dt=trace.dt) as recorder:
        for k in ticks:
            time = float(trace.time[k])
            recorder.write_tick(time, pose=a["pose"][k, b], velocity=a["velocity"][k, b], scan=a["scan"][k, b],
                                executed=a["executed"][k, b], assistant=float(a["assistant"][k, b, 0]),
                                help=bool(a["help"][k, b]), command=a["command"][k, b], gaze=float(a["gaze"][k, b]),
                                goal=int(a["goal"][k, b]))
            for path_points in plans.get(int(k), ()):
                recorder.write_plan(time, path_points)
    return Path(path)


def record_trace(trace: Trace, path: str | Path, *, spec: WheelchairSpec, course: Course | None = None,
                 metadata: Mapping[str, str] | None = None, names: Sequence[str] | None = None) -> list[Path]:
    """One bag per wheelchair of ``trace``: ``path`` itself for a single lap, else ``path/lap-N``."""
    path = Path(path)
    if names is None:
        names = [""] if trace.batch_size == 1 else [f"lap-{b + 1}" for b in range(trace.batch_size)]
    return [record_lap(trace, b, path / name if name else path, spec=spec, course=course, metadata=metadata)
            for b, name in enumerate(names)]
