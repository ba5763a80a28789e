"""A laser scanner mounted on a wheelchair: where it sits and what it measures."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.core.errors import SpecError


@dataclass(frozen=True, kw_only=True)
class ScannerSpec:
    """One planar laser scanner, as in a ``sensor_msgs/LaserScan`` header plus its mount.

    Beam ``k`` points at ``angle_min + k * angle_increment`` [rad] in the scanner's own frame, for
    ``k = 0 .. n_beams - 1``. A full-circle scanner has ``n_beams * angle_increment == 2 pi`` (no repeated
    beam, ``endpoint=False`` spacing).
    """

    name: str
    x: float  # [m] mount position in base_link
    y: float  # [m]
    yaw: float  # [rad] mount heading in base_link
    angle_min: float  # [rad] first beam, in the scanner frame
    angle_increment: float  # [rad] between beams, > 0
    n_beams: int
    range_min: float = 0.02  # [m] readings closer than this are not reported (nan)
    range_max: float = 4.0  # [m] nothing hit within this range reads +inf
    noise_std: float = 0.0  # [m] standard deviation of Gaussian range noise

    def __post_init__(self) -> None:
        src = f"scanner {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise SpecError(src, "name", self.name, "a non-empty string")
        for f in ("x", "y", "yaw", "angle_min", "angle_increment", "range_min", "range_max", "noise_std"):
            v = getattr(self, f)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise SpecError(src, f, v, "a finite number")
            object.__setattr__(self, f, float(v))
        if isinstance(self.n_beams, bool) or int(self.n_beams) != self.n_beams or self.n_beams < 1:
            raise SpecError(src, "n_beams", self.n_beams, "a positive integer")
        object.__setattr__(self, "n_beams", int(self.n_beams))
        if self.angle_increment <= 0:
            raise SpecError(src, "angle_increment", self.angle_increment, "a positive angle in radians")
        if self.fov > 2 * math.pi + 1e-9:
            raise SpecError(src, "fov", self.fov, "a field of view of at most 2*pi rad (360°)")
        if not 0 <= self.range_min < self.range_max:
            raise SpecError(src, "range_max", self.range_max, f"a range above range_min = {self.range_min} m")
        if self.noise_std < 0:
            raise SpecError(src, "noise_std", self.noise_std, "a standard deviation >= 0 m")

    @classmethod
    def from_fov(cls, *, name: str, x: float, y: float, yaw: float, fov: float, resolution: float,
                 range_max: float, range_min: float = 0.02, noise_std: float = 0.0) -> ScannerSpec:
        """A scanner centred on its heading: ``fov`` [rad] sampled every ``resolution`` [rad].

        A 360° scanner gets ``fov / resolution`` beams; a narrower one gets one more, so both edges are beams.
        """
        full = abs(fov - 2 * math.pi) < 1e-9
        n = int(round(fov / resolution)) + (0 if full else 1)
        angle_min = 0.0 if full else -fov / 2
        return cls(name=name, x=x, y=y, yaw=yaw, angle_min=angle_min, angle_increment=resolution, n_beams=n,
                   range_min=range_min, range_max=range_max, noise_std=noise_std)

    @property
    def fov(self) -> float:
        """[rad] angular extent covered by the beams (n_beams * increment for a full circle)."""
        return self.angle_increment * (self.n_beams if self.full_circle else self.n_beams - 1)

    @property
    def full_circle(self) -> bool:
        """True when the beams wrap around the full circle."""
        return abs(self.n_beams * self.angle_increment - 2 * math.pi) < 1e-9

    @property
    def mount(self) -> np.ndarray:
        """``[x, y, yaw]`` of the scanner in base_link, shape (3,)."""
        return np.array([self.x, self.y, self.yaw])

    def beam_angles(self) -> np.ndarray:
        """Beam angles [rad] in the scanner frame, shape (n_beams,)."""
        return self.angle_min + self.angle_increment * np.arange(self.n_beams, dtype=np.float64)
