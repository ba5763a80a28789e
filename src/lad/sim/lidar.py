"""The wheelchair's lidar: its scanners cast exact scans that are merged into one 360° scan in base_link.

:class:`LidarRig` is built once from the wheelchair's scanners and footprint; ``rig.scan(segments, poses)``
then returns the merged ``(B, 720)`` scan of a batch of wheelchairs, and ``rig.raw_scans`` (or
``rig.scan_and_raw``) the per-scanner scans a recording keeps. The ray casting itself is
:func:`lad.sim.lidar_sweep.cast_scans`, re-exported here.

Per scanner (in this order):

1. cast from the scanner's pose in the map frame (its mount composed with the wheelchair's pose);
2. **self-occlusion** (a static mask computed once from the geometry): a beam reads ``nan`` when the part of
   its ray the scanner measures, from ``range_min`` to ``range_max``, runs through the footprint. So a scanner
   outside the footprint loses the beams that cross the body, a scanner set just inside a corner (ARTA, ARTY)
   loses the beams pointing back over the body but keeps those that leave it within ``range_min``, and a
   scanner deep inside the footprint would see nothing, which is refused. A scanner on a mast above the body
   (the benchmark's centred lidar) is not occluded: build the rig with ``footprint=None``;
3. **noise**: ``N(0, noise_std)`` [m] added to every finite reading, seeded by the Generator passed in (none
   when it is ``None`` or every ``noise_std == 0``): one 64-bit key per wheelchair per call,
   ``rng.bit_generator.random_raw(B)``, and the ``u``-th beam the body does not block (in scanner order) gets
   ``noise_std * gaussian(key, u)`` (:mod:`lad.sim.range_noise`), computed in the cast only where the beam
   returns — so a beam's noise does not depend on the scene or on the other beams;
4. **validity** (REP 117): a reading below ``range_min`` becomes ``nan``, one beyond ``range_max`` ``+inf``.

**Merge** (what ROS' laserscan merger does): every finite reading is turned into its hit point in base_link
and binned by angle into the ``n_channels`` channels, ``channel = round(atan2(y, x) / Δ) mod n_channels``
with ``Δ = 2 pi / n_channels`` (channel 0 straight ahead, counter-clockwise); a channel keeps the smallest
range [m] measured from base_link's origin. A beam with no return (``+inf``) marks the channel of its point at
``range_max`` as seen-free: such a channel reads ``+inf`` unless a hit landed in it. A channel that no valid
beam reaches reads ``nan``. When the rig is a single full-circle scanner at base_link's origin, facing
forward, with ``n_channels`` beams from angle 0, the merged scan *is* the raw scan (no binning).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from lad.core.errors import InputError, SpecError
from lad.core.geometry import points_in_polygon, polygon_segments
from lad.core.segment_index import SegmentIndex, build_segment_index
from lad.sim.lidar_sweep import (
    ATAN2_APPROX_ERROR,
    PARALLEL_MIN_BATCH,
    U_TOLERANCE,
    as_poses,
    as_segments,
    beam_bins,
    beam_directions,
    cast_scans,
    cast_scratch,
    fast_atan2,
    sweep_beams_indexed,
)
from lad.sim.range_noise import gaussian
from lad.sim.scanner import ScannerSpec

__all__ = ["LidarRig", "all_finite", "body_occlusion_mask", "cast_scans", "channel_of"]

# Columns of LidarRig's static tables.
_MX, _MY, _MYAW, _ANGLE_MIN, _INCREMENT, _RANGE_MIN, _RANGE_MAX = range(7)  # scanner table (S, 7)
_COS, _SIN, _BX, _BY, _DX, _DY, _STD = range(7)  # beam table (7, T): beam, base_link mount and direction
_CHANNEL, _NOISE = range(2)  # beam index table (2, T): no-return channel, noise column (-1: blocked)
# span table (S, 6): the scanner's beams lo:hi, cast first..last of them, its beam_bins table bin_table[b0:b1]
_LO, _HI, _FIRST, _LAST, _BINS_LO, _BINS_HI = range(6)
_NO_NOISE = np.empty(0, dtype=np.uint64)
_NO_RAW = np.empty((0, 0))
_INVALID, _UNSETTLED = -1, -2  # first-pass channels of the merge: a nan beam, a hit to settle with libm


@nb.njit(cache=True, inline="always")
def channel_of(x: float, y: float, n_channels: int) -> int:
    """Channel of the direction of point ``(x, y)`` in base_link: ``round(atan2(y, x) / Δ) mod n_channels``.

    Exactly that formula with libm's atan2, but only computed with it near a boundary between channels;
    elsewhere :func:`fast_atan2` picks the same channel.
    """
    per_radian = n_channels / (2.0 * math.pi)  # [channels / rad], hoisted out of loops once inlined
    return _settled_channel(fast_atan2(y, x) * per_radian, x, y, n_channels)


@nb.njit(cache=True, inline="always")
def _settled_channel(q: float, x: float, y: float, n_channels: int) -> int:
    """:func:`channel_of` from ``q``, the fast channel coordinate ``fast_atan2(y, x) * n_channels / 2 pi``."""
    if _near_boundary(q, n_channels):
        q = math.atan2(y, x) / (2.0 * math.pi / n_channels)
    return _wrapped(int(np.rint(q)), n_channels)


@nb.njit(cache=True, inline="always")
def _near_boundary(q: float, n_channels: int) -> bool:
    """Whether the fast channel coordinate ``q`` is too near a boundary between channels to round it."""
    per_radian = n_channels / (2.0 * math.pi)
    return abs(q - math.floor(q) - 0.5) <= 2.0 * ATAN2_APPROX_ERROR * per_radian + 1e-9


@nb.njit(cache=True, inline="always")
def _wrapped(c: int, n_channels: int) -> int:
    """Channel ``c`` in ``-n_channels <= c <= n_channels`` wrapped into ``[0, n_channels)``."""
    c = c + n_channels if c < 0 else c
    return c - n_channels if c >= n_channels else c


@nb.njit(cache=True)
def _channels_of(points, n_channels):
    out = np.empty(points.shape[0], dtype=np.int64)
    for i in range(points.shape[0]):
        out[i] = channel_of(points[i, 0], points[i, 1], n_channels)
    return out


@nb.njit(cache=True)
def all_finite(a) -> bool:
    """Whether every value of array ``a`` is finite (``np.isfinite(a).all()`` without the temporary)."""
    flat = a.ravel()
    finite = True
    for i in range(flat.shape[0]):  # no early exit: the loop vectorises
        finite &= abs(flat[i]) < np.inf
    return finite


@nb.njit(cache=True, error_model="numpy")
def _raw_row(b, index, poses, scanners, spans, beams, beam_index, bin_table, keys, cull_back_faces, raw, dirx,
             diry, cell_spans, entries):
    """Raw scans of wheelchair ``b``: cast, occlusion mask, noise and validity, into ``raw[b]`` (T,).

    ``cell_spans`` and ``entries``: :func:`sweep_beams_indexed`'s scratch (:func:`cast_scratch`)."""
    x, y, yaw = poses[b, 0], poses[b, 1], poses[b, 2]
    c, s = math.cos(yaw), math.sin(yaw)
    noisy = keys.shape[0] > 0
    for k in range(scanners.shape[0]):
        mx, my = scanners[k, _MX], scanners[k, _MY]
        sx, sy, syaw = x + c * mx - s * my, y + s * mx + c * my, yaw + scanners[k, _MYAW]
        lo, hi, first, last = spans[k, _LO], spans[k, _HI], spans[k, _FIRST], spans[k, _LAST]
        n = hi - lo
        beam_directions(math.cos(syaw), math.sin(syaw), beams[_COS, lo + first:lo + last + 1],
                         beams[_SIN, lo + first:lo + last + 1], dirx[first:last + 1], diry[first:last + 1])
        row = raw[b, lo:hi]
        row[:] = np.inf
        range_min, range_max = scanners[k, _RANGE_MIN], scanners[k, _RANGE_MAX]
        base = syaw + scanners[k, _ANGLE_MIN]  # [rad] the scan's first beam, map frame
        sweep_beams_indexed(index, sx, sy, math.cos(base), math.sin(base),
                            bin_table[spans[k, _BINS_LO]:spans[k, _BINS_HI]], dirx[:n], diry[:n], range_max,
                            cull_back_faces, first, last, row, cell_spans, entries)
        columns, stds = beam_index[_NOISE, lo:hi], beams[_STD, lo:hi]
        if noisy:
            key = keys[b]
            for j in range(n):
                if columns[j] >= 0 and row[j] < np.inf:  # noise on the clear beams that return
                    row[j] += gaussian(key, columns[j]) * stds[j]
        for j in range(n):  # validity and the body's mask, without branches (it vectorises)
            r = row[j]
            r = np.nan if r < range_min else r
            r = np.inf if r > range_max else r  # (a no-return +inf stays +inf)
            row[j] = np.nan if columns[j] < 0 else r


