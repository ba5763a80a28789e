"""Wheelchair specifications: body, drive, limits, joystick mapping and scanners.

A :class:`WheelchairSpec` is everything the simulator needs to know about one wheelchair model. Built-in
presets live in ``lad/sim/specs/*.yaml`` (``arta``, ``arty``); :func:`get_spec` returns a preset by name or
loads any YAML file with the same layout (see :mod:`lad.sim.spec_yaml` for the file format).

Example:
    >>> from lad.sim.spec import get_spec
    >>> arta = get_spec("arta")
    >>> arta.joystick_to_twist([[1.0, 0.0]]).tolist()
    [[1.0, 0.0]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import cached_property

import numba as nb
import numpy as np

from lad.core.errors import InputError, SpecError
from lad.core.geometry import circumscribed_radius, inscribed_radius, points_in_polygon, polygon_area
from lad.sim.scanner import ScannerSpec

#: Plausibility bounds for a powered wheelchair; a value outside them is almost certainly a unit mistake.
MAX_PLAUSIBLE_SPEED = 5.0  # [m/s]
MAX_PLAUSIBLE_ANGULAR_SPEED = 2.0 * math.pi  # [rad/s]
MAX_PLAUSIBLE_LINEAR_ACCELERATION = 20.0  # [m/s²]
MAX_PLAUSIBLE_ANGULAR_ACCELERATION = 40.0  # [rad/s²]
MAX_PLAUSIBLE_SIZE = 3.0  # [m] farthest footprint vertex from the drive axle's midpoint
MAX_SCANNER_OVERHANG = 0.25  # [m] how far a scanner may sit outside the footprint's bounding box
MAX_SCANNER_RANGE = 100.0  # [m]
MAX_SCANNER_NOISE = 0.5  # [m]


def _orient(a, b, c) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _segments_touch(a, b, c, d) -> bool:
    """Closed segments ab and cd meet (touching and collinear overlap included)."""
    o1, o2, o3, o4 = _orient(c, d, a), _orient(c, d, b), _orient(a, b, c), _orient(a, b, d)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True

    def on(p, q, r):  # r collinear with pq: within its box?
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])

    return ((o1 == 0 and on(c, d, a)) or (o2 == 0 and on(c, d, b))
            or (o3 == 0 and on(a, b, c)) or (o4 == 0 and on(a, b, d)))


def polygon_problem(polygon: np.ndarray) -> str:
    """Why ``polygon`` ``(M, 2)`` is not a simple polygon, or ``""`` when it is one.

    Simple means: at least 3 distinct consecutive vertices, non-zero area, and no edge meeting another edge
    except its two neighbours at their shared vertex (which rules out self-intersecting, "figure eight" and
    folded-back outlines). The outline closes implicitly: do not repeat the first vertex at the end.
    """
    m = polygon.shape[0]
    if m < 3:
        return f"has {m} vertices; a polygon needs at least 3"
    for i in range(m):
        if np.array_equal(polygon[i], polygon[(i + 1) % m]):
            hint = " (do not repeat the first vertex at the end)" if i == m - 1 else ""
            return f"vertices {i} and {(i + 1) % m} coincide{hint}"
    for i in range(m):
        a, b = polygon[i], polygon[(i + 1) % m]
        nxt = polygon[(i + 2) % m]
        if _orient(a, b, nxt) == 0 and np.dot(b - a, nxt - b) < 0:
            return f"folds back on itself at vertex {(i + 1) % m}"
        for j in range(i + 2, m):
            if i == 0 and j == m - 1:
                continue  # neighbours through the closing edge
            if _segments_touch(a, b, polygon[j], polygon[(j + 1) % m]):
                return f"is self-intersecting: edge {i} meets edge {j}"
    if abs(polygon_area(polygon)) < 1e-12:
        return "has zero area"
    return ""


def _number(source: str, name: str, value, *, low: float, high: float, low_open: bool, unit: str) -> float:
    expected = f"a number in {'(' if low_open else '['}{low:g}, {high:g}] {unit}".rstrip()
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SpecError(source, name, value, expected)
    value = float(value)
    if not math.isfinite(value) or value > high or value < low or (low_open and value == low):
        raise SpecError(source, name, value, expected)
    return value


@nb.njit(cache=True)
def _joystick_to_twist(cmd, deadzone, exponent, limits, out) -> bool:
    """Kernel of :meth:`WheelchairSpec.joystick_to_twist`: ``(B, 2)`` deflections to twists into ``out``
    ``(B, 2)``; False at a non-finite input (one pass instead of a dozen numpy calls)."""
    for b in range(cmd.shape[0]):
        for axis in range(2):
            c = cmd[b, axis]
            if not np.isfinite(c):
                return False
            magnitude = min(max((abs(c) - deadzone) / (1.0 - deadzone), 0.0), 1.0) ** exponent
            if axis == 1:
                scale = limits[2]
            else:
                scale = limits[0] if c >= 0.0 else limits[1]
            out[b, axis] = magnitude * scale if c >= 0.0 else -magnitude * scale
    return True


@nb.njit(cache=True)
def _twist_to_joystick(twist, deadzone, exponent, limits, out) -> bool:
    """Kernel of :meth:`WheelchairSpec.twist_to_joystick` (it runs every tick for every driver and assistant):
    ``(B, 2)`` twists to deflections into ``out`` ``(B, 2)``; False at a non-finite input."""
    reverse = limits[1] if limits[1] > 0.0 else np.inf
    for b in range(twist.shape[0]):
        for axis in range(2):
            t = twist[b, axis]
            if not np.isfinite(t):
                return False
            if axis == 1:
                scaled = t / limits[2]
            else:
                scaled = t / limits[0] if t >= 0.0 else t / reverse
            scaled = min(max(scaled, -1.0), 1.0)
            if scaled == 0.0:
                out[b, axis] = 0.0
            else:
                deflection = deadzone + (1.0 - deadzone) * abs(scaled) ** (1.0 / exponent)
                out[b, axis] = deflection if scaled > 0.0 else -deflection
    return True


# A dtype object, not the scalar type: numpy converts a type to a dtype on every call (the mappings run every tick).
_FLOAT64 = np.dtype(np.float64)


@dataclass(frozen=True, kw_only=True, eq=False)
class WheelchairSpec:
    """A differential-drive wheelchair: its body, drive, limits, joystick mapping and laser scanners.

    base_link has x forward, y left and its origin at the midpoint between the two drive wheels. The
    footprint is stored as a read-only float64 ``(M, 2)`` array, counter-clockwise. Accelerations limit
    deceleration too.

    Args:
        name: short identifier, e.g. ``"arta"``.
        description: one line for people.
        footprint: ``(M, 2)`` simple polygon in base_link [m] that contains the origin.
        wheel_separation: [m] between the drive wheels' contact points.
        wheel_radius: [m] of the drive wheels.
        max_linear_speed: [m/s] forward.
        max_reverse_speed: [m/s] backwards, as a positive number.
        max_angular_speed: [rad/s] either way.
        max_linear_acceleration: [m/s²] also the deceleration limit.
        max_angular_acceleration: [rad/s²] also the deceleration limit.
        joystick_deadzone: fraction of each joystick axis around 0 that reads as 0, in [0, 0.5].
        joystick_exponent: response curve of each axis beyond the deadzone (1 = linear, 2 = gentle near 0).
        scanners: the laser scanners, each with its mount in base_link.
        max_wheel_speed: [m/s] the speed limit each drive wheel's rim shares between linear and angular motion,
            ``|v| + |w| * wheel_separation / 2 <= max_wheel_speed``, as on a real chair (turning while driving
            at full speed is then slower, and a command beyond it is scaled down, keeping its curvature);
            ``None`` limits the linear and angular speeds independently.
    """

    name: str
    description: str = ""
    footprint: np.ndarray  # (M, 2) [m] base_link, counter-clockwise
    wheel_separation: float  # [m]
    wheel_radius: float  # [m]
    max_linear_speed: float  # [m/s] forward
    max_reverse_speed: float  # [m/s] backwards, positive
    max_angular_speed: float  # [rad/s]
    max_linear_acceleration: float  # [m/s²], also deceleration
    max_angular_acceleration: float  # [rad/s²], also deceleration
    joystick_deadzone: float = 0.05  # [-] fraction of each axis
    joystick_exponent: float = 1.0  # [-] 1 = linear response
    scanners: tuple[ScannerSpec, ...] = field(default_factory=tuple)
    max_wheel_speed: float | None = None  # [m/s] shared by linear and angular motion; None: independent

    def __post_init__(self) -> None:
        src = f"WheelchairSpec {self.name!r}"
        if not isinstance(self.name, str) or not self.name.strip():
            raise SpecError(src, "name", self.name, "a non-empty string such as 'arta'")
        if not isinstance(self.description, str):
            raise SpecError(src, "description", self.description, "a string")
        object.__setattr__(self, "footprint", self._checked_footprint(src))
        self._check_numbers(src)
        self._check_scanners(src)

    def _checked_footprint(self, src: str) -> np.ndarray:
        expected = "a list of at least 3 [x, y] vertices in metres forming a simple polygon around (0, 0)"
        try:
            polygon = np.array(self.footprint, dtype=np.float64)
        except (TypeError, ValueError):
            raise SpecError(src, "footprint", self.footprint, expected) from None
        if polygon.ndim != 2 or polygon.shape[1] != 2 or not np.all(np.isfinite(polygon)):
            raise SpecError(src, "footprint", self.footprint, expected)
        problem = polygon_problem(polygon)
        if problem:
            raise SpecError(src, "footprint", polygon.tolist(), expected, problem)
        if polygon_area(polygon) < 0:
            polygon = polygon[::-1].copy()
        if not points_in_polygon(np.zeros((1, 2)), polygon)[0] or inscribed_radius(polygon) <= 0.0:
            raise SpecError(src, "footprint", polygon.tolist(), expected,
                            "does not contain the origin (the midpoint of the drive wheels) in its interior")
        if circumscribed_radius(polygon) > MAX_PLAUSIBLE_SIZE:
            raise SpecError(src, "footprint", polygon.tolist(),
                            f"vertices within {MAX_PLAUSIBLE_SIZE} m of the origin (coordinates are metres)")
        polygon.setflags(write=False)
        return polygon

    def _check_numbers(self, src: str) -> None:
        def check(name, low, high, unit, low_open=True):
            value = _number(src, name, getattr(self, name), low=low, high=high, low_open=low_open, unit=unit)
            object.__setattr__(self, name, value)

        half_width = float(np.max(np.abs(self.footprint[:, 1])))
        check("wheel_separation", 0.0, 2.0 * half_width, "m (within the footprint's width)")
        check("wheel_radius", 0.0, 1.0, "m")
        check("max_linear_speed", 0.0, MAX_PLAUSIBLE_SPEED, "m/s")
        check("max_reverse_speed", 0.0, MAX_PLAUSIBLE_SPEED, "m/s (a positive magnitude)", low_open=False)
        check("max_angular_speed", 0.0, MAX_PLAUSIBLE_ANGULAR_SPEED, "rad/s")
        check("max_linear_acceleration", 0.0, MAX_PLAUSIBLE_LINEAR_ACCELERATION, "m/s²")
        check("max_angular_acceleration", 0.0, MAX_PLAUSIBLE_ANGULAR_ACCELERATION, "rad/s²")
        check("joystick_deadzone", 0.0, 0.5, "(fraction of the axis)", low_open=False)
        check("joystick_exponent", 0.0, 5.0, "(1 = linear)")
        if self.max_wheel_speed is not None:
            check("max_wheel_speed", 0.0, MAX_PLAUSIBLE_SPEED, "m/s (or None: independent linear and angular limits)")

    def _check_scanners(self, src: str) -> None:
        scanners = self.scanners
        if isinstance(scanners, ScannerSpec) or not isinstance(scanners, (tuple, list)):
            raise SpecError(src, "scanners", scanners, "a sequence of ScannerSpec")
        scanners = tuple(scanners)
        x_lo, y_lo = self.footprint.min(axis=0) - MAX_SCANNER_OVERHANG
        x_hi, y_hi = self.footprint.max(axis=0) + MAX_SCANNER_OVERHANG
        seen: set[str] = set()
        for i, scanner in enumerate(scanners):
            where = f"scanners[{i}]"
            if not isinstance(scanner, ScannerSpec):
                raise SpecError(src, where, scanner, "a ScannerSpec")
            if scanner.name in seen:
                raise SpecError(src, f"{where}.name", scanner.name, "a name unique among the scanners")
            seen.add(scanner.name)
            if not (x_lo <= scanner.x <= x_hi and y_lo <= scanner.y <= y_hi):
                raise SpecError(src, f"{where}.x/y", [scanner.x, scanner.y],
                                f"a mount within {MAX_SCANNER_OVERHANG} m of the footprint, i.e. x in "
                                f"[{x_lo:.3g}, {x_hi:.3g}] and y in [{y_lo:.3g}, {y_hi:.3g}] m")
            if scanner.range_max > MAX_SCANNER_RANGE:
                raise SpecError(src, f"{where}.range_max", scanner.range_max,
                                f"a range of at most {MAX_SCANNER_RANGE:g} m")
            if scanner.noise_std > MAX_SCANNER_NOISE:
                raise SpecError(src, f"{where}.noise_std", scanner.noise_std,
                                f"a standard deviation of at most {MAX_SCANNER_NOISE:g} m")
        object.__setattr__(self, "scanners", scanners)

    # -- derived geometry -------------------------------------------------------------------------------

    @cached_property
    def circumscribed_radius(self) -> float:
        """[m] radius of the smallest circle around the origin that contains the footprint."""
        return circumscribed_radius(self.footprint)

    @cached_property
    def inscribed_radius(self) -> float:
        """[m] radius of the largest circle around the origin inside the footprint."""
        return inscribed_radius(self.footprint)

    @cached_property
    def limits(self) -> np.ndarray:
        """Read-only ``(7,)`` float64 array of the limits the kernels take (:mod:`lad.core.kinematics`).

        ``[max_linear_speed [m/s], max_reverse_speed [m/s], max_angular_speed [rad/s],
        max_linear_acceleration [m/s²], max_angular_acceleration [rad/s²], max_wheel_speed [m/s] (0: none),
        half_track [m] (half the wheel separation)]``.
        """
        limits = np.array([self.max_linear_speed, self.max_reverse_speed, self.max_angular_speed,
                           self.max_linear_acceleration, self.max_angular_acceleration,
                           self.max_wheel_speed or 0.0, 0.5 * self.wheel_separation], dtype=np.float64)
        limits.setflags(write=False)
        return limits

    @property
    def length(self) -> float:
        """[m] extent of the footprint along x (front to back)."""
        return float(np.ptp(self.footprint[:, 0]))

    @property
    def width(self) -> float:
        """[m] extent of the footprint along y (side to side)."""
        return float(np.ptp(self.footprint[:, 1]))

    # -- joystick -------------------------------------------------------------------------------------------

    def joystick_to_twist(self, cmd) -> np.ndarray:
        """Map joystick deflections to velocity commands.

        Each axis is clipped to [-1, 1] (a real stick cannot go further), then the deadzone reads as 0 and the
        rest of the axis is rescaled to [0, 1] and raised to ``joystick_exponent``. Forward deflection scales
        ``max_linear_speed``, backward ``max_reverse_speed``, sideways ``max_angular_speed`` (left positive).

        Args:
            cmd: ``(B, 2)`` (or ``(2,)``) normalised ``[linear, angular]`` deflections.

        Returns:
            ``(B, 2)`` (or ``(2,)``) ``[linear [m/s], angular [rad/s]]``.

        Raises:
            InputError: the command has the wrong shape or is not finite.
        """
        cmd = np.asarray(cmd, _FLOAT64)
        shape = cmd.shape
        if len(shape) not in (1, 2) or shape[-1] != 2:
            raise InputError("joystick_to_twist", "cmd", shape, "an array of shape (B, 2) or (2,)")
        batch = cmd if len(shape) == 2 else cmd.reshape(1, 2)
        out = np.empty(batch.shape)
        if not _joystick_to_twist(batch, self.joystick_deadzone, self.joystick_exponent, self.limits, out):
            raise InputError("joystick_to_twist", "cmd", cmd.tolist(), "finite joystick values in [-1, 1]")
        return out if len(shape) == 2 else out.reshape(shape)

    def twist_to_joystick(self, twist) -> np.ndarray:
        """Inverse of :meth:`joystick_to_twist`: the deflection ``(B, 2)`` that commands ``twist`` ``(B, 2)``.

        Velocities beyond the limits map to full deflection; zero maps to the stick at rest.
        """
        twist = np.asarray(twist, _FLOAT64)
        shape = twist.shape
        if len(shape) == 0 or shape[-1] != 2:
            raise InputError("twist_to_joystick", "twist", twist.tolist(), "finite values of shape (B, 2)")
        batch = np.ascontiguousarray(twist if len(shape) == 2 else twist.reshape(-1, 2))
        out = np.empty(batch.shape)
        if not _twist_to_joystick(batch, self.joystick_deadzone, self.joystick_exponent, self.limits, out):
            raise InputError("twist_to_joystick", "twist", twist.tolist(), "finite values of shape (B, 2)")
        return out if len(shape) == 2 else out.reshape(shape)

    # -- comparison -----------------------------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, WheelchairSpec):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) if f.name == "footprint"
            else getattr(self, f.name) == getattr(other, f.name)
            for f in fields(self)
        )

    def __hash__(self) -> int:
        return hash(tuple(self.footprint.tobytes() if f.name == "footprint" else getattr(self, f.name)
                          for f in fields(self)))


_YAML_API = ("get_spec", "list_specs", "load_spec", "spec_to_yaml")


def __getattr__(name: str):
    # The YAML layer lives in lad.sim.spec_yaml (it imports this module); re-exported lazily here so that
    # `from lad.sim.spec import get_spec` works whichever module is imported first.
    if name in _YAML_API:
        from lad.sim import spec_yaml

        return getattr(spec_yaml, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["WheelchairSpec", "polygon_problem", *_YAML_API]
