"""Which topics of a bag carry which signal: lad's own names by default, a YAML file for other labs.

A topic map (YAML; every key optional, the defaults are lad's recordings)::

    course: lab-corridor          # the course (task and split) of the bags read with this map
    stamps: header                # header: a message's header stamp where it has one; log: the bag's time
    range_max: 30.0               # [m] nominal max range (default: the largest LaserScan range_max)
    scans:                        # LaserScan topics; several are merged into 720 channels via their mounts
      - topic: /front_laser/scan
      - topic: /rear_laser/scan
        frame: rear_laser         # the frame to look up in /tf_static (default: the header's frame_id)
    mounts:                       # base_link -> scanner [x, y, yaw] [m, m, rad] when the bag has no /tf_static
      rear_laser: [-0.32, 0.0, 3.14159]
    driver:    {topic: /joy, linear_axis: 1, angular_axis: 0, scale: [1.0, 1.0]}
    assistant: {topic: /assistant/cmd_vel, scale: 1.0}
    help:      {topic: /joy, button: 0}
    gaze:      {topic: /gaze}     # or null: no gaze
    intended:  {topic: /joy_intended}  # or null: the driver's intended (optimal) stick, LUPI's privileged signal

A lab's teleoperation bags without an assistant (people driving alone) set ``assistant: null`` and usually
``help: null``: they give the driver columns (``observation.scan``, ``observation.driver``) of a driver-only
dataset, which has no ``action`` (the assistant's target), so it cannot train an assistant (``lad train``)::

    course: lab-corridor
    driver: {topic: /joy, linear_axis: 1, angular_axis: 0}
    assistant: null
    help: null

    lad dataset build lab-bags/ --topic-map lab.yaml --out out/lab-driver

The message type decides how a value is read: ``sensor_msgs/Joy`` (axes, buttons), ``geometry_msgs/Twist``
or ``TwistStamped`` (linear.x, angular.z), ``std_msgs/Bool``, ``std_msgs/Float32``/``Float64`` (data),
``lad_msgs/Gaze`` (yaw). ``scale`` multiplies the values, e.g. ``1 / max speed`` turns a Twist [m/s, rad/s] into
the stick units [-1, 1] of the dataset; a stick that still leaves [-1, 1] is refused with its count and maximum
(the scale is wrong). A help topic that the bag lacks is an error unless ``help: null``
(the button was never pressed). Gaze and the intended stick are read when the bag has their topics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from lad.core.errors import InputError


@dataclass(frozen=True, kw_only=True)
class Source:
    """Where one signal comes from: a topic and, for Joy messages, which axes or button."""

    topic: str
    linear_axis: int = 1  # Joy axis of the linear stick
    angular_axis: int = 0  # Joy axis of the angular stick
    button: int = 0  # Joy button of the help request
    scale: tuple[float, ...] = (1.0, 1.0)  # multiplies (linear, angular), or the single value


@dataclass(frozen=True, kw_only=True)
class ScanTopic:
    """A LaserScan topic, and the frame whose mount places it (default: its header's frame_id)."""

    topic: str
    frame: str | None = None


@dataclass(frozen=True, kw_only=True)
class TopicMap:
    """What :func:`lad.data.bag_reader.read_demonstration` reads from a bag (see the module docstring)."""

    course: str | None = None
    stamps: str = "header"
    range_max: float | None = None
    scans: tuple[ScanTopic, ...] = (ScanTopic(topic="/scan"),)
    mounts: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    driver: Source = Source(topic="/joy")
    assistant: Source | None = Source(topic="/joy_assist")
    help: Source | None = Source(topic="/joy")
    gaze: Source | None = Source(topic="/gaze")
    intended: Source | None = Source(topic="/joy_intended")
    source: str = "<default topic map>"

    @property
    def required_topics(self) -> list[str]:
        """Topics a bag must have (scans, driver, assistant and help)."""
        topics = [s.topic for s in self.scans] + [self.driver.topic]
        topics += [s.topic for s in (self.assistant, self.help) if s is not None]
        return list(dict.fromkeys(topics))


_SOURCE_KEYS = {"topic", "linear_axis", "angular_axis", "button", "scale"}
_TOP_KEYS = {"course", "stamps", "range_max", "scans", "mounts", "driver", "assistant", "help", "gaze", "intended"}


def _source(data, src: str, name: str) -> Source | None:
    if data is None:
        return None
    if isinstance(data, str):
        data = {"topic": data}
    if not isinstance(data, dict) or "topic" not in data:
        raise InputError(src, name, data, "a mapping with a 'topic' (and optional axes, button, scale), or null")
    unknown = set(data) - _SOURCE_KEYS
    if unknown:
        raise InputError(src, f"{name}.{sorted(unknown)[0]}", data[sorted(unknown)[0]],
                         f"only the keys {sorted(_SOURCE_KEYS)}")
    kwargs = dict(data)
    scale = kwargs.get("scale", (1.0, 1.0))
    values = list(scale) if isinstance(scale, (list, tuple)) else [scale]
    if not (1 <= len(values) <= 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                           and math.isfinite(v) and v != 0 for v in values)):
        raise InputError(src, f"{name}.scale", scale, "a non-zero number or [linear, angular] numbers that turn "
                         "the topic's values into stick units [-1, 1], e.g. 1 / max speed for a Twist")
    kwargs["scale"] = tuple(float(v) for v in values)
    for key in ("linear_axis", "angular_axis", "button"):
        if key in kwargs and (not isinstance(kwargs[key], int) or kwargs[key] < 0):
            raise InputError(src, f"{name}.{key}", kwargs[key], "a non-negative index")
    return Source(**kwargs)