@nb.njit(cache=True, error_model="numpy")
def _merge_row(raw_row, beams, beam_index, merged_row):
    """Bin one wheelchair's raw readings (T,) into ``merged_row`` (n_channels,); see the module docstring.

    Two passes: every beam's channel and range from base_link in a loop without branches that the compiler
    vectorises (a no-return beam takes its static channel and +inf, an invalid one the channel _INVALID, a hit
    near a channel boundary _UNSETTLED), then the binning, beam by beam, which settles those rare channels with
    libm's atan2.
    """
    n_channels, n = merged_row.shape[0], raw_row.shape[0]
    per_radian = n_channels / (2.0 * math.pi)
    channels, ranges = np.empty(n, dtype=np.int64), np.empty(n)
    for i in range(n):
        r = raw_row[i]
        x = beams[_BX, i] + r * beams[_DX, i]
        y = beams[_BY, i] + r * beams[_DY, i]
        returned = r < np.inf
        q = fast_atan2(y, x) * per_radian if returned else 0.0  # (a finite value to round when no hit)
        c = _wrapped(int(np.rint(q)), n_channels)
        c = _UNSETTLED if _near_boundary(q, n_channels) else c
        c = c if returned else beam_index[_CHANNEL, i]
        channels[i] = _INVALID if r != r else c
        ranges[i] = math.sqrt(x * x + y * y) if returned else np.inf  # [m] from base_link
    merged_row[:] = np.nan
    for i in range(n):
        c = channels[i]
        if c < 0:
            if c == _INVALID:
                continue
            r = raw_row[i]  # near a channel boundary: about one beam in a thousand
            x = beams[_BX, i] + r * beams[_DX, i]
            y = beams[_BY, i] + r * beams[_DY, i]
            c = _wrapped(int(np.rint(math.atan2(y, x) / (2.0 * math.pi / n_channels))), n_channels)
        rho = ranges[i]
        m = merged_row[c]
        merged_row[c] = m if m <= rho else rho  # a select, not a branch; nan gives way (+inf to a hit)


