"""The safety layer: the last filter before the wheelchair, from the robot's own merged scan (thesis §3.2.6).

Like Navigation2's collision monitor it is a separate filter downstream of whoever commands the wheelchair
(after arbitration), with a stop and a slow-down zone along the direction of motion. Three modes:

- ``collision_avoidance``: only the magnitude of the command is capped; the sign of each axis is kept (an
  axis may be zeroed, never reversed). Two stages, per wheelchair and tick:

  1. *Slow-down and stop zones* (the comfort law): the free distance ``d`` along the direction of motion is
     that of the nearest reading in the corridor the footprint's lateral extent (plus the margin) sweeps
     straight ahead (``v > 0``) or behind (``v < 0``). The linear speed is capped to the least of a linear
     ramp, full speed at ``slow_down_distance`` down to 0 at ``stop_distance``, and the speed that can still
     stop within ``d - stop_distance`` after one control period of latency:
     ``|v| * T + v² / (2 a) <= d - stop_distance``.
  2. *Verification* (the guarantee): the command is accepted only if the footprint, inflated by
     ``footprint_margin``, touches no reading along the trajectory the wheelchair will follow: the current
     velocities ramping towards the command at the acceleration limits for one period, then braking to rest.
     This covers turning commands (the corners swing out along the arc), rotation in place and the velocity
     the wheelchair still has. A reading already inside the margin may not come any closer (sliding past it
     at the same clearance is allowed). If it fails, the largest safe command of the family
     ``(s·v, ω) -> (0, s·ω) -> (0, 0)`` is found by bisection: first the linear speed goes, then the rotation.
     Stopping is always the last resort; if even braking now fails the check (a reading turned up where the
     chair can no longer keep its margin) the action says ``UNAVOIDABLE``. Because "brake now" at the next
     tick is the tail of the trajectory verified now, a wheelchair that starts at rest in free space always
     keeps a safe way to stop, as long as it sees what it could hit.

- ``obstacle_avoidance``: first bends the angular command away from readings inside the slow-down zone (a
  repulsion weighted by proximity, from the nearest reading on each side ahead of the axle when driving
  forwards, behind it when reversing), then applies collision avoidance as the backstop.
- ``off``: commands pass unchanged.

Readings: ``nan`` (invalid) are ignored, ``+inf`` (no return) is free. Ranges are measured from base_link's
origin at the given channel angles. Scanners have blind spots next to the body (ARTA sees nothing just
beside its rear half, nor right in front of its front edge); with ``odom_poses`` and the wheelchair's
scanners, the filter remembers readings that moved into a blind spot, and the unseen space behind them
(:mod:`lad.control.safety_memory`). Without the memory, a turn can swing the footprint into something the
scanners saw a moment ago and no longer see.

The footprint's convex hull is used for the checks (exact for ARTA and ARTY, conservative otherwise).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lad.control.safety_kernels import (
    SAMPLE_SPACING,
    SafetyGeometry,
    filter_batch,
    predict_trajectory,
    safety_params,
    sample_buffer,
)
from lad.control.safety_memory import CAPACITY, SafetyMemory, blind_zone_grid, channel_windows
from lad.core.errors import ConfigError, InputError
from lad.core.geometry import polygon_area
from lad.core.kinematics import N_LIMITS, limit_command

# dtype objects, not the scalar types: numpy converts a type to a dtype on every call.
_FLOAT64, _INT8, _INT64 = np.dtype(np.float64), np.dtype(np.int8), np.dtype(np.int64)

__all__ = ["SafetyAction", "SafetyConfig", "SafetyDebrief", "SafetyFilter", "SafetyMemory", "SafetyMode"]


class SafetyMode(str, enum.Enum):
    """What the safety layer does near obstacles."""

    COLLISION_AVOIDANCE = "collision_avoidance"
    OBSTACLE_AVOIDANCE = "obstacle_avoidance"
    OFF = "off"


class SafetyAction(enum.IntFlag):
    """What the filter did to a wheelchair's command in a tick (flags, combined with ``|``)."""

    NONE = 0
    LINEAR_LIMITED = 1  # |v| reduced
    ANGULAR_LIMITED = 2  # |ω| reduced
    STOPPED = 4  # the command was not zero, the output is
    BENT = 8  # obstacle avoidance changed the angular command
    UNAVOIDABLE = 16  # even braking now fails the check: the margin (not necessarily contact) cannot be kept
    MEMORY_FULL = 32  # the blind-spot memory had no room for everything it should remember


