"""Reading bags: ROS 1 ``.bag`` files, ROS 2 bag directories (sqlite3 or MCAP) and bare ``.mcap``/``.db3``
files, through rosbags' readers, into a :class:`~lad.data.demonstration.Demonstration`.

Every failure of a reader — a missing file, a bag it cannot open (:func:`lad.data.bag_diagnosis.diagnose` says
why: an LFS pointer, a truncated or unindexed recording, a serialisation other than CDR, service events), a topic
the topic map names but the bag lacks — is a :class:`~lad.core.errors.BagError` that names the bag and says what
to do.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

from lad.core.errors import BagError
from lad.data.bag_diagnosis import diagnose
from lad.data.demonstration import Demonstration, ScanSource, Signal
from lad.data.messages import BASE_FRAME, typestore, yaw_of_quaternion
from lad.data.scan_merge import mount_in_base, scanner_of
from lad.data.topic_map import Source, TopicMap

REPAIR_HINT = "the bag is cut short or damaged; if it is an interrupted recording, run `lad bag repair {path}`"


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag."""

    msgtype: str
    count: int


@dataclass(frozen=True)
class BagInfo:
    """What ``lad bag info`` shows."""

    path: Path
    storage: str  # rosbag1 | sqlite3 | mcap
    start: int  # [ns]
    end: int  # [ns]
    message_count: int
    topics: dict[str, TopicSummary]
    custom: dict[str, str] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """[s]."""
        return max(0, self.end - self.start) / 1e9


def _storage_kind(path: Path) -> str:
    if path.suffix == ".bag":
        return "rosbag1"
    if path.suffix in (".mcap", ".db3"):
        return {".mcap": "mcap", ".db3": "sqlite3"}[path.suffix]
    if path.is_dir():
        files = [p.suffix for p in path.iterdir()]
        return "mcap" if ".mcap" in files else "sqlite3" if ".db3" in files else "rosbag2"
    return "unknown"


@contextmanager
def open_bag(path: str | Path) -> Iterator[AnyReader]:
    """An open rosbags ``AnyReader`` on one bag; reader failures become :class:`BagError`."""
    path = Path(path)
    if not path.exists():
        raise BagError(path, "no such bag", "give a ROS 1 .bag file, a ROS 2 bag directory, or a .mcap/.db3 file")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        raise diagnose(path)
    reader = AnyReader([path], default_typestore=typestore())
    try:
        reader.open()
    except Exception as error:  # rosbags raises many kinds (ReaderError, struct.error, sqlite3, zstd...)
        raise diagnose(path, _reason(error)) from None
    try:
        yield reader
    finally:
        try:
            reader.close()
        except Exception:  # noqa: S110 - closing a broken reader must not hide the first error
            pass


def _reason(error: Exception) -> str:
    text = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
    return text[:160]


def _custom_data(reader: AnyReader) -> dict[str, str]:
    for sub in reader.readers:
        metadata = getattr(getattr(sub, "storage", None), "metadata", None) or getattr(sub, "metadata", None)
        custom = getattr(metadata, "custom", None)
        if isinstance(custom, dict):
            return {str(k): str(v) for k, v in custom.items()}
    return {}


def bag_info(path: str | Path) -> BagInfo:
    """Topics (type and message count), time span and ``custom_data`` of a bag."""
    path = Path(path)
    with open_bag(path) as reader:
        topics = {name: TopicSummary(info.msgtype or "?", int(info.msgcount))
                  for name, info in sorted(reader.topics.items())}
        return BagInfo(path=path, storage=_storage_kind(path), start=int(reader.start_time) if topics else 0,
                       end=int(reader.end_time) if topics else 0, message_count=int(reader.message_count),
                       topics=topics, custom=_custom_data(reader))


def describe_topics(topics: dict[str, TopicSummary]) -> str:
    """``/a (type, N msgs), ...`` for error messages."""
    if not topics:
        return "no topics at all"
    return ", ".join(f"{name} ({t.msgtype}, {t.count} msgs)" for name, t in topics.items())


# -- values from messages ---------------------------------------------------------------------------------
STICK_ROLES = ("driver", "intended")  # signals read as both axes (linear, angular); the assistant's is angular only

def _stamp(message, log_time: int, use_header: bool) -> int:
    header = getattr(message, "header", None)
    if use_header and header is not None:
        return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    return int(log_time)