@nb.njit(cache=True, inline="always")
def _rig_one(b, index, poses, scanners, spans, beams, beam_index, bin_table, keys, cull_back_faces, raw, merged,
             identity_merge, dirx, diry, cell_spans, entries):
    _raw_row(b, index, poses, scanners, spans, beams, beam_index, bin_table, keys, cull_back_faces, raw, dirx, diry,
             cell_spans, entries)
    if identity_merge:
        merged[b, :] = raw[b, :]
    elif merged.shape[0] > 0:
        _merge_row(raw[b], beams, beam_index, merged[b])


@nb.njit(cache=True)
def _rig_serial(segments, frame, starts, items, listed, poses, scanners, spans, beams, beam_index, bin_table, keys,
                cull_back_faces, raw, merged, identity_merge):
    index = SegmentIndex(segments, frame, starts, items, listed)
    if not (frame[5] == 1.0 and all_finite(poses)):  # (the index checked its segments once)
        return False
    if raw.shape[0] != poses.shape[0]:  # the caller wants the merged scans only
        raw = np.empty((poses.shape[0], beams.shape[1]))
    dirx, diry = np.empty(beams.shape[1]), np.empty(beams.shape[1])
    cell_spans, entries = cast_scratch(index)
    for b in range(raw.shape[0]):
        _rig_one(b, index, poses, scanners, spans, beams, beam_index, bin_table, keys, cull_back_faces, raw, merged,
                 identity_merge, dirx, diry, cell_spans, entries)
    return True