@dataclass(frozen=True, kw_only=True)
class SafetyConfig:
    """Zones, margins and the braking the safety layer relies on.

    Args:
        mode: a :class:`SafetyMode` or its name.
        stop_distance: [m] free distance kept ahead of (or behind) the footprint when it stops for a reading
            in its path. Keep it above the corners' swing when turning in place (about 0.07 m for ARTA) plus
            the margin, or the wheelchair cannot turn away from a wall it stopped at.
        slow_down_distance: [m] from here down to ``stop_distance`` the speed limit ramps linearly to 0;
            also the reach of obstacle avoidance's repulsion.
        footprint_margin: [m] clearance kept around the footprint along the verified trajectory, also
            sideways; covers the range noise of the scanners and the tick's prediction error.
        control_period: [s] time between two commands (the latency until the next one can act).
        linear_deceleration: [m/s²] braking the filter relies on; ``None`` uses the wheelchair's
            acceleration limit. Never more than the wheelchair achieves.
        angular_deceleration: [rad/s²] likewise for rotation.
        avoidance_gain: [-] obstacle avoidance: the angular correction for a reading at the footprint, as a
            fraction of the maximum angular speed (it falls with the square of the distance, to 0 at
            ``slow_down_distance``).
    """

    mode: SafetyMode = SafetyMode.COLLISION_AVOIDANCE
    stop_distance: float = 0.15  # [m]
    slow_down_distance: float = 0.6  # [m]
    footprint_margin: float = 0.04  # [m]
    control_period: float = 0.1  # [s]
    linear_deceleration: float | None = None  # [m/s²]
    angular_deceleration: float | None = None  # [rad/s²]
    avoidance_gain: float = 0.8  # [-]

    def __post_init__(self) -> None:
        src = "SafetyConfig"
        try:
            object.__setattr__(self, "mode", SafetyMode(self.mode))
        except ValueError:
            raise ConfigError(src, "mode", self.mode,
                              "one of " + ", ".join(repr(m.value) for m in SafetyMode)) from None

        def number(name, low, high, unit, *, low_open=False, optional=False):
            value = getattr(self, name)
            if optional and value is None:
                return
            ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
            if not ok or value > high or value < low or (low_open and value == low):
                raise ConfigError(src, name, value, f"a number in {'(' if low_open else '['}{low:g}, {high:g}] {unit}")
            object.__setattr__(self, name, float(value))

        number("stop_distance", 0.0, 5.0, "m")
        number("slow_down_distance", 0.0, 10.0, "m", low_open=True)
        if self.slow_down_distance <= self.stop_distance:
            raise ConfigError(src, "slow_down_distance", self.slow_down_distance,
                              f"a distance above stop_distance = {self.stop_distance} m")
        number("footprint_margin", 0.0, 0.5, "m")
        number("control_period", 0.0, 2.0, "s", low_open=True)
        number("linear_deceleration", 0.0, 50.0, "m/s²", low_open=True, optional=True)
        number("angular_deceleration", 0.0, 100.0, "rad/s²", low_open=True, optional=True)
        number("avoidance_gain", 0.0, 10.0, "(fraction of the maximum angular speed)")


