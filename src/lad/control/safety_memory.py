"""The safety layer's short memory of readings in the scanners' blind spots.

A wheelchair's scanners do not see everything around its body: ARTA's corner scanners cannot look back along
its sides, nor at the strip just in front of its front edge, and its rear scanner's view is cut by the body.
An obstacle the chair drives up to, or past, disappears from the scan when it enters such a blind spot —
exactly when a turn swings a corner into it. So the filter keeps the readings of the last tick that
odometry says are now in a blind spot (and those remembered before that still are); a reading that leaves
the blind spots is dropped, since the scan sees it again if it is still there. Remembered points are kept
in the odometry frame, snapped to a 1 cm grid with one point per cell, so they do not pile up while the
chair goes back and forth, and cost at most 7 mm of the margin.

Readings only cover the faces a scanner saw. A chair that turns around a post beside it (a post near its
turning centre stays in the blind spot while the chair's side sweeps round it) would meet faces nobody has
seen. So a reading that slides into a blind spot brings its *shadow* along: the space behind it, as seen
from the scanner that saw it, ``SHADOW_DEPTH`` deep, counts as occupied for as long as it stays out of
sight. It is sampled every 1.5 margins (at least ``MIN_SHADOW_STEP``): the filter keeps the footprint a
margin away from every point, so neither an edge nor a corner can slip between two samples.

The blind spots are a static property of the rig: :func:`blind_zone_grid` rasterises them once (a cell is
visible when some scanner has a beam through it that the body does not block, with its neighbours, within
range), dilated by one cell so the lookup is conservative, and remembers which scanner sees each visible
cell best (the nearest). What it cannot know: obstacles already in a blind spot when the memory starts,
things that reach a blind spot hidden behind other obstacles all the way, and readings the merge dropped
(it keeps the nearest hit of each channel).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from lad.core.errors import InputError
from lad.core.geometry import points_in_polygon, polygon_segments

GRID_CELL = 0.02  # [m]
CAPACITY = 4096  # remembered points per wheelchair at most (a lad scan has 720)
SHADOW_DEPTH = 0.3  # [m] how far behind a reading that slid out of sight the space counts as occupied
MIN_SHADOW_STEP = 0.02  # [m]
MEMORY_CELL = 0.01  # [m] remembered points are snapped to this grid of the odometry frame, one per cell
_VISIBLE, _BLIND, _INSIDE, _NEAR = 0, 1, 2, 3


class SafetyMemory(NamedTuple):
    """Readings remembered for the next tick (pass ``debrief.memory`` back to ``SafetyFilter.filter``).

    Attributes:
        points: ``(B, CAPACITY, 2)`` [m] points in the odometry frame: rows ``< live_from[b]`` are in a blind
            spot (snapped to the ``MEMORY_CELL`` grid, one per cell), rows ``live_from[b] .. counts[b] - 1``
            are that tick's readings next to one.
        live_from: ``(B,)`` int64.
        counts: ``(B,)`` int64 valid rows per wheelchair.
        poses: ``(B, 3)`` [m, m, rad] base_link in the odometry frame at that tick.
    """

    points: np.ndarray  # (B, CAPACITY, 2) [m]
    live_from: np.ndarray  # (B,)
    counts: np.ndarray  # (B,)
    poses: np.ndarray  # (B, 3)


class BlindZone(NamedTuple):
    """A rasterised blind-zone map around base_link: ``mask[i, j]`` is the cell of ``x = -radius + (i+½) cell``,
    ``y = -radius + (j+½) cell``; 0 visible, 1 blind, 2 deep inside the footprint, 3 visible but within one
    tick's motion of a blind cell (readings there are kept for the next tick). ``viewer[i, j]`` is the
    scanner that sees the cell from nearest (-1: none), ``mounts[s]`` its position in base_link."""

    mask: np.ndarray  # (G, G) uint8
    viewer: np.ndarray  # (G, G) int8
    mounts: np.ndarray  # (S, 2) [m]
    radius: float  # [m]
    cell: float  # [m], 2 * radius / G


def _blocked_beams(scanner, footprint: np.ndarray) -> np.ndarray:
    """Beams ``(n,)`` whose measured part (``range_min`` to ``range_max``) meets the footprint."""
    angles = scanner.yaw + scanner.angle_min + scanner.angle_increment * np.arange(scanner.n_beams)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (n, 2)
    start = np.array([scanner.x, scanner.y]) + scanner.range_min * d  # (n, 2)
    edges = polygon_segments(footprint)  # (M, 4)
    a, e = edges[None, :, :2], edges[None, :, 2:] - edges[None, :, :2]  # (1, M, 2)
    w = a - start[:, None, :]  # (n, M, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = d[:, None, 0] * e[..., 1] - d[:, None, 1] * e[..., 0]
        t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / denom
        u = (w[..., 0] * d[:, None, 1] - w[..., 1] * d[:, None, 0]) / denom
    crosses = (t >= 0) & (t <= scanner.range_max - scanner.range_min) & (u >= -1e-9) & (u <= 1 + 1e-9)
    return points_in_polygon(start, footprint) | crosses.any(axis=1)


def _dilated(mask: np.ndarray, cells: int) -> np.ndarray:
    """``mask`` grown by ``cells`` cells (8-neighbourhood)."""
    grown = mask.copy()
    for _ in range(cells):
        step = grown.copy()
        step[1:, :] |= grown[:-1, :]
        step[:-1, :] |= grown[1:, :]
        grown = step.copy()
        grown[:, 1:] |= step[:, :-1]
        grown[:, :-1] |= step[:, 1:]
    return grown


def blind_zone_grid(footprint: np.ndarray, scanners, radius: float, tick_motion: float,
                    cell: float = GRID_CELL) -> BlindZone:
    """Rasterise where no scanner of the rig can see, within ``radius`` [m] of base_link's origin.

    Args:
        footprint: ``(M, 2)`` [m] the body's outline in base_link, which blocks beams.
        scanners: objects with ``x, y, yaw`` [m, rad] (mount in base_link), ``angle_min, angle_increment``
            [rad], ``n_beams``, ``range_min, range_max`` [m] — e.g. ``lad.sim.scanner.ScannerSpec``.
        radius: [m] half the side of the square mapped.
        tick_motion: [m] the most a point within ``radius`` moves relative to base_link in one tick.
        cell: [m] cell size.
    """
    try:
        scanners = tuple(scanners)
        fields = [(float(s.x), float(s.y), float(s.yaw), float(s.angle_min), float(s.angle_increment),
                   int(s.n_beams), float(s.range_min), float(s.range_max)) for s in scanners]
    except (AttributeError, TypeError, ValueError):
        raise InputError("SafetyFilter", "scanners", scanners, "a sequence of scanner specs with x, y, yaw, "
                         "angle_min, angle_increment, n_beams, range_min, range_max") from None
    if not fields:
        raise InputError("SafetyFilter", "scanners", scanners, "at least one scanner")
    g = int(math.ceil(2.0 * radius / cell))
    cell = 2.0 * radius / g
    centres = -radius + cell * (np.arange(g) + 0.5)
    x, y = np.meshgrid(centres, centres, indexing="ij")  # (G, G)
    visible = np.zeros((g, g), dtype=bool)
    viewer = np.full((g, g), -1, dtype=np.int8)
    viewer_distance = np.full((g, g), np.inf)
    for index, (scanner, values) in enumerate(zip(scanners, fields, strict=True)):
        sx, sy, syaw, angle_min, increment, n_beams, range_min, range_max = values
        blocked = _blocked_beams(scanner, footprint)
        dist = np.hypot(x - sx, y - sy)
        relative = (np.arctan2(y - sy, x - sx) - syaw - angle_min) % (2.0 * math.pi)  # [0, 2 pi)
        k = np.rint(relative / increment).astype(np.int64)
        full = abs(n_beams * increment - 2.0 * math.pi) < 1e-9
        k = k % n_beams if full else k
        ok = (k >= 0) & (k < n_beams) & (dist >= range_min + cell) & (dist <= range_max - cell)
        # A cell counts as seen only if its beam and both neighbours are unblocked (beams are thin).
        padded = np.concatenate([[True], blocked, [True]])
        if full:
            padded[0], padded[-1] = blocked[-1], blocked[0]
        kk = np.clip(k, 0, n_beams - 1) + 1
        ok &= ~(padded[kk - 1] | padded[kk] | padded[kk + 1])
        visible |= ok
        nearer = ok & (dist < viewer_distance)
        viewer[nearer], viewer_distance[nearer] = index, dist[nearer]
    points = np.stack([x.ravel(), y.ravel()], axis=1)
    edges = polygon_segments(footprint)
    inside = points_in_polygon(points, footprint).reshape(g, g)
    deep = inside & (_outline_distance(points, edges).reshape(g, g) > 1.5 * cell)
    blind = _dilated(~visible & ~deep, 1) & ~deep  # one cell more: the lookup rounds to a cell
    near = _dilated(blind, int(math.ceil(tick_motion / cell)) + 1) & ~blind & ~deep
    mask = np.full((g, g), _VISIBLE, dtype=np.uint8)
    mask[near], mask[blind], mask[deep] = _NEAR, _BLIND, _INSIDE
    mounts = np.array([[f[0], f[1]] for f in fields])
    for table in (mask, viewer, mounts):
        table.flags.writeable = False
    return BlindZone(mask, viewer, mounts, float(radius), float(cell))


def _outline_distance(points: np.ndarray, edges: np.ndarray) -> np.ndarray:
    a, e = edges[None, :, :2], edges[None, :, 2:] - edges[None, :, :2]
    w = points[:, None, :] - a
    t = np.clip(np.sum(w * e, axis=2) / np.maximum(np.sum(e * e, axis=2), 1e-300), 0.0, 1.0)
    return np.min(np.linalg.norm(w - t[..., None] * e, axis=2), axis=1)


@nb.njit(cache=True, inline="always")
def _claim(ix, iy, keys, stamps, stamp) -> bool:
    """Add world cell ``(ix, iy)`` to the hash set of this ``stamp``; False if it is there already (or full)."""
    size = stamps.shape[0]
    h = ((ix * 73856093) ^ (iy * 19349663)) & (size - 1)
    for _ in range(size):
        if stamps[h] != stamp:
            stamps[h], keys[h, 0], keys[h, 1] = stamp, ix, iy
            return True
        if keys[h, 0] == ix and keys[h, 1] == iy:
            return False
        h = (h + 1) & (size - 1)
    return False


@nb.njit(cache=True)
def recall_one(points, live_from, count, old_pose, pose, mask, viewer, mounts, radius, shadow_step, keys, stamps,
               stamp, out_odom, out_base):
    """One wheelchair's remembered points that are now in a blind cell of ``mask``.

    ``points (E, 2)`` are in the odometry frame: rows ``< live_from`` remembered before (snapped to the
    ``MEMORY_CELL`` grid), rows ``live_from .. count - 1`` the readings of the last tick, taken at
    ``old_pose``. A reading now out of sight is snapped and kept, with its shadow (sampled every
    ``shadow_step`` [m], away from the scanner that saw it). One point per grid cell (the hash set ``keys``,
    ``stamps`` with this wheelchair's ``stamp``). Writes them to ``out_odom`` and, in base_link at
    ``pose``, to ``out_base``; returns ``(kept, overflowed)``.
    """
    x, y = pose[0], pose[1]
    cy, sy = math.cos(pose[2]), math.sin(pose[2])
    co, so = math.cos(old_pose[2]), math.sin(old_pose[2])
    n_shadow = int(SHADOW_DEPTH / shadow_step)
    capacity = out_odom.shape[0]
    g = mask.shape[0]
    per_metre = g / (2.0 * radius)  # [cells / m]
    m = 0
    full = False
    # The cell lookups are written out: numba runs them twice as fast as through a helper.
    for i in range(min(count, points.shape[0])):
        ox, oy = points[i, 0], points[i, 1]
        if i >= live_from:  # a reading of the last tick: now out of sight?
            bx, by = cy * (ox - x) + sy * (oy - y), cy * (oy - y) - sy * (ox - x)
            u, v = (bx + radius) * per_metre, (by + radius) * per_metre
            if not (0.0 <= u < g and 0.0 <= v < g and mask[int(u), int(v)] == _BLIND):
                continue
            # Its shadow points away from the scanner that saw it, from where the chair was then.
            dx, dy = ox - old_pose[0], oy - old_pose[1]
            qx, qy = co * dx + so * dy, co * dy - so * dx
            u, v = (qx + radius) * per_metre, (qy + radius) * per_metre
            seen_by = viewer[int(u), int(v)] if 0.0 <= u < g and 0.0 <= v < g else -1
            n_behind = 0
            ux, uy = 0.0, 0.0
            if seen_by >= 0:
                vx, vy = qx - mounts[seen_by, 0], qy - mounts[seen_by, 1]
                norm = math.sqrt(vx * vx + vy * vy)
                if norm > 0.0:
                    ux = (co * vx - so * vy) * shadow_step / norm  # in the odometry frame
                    uy = (so * vx + co * vy) * shadow_step / norm
                    n_behind = n_shadow
        else:
            n_behind = 0
            ux, uy = 0.0, 0.0
        for k in range(n_behind + 1):
            px, py = ox + k * ux, oy + k * uy
            ix, iy = int(math.floor(px * (1.0 / MEMORY_CELL))), int(math.floor(py * (1.0 / MEMORY_CELL)))
            px, py = (ix + 0.5) * MEMORY_CELL, (iy + 0.5) * MEMORY_CELL
            bx, by = cy * (px - x) + sy * (py - y), cy * (py - y) - sy * (px - x)
            u, v = (bx + radius) * per_metre, (by + radius) * per_metre
            if not (0.0 <= u < g and 0.0 <= v < g and mask[int(u), int(v)] == _BLIND):
                continue
            if not _claim(ix, iy, keys, stamps, stamp):
                continue
            if m == capacity:
                full = True
                continue
            out_odom[m, 0], out_odom[m, 1], out_base[m, 0], out_base[m, 1] = px, py, bx, by
            m += 1
    return m, full


def channel_windows(blind: BlindZone, trig: np.ndarray) -> np.ndarray:
    """``(2, C)`` [m] for each channel (direction ``trig[:, k]``), the ranges between which its ray crosses
    cells next to or in a blind spot (``[inf, -inf]`` when it crosses none): readings outside are not kept."""
    g, radius = blind.mask.shape[0], blind.radius
    ranges = np.arange(0.0, radius * math.sqrt(2.0), blind.cell / 4)  # (R,) [m]
    u = (ranges[:, None] * trig[0][None, :] + radius) * g / (2 * radius)  # (R, C) [cells]
    v = (ranges[:, None] * trig[1][None, :] + radius) * g / (2 * radius)
    inside = (u >= 0) & (u < g) & (v >= 0) & (v < g)
    zone = np.full(u.shape, _VISIBLE, dtype=np.uint8)
    zone[inside] = blind.mask[u[inside].astype(np.int64), v[inside].astype(np.int64)]
    kept = (zone == _NEAR) | (zone == _BLIND)
    lo = np.where(kept.any(axis=0), np.where(kept, ranges[:, None], np.inf).min(axis=0) - blind.cell, np.inf)
    hi = np.where(kept.any(axis=0), np.where(kept, ranges[:, None], -np.inf).max(axis=0) + blind.cell, -np.inf)
    windows = np.ascontiguousarray(np.stack([lo, hi]))
    windows.flags.writeable = False
    return windows


@nb.njit(cache=True)
def remember_one(scan, trig, windows, recalled, n_recalled, pose, mask, radius, out) -> int:
    """One wheelchair's memory for the next tick into ``out (W, 2)``, odometry frame: the ``n_recalled``
    points, then the scan's readings (channel ``k`` along ``trig[:, k]``) that one tick can carry into a
    blind cell, taken at ``pose``. Returns the count (the readings start at ``n_recalled``)."""
    cy, sy = math.cos(pose[2]), math.sin(pose[2])
    g = mask.shape[0]
    per_metre = g / (2.0 * radius)  # [cells / m]
    m = 0
    for i in range(min(n_recalled, out.shape[0])):
        out[m, 0], out[m, 1] = recalled[i, 0], recalled[i, 1]
        m += 1
    # Most ticks few readings (often none) fall in a window: find the span of channels that do in a cheap
    # branch-free pass, then look only there.
    lo, hi = windows[0], windows[1]
    n_scan = scan.shape[0]
    first, last = n_scan, -1
    for k in range(n_scan):
        hit = (lo[k] <= scan[k]) & (scan[k] <= hi[k])
        first = min(first, k if hit else n_scan)
        last = max(last, k if hit else -1)
    for k in range(first, last + 1):
        r = scan[k]
        if lo[k] <= r <= hi[k] and m < out.shape[0]:  # nan and +inf fail the test
            bx, by = r * trig[0, k], r * trig[1, k]
            u, v = (bx + radius) * per_metre, (by + radius) * per_metre
            zone = mask[int(u), int(v)] if 0.0 <= u < g and 0.0 <= v < g else _VISIBLE
            if zone == _NEAR or zone == _BLIND:
                out[m, 0], out[m, 1] = pose[0] + cy * bx - sy * by, pose[1] + sy * bx + cy * by
                m += 1
    return m
