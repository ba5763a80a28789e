"""Recording: a wheelchair's lap written as a rosbag2 directory with MCAP storage, tick by tick.

:class:`BagRecorder` streams: :meth:`~BagRecorder.write_tick` (or :meth:`~BagRecorder.write_ticks`, many at
once) buffers ticks; every ``flush_every`` ticks (10 s) they are serialised together — the fixed-layout messages
by :mod:`lad.data.cdr`, byte for byte what rosbags' serialiser gives — and written as one MCAP chunk by
:mod:`lad.data.mcap_writer`, so memory stays bounded however long the recording runs. Leaving the recorder's
``with`` block by an exception (Ctrl-C included) still closes the bag — it is readable, and its
``custom_data`` says ``lad.complete: 'false'``. A process killed outright leaves an MCAP file without its
summary and no ``metadata.yaml``: ``lad bag repair`` recovers every complete chunk.

Every message is stamped with simulation time (header stamp and bag log time alike, [ns] since the start of
the run). Topics and types: :mod:`lad.data.messages`.

Example:
    >>> from lad.data.bag_writer import record_trace
    >>> paths = record_trace(trace, "out/bags/lap", spec=get_spec("arta"), course=course)  # doctest: +SKIP
"""

from __future__ import annotations

import errno
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag2.metadata import dump_qos_v9

from lad import __version__
from lad.core.errors import BagError
from lad.data import cdr
from lad.data.mcap_writer import McapBagWriter
from lad.data.messages import (
    BASE_FRAME,
    LATCHED_QOS,
    LATCHED_TOPICS,
    MAP_FRAME,
    ODOM_FRAME,
    TOPICS,
    MessageFactory,
    message_definition,
    seconds_to_ns,
)
from lad.sim.spec import WheelchairSpec
from lad.triad.trace import Trace
from lad.world.course import Course

N_CHANNELS = 720  # channels of the merged scan (DESIGN.md)
SIDECAR = "lad-recording.yaml"  # what was run, written when the bag is opened
BAG_VERSION = 9  # rosbag2 metadata version (Jazzy and later; rosbags writes 8 or 9)


class RecordingStoppedError(BagError):
    """A recording could not write its bag (a full disk, a lost mount); what reached the disk is repairable."""

    def __init__(self, path, problem: str, fix: str, cause: str):
        super().__init__(path, problem, fix)
        self.cause = cause  # the file system's words, e.g. "No space left on device"