def _axes(message, source: Source, topic: str, path: Path, role: str) -> tuple[float, ...]:
    if hasattr(message, "axes"):
        axes = message.axes
        both = role in STICK_ROLES
        needed = max(source.linear_axis, source.angular_axis) if both else source.angular_axis
        if len(axes) <= needed:
            raise BagError(path, f"{topic}: a Joy message with {len(axes)} axes has no axis {needed}",
                           "set linear_axis/angular_axis in the topic map")
        return float(axes[source.linear_axis]) if both else 0.0, float(axes[source.angular_axis])
    twist = getattr(message, "twist", message)
    if hasattr(twist, "linear") and hasattr(twist, "angular"):
        return float(twist.linear.x), float(twist.angular.z)
    if hasattr(message, "data"):
        return 0.0, float(message.data)
    raise BagError(path, f"{topic}: cannot read a stick from a {type(message).__name__}",
                   "map the signal to a Joy, Twist, TwistStamped or Float topic")


def _value(message, source: Source, role: str, topic: str, path: Path):
    if role == "help":
        if hasattr(message, "buttons"):
            if len(message.buttons) <= source.button:
                raise BagError(path, f"{topic}: a Joy message with {len(message.buttons)} buttons has no button "
                               f"{source.button}", "set help.button in the topic map")
            return bool(message.buttons[source.button])
        if hasattr(message, "data"):
            return bool(message.data)
        raise BagError(path, f"{topic}: cannot read a help flag from a {type(message).__name__}",
                       "map help to a Joy or std_msgs/Bool topic, or set help: null")
    if role == "gaze":
        value = getattr(message, "yaw", getattr(message, "data", None))
        if value is None:
            raise BagError(path, f"{topic}: cannot read a gaze yaw from a {type(message).__name__}",
                           "map gaze to a lad_msgs/Gaze or std_msgs/Float64 topic, or set gaze: null")
        return float(value)
    linear, angular = _axes(message, source, topic, path, role)
    scale = source.scale
    if role in STICK_ROLES:
        return linear * scale[0], angular * scale[-1]
    return angular * scale[-1]


def _mount(frame: str, transforms: dict[str, tuple[str, float, float, float]], topic_map: TopicMap,
           path: Path, topic: str) -> tuple[float, float, float]:
    """``[x, y, yaw]`` of ``frame`` in base_link, from the topic map or by chaining static transforms."""
    mount = mount_in_base(frame, transforms, topic_map.mounts)
    if mount is None:
        raise BagError(path, f"{topic}: no transform from {BASE_FRAME} to its frame {frame!r} in /tf_static",
                       f"add `mounts: {{{frame}: [x, y, yaw]}}` to the topic map")
    return mount