class SafetyDebrief(NamedTuple):
    """What the filter did, per wheelchair (for traces and metrics).

    Attributes:
        scale: ``(B, 2)`` output / input per axis (1 where the input is 0); in obstacle avoidance the angular
            ratio includes the bending.
        nearest: ``(B,)`` [m] distance from the footprint to the nearest valid reading (remembered ones
            included), ``inf`` when there is none.
        free_distance: ``(B,)`` [m] free distance along the direction of the commanded linear motion (the
            corridor of stage 1), ``inf`` when the corridor is clear or the command has no linear part.
        action: ``(B,)`` int8 :class:`SafetyAction` flags.
        memory: the readings remembered in blind spots, to pass to the next call; ``None`` without odometry.
    """

    scale: np.ndarray  # (B, 2)
    nearest: np.ndarray  # (B,) [m]
    free_distance: np.ndarray  # (B,) [m]
    action: np.ndarray  # (B,) int8
    memory: SafetyMemory | None = None


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull ``(H, 2)`` of ``points (M, 2)`` (monotone chain, collinear points dropped)."""
    pts = sorted(set(map(tuple, np.asarray(points, dtype=np.float64).tolist())))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    upper: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=np.float64)


class SafetyFilter:
    """The safety layer of one wheelchair model; one instance filters any batch (it holds only geometry).

    Args:
        footprint: ``(M, 2)`` [m] outline in base_link (``spec.footprint``), around the origin.
        scan_angles: ``(C,)`` [rad] direction of each channel of the merged scan in base_link (lad's merged
            scan: ``k * 2 pi / 720``).
        limits: ``(5,)`` ``[max_linear_speed [m/s], max_reverse_speed [m/s], max_angular_speed [rad/s],
            max_linear_acceleration [m/s²], max_angular_acceleration [rad/s²]]``, or ``(7,)`` with
            ``max_wheel_speed [m/s]`` (0: none) and ``half_track [m]`` (``spec.limits``;
            :func:`lad.core.kinematics.limit_command`).
        config: zones, margins and mode.
        scanners: the wheelchair's scanners (``spec.scanners``, or anything with ``x, y, yaw, angle_min,
            angle_increment, n_beams, range_min, range_max``); needed only to remember readings in blind
            spots (``filter(..., odom_poses=...)``).

    Example:
        >>> import numpy as np
        >>> box = np.array([[-0.3, -0.34], [0.8, -0.34], [0.8, 0.34], [-0.3, 0.34]])
        >>> angles = np.arange(720) * 2 * np.pi / 720
        >>> safety = SafetyFilter(box, angles, np.array([1.0, 0.5, 1.0, 0.8, 1.5]))
        >>> wall = np.where(np.abs(np.sin(angles)) < 0.2, 1.2 / np.maximum(np.cos(angles), 1e-9), np.inf)
        >>> wall[np.cos(angles) < 0] = np.inf  # a wall 0.4 m ahead of the front edge, nothing behind
        >>> commands, debrief = safety.filter([[1.0, 0.0]], wall[None], [[0.0, 0.0]])
        >>> round(float(commands[0, 0]), 3), round(float(debrief.free_distance[0]), 3)
        (0.556, 0.4)
    """

    def __init__(self, footprint, scan_angles, limits, config: SafetyConfig | None = None, *, scanners=None):
        self.config = config or SafetyConfig()
        polygon = np.array(footprint, dtype=np.float64)
        if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3 or not np.isfinite(polygon).all() \
                or abs(polygon_area(polygon)) < 1e-9:
            raise InputError("SafetyFilter", "footprint", np.asarray(footprint).tolist(),
                             "an (M >= 3, 2) polygon in base_link [m] with non-zero area")
        if polygon_area(polygon) < 0:
            polygon = polygon[::-1].copy()
        hull = _convex_hull(polygon)
        edges = np.roll(hull, -1, axis=0) - hull
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.hypot(edges[:, 0], edges[:, 1])[:, None]
        offsets = np.einsum("hk,hk->h", normals, hull)
        if not (offsets > 0).all():
            raise InputError("SafetyFilter", "footprint", polygon.tolist(), "a polygon around base_link's origin")
        angles = np.asarray(scan_angles, dtype=np.float64)
        if angles.ndim != 1 or len(angles) < 1 or not np.isfinite(angles).all():
            raise InputError("SafetyFilter", "scan_angles", angles.shape, "a finite (C,) array of angles [rad]")
        limits = np.array(limits, dtype=np.float64)
        if limits.shape not in ((5,), (N_LIMITS,)) or not np.isfinite(limits).all() \
                or (limits[[0, 2, 3, 4]] <= 0).any() or (limits[[1, *range(5, len(limits))]] < 0).any():
            raise InputError("SafetyFilter", "limits", limits.tolist(),
                             "[max_linear_speed, max_reverse_speed, max_angular_speed, max_linear_acceleration, "
                             "max_angular_acceleration(, max_wheel_speed, half_track)], positive (reverse, wheel >= 0)")
        self.footprint = polygon  # (M, 2)
        self.hull = hull  # (H, 2) counter-clockwise
        self.halfplanes = np.ascontiguousarray(np.column_stack([normals, offsets]))  # (H, 3) n·p <= offset inside
        self.edges = np.ascontiguousarray(np.hstack([polygon, np.roll(polygon, -1, axis=0)]))  # (M, 4)
        self.trig = np.ascontiguousarray(np.stack([np.cos(angles), np.sin(angles)]))  # (2, C)
        self.limits = limits
        self.circumscribed_radius = float(np.max(np.hypot(hull[:, 0], hull[:, 1])))  # [m]
        cfg = self.config
        lin_dec = cfg.linear_deceleration or float(limits[3])
        ang_dec = cfg.angular_deceleration or float(limits[4])
        # Memory reach: what one verified trajectory can sweep, plus the margins.
        reach = (limits[0] * cfg.control_period + limits[0] ** 2 / (2 * lin_dec)
                 + (limits[2] * cfg.control_period + limits[2] ** 2 / (2 * ang_dec)) * self.circumscribed_radius)
        self.memory_radius = self.circumscribed_radius + max(reach, cfg.slow_down_distance) \
            + cfg.footprint_margin + 2 * SAMPLE_SPACING  # [m]
        mode = {SafetyMode.COLLISION_AVOIDANCE: 0, SafetyMode.OBSTACLE_AVOIDANCE: 1, SafetyMode.OFF: 2}[cfg.mode]
        box = [hull[:, 0].min(), hull[:, 0].max(), hull[:, 1].min(), hull[:, 1].max()]
        self._params, self._params_memory = (safety_params(
            stop=cfg.stop_distance, slow=cfg.slow_down_distance, margin=cfg.footprint_margin,
            period=cfg.control_period, lin_dec=lin_dec, ang_dec=ang_dec, gain=cfg.avoidance_gain,
            rho=self.circumscribed_radius, mode=mode, box=box, limits=limits, memory_radius=self.memory_radius,
            memory=memory) for memory in (False, True))
        tick_motion = (limits[0] + limits[2] * self.memory_radius) * cfg.control_period  # [m] relative motion
        self.blind = None if scanners is None else blind_zone_grid(polygon, tuple(scanners), self.memory_radius,
                                                                   tick_motion)
        self.windows = None if self.blind is None else channel_windows(self.blind, self.trig)  # (2, C) [m]
        # Without odometry poses, the kernel's blind zone masks nothing and its memory is empty.
        geometry = SafetyGeometry(self.trig, self.halfplanes, self.hull, self.edges, np.zeros((1, 1), np.uint8),
                                  np.zeros((1, 1), np.int8), np.zeros((1, 2)), np.zeros((2, 1)))
        geometry_memory = None if self.blind is None else SafetyGeometry(
            self.trig, self.halfplanes, self.hull, self.edges, self.blind.mask, self.blind.viewer, self.blind.mounts,
            self.windows)
        # The records as filter_batch takes them (plain tuples), made once.
        self._kernel_records = (tuple(geometry), tuple(self._params))
        self._kernel_records_memory = None if self.blind is None else (tuple(geometry_memory),
                                                                        tuple(self._params_memory))

    @classmethod
    def from_wheelchair(cls, spec, config: SafetyConfig | None = None, *, n_channels: int = 720) -> SafetyFilter:
        """The filter of a wheelchair spec (``footprint``, ``limits``, ``scanners``) for lad's merged scan."""
        angles = np.arange(n_channels) * (2.0 * math.pi / n_channels)
        return cls(spec.footprint, angles, spec.limits, config, scanners=spec.scanners)

    def predicted_trajectory(self, velocity, command) -> np.ndarray:
        """The poses ``(K, 3)`` [m, m, rad] the filter checks for ``command (2,)`` [m/s, rad/s] from the measured
        ``velocity (2,)``, in base_link at the start: one control period ramping towards the command, then braking
        to rest; the last pose is where the wheelchair comes to rest. Consecutive poses are at most
        ``SAMPLE_SPACING`` of footprint motion apart. The command is limited as the dynamics limit it.
        """
        velocity = np.asarray(velocity, dtype=np.float64).reshape(2)
        command = np.asarray(command, dtype=np.float64).reshape(2)
        params = self._params
        limits = params.limits
        v, w = limit_command(command[0], command[1], limits, limits[5], limits[6])
        samples = sample_buffer(params)
        count = predict_trajectory(velocity[0], velocity[1], v, w, limits, params, samples)
        if count < 0:
            raise InputError("SafetyFilter.predicted_trajectory", "velocity/command",
                             (velocity.tolist(), command.tolist()), "velocities within twice the limits")
        return np.column_stack([samples[:count, 0], samples[:count, 1],
                                np.arctan2(samples[:count, 3], samples[:count, 2])])

    def empty_memory(self, odom_poses) -> SafetyMemory:
        """A memory with nothing remembered, for wheelchairs at ``odom_poses (B, 3)``."""
        poses = np.array(odom_poses, dtype=np.float64).reshape(-1, 3)
        counts = np.zeros(len(poses), dtype=np.int64)
        return SafetyMemory(np.empty((len(poses), 0, 2)), counts, counts, poses)

    def filter(self, commands, scans, velocities, *, odom_poses=None,
               memory: SafetyMemory | None = None) -> tuple[np.ndarray, SafetyDebrief]:
        """Make a batch of commands safe.

        Args:
            commands: ``(B, 2)`` ``[linear [m/s], angular [rad/s]]`` after arbitration.
            scans: ``(B, C)`` [m] merged scans in base_link (``+inf`` no return, ``nan`` invalid).
            velocities: ``(B, 2)`` [m/s, rad/s] the wheelchairs' current (measured) velocities.
            odom_poses: ``(B, 3)`` [m, m, rad] base_link in the odometry frame, to remember readings that
                move into a blind spot; ``None`` filters from the scan alone.
            memory: the previous call's ``debrief.memory``; ``None`` starts with nothing remembered.

        Returns:
            ``(safe_commands (B, 2) [m/s, rad/s], debrief)``. Safe commands are clipped to the limits (in
            ``off`` mode commands pass unchanged).

        Raises:
            InputError: wrong shapes, non-finite commands, velocities or poses, or ``odom_poses`` without
                the scanners given at construction.
        """
        commands = _batch("commands", commands, 2)
        n = commands.shape[0]
        scans = _batch("scans", scans, self.trig.shape[1], n)
        velocities = _batch("velocities", velocities, 2, n)
        if odom_poses is not None:
            if self.blind is None:
                raise InputError("SafetyFilter.filter", "odom_poses", "given",
                                 "a filter built with the wheelchair's scanners (SafetyFilter(..., scanners=...)) "
                                 "to remember readings in blind spots")
            poses = _batch("odom_poses", odom_poses, 3, n)
            if memory is None:
                memory = self.empty_memory(poses)
            elif memory.points.shape[0] != n:
                raise InputError("SafetyFilter.filter", "memory", memory.points.shape[0],
                                 f"the memory of a batch of {n} (debrief.memory of the previous call)")
            poses = poses.copy()  # (the new memory keeps it; the caller may change its own array)
            geometry, params = self._kernel_records_memory
            new_memory = SafetyMemory(np.empty((n, CAPACITY, 2)), np.empty(n, _INT64), np.empty(n, _INT64), poses)
        else:
            none, counts = np.empty((n, 0, 2)), np.zeros(n, _INT64)
            memory = new_memory = SafetyMemory(none, counts, counts, velocities)
            geometry, params = self._kernel_records
        out, scale, nearest, free = np.empty((n, 2)), np.empty((n, 2)), np.empty(n), np.empty(n)
        action = np.empty(n, _INT8)
        if not filter_batch(commands, scans, velocities, geometry, params, memory, new_memory, out, scale, nearest,
                            free, action):
            _raise_non_finite(commands, velocities, odom_poses)
        return out, SafetyDebrief(scale, nearest, free, action, None if odom_poses is None else new_memory)


def _raise_non_finite(commands: np.ndarray, velocities: np.ndarray, odom_poses: np.ndarray | None) -> None:
    """Raise for the first of the arrays with a value that is not finite (the kernel found one)."""
    for name, array in (("commands", commands), ("velocities", velocities), ("odom_poses", odom_poses)):
        if array is not None and not np.isfinite(array).all():
            raise InputError("SafetyFilter.filter", name, np.asarray(array).tolist(), "finite values")


def _batch(name: str, value, width: int, n: int | None = None) -> np.ndarray:
    """``value`` as a C-contiguous float64 ``(n, width)`` array (``(B, width)`` when ``n`` is None)."""
    array = np.ascontiguousarray(value, _FLOAT64)
    # One tuple comparison when the batch size is known (this runs four times a tick).
    if (array.shape != (n, width)) if n is not None else (array.ndim != 2 or array.shape[1] != width):
        rows = "B" if n is None else str(n)
        raise InputError("SafetyFilter.filter", name, array.shape, f"an array of shape ({rows}, {width})")
    return array