def recording_error(path: Path, error: OSError) -> RecordingStoppedError:
    """The one-line error of a recording that could not write to ``path``: the bag, the cause, what to do."""
    cause = os.strerror(error.errno) if error.errno else str(error)
    where = f" ({error.filename})" if getattr(error, "filename", None) else ""
    fix = f"what reached the disk is kept: recover it with `lad bag repair {path}`"
    if error.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        fix = f"free space on that disk or record elsewhere; {fix}"
    return RecordingStoppedError(path, f"recording stopped: cannot write the bag ({cause}){where}", fix, cause)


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
    Ticks are buffered and serialised ``flush_every`` at a time (:mod:`lad.data.cdr`), one chunk per flush.
    """

    def __init__(self, path: str | Path, *, spec: WheelchairSpec, course: Course | None = None,
                 metadata: Mapping[str, str] | None = None, dt: float = 0.1, flush_every: int = 100):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(self.path, "exists already", "choose a new bag path or delete the old bag")
        self.spec, self.course, self.dt, self.flush_every = spec, course, float(dt), max(1, int(flush_every))
        self.metadata = {"lad.version": __version__, "lad.wheelchair": spec.name,
                         "lad.course": course.name if course is not None else "", **dict(metadata or {})}
        self.msg = MessageFactory()
        self._writer: McapBagWriter | None = None
        self._channels: dict[str, int] = {}
        self._goal = None
        self._started = False
        self.error: RecordingStoppedError | None = None  # why the recording stopped, after a failed write
        self.n_ticks = 0
        self.range_min, self.range_max = scan_range_limits(spec)
        self._buffer = _TickBuffer(self.flush_every)
        self._extras: list[tuple[int, int, int, bytes]] = []  # (after buffered tick, channel, stamp, CDR)
        self._layouts = {"/scan": cdr.laser_scan_layout(BASE_FRAME, N_CHANNELS),
                         "/odom": cdr.odometry_layout(ODOM_FRAME, BASE_FRAME),
                         "/tf": cdr.tf_layout([(MAP_FRAME, ODOM_FRAME), (ODOM_FRAME, BASE_FRAME)]),
                         "/joy": cdr.joy_layout(BASE_FRAME, 2, 1), "/joy_assist": cdr.joy_layout(BASE_FRAME, 2, 0),
                         "/joy_intended": cdr.joy_layout(BASE_FRAME, 2, 0),
                         "/cmd_vel_driver": cdr.twist_layout(), "/cmd_vel_assist": cdr.twist_layout(),
                         "/cmd_vel": cdr.twist_layout(), "/gaze": cdr.gaze_layout(BASE_FRAME)}

    # -- lifecycle --------------------------------------------------------------------------------------
    @contextmanager
    def _disk(self) -> Iterator[None]:
        """File system errors (a full disk, a lost mount) stop the recording: the file is closed as it is, so the
        chunks already on disk stay recoverable, and one :class:`BagError` names the bag and the cause."""
        try:
            yield
        except OSError as error:
            writer, self._writer = self._writer, None
            if writer is not None:
                writer.abort()
            self.error = recording_error(self.path, error)
            raise self.error from None

    def open(self) -> BagRecorder:
        """Create the bag directory and its topics."""
        with self._disk():
            self.path.parent.mkdir(parents=True, exist_ok=True)
            writer = McapBagWriter(self.path, version=BAG_VERSION)
            self._writer = writer
            for topic, msgtype in TOPICS.items():
                if topic == "/map" and self.course is None:
                    continue
                qos = dump_qos_v9([LATCHED_QOS]) if topic in LATCHED_TOPICS else []
                self._channels[topic] = writer.add_connection(topic, msgtype, *message_definition(msgtype), qos)
            # What was run, beside the bag: metadata.yaml is written only at close, so a repair reads it from here.
            (self.path / SIDECAR).write_text(yaml.safe_dump(self.metadata, sort_keys=True), encoding="utf-8")
        return self

    def flush(self) -> None:
        """Serialise the buffered ticks, close the pending MCAP chunk and push it to disk (what a repair can
        recover after a crash)."""
        if self._writer is None:
            return
        with self._disk():
            self._write_buffered()
            self._writer.close_chunk()

    def close(self, *, complete: bool = True) -> Path:
        """Finish the bag (MCAP summary and ``metadata.yaml``); returns its path. After a failed write (see
        :attr:`error`) there is nothing left to close: the bag stays as the failure left it, for ``lad bag
        repair``."""
        if self._writer is not None:
            with self._disk():
                self._write_buffered()
                writer = self._writer
                writer.custom_data = {key: str(value) for key, value in {
                    **self.metadata, "lad.complete": "true" if complete else "false",
                    "lad.ticks": str(self.n_ticks)}.items()}
                writer.close()
                self._writer = None
        return self.path

    def __enter__(self) -> BagRecorder:
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> None:
        # An interrupted recording is closed too: the bag stays readable, marked incomplete.
        self.close(complete=exc_type is None)

    # -- writing ----------------------------------------------------------------------------------------
    def _write(self, topic: str, stamp_ns: int, message) -> None:
        """One message through rosbags' serialiser, after the ticks buffered so far."""
        data = bytes(self.msg.serialize(message, TOPICS[topic]))
        self._extras.append((self._buffer.n, self._channels[topic], stamp_ns, data))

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

    def write_tick(self, time: float, *, pose, velocity, scan, intended, executed, assistant: float, help: bool,
                   command, gaze: float, goal: int) -> None:
        """One tick of one wheelchair, in the units of :data:`lad.triad.trace.TICK_FIELDS`.

        Args:
            time: [s] simulation time of the tick.
            pose: (3,) [m, m, rad] base_link in the map frame.
            velocity: (2,) [m/s, rad/s] odometry.
            scan: (720,) [m] merged scan, inf/nan kept.
            intended: (2,) [-1, 1] the driver's intended stick ``[linear, angular]``, before the disability (in
                simulation the optimal command; LUPI's privileged signal).
            executed: (2,) [-1, 1] the driver's stick ``[linear, angular]``.
            assistant: [-1, 1] the assistant's angular stick.
            help: the help button.
            command: (2,) [m/s, rad/s] sent to the wheelchair.
            gaze: [rad] the driver's gaze yaw in base_link.
            goal: the goal id being driven to (0: none).
        """
        self.write_ticks(np.array([time]), pose=np.asarray(pose)[None], velocity=np.asarray(velocity)[None],
                         scan=np.asarray(scan)[None], intended=np.asarray(intended)[None],
                         executed=np.asarray(executed)[None],
                         assistant=np.array([assistant]), help=np.array([help]),
                         command=np.asarray(command)[None], gaze=np.array([gaze]), goal=np.array([goal]))

    def write_ticks(self, times: np.ndarray, *, pose, velocity, scan, intended, executed, assistant, help, command,
                    gaze, goal) -> None:
        """``n`` ticks in time order: the arguments of :meth:`write_tick` with a leading axis ``(n, ...)``."""
        if self._writer is None:
            if self.error is not None:
                raise self.error
            raise BagError(self.path, "write_tick on a recorder that is not open", "use it in a with block")
        stamps = np.rint(np.asarray(times, dtype=np.float64) * 1e9).astype(np.int64)  # as seconds_to_ns
        n = len(stamps)
        if n == 0:
            return
        if not self._started:
            self._write_static(int(stamps[0]))
            self.flush()  # schemas, channels, /map and /tf_static survive any crash from here on
            self._started = True
        goal = np.asarray(goal).astype(np.int64)
        previous = np.concatenate([[-1 if self._goal is None else self._goal], goal[:-1]])
        changes = set(np.flatnonzero((goal != previous) & (goal != 0)).tolist()) if self.course is not None else ()
        columns = {"stamp": stamps, "pose": pose, "velocity": velocity, "scan": scan, "intended": intended,
                   "executed": executed, "assistant": assistant, "help": np.asarray(help).astype(bool),
                   "command": command, "gaze": gaze}
        done = 0
        while done < n:
            first = self._buffer.n
            take = min(n - done, self.flush_every - first)
            self._buffer.extend(columns, done, done + take)
            for j in sorted(c for c in changes if done <= c < done + take):
                g = self.course.goals.get(int(goal[j]))
                if g is not None:
                    m, stamp = self.msg, int(stamps[j])
                    self._buffer.n = first + j - done + 1  # the goal follows its tick's messages
                    self._write("/goal", stamp, m.PoseStamped(header=m.header(stamp, MAP_FRAME),
                                                              pose=m.pose(g.x, g.y, g.yaw)))
            self._buffer.n = first + take
            done += take
            self.n_ticks += take
            if self._buffer.n == self.flush_every:
                self.flush()
        self._goal = int(goal[-1])

    def write_plan(self, time: float, path: np.ndarray) -> None:
        """A global plan ``(K, 2)`` [m] in the map frame, made at ``time`` [s]; anything without points (a
        planner that found no path reports ``nan``) is recorded as an empty ``Path``."""
        if self._writer is None:
            raise BagError(self.path, "write_plan on a recorder that is not open", "use it in a with block")
        points = np.asarray(path, dtype=np.float64)
        points = points.reshape(-1, 2) if points.ndim and points.size % 2 == 0 else np.zeros((0, 2))
        stamp = seconds_to_ns(time)
        self._extras.append((self._buffer.n, self._channels["/plan"], stamp,
                             cdr.path_message(stamp, MAP_FRAME, points)))

    def _tick_payloads(self) -> tuple[list[str], np.ndarray]:
        """The buffered ticks' messages: topics in their order within a tick, and ``(n, bytes per tick)``."""
        b, n, lay = self._buffer, self._buffer.n, self._layouts
        stamps = b.stamp[:n]
        pose, velocity, executed = b.pose[:n], b.velocity[:n], b.executed[:n]
        half_yaw = pose[:, 2] / 2
        rows = {topic: layout.rows(n) for topic, layout in lay.items()}
        for topic in ("/scan", "/odom", "/joy", "/joy_assist", "/joy_intended", "/gaze"):
            cdr.stamp_fields(rows[topic], stamps)
        scan = rows["/scan"]
        scan["angle_max"] = 2 * math.pi * (N_CHANNELS - 1) / N_CHANNELS
        scan["angle_increment"] = 2 * math.pi / N_CHANNELS
        scan["scan_time"], scan["range_min"], scan["range_max"] = self.dt, self.range_min, self.range_max
        scan["ranges"] = b.scan[:n]
        odom = rows["/odom"]
        odom["position_x"], odom["position_y"] = pose[:, 0], pose[:, 1]
        odom["orientation_z"], odom["orientation_w"] = np.sin(half_yaw), np.cos(half_yaw)
        odom["linear_x"], odom["angular_z"] = velocity[:, 0], velocity[:, 1]
        tf = rows["/tf"]
        cdr.stamp_fields(tf, stamps, "t0_")
        cdr.stamp_fields(tf, stamps, "t1_")
        tf["t0_rotation_w"] = 1.0
        tf["t1_translation_x"], tf["t1_translation_y"] = pose[:, 0], pose[:, 1]
        tf["t1_rotation_z"], tf["t1_rotation_w"] = np.sin(half_yaw), np.cos(half_yaw)
        assist = np.stack([executed[:, 0], b.assistant[:n]], axis=1)  # (n, 2) [linear, angular]
        rows["/joy"]["axes"] = executed[:, ::-1]
        rows["/joy"]["buttons"] = b.help[:n, None]
        rows["/joy_assist"]["axes"] = assist[:, ::-1]
        rows["/joy_intended"]["axes"] = b.intended[:n, ::-1]
        sticks = self.spec.joystick_to_twist(np.concatenate([executed, assist]))  # (2n, 2) [m/s, rad/s]
        for topic, twist in (("/cmd_vel_driver", sticks[:n]), ("/cmd_vel_assist", sticks[n:]),
                             ("/cmd_vel", b.command[:n])):
            rows[topic]["linear_x"], rows[topic]["angular_z"] = twist[:, 0], twist[:, 1]
        rows["/gaze"]["yaw"] = b.gaze[:n]
        topics = list(rows)
        payload = np.concatenate([rows[t].view(np.uint8).reshape(n, -1) for t in topics], axis=1)
        return topics, payload

    def _write_buffered(self) -> None:
        """Hand the buffered ticks and the messages between them to the writer, in time order."""
        n, extras = self._buffer.n, self._extras
        writer = self._writer
        if n:
            topics, payload = self._tick_payloads()
            channels = np.array([self._channels[t] for t in topics])
            sizes = np.array([self._layouts[t].size for t in topics])
            stamps = self._buffer.stamp[:n]
        done = 0
        for after in sorted({e[0] for e in extras} | {n}):
            if after > done:  # the ticks done..after, then what came after tick `after - 1`
                writer.write_rows(channels, stamps[done:after], payload[done:after], sizes)
                done = after
            for _, channel, stamp, data in (e for e in extras if e[0] == after):
                writer.write(channel, stamp, data)
        self._buffer.n, self._extras = 0, []