def read_demonstration(path: str | Path, topic_map: TopicMap | None = None, *,
                       course: str | None = None) -> Demonstration:
    """One bag as a demonstration.

    Args:
        path: the bag.
        topic_map: which topics carry which signal (default: lad's own topics).
        course: the physical course (overrides the topic map's and the bag's ``lad.course``).

    Raises:
        BagError: unreadable bag, missing topics (the message lists what the bag has), unknown course.
    """
    path = Path(path)
    tm = topic_map or TopicMap()
    info = bag_info(path)
    missing = [t for t in tm.required_topics if t not in info.topics]
    if missing:
        raise BagError(path, f"missing topic(s) {', '.join(missing)}; the bag has {describe_topics(info.topics)}",
                       "name the bag's topics in a topic map (--topic-map, see `lad dataset build --help`)")
    course = course or tm.course or info.custom.get("lad.course") or None
    if not course:
        raise BagError(path, "does not say which course it was recorded on",
                       "give --course NAME or `course:` in the topic map")
    roles: dict[str, list[tuple[str, Source | None]]] = {}
    for role in ("driver", "assistant", "help", "gaze", "intended"):
        src = getattr(tm, role)
        if src is not None and (role not in ("gaze", "intended") or src.topic in info.topics):
            roles.setdefault(src.topic, []).append((role, src))
    scan_topics = {s.topic: s for s in tm.scans}
    use_header = tm.stamps == "header"
    samples: dict[str, tuple[list[int], list]] = {role: ([], []) for srcs in roles.values() for role, _ in srcs}
    scans: dict[str, tuple[list[int], list[np.ndarray]]] = {t: ([], []) for t in scan_topics}
    first_scan: dict[str, object] = {}
    transforms: dict[str, tuple[str, float, float, float]] = {}
    wanted = set(roles) | set(scan_topics) | {"/tf_static"}
    with open_bag(path) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        try:
            for connection, log_time, raw in reader.messages(connections=connections):
                message = reader.deserialize(raw, connection.msgtype)
                topic = connection.topic
                if topic == "/tf_static":
                    for t in message.transforms:
                        q = t.transform.rotation
                        transforms[t.child_frame_id] = (t.header.frame_id, float(t.transform.translation.x),
                                                        float(t.transform.translation.y),
                                                        yaw_of_quaternion(q.z, q.w, q.x, q.y))
                    continue
                stamp = _stamp(message, log_time, use_header)
                if topic in scans:
                    first_scan.setdefault(topic, message)
                    scans[topic][0].append(stamp)
                    scans[topic][1].append(np.asarray(message.ranges, dtype=np.float32))
                for role, src in roles.get(topic, ()):
                    samples[role][0].append(stamp)
                    samples[role][1].append(_value(message, src, role, topic, path))
        except BagError:
            raise
        except Exception as error:
            raise BagError(path, f"cannot be read to the end ({_reason(error)})",
                           REPAIR_HINT.format(path=path)) from None
    sources = []
    for topic, spec in scan_topics.items():
        stamps, rows = scans[topic]
        if not rows:
            raise BagError(path, f"{topic} has no messages", "record the scan, or map another scan topic")
        if len({len(r) for r in rows}) != 1:
            raise BagError(path, f"{topic}: scans of different lengths", "one scanner per topic")
        first = first_scan[topic]
        frame = spec.frame or first.header.frame_id or BASE_FRAME
        mount = (0.0, 0.0, 0.0) if frame == BASE_FRAME else _mount(frame, transforms, tm, path, topic)
        scanner, reverse = scanner_of(frame, first, mount)
        values = np.stack(rows)
        sources.append(ScanSource(_signal(stamps, values[:, ::-1] if reverse else values), scanner))
    range_max = tm.range_max or max(s.scanner.range_max for s in sources)

    def signal(role: str, dtype) -> Signal | None:
        if role not in samples:
            return None
        stamps, values = samples[role]
        return _signal(stamps, np.array(values, dtype=dtype))

    help_signal = signal("help", bool)
    driver = signal("driver", np.float32)
    if help_signal is None:  # help: null, the button was never pressed
        help_signal = Signal(driver.stamps, np.zeros(len(driver), dtype=bool))
    assistant = signal("assistant", np.float32)  # None: assistant: null, a driver-only recording
    intended = signal("intended", np.float32)
    for role, sig in (("driver", driver), ("assistant", assistant), ("intended", intended)):
        if sig is not None:
            check_stick_range(path, role, getattr(tm, role), sig.values)
    return Demonstration(source=str(path), course=str(course), scans=tuple(sources), range_max=float(range_max),
                         driver=Signal(driver.stamps, driver.values.reshape(-1, 2)),
                         assistant=assistant, help=help_signal, gaze=signal("gaze", np.float64),
                         intended=None if intended is None else Signal(intended.stamps, intended.values.reshape(-1, 2)),
                         metadata=info.custom)


STICK_TOLERANCE = 1e-3  # how far past [-1, 1] a stick may read (float rounding of a scaled Twist)


def check_stick_range(path: Path, role: str, source: Source, values: np.ndarray) -> None:
    """Refuse a stick signal that leaves [-1, 1]: its topic map's ``scale`` does not turn the topic's values into
    stick units (e.g. a Twist in m/s read with scale 1), and a model would learn from values it never sees.

    Raises:
        BagError: naming the role, topic, how many samples are out of range, the largest and the scale to use.
    """
    magnitude = np.abs(np.asarray(values, dtype=np.float64))
    outside = magnitude > 1.0 + STICK_TOLERANCE
    if not outside.any():
        return
    largest = float(magnitude.max())
    rows = int(outside.reshape(len(outside), -1).any(axis=1).sum())
    suggested = ", ".join(f"{v / largest:.3g}" for v in source.scale)
    raise BagError(path, f"{role} ({source.topic}): {rows} of {len(values)} samples leave the stick range [-1, 1] "
                   f"after scale {list(source.scale)} (largest |value| {largest:.3g})",
                   f"set {role}.scale in the topic map to 1 / the topic's full deflection or top speed "
                   f"(at most [{suggested}] for this bag)")


def _signal(stamps: list[int], values: np.ndarray) -> Signal:
    """Samples sorted by time (stable: equal stamps keep the bag's order)."""
    stamps_array = np.asarray(stamps, dtype=np.int64)
    order = np.argsort(stamps_array, kind="stable")
    return Signal(stamps_array[order], values[order])
