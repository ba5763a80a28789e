"""Exact 2-D ray casting against the course's wall segments: batched numba kernels (the lidar's core).

The caster is an *angular sweep*: instead of testing every beam against every segment, each segment computes
the interval of beam indices its two endpoints span as seen from the scanner and tests only those beams
(plus a margin, so a beam on the boundary is never missed). Segments farther than ``range_max`` are skipped,
and so are segments seen from behind (the obstacle side) when ``cull_back_faces`` is on, which is exact for
closed outlines oriented with the obstacle on the left (``lad.core.geometry.solid_outline``) as long as the
scanner is outside every solid.

Per (segment, beam) pair the arithmetic is the one of :mod:`lad.sim.lidar_reference`, so the two agree to
rounding (bit for bit where numpy's cos/sin are libm's, as on the benchmark machine):

    ray      o + t d,  d = (cos, sin) of the beam, t >= 0
    segment  a + u e,  e = b - a, u in [0, 1]
    denom = d x e,  t = ((a - o) x e) / denom,  u = ((a - o) x d) / denom

A beam reads the smallest ``t`` with ``0 < t <= range_max`` and ``-U_TOLERANCE <= u <= 1 + U_TOLERANCE``
(the tolerance closes the pin-holes a ray through a shared corner would otherwise find in rounding), and
``+inf`` when there is none (REP 117). A ray that starts exactly on a segment does not see that segment.

Beam directions are the beams' unit vectors in the scanner frame (cos/sin computed once per layout) rotated
by the scanner's yaw, as the reference computes them. Which beams a segment (or a cell of the index) may hit
is found without a transcendental: its endpoints (corners) are turned into the frame of the scan's first beam
and given a *pseudo-angle* (:func:`pseudo_angle`, one division, monotone in the angle), and a table of the
beams' own pseudo-angles, computed once per beam layout (:func:`beam_bins`), maps that interval to beam
indices. The interval is widened by a slack far above the rounding, so the beams found are a superset of
those the exact test can accept; the inner loop over them is written to vectorise (see :func:`_test_beams`).
"""

from __future__ import annotations

import functools
import math

import numba as nb
import numpy as np

from lad.core.errors import InputError
from lad.core.segment_index import SegmentIndex, build_segment_index, grid_frame

U_TOLERANCE = 1e-12  # slack on the segment parameter u, so a ray through a shared vertex never leaks
ATAN2_APPROX_ERROR = 1.7e-6  # [rad] bound on the error of fast_atan2 (checked in the tests)
_TWO_PI = 2.0 * math.pi
# Slack on the pseudo-angle interval of a segment or a cell: it covers an angle of at least this many radians
# (a pseudo-angle changes at most as fast as the angle), far above the rounding of the rotation and the
# division, and above the angle the u tolerance adds (see _NEAR_ENDPOINT).
_PSEUDO_SLACK = 1e-5
_QUARTER_TURN = 1.0  # a quarter turn in pseudo-angle units (a full turn is 4)
# An origin closer to a segment's endpoint than this fraction of the segment's length tests all the beams the
# segment could reach: there the u tolerance alone can move a hit by more than _PSEUDO_SLACK.
_NEAR_ENDPOINT = 1e-6
BINS_PER_BEAM = 2  # bins of a beam layout's table per beam of a full turn


@nb.njit(cache=True, inline="always")
def fast_atan2(y: float, x: float) -> float:
    """atan2 [rad] to within ``ATAN2_APPROX_ERROR``, several times cheaper than libm's.

    Only ever used where an error that small is then settled exactly: picking the beams a segment may hit,
    and binning hit points into channels away from the channel boundaries.

    Octant reduction to z in [0, 1] and an odd minimax-style polynomial for atan(z) on that interval.
    """
    ax = abs(x)
    ay = abs(y)
    swap = ay > ax
    hi = ay if swap else ax
    lo = ax if swap else ay
    if hi == 0.0:
        return 0.0
    z = lo / hi
    z2 = z * z
    # atan(z) ~ z * P(z^2) on [0, 1]: a degree-5 P fitted for lad by iteratively reweighted least squares
    # towards the minimax fit; max error 1.7e-6 rad (checked in the tests).
    p = -0.11642647 + z2 * (0.05264734 - z2 * 0.01171913)
    r = z * (0.99997722 + z2 * (-0.33262283 + z2 * (0.19354037 + z2 * p)))
    if swap:
        r = 0.5 * math.pi - r
    if x < 0.0:
        r = math.pi - r
    if y < 0.0:
        r = -r
    return r


