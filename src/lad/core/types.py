"""SI value types shared by every layer (REP 103: x forward, y left, yaw counter-clockwise)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.core.errors import ConfigError


def _finite(name: str, value: float, owner: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(owner, name, value, "a finite number")
    return value


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A planar pose in some frame (the frame is in the variable's name, e.g. ``goal_map``)."""

    x: float  # [m]
    y: float  # [m]
    yaw: float = 0.0  # [rad], counter-clockwise from +x

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            object.__setattr__(self, name, _finite(name, getattr(self, name), "Pose2D"))

    def as_array(self) -> np.ndarray:
        """``[x, y, yaw]`` as a float64 array of shape (3,)."""
        return np.array([self.x, self.y, self.yaw], dtype=np.float64)

    @classmethod
    def from_array(cls, a) -> Pose2D:
        """Build from any sequence ``[x, y, yaw]``."""
        return cls(float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True, slots=True)
class Twist:
    """A planar velocity in base_link."""

    linear: float  # [m/s], positive forward
    angular: float  # [rad/s], positive counter-clockwise

    def __post_init__(self) -> None:
        object.__setattr__(self, "linear", _finite("linear", self.linear, "Twist"))
        object.__setattr__(self, "angular", _finite("angular", self.angular, "Twist"))


@dataclass(frozen=True, slots=True)
class JoystickCommand:
    """A joystick deflection normalised to [-1, 1] per axis; a wheelchair spec maps it to a Twist."""

    linear: float  # [-1, 1], forward positive
    angular: float  # [-1, 1], left (counter-clockwise) positive

    def __post_init__(self) -> None:
        for name in ("linear", "angular"):
            v = _finite(name, getattr(self, name), "JoystickCommand")
            if not -1.0 <= v <= 1.0:
                raise ConfigError("JoystickCommand", name, v, "a value in [-1, 1]")
            object.__setattr__(self, name, v)


@dataclass(frozen=True, slots=True, kw_only=True)
class ScanSpec:
    """Layout of a laser scan: ``n_channels`` beams from ``angle_min``, spaced evenly with ``endpoint=False``.

    The merged scan of lad is the full circle: 720 channels, channel 0 straight ahead, counter-clockwise.
    """

    n_channels: int = 720
    angle_min: float = 0.0  # [rad]
    fov: float = 2.0 * math.pi  # [rad], angular extent; beams at angle_min + k * fov / n_channels
    range_min: float = 0.0  # [m]
    range_max: float = 30.0  # [m]

    def __post_init__(self) -> None:
        if int(self.n_channels) != self.n_channels or self.n_channels < 1:
            raise ConfigError("ScanSpec", "n_channels", self.n_channels, "a positive integer")
        if not 0.0 < self.fov <= 2.0 * math.pi + 1e-12:
            raise ConfigError("ScanSpec", "fov", self.fov, "an angle in (0, 2*pi] radians")
        if not 0.0 <= self.range_min < self.range_max:
            raise ConfigError("ScanSpec", "range_max", self.range_max, f"a range above range_min={self.range_min}")

    @property
    def angle_increment(self) -> float:
        """[rad] between neighbouring channels."""
        return self.fov / self.n_channels

    @property
    def full_circle(self) -> bool:
        """True when the beams cover 360° (the last beam is followed by the first)."""
        return abs(self.fov - 2.0 * math.pi) < 1e-9

    def angles(self) -> np.ndarray:
        """Beam angles [rad], shape (n_channels,)."""
        return self.angle_min + self.angle_increment * np.arange(self.n_channels, dtype=np.float64)