@nb.njit(cache=True, parallel=True)
def _rig_parallel(segments, frame, starts, items, listed, poses, scanners, spans, beams, beam_index, bin_table,
                  keys, cull_back_faces, raw, merged, identity_merge):
    index = SegmentIndex(segments, frame, starts, items, listed)
    if not (frame[5] == 1.0 and all_finite(poses)):  # (the index checked its segments once)
        return False
    if raw.shape[0] != poses.shape[0]:  # the caller wants the merged scans only
        raw = np.empty((poses.shape[0], beams.shape[1]))
    for b in nb.prange(raw.shape[0]):
        dirx, diry = np.empty(beams.shape[1]), np.empty(beams.shape[1])
        cell_spans, entries = cast_scratch(index)
        _rig_one(b, index, poses, scanners, spans, beams, beam_index, bin_table, keys, cull_back_faces, raw,
                 merged, identity_merge, dirx, diry, cell_spans, entries)
    return True


def body_occlusion_mask(scanner: ScannerSpec, footprint: np.ndarray) -> np.ndarray:
    """Beams of ``scanner`` that the chair's own body blocks, boolean ``(n_beams,)``.

    A beam is blocked when the part of its ray the scanner measures, from ``range_min`` to ``range_max``,
    enters the footprint polygon ``(M, 2)`` [m, base_link]: its point at ``range_min`` lies strictly inside
    the footprint, or the ray crosses or touches a footprint edge beyond ``range_min``.
    """
    angles = scanner.yaw + scanner.beam_angles()  # (n,) [rad] in base_link
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (n, 2)
    start = scanner.mount[:2] + scanner.range_min * d  # (n, 2) where the measured part of each ray begins
    edges = polygon_segments(footprint)  # (M, 4)
    a, e = edges[None, :, 0:2], edges[None, :, 2:4] - edges[None, :, 0:2]  # (1, M, 2)
    w = a - start[:, None, :]  # (n, M, 2)
    dd = d[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = dd[..., 0] * e[..., 1] - dd[..., 1] * e[..., 0]
        t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / denom
        u = (w[..., 0] * dd[..., 1] - w[..., 1] * dd[..., 0]) / denom
    reach = scanner.range_max - scanner.range_min
    crosses = (t > 0) & (t <= reach) & (u >= -U_TOLERANCE) & (u <= 1 + U_TOLERANCE)
    clearance = _distance_to_outline(start, edges)
    inside = points_in_polygon(start, footprint) & (clearance > 1e-9)
    return inside | crosses.any(axis=1)


def _distance_to_outline(points: np.ndarray, edges: np.ndarray) -> np.ndarray:
    a, e = edges[None, :, 0:2], edges[None, :, 2:4] - edges[None, :, 0:2]
    w = points[:, None, :] - a
    p = np.clip(np.sum(w * e, axis=2) / np.maximum(np.sum(e * e, axis=2), 1e-300), 0.0, 1.0)
    return np.min(np.linalg.norm(w - p[..., None] * e, axis=2), axis=1)


class LidarRig:
    """The scanners of one wheelchair model and how their scans merge into one 360° scan in base_link.

    Build it once per wheelchair model; it holds only static geometry, so one rig serves any batch. See the
    module docstring for the occlusion, noise, validity and merge rules.

    Args:
        scanners: the scanners, each with its mount in base_link; raw scans keep this order.
        footprint: ``(M, 2)`` [m] the chair's outline in base_link, which occludes the scanners' beams;
            ``None`` for no self-occlusion (scanners mounted above the body).
        n_channels: channels of the merged 360° scan (channel ``k`` at ``k * 2 pi / n_channels`` [rad]).
        cull_back_faces: skip wall segments seen from their obstacle side (exact for closed outlines while
            the scanners are outside the solids); see :func:`cast_scans`.

    Example:
        >>> import math
        >>> from lad.core.geometry import rectangle, polygon_segments
        >>> lidar = ScannerSpec(name="lidar", x=0.0, y=0.0, yaw=0.0, angle_min=0.0,
        ...                     angle_increment=2 * math.pi / 720, n_beams=720, range_max=10.0)
        >>> rig = LidarRig((lidar,), footprint=None)
        >>> room = polygon_segments(rectangle(-2, -2, 2, 2)[::-1])  # clockwise: walls outside, free inside
        >>> rig.scan(room, [[0.0, 0.0, 0.0]])[0, :2]  # (B, 720) [m]
        array([2.        , 2.00007616])
    """

    def __init__(self, scanners, footprint=None, *, n_channels: int = 720, cull_back_faces: bool = True):
        if isinstance(scanners, ScannerSpec):
            scanners = (scanners,)
        self.scanners: tuple[ScannerSpec, ...] = tuple(scanners)
        if not self.scanners or not all(isinstance(s, ScannerSpec) for s in self.scanners):
            raise SpecError("LidarRig", "scanners", scanners, "a non-empty sequence of ScannerSpec")
        if isinstance(n_channels, bool) or int(n_channels) != n_channels or n_channels < 1:
            raise SpecError("LidarRig", "n_channels", n_channels, "a positive integer")
        self.n_channels = int(n_channels)
        self.cull_back_faces = bool(cull_back_faces)
        self.footprint = None if footprint is None else self._checked_footprint(footprint)

        counts = [s.n_beams for s in self.scanners]
        self.offsets = np.cumsum([0] + counts).astype(np.int64)  # (S + 1,) each scanner's first beam
        blocked = [np.zeros(s.n_beams, dtype=bool) if self.footprint is None
                   else body_occlusion_mask(s, self.footprint) for s in self.scanners]
        for sc, mask in zip(self.scanners, blocked, strict=True):
            if mask.all():
                raise SpecError(f"scanner {sc.name!r}", "x/y", [sc.x, sc.y], problem="the chair's footprint "
                                "blocks every beam (the scanner sits too deep inside it for its range_min)",
                                expected="a mount at the footprint's edge or outside it, or a rig built with "
                                "footprint=None for a scanner mounted above the body")
        self.blocked = np.concatenate(blocked)  # (T,) bool, beams the body occludes
        # Each scanner's beams lo:hi in the raw scans, and first..last, those it casts: the body blocks the rest.
        clear = [np.flatnonzero(~mask) for mask in blocked]
        tables = [beam_bins(sc.angle_increment, sc.n_beams) for sc in self.scanners]
        self.bin_table = np.concatenate(tables)  # each scanner's beam_bins, one after the other
        bins_at = np.cumsum([0] + [len(t) for t in tables])
        self.spans = np.array([[lo, hi, beams[0], beams[-1], b0, b1] for lo, hi, beams, b0, b1
                               in zip(self.offsets[:-1], self.offsets[1:], clear, bins_at[:-1], bins_at[1:],
                                      strict=True)], dtype=np.int64)
        self.scanner_table = np.array([[s.x, s.y, s.yaw, s.angle_min, s.angle_increment, s.range_min,
                                        s.range_max] for s in self.scanners])  # (S, 7), columns _MX.._RANGE_MAX
        per_beam = np.repeat(self.scanner_table, counts, axis=0)  # (T, 7)
        angles = np.concatenate([s.beam_angles() for s in self.scanners])  # (T,) [rad] scanner frames
        beam_cos, beam_sin = np.cos(angles), np.sin(angles)
        cos_mount, sin_mount = np.cos(per_beam[:, _MYAW]), np.sin(per_beam[:, _MYAW])
        dx = cos_mount * beam_cos - sin_mount * beam_sin  # (T,) beam directions in base_link
        dy = sin_mount * beam_cos + cos_mount * beam_sin
        std = np.repeat([sc.noise_std for sc in self.scanners], counts)  # (T,) [m]
        self.beam_table = np.ascontiguousarray(np.stack(
            [beam_cos, beam_sin, per_beam[:, _MX], per_beam[:, _MY], dx, dy, std]))  # (7, T)
        no_return = per_beam[:, [_MX, _MY]] + per_beam[:, [_RANGE_MAX]] * np.stack([dx, dy], axis=1)  # (T, 2)
        self.n_noisy = int(np.count_nonzero(~self.blocked)) if std.any() else 0  # noisy beams per wheelchair
        noise_column = np.where(self.blocked, -1, np.cumsum(~self.blocked) - 1)
        self.beam_index = np.ascontiguousarray(np.stack(
            [_channels_of(no_return, self.n_channels), noise_column]))  # (2, T) int64
        only = self.scanners[0]
        self.identity_merge = (len(self.scanners) == 1 and only.full_circle
                               and only.n_beams == self.n_channels and only.angle_min == 0.0
                               and only.x == 0.0 and only.y == 0.0 and only.yaw == 0.0)
        for table in (self.offsets, self.spans, self.blocked, self.scanner_table, self.beam_table,
                      self.beam_index, self.bin_table, self.footprint):
            if table is not None:
                table.flags.writeable = False  # static geometry, shared by every call

    def __repr__(self) -> str:
        names = ", ".join(repr(s.name) for s in self.scanners)
        body = "None" if self.footprint is None else f"<{len(self.footprint)}-gon>"
        return f"LidarRig(scanners=({names}), footprint={body}, n_channels={self.n_channels})"

    @classmethod
    def from_wheelchair(cls, spec, **kwargs) -> LidarRig:
        """The rig of a wheelchair spec (anything with ``scanners`` and ``footprint``)."""
        return cls(spec.scanners, spec.footprint, **kwargs)

    @staticmethod
    def _checked_footprint(footprint) -> np.ndarray:
        try:
            polygon = np.array(footprint, dtype=np.float64)
        except (TypeError, ValueError):
            raise SpecError("LidarRig", "footprint", footprint, "an (M, 2) polygon [m]") from None
        if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3 or not np.isfinite(polygon).all():
            raise SpecError("LidarRig", "footprint", footprint, "an (M >= 3, 2) polygon, finite [m]")
        return polygon

    @property
    def n_beams(self) -> tuple[int, ...]:
        """Beams per scanner, in the order of ``scanners``."""
        return tuple(s.n_beams for s in self.scanners)

    def scan(self, segments, poses_map, rng: np.random.Generator | None = None) -> np.ndarray:
        """Merged scans of a batch of wheelchairs, ``(B, n_channels)`` [m] (REP 117 ``inf``/``nan``).

        Args:
            segments: (N, 4) wall segments ``[x0, y0, x1, y1]`` [m], map frame, or their
                :class:`~lad.core.segment_index.SegmentIndex` (built here otherwise, once per call).
            poses_map: (B, 3) base_link poses ``[x, y, yaw]`` in the map frame (a (3,) pose is a batch of 1).
            rng: source of the range noise; ``None`` for noise-free scans.
        """
        return self._run(segments, poses_map, rng, merge=True, keep_raw=False)[0]

    def scan_validated(self, index: SegmentIndex, poses: np.ndarray,
                       rng: np.random.Generator | None = None) -> np.ndarray:
        """:meth:`scan` for the segments' index and poses as :func:`as_poses` returns them, C-contiguous
        float64 ``(B, 3)`` (the simulator's tick). Only their finiteness is checked."""
        return self._cast(index, poses, rng, merge=True, keep_raw=False)[0]

    def raw_scans(self, segments, poses_map, rng: np.random.Generator | None = None) -> list[np.ndarray]:
        """Per-scanner scans ``[(B, n_beams_s), ...]`` [m], after occlusion, noise and validity."""
        return self._split(self._run(segments, poses_map, rng, merge=False, keep_raw=True)[1])

    def scan_and_raw(self, segments, poses_map,
                     rng: np.random.Generator | None = None) -> tuple[np.ndarray, list[np.ndarray]]:
        """``(scan(...), raw_scans(...))`` from one cast and one noise draw (what a recording wants)."""
        merged, raw = self._run(segments, poses_map, rng, merge=True, keep_raw=True)
        return merged, self._split(raw)

    def _split(self, raw: np.ndarray) -> list[np.ndarray]:
        return [raw[:, lo:hi] for lo, hi in zip(self.offsets[:-1], self.offsets[1:], strict=True)]

    def _run(self, segments, poses_map, rng, merge: bool, keep_raw: bool) -> tuple[np.ndarray, np.ndarray]:
        if not isinstance(segments, SegmentIndex):
            # (finiteness is checked in the kernel)
            segments = build_segment_index(as_segments(segments, "LidarRig.scan", check_finite=False))
        poses = as_poses(poses_map, "LidarRig.scan", "poses_map", check_finite=False)
        return self._cast(segments, poses, rng, merge, keep_raw)

    def _cast(self, index, poses, rng, merge: bool, keep_raw: bool) -> tuple[np.ndarray, np.ndarray]:
        """``(merged (B, n_channels), raw (B, T))``; each is ``(0, …)`` when not asked for."""
        n_batch = poses.shape[0]
        if rng is None or self.n_noisy == 0:
            keys = _NO_NOISE
        elif isinstance(rng, np.random.Generator):
            keys = rng.bit_generator.random_raw(n_batch)  # (B,) uint64 keys of the range noise
        else:
            raise InputError("LidarRig.scan", "rng", rng, "a numpy.random.Generator or None")
        raw = np.empty((n_batch, int(self.offsets[-1]))) if keep_raw else _NO_RAW  # the kernel's scratch then
        merged = np.empty((n_batch if merge else 0, self.n_channels))
        kernel = _rig_parallel if n_batch >= PARALLEL_MIN_BATCH else _rig_serial
        if not kernel(*index, poses, self.scanner_table, self.spans, self.beam_table, self.beam_index,
                      self.bin_table, keys, self.cull_back_faces, raw, merged, self.identity_merge and merge):
            bad = "segments" if not np.isfinite(index.segments).all() else "poses_map"
            raise InputError("LidarRig.scan", bad, "non-finite values", "finite coordinates [m, rad]")
        return merged, raw

    def scanner_poses(self, poses_map) -> np.ndarray:
        """Map-frame poses ``(B, S, 3)`` of every scanner (yaw unwrapped) for base_link poses ``(B, 3)``."""
        poses = np.asarray(poses_map, dtype=np.float64).reshape(-1, 3)
        c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])  # (B, 1)
        mx, my, myaw = (self.scanner_table[:, k] for k in (_MX, _MY, _MYAW))  # (S,)
        return np.stack([poses[:, 0:1] + c * mx - s * my, poses[:, 1:2] + s * mx + c * my,
                         poses[:, 2:3] + myaw], axis=2)