@nb.njit(cache=True, inline="always")
def pseudo_angle(x: float, y: float) -> float:
    """A pseudo-angle of direction ``(x, y)`` in ``[0, 4)``: increasing with ``atan2(y, x)`` taken in
    ``[0, 2 pi)``, 0 along +x, 1 along +y, 2 along -x, 3 along -y (the "diamond angle").

    One division and no transcendental. It changes between half as fast and as fast as the angle
    (``d pseudo / d angle = 1 / (|cos| + |sin|)^2``), so a slack of ``s`` pseudo-angle units covers at least
    ``s`` radians. ``(0, 0)`` gives 0.

    Example:
        >>> [pseudo_angle(1.0, 0.0), pseudo_angle(1.0, 1.0), pseudo_angle(-1.0, 0.0), pseudo_angle(1.0, -1.0)]
        [0.0, 0.5, 2.0, 3.5]
    """
    s = abs(x) + abs(y)
    t = y / s if s > 0.0 else 0.0  # in [-1, 1]
    p = t if x >= 0.0 else 2.0 - t  # in [-1, 3]
    return p + 4.0 if p < 0.0 else p


@functools.lru_cache(maxsize=64)
def beam_bins(angle_increment: float, n_beams: int) -> np.ndarray:
    """The table that turns a pseudo-angle interval into beam indices, for beams ``k = 0 .. n_beams - 1`` at
    ``k * angle_increment`` [rad] from the scan's first beam: ``(K + 1,)`` int64, ``K`` bins of ``4 / K``
    pseudo-angle units.

    ``bins[b]`` counts the beams whose pseudo-angle (:func:`pseudo_angle` of the beam's direction in the frame
    of the first beam) is below ``b * 4 / K``; so the beams of pseudo-angles within ``[lo, hi]`` are among
    ``bins[bin(lo)] .. bins[bin(hi) + 1] - 1`` with ``bin(p) = floor(p * K / 4)``. ``K`` is
    ``BINS_PER_BEAM`` bins per beam of a full turn, so that range holds at most one beam more at each end.
    One read-only table per layout, kept (a cast of one scan at a time would otherwise spend most of its time
    here).
    """
    k = np.arange(int(n_beams), dtype=np.float64) * float(angle_increment)
    x, y = np.cos(k), np.sin(k)
    t = y / (np.abs(x) + np.abs(y))
    p = np.where(x >= 0.0, t, 2.0 - t)
    p = np.where(p < 0.0, p + 4.0, p)  # (n_beams,) as pseudo_angle computes them
    if not (np.diff(p) >= 0.0).all():  # (beams within a turn: they are, up to rounding far below a bin)
        raise InputError("lidar", "angle_increment", angle_increment, "beams within one turn")
    n_bins = BINS_PER_BEAM * max(1, math.ceil(_TWO_PI / float(angle_increment) - 1e-9))
    edges = np.arange(n_bins + 1, dtype=np.float64) * (4.0 / n_bins)
    bins = np.searchsorted(p, edges, side="left").astype(np.int32)
    bins.flags.writeable = False
    return bins


@nb.njit(cache=True, inline="always")
def _bin_of(p, n_bins):
    """The bin of pseudo-angle ``p`` (``0 <= p <= 4``) in a :func:`beam_bins` table of ``n_bins`` bins: the beams
    of pseudo-angles within ``[lo, hi]`` are among ``bins[_bin_of(lo)] .. bins[_bin_of(hi) + 1] - 1``.

    (The callers index the table themselves: an array handed to an inlined helper costs a reference count
    on every call, which here was a quarter of the caster's time.)"""
    return min(int(p * (n_bins * 0.25)), n_bins - 1)


@nb.njit(cache=True, inline="always")
def _test_beams(j0, j1, dirx, diry, wx, wy, ex, ey, tn, range_max, best):
    """Exact test of beams ``j0..j1`` (inclusive) against one segment, keeping minima in ``best``.

    Written branch-free over slices (non-negative indices, no wrap-around checks) so LLVM vectorises it:
    every lane computes its division and a select keeps the smaller range.
    """
    u_lo = -U_TOLERANCE
    u_hi = 1.0 + U_TOLERANCE
    for j in range(j0, j1 + 1):
        dx = dirx[j]
        dy = diry[j]
        denom = dx * ey - dy * ex
        t = tn / denom
        u = (wx * dy - wy * dx) / denom
        b = best[j]
        hit = (t > 0.0) & (t <= range_max) & (u >= u_lo) & (u <= u_hi) & (t < b)
        best[j] = t if hit else b


