"""The logic of ``lad ros assist``, free of rospy: the chair's scans, the driver's joystick and odometry in,
the command for the wheelchair out, with the failsafes.

Each complete set of scans (every scanner has delivered a new one, stamped no sooner than ``0.8 / rate`` after
the last tick's) is one tick, the triad's order on a real chair::

    merged scan (scan_merge) + joystick (topic map) + odometry
      -> assistant (ONNX model or the simulated one)          model failure: the driver keeps control, reported
      -> ask-for-help arbitration (lad.control.arbitration)
      -> joystick mapping of the wheelchair spec -> safety layer (lad.control.safety) -> cmd_vel

Failsafes (ages are measured from each message's *arrival* on the node's monotonic clock, so they hold with
``use_sim_time`` and with a sender whose clock is off):

- a scan, joystick or odometry older than ``stale_after`` (0.3 s) gives zero velocity, at that moment:
  :meth:`AssistCore.check` is called by a wall-clock timer (every 20 ms), not only when scans arrive;
- an assistant that raises or returns a non-finite command leaves the driver in control for that tick; the
  status counts the failures and carries the last error;
- :meth:`AssistCore.stop` is the zero command a wrapper publishes when the node stops (its publishers are not
  latched, so no late subscriber receives an old moving command).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from lad.agents.assistant import SimulatedAssistant, assistant_command
from lad.agents.observation import AssistantObservation, RobotObservation
from lad.apps.ros.scans import LaserScanValues, ScanSet
from lad.control.arbitration import ArbitrationConfig, Steering, arbitrate
from lad.control.dwa import DriveLimits
from lad.control.safety import SafetyConfig, SafetyFilter
from lad.core.errors import ConfigError, InputError
from lad.data.topic_map import TopicMap
from lad.sim.spec import WheelchairSpec

SIMULATED = "simulated"  # the assistant that reads the driver's intended stick (simulation only)
CONFIG_KEYS = {"topic_map", "assistant", "wheelchair", "rate", "stale_after", "safety", "arbitration", "odom",
         "cmd_vel", "assistant_joy", "assistant_cmd_vel", "status"}


@dataclass(frozen=True, kw_only=True)
class AssistConfig:
    """The parameters of ``lad ros assist`` (a YAML file with these keys, or ROS private params of the same names).

    Args:
        topic_map: the topic map YAML of bag import (scans and mounts, the driver's Joy and help button,
            ``intended`` for the simulated assistant); ``None``: lad's own topics.
        assistant: ``model:RUN`` (a GLAD run of ``lad train``), ``simulated`` (needs the intended stick) or
            ``none``.
        wheelchair: a preset name or spec YAML (footprint, limits, joystick mapping, scanners).
        rate: [Hz] the most commands per second; the learned assistant's frames are the dataset's 0.1 s.
        stale_after: [s] an input older than this stops the chair.
        safety: the safety layer's mode.
        arbitration: ``ask_for_help``, ``takeover`` or ``blend``.
        odom: the ``nav_msgs/Odometry`` topic.
        cmd_vel: the ``geometry_msgs/Twist`` topic to the wheelchair's base.
        assistant_joy: the assistant's stick as ``sensor_msgs/Joy`` (axes ``[angular, linear]``, as in bags).
        assistant_cmd_vel: the assistant's stick as a Twist [m/s, rad/s].
        status: the JSON status topic (``std_msgs/String``).
    """

    topic_map: str | None = None
    assistant: str = "none"
    wheelchair: str = "arta"
    rate: float = 10.0  # [Hz]
    stale_after: float = 0.3  # [s]
    safety: str = "collision_avoidance"
    arbitration: str = "ask_for_help"
    odom: str = "/odom"
    cmd_vel: str = "/cmd_vel"
    assistant_joy: str = "/joy_assist"
    assistant_cmd_vel: str = "/cmd_vel_assist"
    status: str = "/lad/assist/status"
    source: str = field(default="<defaults>", compare=False)

    def __post_init__(self) -> None:
        for name in ("rate", "stale_after"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value)
                                                                                        and value > 0):
                raise ConfigError(self.source, name, value, "a positive number")
            object.__setattr__(self, name, float(value))
        if not (self.assistant in ("none", SIMULATED) or self.assistant.startswith("model:")):
            raise ConfigError(self.source, "assistant", self.assistant, "'none', 'simulated' or model:RUN")
        for name in ("odom", "cmd_vel", "assistant_joy", "assistant_cmd_vel", "status"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise ConfigError(self.source, name, getattr(self, name), "a topic name")

    @classmethod
    def load(cls, path: str | Path | None, overrides: dict | None = None) -> AssistConfig:
        """The YAML file's keys (none: the defaults), then ``overrides`` (ROS params, command-line options)."""
        data: dict = {}
        source = "<defaults>"
        if path is not None:
            source = str(path)
            try:
                data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
            except FileNotFoundError:
                raise InputError(source, "", problem="no such file", expected="an assist config YAML") from None
            except yaml.YAMLError as error:
                raise InputError(source, "", problem=f"not valid YAML ({error})", expected="YAML") from None
            if not isinstance(data, dict):
                raise InputError(source, "", data, "a mapping of " + ", ".join(sorted(CONFIG_KEYS)))
            base = Path(path).parent
            if isinstance(data.get("topic_map"), str) and not Path(data["topic_map"]).is_absolute():
                data["topic_map"] = str(base / data["topic_map"])  # relative to the config file
        data = {**data, **{k: v for k, v in (overrides or {}).items() if v is not None}}
        unknown = set(data) - CONFIG_KEYS
        if unknown:
            key = sorted(unknown)[0]
            raise InputError(source, key, data[key], "one of the keys " + ", ".join(sorted(CONFIG_KEYS)))
        return cls(**data, source=source)


