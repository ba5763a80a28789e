"""Several laser scanners merged into one 360° scan in base_link through their mounts.

The rule is the simulator's (:mod:`lad.sim.lidar`, what ROS' laserscan mergers do), applied to recorded scans:
every valid reading becomes its hit point in base_link and is binned by angle, ``channel = round(atan2(y, x) /
Δ) mod n_channels``; a channel keeps the smallest range measured from base_link's origin. A beam with no return
(``+inf``, or beyond ``range_max``) marks the channel of its point at ``range_max`` as seen-free (``+inf``
unless a hit lands there); ``nan`` readings and readings below ``range_min`` are dropped; a channel no beam
reaches reads ``nan``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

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