@nb.njit(cache=True, error_model="numpy")
def sweep_beams(segments, ox, oy, base_cos, base_sin, bins, dirx, diry, range_max, cull_back_faces, first, last,
                best):
    """Cast beams ``first..last`` (inclusive) of one scan from ``(ox, oy)`` [m] into ``best`` (n_beams,),
    testing every segment: the brute-force caster :func:`sweep_beams_indexed` is held to.

    ``best`` must be filled with +inf; the beams outside ``first..last`` keep it (the lidar skips the beams its
    chair's body blocks this way). Each cast beam gets exactly the value a cast of the whole scan gives it.

    Args:
        segments: (N, 4) float64 ``[x0, y0, x1, y1]`` [m], map frame.
        ox, oy: scanner position [m], map frame.
        base_cos, base_sin: cos and sin of the direction of the scan's first beam in the map frame (the
            scanner's yaw plus its ``angle_min``); only used to pick which beams a segment may hit.
        bins: the beam layout's table, :func:`beam_bins` ``(angle_increment, n_beams)``.
        dirx, diry: (n_beams,) unit beam directions in the map frame, beam ``k`` at
            ``yaw + angle_min + k * angle_increment``.
        range_max: [m] farthest hit reported.
        cull_back_faces: skip segments whose left (obstacle) side faces the scanner.
        first, last: the beams to cast, ``0 <= first``, ``last < n_beams``.
        best: (n_beams,) output ranges [m], +inf where nothing is within ``range_max``.
    """
    for i in range(segments.shape[0]):
        ax, ay = segments[i, 0], segments[i, 1]
        ex, ey = segments[i, 2] - ax, segments[i, 3] - ay
        keep, lo, hi = _segment_span(ax, ay, ex, ey, ox, oy, base_cos, base_sin, range_max, cull_back_faces, True)
        if keep:
            _test_span(lo, hi, ax - ox, ay - oy, ex, ey, bins, dirx, diry, range_max, first, last, best)