def load_topic_map(path: str | Path) -> TopicMap:
    """Read a topic map YAML file (see the module docstring); errors name the file and the key."""
    path = Path(path)
    src = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except FileNotFoundError:
        raise InputError(src, "", problem="no such file", expected="a topic map YAML file") from None
    except yaml.YAMLError as error:
        raise InputError(src, "", problem=f"not valid YAML ({error})", expected="a topic map YAML file") from None
    if not isinstance(data, dict):
        raise InputError(src, "", data, "a mapping of topic-map keys")
    unknown = set(data) - _TOP_KEYS
    if unknown:
        key = sorted(unknown)[0]
        raise InputError(src, key, data[key], f"one of the keys {sorted(_TOP_KEYS)}")
    default = TopicMap()
    kwargs: dict = {"source": src}
    if "course" in data:
        kwargs["course"] = None if data["course"] is None else str(data["course"])
    if "stamps" in data:
        if data["stamps"] not in ("header", "log"):
            raise InputError(src, "stamps", data["stamps"], "'header' or 'log'")
        kwargs["stamps"] = data["stamps"]
    if data.get("range_max") is not None:
        value = data["range_max"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
            raise InputError(src, "range_max", value, "a positive range [m]")
        kwargs["range_max"] = float(value)
    if "scans" in data:
        scans = data["scans"]
        if isinstance(scans, (str, dict)):
            scans = [scans]
        if not isinstance(scans, list) or not scans:
            raise InputError(src, "scans", scans, "a list of LaserScan topics")
        items = []
        for i, item in enumerate(scans):
            item = {"topic": item} if isinstance(item, str) else item
            if not isinstance(item, dict) or "topic" not in item or set(item) - {"topic", "frame"}:
                raise InputError(src, f"scans[{i}]", item, "a topic name or {topic: ..., frame: ...}")
            items.append(ScanTopic(topic=str(item["topic"]), frame=item.get("frame")))
        kwargs["scans"] = tuple(items)
    if "mounts" in data:
        mounts = {}
        for frame, value in (data["mounts"] or {}).items():
            if not (isinstance(value, (list, tuple)) and len(value) == 3
                    and all(isinstance(v, (int, float)) for v in value)):
                raise InputError(src, f"mounts.{frame}", value, "[x, y, yaw] in metres and radians")
            mounts[str(frame)] = tuple(float(v) for v in value)
        kwargs["mounts"] = mounts
    for name in ("driver", "assistant", "help", "gaze", "intended"):
        if name in data:
            kwargs[name] = _source(data[name], src, name)
    if "driver" in kwargs and kwargs["driver"] is None:
        raise InputError(src, "driver", None, "the topic of the driver's stick")
    return TopicMap(**{**{k: getattr(default, k) for k in _TOP_KEYS | {"source"}}, **kwargs})