class _TickBuffer:
    """Preallocated arrays of up to ``capacity`` ticks."""

    def __init__(self, capacity: int):
        self.n = 0
        self.stamp = np.zeros(capacity, np.int64)  # [ns]
        self.pose = np.zeros((capacity, 3))
        self.velocity = np.zeros((capacity, 2))
        self.scan = np.zeros((capacity, N_CHANNELS), np.float32)
        self.intended = np.zeros((capacity, 2))
        self.executed = np.zeros((capacity, 2))
        self.assistant = np.zeros(capacity)
        self.help = np.zeros(capacity, np.int32)  # 0 or 1
        self.command = np.zeros((capacity, 2))
        self.gaze = np.zeros(capacity)

    def extend(self, columns: Mapping[str, np.ndarray], start: int, stop: int) -> None:
        """Append rows ``start:stop`` of ``columns`` (name -> ``(n, ...)``)."""
        i, k = self.n, stop - start
        for name, values in columns.items():
            getattr(self, name)[i:i + k] = np.asarray(values)[start:stop]
        self.n = i + k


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
        # Ticks in runs that end where a plan was made (the plan follows its tick's messages).
        lap = set(ticks.tolist())
        ends = sorted({int(np.searchsorted(ticks, k)) + 1 for k in plans if k in lap} | {len(ticks)})
        start = 0
        for end in ends:
            run = ticks[start:end]
            recorder.write_ticks(trace.time[run], pose=a["pose"][run, b], velocity=a["velocity"][run, b],
                                 scan=a["scan"][run, b], intended=a["intended"][run, b],
                                 executed=a["executed"][run, b],
                                 assistant=a["assistant"][run, b, 0], help=a["help"][run, b].astype(bool),
                                 command=a["command"][run, b], gaze=a["gaze"][run, b], goal=a["goal"][run, b])
            if len(run):
                for path_points in plans.get(int(run[-1]), ()):
                    recorder.write_plan(float(trace.time[run[-1]]), path_points)
            start = end
    return Path(path)


def lap_bag_paths(path: str | Path, batch_size: int, names: Sequence[str] | None = None) -> list[Path]:
    """Where the bags of a batch of ``batch_size`` laps go: ``path`` itself for a single lap, else
    ``path/lap-N`` (or ``path/<name>`` for given ``names``, one per wheelchair)."""
    path = Path(path)
    if names is None:
        names = [""] if batch_size == 1 else [f"lap-{b + 1}" for b in range(batch_size)]
    if len(names) != batch_size:
        raise BagError(path, f"{len(names)} bag names for {batch_size} wheelchairs", "one name per wheelchair")
    return [path / name if name else path for name in names]


def record_trace(trace: Trace, path: str | Path, *, spec: WheelchairSpec, course: Course | None = None,
                 metadata: Mapping[str, str] | None = None, names: Sequence[str] | None = None) -> list[Path]:
    """One bag per wheelchair of ``trace``, at :func:`lap_bag_paths`."""
    return [record_lap(trace, b, bag, spec=spec, course=course, metadata=metadata)
            for b, bag in enumerate(lap_bag_paths(path, trace.batch_size, names))]
