"""A slow, obviously correct lidar: every beam against every segment, in plain numpy.

It is the specification the fast kernels of :mod:`lad.sim.lidar_sweep` and :mod:`lad.sim.lidar` are tested
against; nothing in the simulator calls it. The arithmetic per (beam, segment) pair is written exactly as the
kernels write it, so the two agree to rounding even on rays through shared corners.
"""

from __future__ import annotations

import math

import numpy as np

from lad.sim.lidar_sweep import U_TOLERANCE
from lad.sim.range_noise import gaussians


def reference_scans(segments, origins, angle_min: float, angle_increment: float, n_beams: int,
                    range_max: float, cull_back_faces: bool = False) -> np.ndarray:
    """Ranges ``(B, n_beams)`` [m] of scans from ``origins`` (B, 3) against ``segments`` (N, 4); see
    :func:`lad.sim.lidar_sweep.cast_scans`. With ``cull_back_faces`` a segment counts only when the origin
    is strictly on its right (free) side."""
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    angles = angle_min + angle_increment * np.arange(n_beams, dtype=np.float64)
    beam_cos, beam_sin = np.cos(angles), np.sin(angles)  # (n,) scanner frame
    cos_yaw, sin_yaw = np.cos(origins[:, 2]), np.sin(origins[:, 2])  # (B,)
    ax, ay = segments[:, 0], segments[:, 1]  # (N,)
    ex, ey = segments[:, 2] - ax, segments[:, 3] - ay
    out = np.full((origins.shape[0], n_beams), np.inf)
    for b, (ox, oy, _) in enumerate(origins):
        dx = (cos_yaw[b] * beam_cos - sin_yaw[b] * beam_sin)[:, None]  # (n, 1) map frame
        dy = (sin_yaw[b] * beam_cos + cos_yaw[b] * beam_sin)[:, None]
        wx, wy = ax - ox, ay - oy  # (N,) from the origin to each segment's start
        tn = wx * ey - wy * ex  # (N,)
        with np.errstate(all="ignore"):  # parallel beams divide by zero, and never count
            denom = dx * ey - dy * ex  # (n, N)
            t = tn / denom
            u = (wx * dy - wy * dx) / denom
        hit = (t > 0) & (t <= range_max) & (u >= -U_TOLERANCE) & (u <= 1 + U_TOLERANCE)
        if cull_back_faces:
            hit &= tn < 0
        out[b] = np.where(hit, t, np.inf).min(axis=1, initial=np.inf)
    return out


def reference_body_mask(scanner, footprint) -> np.ndarray:
    """Beams ``(n_beams,)`` whose measured part of the ray (``range_min`` .. ``range_max``) enters the
    footprint (M, 2) [m, base_link]: it starts strictly inside it or hits its outline."""
    footprint = np.asarray(footprint, dtype=np.float64)
    outline = np.hstack([footprint, np.roll(footprint, -1, axis=0)])
    blocked = np.zeros(scanner.n_beams, dtype=bool)
    for k, angle in enumerate(scanner.beam_angles()):
        heading = scanner.yaw + angle
        direction = np.array([np.cos(heading), np.sin(heading)])
        start = np.array([scanner.x, scanner.y]) + scanner.range_min * direction
        reach = scanner.range_max - scanner.range_min
        hit = reference_scans(outline, [start[0], start[1], heading], 0.0, 1.0, 1, reach)[0, 0] < np.inf
        blocked[k] = hit or _strictly_inside(start, footprint)
    return blocked


def _strictly_inside(point, polygon) -> bool:
    x, y = point
    inside = False
    for (x0, y0), (x1, y1) in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        e = np.array([x1 - x0, y1 - y0])
        p = np.clip(np.dot([x - x0, y - y0], e) / np.dot(e, e), 0.0, 1.0)
        if math.hypot(x - x0 - p * e[0], y - y0 - p * e[1]) <= 1e-9:
            return False  # on the outline
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def reference_merge(raw_scans, scanners, n_channels: int = 720) -> np.ndarray:
    """Merge per-scanner scans ``[(B, n_s), ...]`` into ``(B, n_channels)``; see :mod:`lad.sim.lidar`."""
    delta = 2.0 * math.pi / n_channels
    n_batch = raw_scans[0].shape[0]
    merged = np.full((n_batch, n_channels), np.nan)

    def channel(x, y):
        return (int(np.rint(math.atan2(y, x) / delta)) + n_channels) % n_channels

    for scanner, raw in zip(scanners, raw_scans, strict=True):
        c, s = math.cos(scanner.yaw), math.sin(scanner.yaw)
        for k, angle in enumerate(scanner.beam_angles()):
            dx = c * math.cos(angle) - s * math.sin(angle)  # beam direction in base_link
            dy = s * math.cos(angle) + c * math.sin(angle)
            for b in range(n_batch):
                r = raw[b, k]
                if np.isnan(r):
                    continue
                if np.isinf(r):  # no return: the channel it points into is seen free
                    ch = channel(scanner.x + scanner.range_max * dx, scanner.y + scanner.range_max * dy)
                    if np.isnan(merged[b, ch]):
                        merged[b, ch] = np.inf
                    continue
                x, y = scanner.x + r * dx, scanner.y + r * dy
                ch, rho = channel(x, y), math.sqrt(x * x + y * y)
                if not merged[b, ch] <= rho:  # nan (unseen) and +inf (seen free) give way to any hit
                    merged[b, ch] = rho
    return merged


def reference_rig_scan(scanners, footprint, segments, poses_map, rng=None, n_channels: int = 720,
                       cull_back_faces: bool = False) -> tuple[np.ndarray, list[np.ndarray]]:
    """``(merged (B, n_channels), raw [(B, n_s), ...])`` as :class:`lad.sim.lidar.LidarRig` defines them.

    The noise is the rig's: one key per wheelchair, ``rng.bit_generator.random_raw(B)``, and
    :func:`lad.sim.range_noise.gaussian` ``(key, u)`` for the ``u``-th beam the body does not block (in scanner
    order), scaled by its scanner's ``noise_std``.
    """
    poses = np.asarray(poses_map, dtype=np.float64).reshape(-1, 3)
    masks = [reference_body_mask(sc, footprint) if footprint is not None else np.zeros(sc.n_beams, bool)
             for sc in scanners]
    n_clear = sum(int(np.count_nonzero(~m)) for m in masks)
    noisy = rng is not None and any(sc.noise_std > 0 for sc in scanners)
    keys = rng.bit_generator.random_raw(poses.shape[0]) if noisy else None
    noise = np.stack([gaussians(key, n_clear) for key in keys]) if noisy else np.zeros((poses.shape[0], n_clear))
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    raws, used = [], 0
    for sc, blocked in zip(scanners, masks, strict=True):
        origins = np.stack([poses[:, 0] + c * sc.x - s * sc.y, poses[:, 1] + s * sc.x + c * sc.y,
                            poses[:, 2] + sc.yaw], axis=1)
        r = reference_scans(segments, origins, sc.angle_min, sc.angle_increment, sc.n_beams, sc.range_max,
                            cull_back_faces)
        clear = np.flatnonzero(~blocked)
        r[:, clear] += noise[:, used:used + len(clear)] * sc.noise_std
        used += len(clear)
        r = np.where(r < sc.range_min, np.nan, np.where(r > sc.range_max, np.inf, r))
        r[:, blocked] = np.nan
        raws.append(r)
    return reference_merge(raws, scanners, n_channels), raws