@nb.njit(cache=True, error_model="numpy")
def sweep_beams_indexed(index, ox, oy, base_cos, base_sin, bins, dirx, diry, range_max, cull_back_faces, first,
                        last, best, spans, entries):
    """:func:`sweep_beams` through a :class:`~lad.core.segment_index.SegmentIndex`: the same ranges, bit for
    bit, from the segments of the cells a beam can reach before it has hit something.

    Cells are visited ring by ring (Chebyshev rings of cells around the scanner's cell), so nearer cells come
    first. A cell is skipped when it is farther than ``range_max``, or when every cast beam that can pass
    through it already reads less than the cell's distance (no segment in it can give a nearer hit: a hit's
    range is at least the distance to the cell, and the cell holding the hit point lists the segment). The
    sweep stops at the first ring nearer than which every cast beam has already hit. A segment listed in
    several cells may be tested once for each: a beam keeps the minimum, which a second test of the same
    segment leaves as it is. Each test is :func:`sweep_beams`' own, so a beam reads the same minimum over the
    same candidates.

    Args:
        index: the segments and their grid.
        spans: (2, L) float64 and entries: (L,) int64 scratch, L at least the most entries a cell lists
            (``index.frame[6]``).
        The other arguments as in :func:`sweep_beams`.
    """
    x0, y0, cell, nx, ny = grid_frame(index)
    starts = index.starts
    c0 = int(math.floor((ox - x0) / cell))
    r0 = int(math.floor((oy - y0) / cell))
    rings = int(math.ceil(range_max / cell)) + 1
    check = 2  # the next ring at which to look whether every beam has hit already
    farthest = np.inf  # [m] at least the longest reading of any cast beam (readings only ever shorten)
    for ring in range(rings + 1):
        if ring == check:
            # Every cell of this ring is at least (ring - 1) cells away: once every cast beam is nearer, stop.
            # (Looked at every ~1.4x farther ring: each look reads every beam.)
            check = max(ring + 1, (ring * 3) // 2)
            farthest = 0.0
            for j in range(first, last + 1):
                farthest = max(farthest, best[j])
            if farthest < (ring - 1) * cell * (1.0 - 1e-9) - 1e-12:
                return
        rlo, rhi = max(r0 - ring, 0), min(r0 + ring, ny - 1)
        for r in range(rlo, rhi + 1):
            edge_row = r == r0 - ring or r == r0 + ring
            c_step = 1 if edge_row else 2 * ring
            c = c0 - ring
            while c <= c0 + ring:
                if 0 <= c < nx:
                    k = r * nx + c
                    if starts[k] < starts[k + 1]:
                        _sweep_cell(index, k, x0 + c * cell, y0 + r * cell, ox, oy, base_cos, base_sin, bins,
                                    dirx, diry, range_max, cull_back_faces, first, last, best, farthest, spans,
                                    entries)
                if ring == 0:
                    break
                c += c_step


@nb.njit(cache=True, inline="always", error_model="numpy")
def _sweep_cell(index, k, bx0, by0, ox, oy, base_cos, base_sin, bins, dirx, diry, range_max, cull_back_faces,
                first, last, best, farthest, spans, entries):
    """Test the segments of cell ``k`` (lower-left corner ``(bx0, by0)`` [m]), unless the cell is out of range
    or hidden behind what every beam through it has already hit (``farthest`` [m] bounds the longest reading
    of any beam).

    In two passes: every entry's :func:`_segment_span` into ``spans`` (a loop without branches over the cell's
    contiguous rows of ``index.listed``, which the compiler vectorises), then the exact beam tests of the
    entries kept, gathered into ``entries``."""
    cell = index.frame[2]
    bx1, by1 = bx0 + cell, by0 + cell
    dx = max(bx0 - ox, 0.0, ox - bx1)
    dy = max(by0 - oy, 0.0, oy - by1)
    distance = math.sqrt(dx * dx + dy * dy)  # [m] from the scanner to the cell
    if distance > range_max * (1.0 + 1e-12) or farthest < distance * (1.0 - 1e-9) - 1e-12:
        return  # out of range, or behind every hit
    if distance > 1e-3 * cell:  # the scanner is outside the cell: the cell subtends less than half a turn
        # The directions through a square seen from outside lie between those of its two silhouette corners:
        # (cx0, cy0) the clockwise one, (cx1, cy1) the counter-clockwise one.
        if ox < bx0:
            cx0, cy0, cx1, cy1 = (bx1, by0, bx0, by1) if oy < by0 else (bx0, by0, bx1 if oy > by1 else bx0, by1)
        elif ox > bx1:
            cx0, cy0, cx1, cy1 = (bx1, by1, bx0, by0) if oy < by0 else (bx0 if oy > by1 else bx1, by1, bx1, by0)
        else:
            cx0, cy0, cx1, cy1 = (bx1, by0, bx0, by0) if oy < by0 else (bx0, by1, bx1, by1)
        lo = _pseudo_angle_in_scan(cx0 - ox, cy0 - oy, base_cos, base_sin)
        hi = _pseudo_angle_in_scan(cx1 - ox, cy1 - oy, base_cos, base_sin)
        hi = hi + 4.0 if hi < lo else hi
        lo -= _PSEUDO_SLACK
        hi += _PSEUDO_SLACK
        nearest_open = -1.0  # the longest reading among the beams through the cell
        n_bins = bins.shape[0] - 1
        for m in range(-1, 2):  # the parts of [lo, hi] in each turn
            a, b = max(lo + 4.0 * m, 0.0), min(hi + 4.0 * m, 4.0)
            if a <= b:
                for j in range(max(first, bins[_bin_of(a, n_bins)]), min(last, bins[_bin_of(b, n_bins) + 1] - 1) + 1):
                    nearest_open = max(nearest_open, best[j])
        if nearest_open < distance * (1.0 - 1e-9) - 1e-12:
            return
    check_range = (max(bx1 - ox, ox - bx0) ** 2 + max(by1 - oy, oy - by0) ** 2 > range_max * range_max)
    listed = index.listed
    q0, q1 = index.starts[k], index.starts[k + 1]
    for q in range(q0, q1):  # first pass: no branch, so it vectorises
        keep, lo, hi = _segment_span(listed[0, q], listed[1, q], listed[2, q], listed[3, q], ox, oy, base_cos,
                                     base_sin, range_max, cull_back_faces, check_range)
        spans[0, q - q0] = lo
        spans[1, q - q0] = hi
        entries[q - q0] = keep
    kept = 0
    for q in range(q1 - q0):  # gather the kept entries in place (kept <= q)
        keep = entries[q]
        entries[kept] = q + q0
        spans[0, kept] = spans[0, q]
        spans[1, kept] = spans[1, q]
        kept += keep
    for n in range(kept):  # second pass: the exact beam tests of the kept ones
        q = entries[n]
        ax, ay = listed[0, q], listed[1, q]
        _test_span(spans[0, n], spans[1, n], ax - ox, ay - oy, listed[2, q], listed[3, q], bins, dirx, diry,
                   range_max, first, last, best)


@nb.njit(cache=True, inline="always")
def _pseudo_angle_in_scan(x, y, base_cos, base_sin):
    """:func:`pseudo_angle` of map-frame direction ``(x, y)`` in the frame of the scan's first beam."""
    return pseudo_angle(base_cos * x + base_sin * y, base_cos * y - base_sin * x)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _segment_span(ax, ay, ex, ey, ox, oy, base_cos, base_sin, range_max, cull_back_faces, check_range):
    """Whether segment ``a + u e`` [m] may shorten a beam cast from ``(ox, oy)``, and the pseudo-angle interval
    ``[lo, hi]`` (``0 <= lo < 4``, ``hi < lo + 8``) of the beams it may hit; ``(keep, lo, hi)``.

    Not kept: a segment the scanner lies on the line of (``(a - o) x e == 0``), one seen from behind when
    ``cull_back_faces``, one of zero length, and with ``check_range`` one farther than ``range_max``
    (``check_range=False`` skips the distance test, for a cell wholly within range: the test only saves work,
    the beams' own test keeps hits within ``range_max``). Without a branch, so that a loop over many segments
    vectorises: every value is computed and selects combine them.
    """
    wx = ax - ox
    wy = ay - oy
    tn = wx * ey - wy * ex  # (a - o) x e: < 0 when o is on the right (the free side) of the segment
    ee = ex * ex + ey * ey
    p = -(wx * ex + wy * ey) / ee  # distance from o to the segment, to skip segments out of range
    p = min(max(p, 0.0), 1.0)
    cx = wx + p * ex
    cy = wy + p * ey
    in_range = cx * cx + cy * cy <= range_max * range_max * (1.0 + 1e-12)
    keep = ((tn < 0.0) | ((tn > 0.0) & (not cull_back_faces))) & (ee != 0.0) & (in_range | (not check_range))
    bx = wx + ex
    by = wy + ey
    pa = _pseudo_angle_in_scan(wx, wy, base_cos, base_sin)
    pb = _pseudo_angle_in_scan(bx, by, base_cos, base_sin)
    # Seen from o a front face runs clockwise (b is counter-clockwise-first), a back face the other way.
    lo = pb if tn < 0.0 else pa
    hi = pa if tn < 0.0 else pb
    hi = hi + 4.0 if hi < lo else hi
    near = min(wx * wx + wy * wy, bx * bx + by * by) < _NEAR_ENDPOINT * _NEAR_ENDPOINT * ee
    pad = _QUARTER_TURN if near else _PSEUDO_SLACK  # a quarter turn either way: well past any rounding
    return keep, lo - pad, hi + pad


@nb.njit(cache=True, inline="always", error_model="numpy")
def _test_span(lo, hi, wx, wy, ex, ey, bins, dirx, diry, range_max, first, last, best):
    """Test the beams ``first..last`` within pseudo-angles ``[lo, hi]`` (:func:`_segment_span`) against the
    segment ``a + u e`` with ``w = a - o`` [m], keeping minima in ``best``."""
    tn = wx * ey - wy * ex
    n_bins = bins.shape[0] - 1
    for m in range(-1, 2):  # the parts of [lo, hi] in each turn
        a, b = max(lo + 4.0 * m, 0.0), min(hi + 4.0 * m, 4.0)
        if a <= b:
            j0 = max(first, bins[_bin_of(a, n_bins)])
            j1 = min(last, bins[_bin_of(b, n_bins) + 1] - 1)
            if j0 <= j1:
                _test_beams(j0, j1, dirx, diry, wx, wy, ex, ey, tn, range_max, best)


@nb.njit(cache=True, inline="always")
def beam_directions(cos_yaw, sin_yaw, beam_cos, beam_sin, dirx, diry):
    """Rotate the scanner-frame beam directions by the scanner's yaw (same arithmetic as the reference)."""
    for k in range(beam_cos.shape[0]):
        dirx[k] = cos_yaw * beam_cos[k] - sin_yaw * beam_sin[k]
        diry[k] = sin_yaw * beam_cos[k] + cos_yaw * beam_sin[k]


@nb.njit(cache=True)
def cast_scratch(index):
    """The scratch :func:`sweep_beams_indexed` takes for ``index``: ``spans (2, L)`` float64 and ``entries
    (L,)`` int64, L the most entries a cell lists (numba kernels call it too)."""
    most = int(index.frame[6])
    return np.empty((2, most)), np.empty(most, dtype=np.int64)


@nb.njit(cache=True)
def _cast_one_origin(index, origins, cos_yaw, sin_yaw, base_cos, base_sin, bins, beam_cos, beam_sin, range_max,
                     cull_back_faces, out, b, dirx, diry, spans, entries):
    beam_directions(cos_yaw[b], sin_yaw[b], beam_cos, beam_sin, dirx, diry)
    row = out[b]
    row[:] = np.inf
    sweep_beams_indexed(index, origins[b, 0], origins[b, 1], base_cos[b], base_sin[b], bins, dirx, diry,
                        range_max, cull_back_faces, 0, row.shape[0] - 1, row, spans, entries)


@nb.njit(cache=True)
def _cast_scans_serial(segments, frame, starts, items, listed, origins, cos_yaw, sin_yaw, base_cos, base_sin, bins,
                       beam_cos, beam_sin, range_max, cull_back_faces, out):
    index = SegmentIndex(segments, frame, starts, items, listed)
    dirx = np.empty(beam_cos.shape[0])
    diry = np.empty(beam_cos.shape[0])
    spans, entries = cast_scratch(index)
    for b in range(origins.shape[0]):
        _cast_one_origin(index, origins, cos_yaw, sin_yaw, base_cos, base_sin, bins, beam_cos, beam_sin,
                         range_max, cull_back_faces, out, b, dirx, diry, spans, entries)


@nb.njit(cache=True, parallel=True)
def _cast_scans_parallel(segments, frame, starts, items, listed, origins, cos_yaw, sin_yaw, base_cos, base_sin,
                         bins, beam_cos, beam_sin, range_max, cull_back_faces, out):
    index = SegmentIndex(segments, frame, starts, items, listed)
    for b in nb.prange(origins.shape[0]):
        dirx = np.empty(beam_cos.shape[0])
        diry = np.empty(beam_cos.shape[0])
        spans, entries = cast_scratch(index)
        _cast_one_origin(index, origins, cos_yaw, sin_yaw, base_cos, base_sin, bins, beam_cos, beam_sin,
                         range_max, cull_back_faces, out, b, dirx, diry, spans, entries)


PARALLEL_MIN_BATCH = 4  # below this many scans, thread start-up costs more than it saves


def _float_rows(array, columns: int) -> np.ndarray:
    if (type(array) is np.ndarray and array.dtype == np.float64 and array.ndim == 2
            and array.shape[1] == columns and array.flags.c_contiguous):
        return array  # the hot path: nothing to convert
    return np.ascontiguousarray(array, dtype=np.float64)


def as_segments(segments, source: str = "lidar", check_finite: bool = True) -> np.ndarray:
    """Validate segments: a C-contiguous float64 ``(N, 4)`` array of finite ``[x0, y0, x1, y1]`` [m]."""
    arr = _float_rows(segments, 4)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise InputError(source, "segments", f"array of shape {arr.shape}", "(N, 4) rows [x0, y0, x1, y1]")
    if check_finite and not np.isfinite(arr).all():
        raise InputError(source, "segments", "non-finite coordinates", "finite coordinates in metres")
    return arr


def as_poses(poses, source: str = "lidar", field: str = "poses", check_finite: bool = True) -> np.ndarray:
    """Validate poses: a C-contiguous float64 ``(B, 3)`` array of finite ``[x, y, yaw]``; (3,) is (1, 3)."""
    arr = _float_rows(poses, 3)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(source, field, f"array of shape {arr.shape}", "a (B, 3) array [x, y, yaw]")
    if check_finite and not np.isfinite(arr).all():
        raise InputError(source, field, "non-finite values", "finite [x, y, yaw] in metres and radians")
    return arr


def cast_scans(segments, origins, angle_min: float, angle_increment: float, n_beams: int, range_max: float,
               cull_back_faces: bool = True) -> np.ndarray:
    """Exact ranges of a batch of scans against wall segments.

    Args:
        segments: (N, 4) ``[x0, y0, x1, y1]`` [m] in the map frame; closed obstacle outlines keep the obstacle
            on the left of each segment. A :class:`~lad.core.segment_index.SegmentIndex` of them saves building
            it again (casting many times against the same walls).
        origins: (B, 3) scanner poses ``[x, y, yaw]`` [m, rad] in the map frame (a (3,) pose is a batch of 1).
        angle_min: [rad] first beam in the scanner frame; beam ``k`` at ``angle_min + k * angle_increment``.
        angle_increment: [rad] between beams, > 0; ``n_beams * angle_increment`` at most 2 pi.
        n_beams: beams per scan.
        range_max: [m] farthest reported hit, > 0.
        cull_back_faces: skip segments seen from their obstacle side (exact when every origin is outside all
            solids of closed, correctly oriented outlines; turn off for arbitrary segment soups).

    Returns:
        (B, n_beams) float64 ranges [m]; ``+inf`` where nothing is hit within ``range_max``.

    Example:
        >>> from lad.core.geometry import rectangle, polygon_segments
        >>> room = polygon_segments(rectangle(-1, -1, 1, 1)[::-1])  # clockwise: walls outside, free inside
        >>> cast_scans(room, [0.0, 0.0, 0.0], 0.0, math.pi / 2, 4, 5.0)
        array([[1., 1., 1., 1.]])
    """
    index = segments if isinstance(segments, SegmentIndex) else build_segment_index(as_segments(segments))
    origins = as_poses(origins, field="origins")
    beam_cos, beam_sin = beam_unit_vectors(angle_min, angle_increment, n_beams, range_max)
    out = np.empty((origins.shape[0], int(n_beams)))
    cast_scans_into(index, origins, beam_cos, beam_sin, float(angle_min), float(angle_increment),
                    float(range_max), bool(cull_back_faces), out)
    return out


def beam_unit_vectors(angle_min: float, angle_increment: float, n_beams: int,
                      range_max: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Validate a beam layout; return (cos, sin) of the beam angles in the scanner frame, each (n_beams,)."""
    named = {"angle_min": angle_min, "angle_increment": angle_increment, "range_max": range_max}
    for name, value in named.items():
        if not math.isfinite(value):
            raise InputError("lidar", name, value, "a finite number")
    if angle_increment <= 0:
        raise InputError("lidar", "angle_increment", angle_increment, "a positive angle [rad]")
    if isinstance(n_beams, bool) or int(n_beams) != n_beams or n_beams < 1:
        raise InputError("lidar", "n_beams", n_beams, "a positive integer")
    if n_beams * angle_increment > _TWO_PI + 1e-9:
        raise InputError("lidar", "angle_increment", angle_increment,
                         f"at most 2*pi / n_beams = {_TWO_PI / n_beams} rad (the beams may not overlap)")
    if range_max <= 0:
        raise InputError("lidar", "range_max", range_max, "a positive range [m]")
    angles = angle_min + angle_increment * np.arange(int(n_beams), dtype=np.float64)
    return np.cos(angles), np.sin(angles)


def cast_scans_into(index, origins, beam_cos, beam_sin, angle_min, angle_increment, range_max,
                    cull_back_faces, out) -> None:
    """Unchecked core of :func:`cast_scans`: fills ``out`` (B, n_beams); inputs as that function validates,
    the segments in their :class:`~lad.core.segment_index.SegmentIndex`."""
    cos_yaw = np.cos(origins[:, 2])
    sin_yaw = np.sin(origins[:, 2])
    base = origins[:, 2] + angle_min  # (B,) [rad] each scan's first beam in the map frame
    bins = beam_bins(float(angle_increment), int(beam_cos.shape[0]))
    kernel = _cast_scans_parallel if origins.shape[0] >= PARALLEL_MIN_BATCH else _cast_scans_serial
    kernel(*index, origins, cos_yaw, sin_yaw, np.cos(base), np.sin(base), bins, beam_cos, beam_sin, range_max,
           cull_back_faces, out)