@dataclass(frozen=True)
class AssistOutput:
    """What a tick publishes.

    Attributes:
        command: ``(2,)`` [m/s, rad/s] for ``cmd_vel``.
        assistant: ``(2,)`` [-1, 1] the assistant's stick ``[linear, angular]`` (zero when it failed or is off).
        status: the status message's fields (JSON-serialisable).
    """

    command: np.ndarray
    assistant: np.ndarray
    status: dict


class _Input:
    """The latest value of one input and when it arrived [s, monotonic]."""

    def __init__(self, value):
        self.value, self.arrival = value, -math.inf

    def set(self, value, now: float) -> None:
        self.value, self.arrival = value, now


class AssistCore:
    """``lad ros assist`` without ROS: feed it messages as values with their arrival times, publish what it returns.

    Args:
        config: the node's parameters.
        spec: the wheelchair.
        topic_map: where the scans, the joystick and the help button are.
        assistant: the assistant object (``LearnedAssistant``, ``SimulatedAssistant``) or ``None``.

    Example (no ROS):
        >>> core = AssistCore(AssistConfig(), get_spec("arta"), TopicMap(), None)  # doctest: +SKIP
        >>> core.on_joy([0.0, 0.5], [0], now=0.0); core.on_odom((0, 0, 0), (0, 0), now=0.0)  # doctest: +SKIP
        >>> out = core.on_scan("/scan", scan_values, now=0.01)  # doctest: +SKIP
    """

    def __init__(self, config: AssistConfig, spec: WheelchairSpec, topic_map: TopicMap, assistant):
        self.config, self.spec, self.topic_map, self.assistant = config, spec, topic_map, assistant
        if assistant is not None and isinstance(assistant, SimulatedAssistant) and topic_map.intended is None:
            raise ConfigError(config.source, "assistant", SIMULATED,
                              "a topic map with `intended:` (the simulated assistant follows the intended stick)")
        self.scans = ScanSet(topic_map.scans, topic_map.mounts)
        limits = DriveLimits.from_spec(spec)
        self.safety = SafetyFilter(spec.footprint, 2 * np.pi * np.arange(720) / 720, limits.as_array(),
                                   SafetyConfig(mode=config.safety, control_period=1.0 / config.rate),
                                   scanners=spec.scanners)
        self.arbitration = ArbitrationConfig(mode=config.arbitration)
        self._memory = None
        self.joy = _Input((np.zeros(2), False))  # (stick [linear, angular], help)
        self.intended = _Input(np.zeros(2))
        self.odom = _Input((np.zeros(3), np.zeros(2)))  # (pose [m, m, rad] in odom, velocity [m/s, rad/s])
        self.min_period = 0.8 / config.rate
        self.last_tick = -math.inf
        self.last_tick_stamp = -math.inf  # [s] the stamp (or arrival) of the last tick's scans
        self.last_command = np.zeros(2)
        self.last_output = -math.inf
        self.ticks = 0
        self.stale_stops = 0
        self.model_failures = 0
        self.last_model_error: str | None = None
        if assistant is not None:
            assistant.reset(1, np.random.default_rng(0))

    # -- inputs ---------------------------------------------------------------------------------------
    def on_joy(self, axes, buttons, now: float, *, role: str = "driver") -> None:
        """A ``Joy`` message of the driver's topic (or of ``intended``) at arrival ``now`` [s]."""
        source = self.topic_map.intended if role == "intended" else self.topic_map.driver
        stick = _stick(axes, source, role)
        if role == "intended":
            self.intended.set(stick, now)
            return
        help_source = self.topic_map.help
        pressed = False
        if help_source is not None and help_source.topic == source.topic:
            pressed = bool(len(buttons) > help_source.button and buttons[help_source.button])
        elif help_source is not None:
            pressed = self.joy.value[1]
        self.joy.set((stick, pressed), now)

    def on_help(self, pressed: bool, now: float) -> None:
        """A help button on its own topic (``std_msgs/Bool`` or a second Joy)."""
        self.joy.value = (self.joy.value[0], bool(pressed))

    def on_odom(self, pose, velocity, now: float) -> None:
        """``nav_msgs/Odometry``: ``pose`` ``[x, y, yaw]`` in odom, ``velocity`` ``[linear, angular]`` in base_link."""
        self.odom.set((np.asarray(pose, dtype=np.float64), np.asarray(velocity, dtype=np.float64)), now)

    def on_transforms(self, transforms) -> None:
        """``(parent, child, x, y, yaw)`` transforms (``/tf_static``): the scanners' mounts."""
        self.scans.add_transforms(transforms)

    def on_scan(self, topic: str, scan: LaserScanValues, now: float) -> AssistOutput | None:
        """A ``LaserScan`` of ``topic`` at arrival ``now`` [s]: a tick when the set is complete."""
        merged = self.scans.add(topic, scan, now)
        if merged is None:
            return None
        # The decimation goes by the scans' stamps where they have them (sensor time, not delayed by a busy
        # machine: a tick handled late must not make the next one look too early), else by arrival.
        stamp = self.scans.newest_stamp()
        when = stamp if math.isfinite(stamp) else now
        if when - self.last_tick_stamp < self.min_period:
            return None
        self.last_tick_stamp = when
        return self.tick(merged, now)

    # -- the tick -------------------------------------------------------------------------------------
    def stale(self, now: float) -> list[str]:
        """The inputs older than ``stale_after`` at ``now`` (the failsafe's reasons)."""
        limit = self.config.stale_after
        reasons = []
        if now - self.scans.oldest_arrival() > limit:
            reasons.append("scan")
        if now - self.joy.arrival > limit:
            reasons.append("joy")
        if now - self.odom.arrival > limit:
            reasons.append("odom")
        if self.assistant is not None and isinstance(self.assistant, SimulatedAssistant) \
                and now - self.intended.arrival > limit:
            reasons.append("intended")
        return reasons

    def tick(self, merged: np.ndarray, now: float) -> AssistOutput:
        """One command from the merged scan ``(720,)`` and the latest joystick and odometry."""
        started = _time.perf_counter()
        self.last_tick = now
        self.ticks += 1
        stale = self.stale(now)
        (stick, pressed), (pose, velocity) = self.joy.value, self.odom.value
        driver = stick[None]  # (1, 2)
        robot = RobotObservation(now, pose[None], velocity[None], merged[None].astype(np.float64),
                                 np.zeros(1, dtype=bool))
        help_on = np.array([pressed])
        assistant, error = driver.copy(), None
        if self.assistant is not None and not stale:
            seen = AssistantObservation(robot, driver, self.intended.value[None], help_on)
            try:
                assistant = assistant_command(self.assistant, seen)
                if assistant.shape != (1, 2) or not np.isfinite(assistant).all():
                    raise ValueError(f"the assistant returned {assistant.tolist()}")
                assistant = np.clip(assistant, -1.0, 1.0)
            except Exception as failure:  # any failure of a model leaves the driver in control
                error = f"{type(failure).__name__}: {failure}"[:300]
                self.model_failures += 1
                self.last_model_error = error
                assistant = driver.copy()
        arbitrated, steering = arbitrate(driver, assistant, help_on if error is None else np.zeros(1, bool),
                                         self.arbitration)
        if self.assistant is None:
            steering[:] = Steering.DRIVER
        twist = self.spec.joystick_to_twist(arbitrated)
        command, debrief = self.safety.filter(twist, merged[None].astype(np.float64), velocity[None],
                                              odom_poses=pose[None], memory=self._memory)
        self._memory = debrief.memory
        command = command[0]
        if stale:
            command = np.zeros(2)
            self.stale_stops += 1
        status = {"tick": self.ticks, "steering": Steering(int(steering[0])).name.lower(), "help": bool(pressed),
                  "driver": _round(stick), "assistant": _round(assistant[0]), "command": _round(command),
                  "safety": int(debrief.action[0]), "nearest": round(float(debrief.nearest[0]), 3),
                  "failsafe": stale, "model_error": error, "model_failures": self.model_failures,
                  "compute_ms": round(1e3 * (_time.perf_counter() - started), 3)}
        return self._out(command, assistant[0] if error is None and self.assistant is not None else np.zeros(2),
                         status, now)

    def check(self, now: float) -> AssistOutput | None:
        """The failsafe timer: a zero command when an input turned stale since the last command (at once), and
        then again every period while it stays stale (no scans may be arriving to make ticks)."""
        stale = self.stale(now)
        if not stale:
            return None
        moving = bool(np.any(self.last_command != 0))
        if not moving and now - self.last_output < 1.0 / self.config.rate:
            return None
        self.stale_stops += 1
        status = {"tick": self.ticks, "steering": "none", "help": False, "command": [0.0, 0.0], "failsafe": stale,
                  "model_error": None, "model_failures": self.model_failures}
        return self._out(np.zeros(2), np.zeros(2), status, now)

    def stop(self) -> AssistOutput:
        """The zero command to publish when the node stops."""
        status = {"tick": self.ticks, "steering": "none", "command": [0.0, 0.0], "failsafe": ["stopped"],
                  "model_failures": self.model_failures}
        return self._out(np.zeros(2), np.zeros(2), status, self.last_output)

    def _out(self, command: np.ndarray, assistant: np.ndarray, status: dict, now: float) -> AssistOutput:
        self.last_command = np.asarray(command, dtype=np.float64)
        self.last_output = now
        status["last_model_error"] = self.last_model_error
        return AssistOutput(self.last_command, np.asarray(assistant, dtype=np.float64), status)


def _stick(axes, source, role: str) -> np.ndarray:
    """``[linear, angular]`` in [-1, 1] from a Joy's axes through the topic map's axes and scale."""
    needed = max(source.linear_axis, source.angular_axis)
    if len(axes) <= needed:
        raise InputError(source.topic, "axes", list(axes), f"a Joy with an axis {needed} ({role}; set "
                         "linear_axis/angular_axis in the topic map)")
    stick = np.array([float(axes[source.linear_axis]) * source.scale[0],
                      float(axes[source.angular_axis]) * source.scale[-1]])
    if not np.isfinite(stick).all():
        raise InputError(source.topic, "axes", list(axes), "finite axes")
    return np.clip(stick, -1.0, 1.0)


def _round(values) -> list[float]:
    return [round(float(v), 4) for v in np.asarray(values).reshape(-1)]
