"""Several laser scanners merged into one 360° scan in base_link through their mounts.

The rule is the simulator's (:mod:`lad.sim.lidar`, what ROS' laserscan mergers do), applied to recorded scans:
every valid reading becomes its hit point in base_link and is binned by angle, ``channel = round(atan2(y, x) /
Δ) mod n_channels``; a channel keeps the smallest range measured from base_link's origin. A beam with no return
(``+inf``, or beyond ``range_max``) marks the channel of its point at ``range_max`` as seen-free (``+inf``
unless a hit lands there); ``nan`` readings and readings below ``range_min`` are dropped; a channel no beam
reaches reads ``nan``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from lad.data.messages import BASE_FRAME
from lad.sim.scanner import ScannerSpec


def merge_scans(scans: Sequence[np.ndarray], scanners: Sequence[ScannerSpec], n_channels: int = 720) -> np.ndarray:
    """Merge per-scanner scans ``[(N, n_beams_s), ...]`` [m] into ``(N, n_channels)`` float32 [m]."""
    n = len(scans[0])
    merged = np.full((n, n_channels), np.inf, dtype=np.float64)
    reached = np.zeros((n, n_channels), dtype=bool)
    step = 2 * np.pi / n_channels
    rows = np.arange(n)[:, None]
    for ranges, s in zip(scans, scanners, strict=True):
        ranges = np.asarray(ranges, dtype=np.float64)
        if ranges.shape[1] != s.n_beams:
            raise ValueError(f"scanner {s.name!r}: {ranges.shape[1]} readings for {s.n_beams} beams")
        angles = s.yaw + s.beam_angles()  # (n_beams,) [rad] in base_link
        dx, dy = np.cos(angles), np.sin(angles)
        hit = np.isfinite(ranges) & (ranges >= s.range_min) & (ranges <= s.range_max)
        free = (ranges == np.inf) | (np.isfinite(ranges) & (ranges > s.range_max))
        r = np.where(hit, ranges, s.range_max)
        x, y = s.x + r * dx, s.y + r * dy  # (N, n_beams) [m]
        channel = np.rint(np.arctan2(y, x) / step).astype(np.int64) % n_channels
        rho = np.where(hit, np.hypot(x, y), np.inf)
        np.minimum.at(merged, (np.broadcast_to(rows, channel.shape)[hit | free], channel[hit | free]),
                      rho[hit | free])
        reached[np.broadcast_to(rows, channel.shape)[hit | free], channel[hit | free]] = True
    merged[~reached] = np.nan
    return merged.astype(np.float32)


def mount_in_base(frame: str, transforms: Mapping[str, tuple[str, float, float, float]],
                  mounts: Mapping[str, Sequence[float]]) -> tuple[float, float, float] | None:
    """``[x, y, yaw]`` of ``frame`` in base_link: ``mounts`` (a topic map's) first, else the chain of static
    ``transforms`` (child -> ``(parent, x, y, yaw)``) up to base_link; ``None`` when no chain reaches it."""
    if frame in mounts:
        x, y, yaw = mounts[frame]
        return float(x), float(y), float(yaw)
    x, y, yaw = 0.0, 0.0, 0.0
    current, seen = frame, set()
    while current != BASE_FRAME:
        if current not in transforms or current in seen:
            return None
        seen.add(current)
        parent, px, py, pyaw = transforms[current]
        c, s = math.cos(pyaw), math.sin(pyaw)
        x, y, yaw = px + c * x - s * y, py + s * x + c * y, pyaw + yaw
        current = parent
    return x, y, yaw


def scanner_of(name: str, scan, mount: Sequence[float]) -> tuple[ScannerSpec, bool]:
    """The scanner a LaserScan ``scan`` (a message or anything with its ``ranges``, ``angle_min``,
    ``angle_increment``, ``range_min``, ``range_max``) describes at ``mount``, and whether its beams must be
    reversed (a negative ``angle_increment``)."""
    n = len(scan.ranges)
    increment, angle_min = float(scan.angle_increment), float(scan.angle_min)
    reverse = increment < 0
    if reverse:
        increment, angle_min = -increment, angle_min + (n - 1) * increment
    return ScannerSpec(name=name, x=mount[0], y=mount[1], yaw=mount[2], angle_min=angle_min,
                       angle_increment=increment, n_beams=n, range_min=max(float(scan.range_min), 0.0),
                       range_max=float(scan.range_max)), reverse
