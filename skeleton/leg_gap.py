"""The leg gap of trousers and shorts read from the photo at full resolution.

Why: the crotch, where a fold of trousers picks, is the apex of the wedge between the two
inner leg edges. Flat legs lie close together, so the wedge is a few full-resolution pixels
wide at the hem and narrows to nothing over the top third of the inseam. The segmentation
works at about a third of a 640x480 photo's resolution: there the top half of the wedge is
less than a pixel wide, and on striped, dotted or printed legs (whose texture cue measures a
window) the whole gap can vanish. Every estimate from the working resolution then puts the
crotch 0.1-0.5 size too low. The photo itself still shows the gap: its pixels are blends of
the surface seen through it and the legs on either side, and the blend's share of surface,
added up across a row, is the gap's width with sub-pixel accuracy (an anti-aliased edge, a
blur or a downscaling all keep that integral).

Strategy (:func:`crotch_from_image`), in the garment frame (u right, v up, unit = size):

1. sample the photo on a grid aligned with the garment's axis (``cv2.remap``, about one
   full-resolution pixel per step) over a band around the axis, from below the legs' hems up
   to the waist;
2. colours: a few clusters of the surely-garment pixels of the band (the working mask,
   eroded) and of the surely-surface ones (outside the dilated mask: below the hems and in
   the part of the gap the segmentation saw);
3. every pixel's surface share ``q``: the pixel is explained as a blend of the best pair of
   one surface and one garment colour, or of two garment colours (a stripe's edge, ``q = 0``);
4. trace the gap up from the hems: per row, the gap's width is the sum of ``q`` in a window
   around its centre (which follows the gap, so a leg gap off the axis is traced too), until
   it stays below a fraction of a pixel; the apex is where a line fitted to the width over
   the gap's upper part reaches zero, at most a little above the last row where the gap was
   seen.

Cost: one remap and a few passes over a band of ~0.4 x 1.2 size (about 10-20k pixels at
640x480), only for legged garments and only when the pipeline segmented the image. The surface
shares are computed only where the search for the gap's start and the trace look (compiled
kernels that evaluate the blend model per pixel on demand; the same values as computing them
all first), because most of the band is never looked at.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numba
import numpy as np

from skeleton.garment_frame import Frame2D
from skeleton.leg_parts import GapProbe
from skeleton.polyline import line_zero_crossing

#: Half width of the sampled band around the axis [size].
BAND_HALF_WIDTH_FRAC = 0.16
#: Longest extent of the garment (its size) in sampling steps: ~1 full-res px at 640x480.
MAX_SIZE_STEPS = 170.0
#: The photo is not used when more than this share of the garment's own samples in the band
#: read as mostly surface.
MAX_GARMENT_AS_SURFACE = 0.2
#: Garment samples tested by that guard (at most about).
GUARD_SAMPLES = 200
#: Above its start, the trace sees a corridor this wide [size] either side of the gap
#: (wider when the gap starts wider).
CORRIDOR_FRAC = 0.07
#: Rows are this many times farther apart than columns.
ROW_STEP_FACTOR = 4.0
#: Surface shares below this are noise (sensor noise, a pattern's blends) and count as 0.
Q_FLOOR = 0.08
#: The gap is seen where its width is at least this [full-res px]; it has ended when it
#: stays narrower over ``END_GAP_FRAC`` [size] (at least ``_END_ROWS`` rows).
MIN_WIDTH_PX = 0.3
END_GAP_FRAC = 0.03
_END_ROWS = 3
#: Garment colours are sampled this far [size] or farther from the axis.
GARMENT_MIN_U_FRAC = 0.07
#: The trace starts at the row with the widest open gap within this [size] above the hems.
START_SEARCH_FRAC = 0.12
#: The apex line is fitted over this depth [size] below the last row seen, on rows at least
#: ``FIT_MIN_WIDTH_PX`` wide.
FIT_DEPTH_FRAC = 0.45
FIT_MIN_WIDTH_PX = 0.8
#: A gap narrower than about this [full-res px] shows no surface at all: where an
#: anti-aliased edge on either side covers it (a renderer's edges, a camera's sharpening),
#: the measured width is the true width minus this, so the apex is where the fitted line
#: reaches ``-HIDDEN_WIDTH_PX``.
HIDDEN_WIDTH_PX = 1.0
#: The gap's wide part: rows at least this wide [full-res px], over this depth [size] below
#: its top; the apex stays within ``LINE_TOL_FRAC`` [size] of where its line reaches zero.
WIDE_PX = 3.0
WIDE_DEPTH_FRAC = 0.3
LINE_TOL_FRAC = 0.06
#: The wide part ends where the width exceeds this times its running minimum (+1 px).
REWIDEN_FACTOR = 1.5
#: The apex is at most this far [size] above the last row where the gap was seen.
MAX_EXTRAPOLATION_FRAC = 0.12

_CROSS3 = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


@dataclass(frozen=True)
class GapTrace:
    """The leg gap traced up from the hems (rows from the bottom up).

    Attributes
    ----------
    v : (n,) float array
        Row positions [size units of the garment frame].
    width_px : (n,) float array
        Gap width per row [full-resolution px].
    centre_u : (n,) float array
        Gap centre per row [size units].
    apex_v : float or None
        ``v`` of the crotch (the wedge's apex), ``None`` when no gap was found.
    """

    v: np.ndarray
    width_px: np.ndarray
    centre_u: np.ndarray
    apex_v: float | None


def surface_share(
    pixels: np.ndarray, surface_rgb: np.ndarray, garment_rgb: np.ndarray
) -> np.ndarray:
    """Per pixel, the share of surface in the blend of colours that best explains it.

    Parameters
    ----------
    pixels : (n, 3) float array
        RGB values.
    surface_rgb, garment_rgb : (ks, 3), (kg, 3) float arrays
        Colour clusters of the surface and of the garment.

    Returns
    -------
    (n,) float32 array in [0, 1]
        For each pixel the best (least residual) pair: a surface and a garment colour, whose
        blend ``q * s + (1 - q) * g`` is nearest to it, or two garment colours (q = 0: the
        edge of a stripe or a dot is no gap).
    """
    return BlendModel.fit(surface_rgb, garment_rgb).surface_share(pixels)


@dataclass(frozen=True)
class BlendModel:
    """Every pair of colours a pixel may be a blend of (see :func:`surface_share`).

    Pair ``p`` runs from colour ``start[p]`` along ``step[p]``; ``is_surface[p]`` says the
    far end is a surface colour (else both are garment colours)."""

    start: np.ndarray  # (P, 3)
    step: np.ndarray  # (P, 3)
    is_surface: np.ndarray  # (P,) float32 0/1

    @classmethod
    def fit(cls, surface_rgb: np.ndarray, garment_rgb: np.ndarray) -> BlendModel:
        s_c = np.ascontiguousarray(np.asarray(surface_rgb, dtype=np.float32).reshape(-1, 3))
        g_c = np.ascontiguousarray(np.asarray(garment_rgb, dtype=np.float32).reshape(-1, 3))
        start, step, surf = _blend_pairs(s_c, g_c)
        return cls(start, step, surf)

    def surface_share(self, pixels: np.ndarray) -> np.ndarray:
        """(n, 3) RGB -> (n,) float32 share of surface (:func:`surface_share`)."""
        x = np.ascontiguousarray(np.asarray(pixels, dtype=np.float32).reshape(-1, 3))
        return _share_kernel(x, self.start, self.step, self.is_surface)


@numba.njit(cache=True, nogil=True)
def _blend_pairs(
    s_c: np.ndarray, g_c: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """The pairs of :class:`BlendModel`: garment ``i`` -> surface ``j`` (``i`` major), then
    garment ``i`` -> garment ``j`` for ``i < j``; steps in float32 (compiled: a dozen pairs,
    which numpy's index helpers built in ~50 us)."""
    ks, kg = s_c.shape[0], g_c.shape[0]
    npair = kg * ks + kg * (kg - 1) // 2
    start = np.empty((npair, 3), np.float32)
    step = np.empty((npair, 3), np.float32)
    surf = np.zeros(npair, np.float32)
    p = 0
    for i in range(kg):
        for j in range(ks):
            for c in range(3):
                start[p, c] = g_c[i, c]
                step[p, c] = s_c[j, c] - g_c[i, c]
            surf[p] = 1.0
            p += 1
    for i in range(kg):
        for j in range(i + 1, kg):
            for c in range(3):
                start[p, c] = g_c[i, c]
                step[p, c] = g_c[j, c] - g_c[i, c]
            p += 1
    return start, step, surf


@numba.njit(cache=True, nogil=True)
def _inverse_lengths(step: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """1 / |step|^2 per pair (float32), guarded against a pair of equal colours."""
    npair = step.shape[0]
    inv_dd = np.empty(npair, np.float32)
    for p in range(npair):
        dd = step[p, 0] * step[p, 0] + step[p, 1] * step[p, 1] + step[p, 2] * step[p, 2]
        inv_dd[p] = 1.0 / max(dd, np.float32(1e-6))
    return inv_dd


@numba.njit(cache=True, nogil=True)
def _share_px(
    x0: np.float32,
    x1: np.float32,
    x2: np.float32,
    start: np.ndarray,
    step: np.ndarray,
    is_surface: np.ndarray,
    inv_dd: np.ndarray,
) -> np.float32:  # pragma: no cover - compiled
    """One pixel's share of surface: the blend parameter of the pair with the least
    residual, times whether its far end is a surface colour."""
    best_r = np.float32(np.inf)
    best_q = np.float32(0.0)
    for p in range(start.shape[0]):
        r0 = x0 - start[p, 0]
        r1 = x1 - start[p, 1]
        r2 = x2 - start[p, 2]
        t = (r0 * step[p, 0] + r1 * step[p, 1] + r2 * step[p, 2]) * inv_dd[p]
        t = min(max(t, np.float32(0.0)), np.float32(1.0))
        e0 = r0 - t * step[p, 0]
        e1 = r1 - t * step[p, 1]
        e2 = r2 - t * step[p, 2]
        r = e0 * e0 + e1 * e1 + e2 * e2
        if r < best_r:
            best_r = r
            best_q = t * is_surface[p]
    return best_q


@numba.njit(cache=True, nogil=True)
def _share_at(
    q: np.ndarray,
    rgb: np.ndarray,
    start: np.ndarray,
    step: np.ndarray,
    is_surface: np.ndarray,
    inv_dd: np.ndarray,
    i: int,
    j: int,
) -> float:  # pragma: no cover - compiled
    """The share of sample ``(i, j)``: ``q[i, j]``, or when ``q`` is empty :func:`_share_px`
    of pixel ``rgb[i, j]`` (as float64: a float32 share converts exactly)."""
    if q.shape[0] == 0:
        return float(
            _share_px(rgb[i, j, 0], rgb[i, j, 1], rgb[i, j, 2], start, step, is_surface, inv_dd)
        )
    return float(q[i, j])


@numba.njit(cache=True, nogil=True)
def _share_kernel(
    x: np.ndarray, start: np.ndarray, step: np.ndarray, is_surface: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """:func:`_share_px` of every pixel (compiled: one pass, no (n, P) temporaries)."""
    inv_dd = _inverse_lengths(step)
    n = x.shape[0]
    q = np.empty(n, np.float32)
    for i in range(n):
        q[i] = _share_px(x[i, 0], x[i, 1], x[i, 2], start, step, is_surface, inv_dd)
    return q


def _clusters(rgb: np.ndarray, sel: np.ndarray, n_sel: int, k: int) -> np.ndarray:
    """Up to ``k`` colour clusters of the ``n_sel`` pixels ``rgb[sel]``: deterministic k-means
    on at most ~500 of them (every ``n_sel // 500``-th; farthest-point initialisation from
    the median, as the segmentation's background model does, then ``_KMEANS_ITERS`` Lloyd
    steps)."""
    return np.asarray(_kmeans_kernel(_subsample(rgb, sel, n_sel, 500), k, _KMEANS_ITERS))


_KMEANS_ITERS = 2


@numba.njit(cache=True, nogil=True)
def _every_kth_selected(
    rgb: np.ndarray, sel: np.ndarray, step: int
) -> np.ndarray:  # pragma: no cover - compiled
    """``rgb[sel][::step]`` (float32 (m, 3)) without gathering every selected pixel first."""
    rows, cols = sel.shape
    n = 0
    for i in range(rows):
        for j in range(cols):
            if sel[i, j]:
                n += 1
    out = np.empty(((n + step - 1) // step, 3), np.float32)
    k = 0
    m = 0
    for i in range(rows):
        for j in range(cols):
            if sel[i, j]:
                if k % step == 0:
                    out[m, 0], out[m, 1], out[m, 2] = rgb[i, j, 0], rgb[i, j, 1], rgb[i, j, 2]
                    m += 1
                k += 1
    return out


def _subsample(rgb: np.ndarray, sel: np.ndarray, n_sel: int, n_max: int) -> np.ndarray:
    """``rgb[sel][:: max(1, n_sel // n_max)]``: about ``n_max`` of the ``n_sel`` selected
    pixels, evenly spaced in raster order."""
    return np.asarray(_every_kth_selected(rgb, sel, max(1, n_sel // n_max)))


@numba.njit(cache=True, nogil=True)
def _kmeans_kernel(x: np.ndarray, k: int, iters: int) -> np.ndarray:  # pragma: no cover - compiled
    n = x.shape[0]
    centres = np.empty((k, 3), np.float32)
    c0 = np.empty(3, np.float32)
    for ch in range(3):
        c0[ch] = np.median(x[:, ch])
    centres[0] = c0
    d2 = np.empty(n, np.float32)
    for i in range(n):
        d2[i] = (x[i, 0] - c0[0]) ** 2 + (x[i, 1] - c0[1]) ** 2 + (x[i, 2] - c0[2]) ** 2
    m = 1
    while m < k:
        j = int(np.argmax(d2))
        if d2[j] < 16.0:  # everything within 4 RGB units of a centre: enough clusters
            break
        centres[m] = x[j]
        for i in range(n):
            d = (x[i, 0] - x[j, 0]) ** 2 + (x[i, 1] - x[j, 1]) ** 2 + (x[i, 2] - x[j, 2]) ** 2
            d2[i] = min(d2[i], d)
        m += 1
    c = centres[:m].copy()
    for _ in range(iters):
        sums = np.zeros((m, 3), np.float64)
        counts = np.zeros(m, np.int64)
        for i in range(n):
            best, best_d = 0, np.inf
            for j in range(m):
                d = (x[i, 0] - c[j, 0]) ** 2 + (x[i, 1] - c[j, 1]) ** 2 + (x[i, 2] - c[j, 2]) ** 2
                if d < best_d:
                    best, best_d = j, d
            counts[best] += 1
            for ch in range(3):
                sums[best, ch] += x[i, ch]
        kept = 0
        for j in range(m):
            if counts[j] > 0:
                for ch in range(3):
                    c[kept, ch] = sums[j, ch] / counts[j]
                kept += 1
        c = c[:kept].copy()
        m = kept
    return c


def trace_gap(
    q: np.ndarray,
    v: np.ndarray,
    u: np.ndarray,
    *,
    start_row: int,
    step_px: tuple[float, float],
    size_px: float,
) -> GapTrace:
    """Follow the gap in a surface-share image up from near ``start_row``.

    Parameters
    ----------
    q : (rows, cols) float array
        Surface share per sample; row ``i`` lies at ``v[i]`` [size], column ``j`` at ``u[j]``;
        rows go up (``v`` increasing), columns to the right.
    start_row : int
        A row near the hems, where the gap is open; the trace starts at the row within
        ``START_SEARCH_FRAC`` above it whose open run (``q >= 0.5``) nearest to the axis
        is the widest.
    step_px : (float, float)
        Sampling steps across (u) and along (v) the axis [full-resolution px].
    size_px : float
        Garment size [full-resolution px].
    """
    rows = q.shape[0]
    if not 0 <= start_row < rows:
        return _EMPTY
    last = min(rows, start_row + _start_rows(size_px, step_px))
    start = find_gap_start(q[start_row:last], u, size_px=size_px, step_px=step_px)
    if start is None:
        return _EMPTY
    k, a, b = start
    return follow_gap(
        q[start_row + k :], v[start_row + k :], u, a, b, step_px=step_px, size_px=size_px
    )


def _start_rows(size_px: float, step_px: tuple[float, float]) -> int:
    return max(1, round(START_SEARCH_FRAC * size_px / step_px[1]))


def find_gap_start(
    q: np.ndarray, u: np.ndarray, *, size_px: float, step_px: tuple[float, float]
) -> tuple[int, int, int] | None:
    """Where a trace up the gap starts, among the rows ``q`` (surface shares, bottom up).

    The row with the most open samples (``q >= 0.5``) within 0.15 size of the axis, and its
    open run nearest to the axis: ``(row, first column, last column)``, or ``None`` when no
    row is open near the axis.
    """
    q = np.ascontiguousarray(q)
    if q.shape[0] == 0:
        return None
    return _gap_start(q, _NO_RGB, _NO_PAIRS, _NO_PAIRS, _NO_FLAGS, u, size_px, step_px)


_NO_RGB = np.zeros((0, 0, 3), np.float32)
_NO_PAIRS = np.zeros((0, 3), np.float32)
_NO_FLAGS = np.zeros(0, np.float32)
_NO_Q = np.zeros((0, 0), np.float32)


def _gap_start(
    q: np.ndarray,
    rgb: np.ndarray,
    start: np.ndarray,
    step: np.ndarray,
    is_surface: np.ndarray,
    u: np.ndarray,
    size_px: float,
    step_px: tuple[float, float],
) -> tuple[int, int, int] | None:
    """:func:`find_gap_start` on the shares ``q``, or (``q`` empty) on the shares of the
    pixels ``rgb`` under the blend model ``(start, step, is_surface)``."""
    cols = q.shape[1] if q.shape[0] else rgb.shape[1]
    mid = int(np.argmin(np.abs(u)))
    reach = max(2, round(0.15 * size_px / step_px[0]))
    lo, hi = max(mid - reach, 0), min(mid + reach + 1, cols)
    k, a, b = _gap_start_kernel(q, rgb, start, step, is_surface, lo, hi, mid)
    if k < 0:
        return None
    return int(k), int(a), int(b)


@numba.njit(cache=True, nogil=True)
def _gap_start_kernel(
    q: np.ndarray,
    rgb: np.ndarray,
    start: np.ndarray,
    step: np.ndarray,
    is_surface: np.ndarray,
    lo: int,
    hi: int,
    mid: int,
) -> tuple[int, int, int]:  # pragma: no cover - compiled
    """The search of :func:`find_gap_start` (``(-1, -1, -1)`` for none): the row with the
    most open samples (share >= 0.5) in columns ``lo:hi`` (the first such), its open sample
    nearest to column ``mid`` (the first of equals), and that sample's open run. Shares are
    read from ``q``, or computed from ``rgb`` where the search looks when ``q`` is empty."""
    from_rgb = q.shape[0] == 0
    rows = rgb.shape[0] if from_rgb else q.shape[0]
    cols = rgb.shape[1] if from_rgb else q.shape[1]
    inv_dd = _inverse_lengths(step) if from_rgb else np.zeros(0, np.float32)
    best_k, best_count = -1, -1
    for i in range(rows):
        count = 0
        for j in range(lo, hi):
            if _share_at(q, rgb, start, step, is_surface, inv_dd, i, j) >= 0.5:
                count += 1
        if count > best_count:
            best_k, best_count = i, count
    if best_count <= 0:
        return -1, -1, -1
    k = best_k
    c = -1
    for j in range(lo, hi):
        is_open = _share_at(q, rgb, start, step, is_surface, inv_dd, k, j) >= 0.5
        if is_open and (c < 0 or abs(j - mid) < abs(c - mid)):
            c = j
    a, b = c, c
    while a - 1 >= 0 and _share_at(q, rgb, start, step, is_surface, inv_dd, k, a - 1) >= 0.5:
        a -= 1
    while b + 1 < cols and _share_at(q, rgb, start, step, is_surface, inv_dd, k, b + 1) >= 0.5:
        b += 1
    return k, a, b


def follow_gap(
    q: np.ndarray,
    v: np.ndarray,
    u: np.ndarray,
    a: int,
    b: int,
    *,
    step_px: tuple[float, float],
    size_px: float,
) -> GapTrace:
    """Follow the gap up from its open run ``a..b`` (columns) on the first row of ``q``.

    Per row the width is the sum of the surface shares (those below ``Q_FLOOR`` count as 0)
    in a window of the gap's last width plus 2 samples either side, around its last centre;
    the centre moves to the shares' centroid. The trace ends when the width stays below
    ``MIN_WIDTH_PX`` for ``END_GAP_FRAC``; the apex is :func:`gap_apex` of the widths.
    """
    q32 = np.ascontiguousarray(q, dtype=np.float32)
    no_rgb = np.zeros((0, 0, 3), np.float32)
    no_pairs = np.zeros((0, 3), np.float32)
    n, widths, centres = _follow_kernel(
        q32,
        no_rgb,
        no_pairs,
        no_pairs,
        np.zeros(0, np.float32),
        0,
        0,
        a,
        b,
        float(step_px[0]),
        float(Q_FLOOR),
        float(MIN_WIDTH_PX),
        _end_rows(size_px, step_px),
    )
    return _gap_trace(n, widths, centres, v, u)


def _end_rows(size_px: float, step_px: tuple[float, float]) -> int:
    return int(max(_END_ROWS, round(END_GAP_FRAC * size_px / step_px[1])))


def _gap_trace(
    n: int, widths: np.ndarray, centres: np.ndarray, v: np.ndarray, u: np.ndarray
) -> GapTrace:
    """The :class:`GapTrace` of the first ``n`` rows a follow kernel measured."""
    v_arr = np.asarray(v[:n], dtype=float)
    w_arr = np.asarray(widths[:n], dtype=float)
    c_arr = np.interp(centres[:n], np.arange(len(u)), u)
    return GapTrace(v_arr, w_arr, c_arr, gap_apex(v_arr, w_arr))


@numba.njit(cache=True, nogil=True)
def _follow_kernel(
    q: np.ndarray,
    rgb: np.ndarray,
    start: np.ndarray,
    step: np.ndarray,
    is_surface: np.ndarray,
    j_off: int,
    n_cols: int,
    a: int,
    b: int,
    su: float,
    q_floor: float,
    min_width: float,
    end_rows: int,
) -> tuple[int, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """The loop of :func:`follow_gap` over the shares ``q`` (rows, cols), or, when ``q`` is
    empty, over the shares of the pixels ``rgb[:, j_off:j_off + n_cols]`` under the blend
    model ``(start, step, is_surface)``, each computed only when the trace's window reaches
    it (the trace stops after a few dozen rows and looks at a few columns per row; the
    shares of the whole corridor cost more than the trace)."""
    from_rgb = q.shape[0] == 0
    if from_rgb:
        rows, cols = rgb.shape[0], n_cols
        inv_dd = _inverse_lengths(step)
    else:
        rows, cols = q.shape
        inv_dd = np.zeros(0, np.float32)
    widths = np.zeros(rows, np.float64)
    centres = np.zeros(rows, np.float64)
    centre = 0.5 * (a + b)
    half = 0.5 * (b - a + 1)
    margin = 2.0
    min_total = min_width / su
    below = 0
    n = 0
    for i in range(rows):
        j0 = max(int(np.floor(centre - half - margin)), 0)
        j1 = min(int(np.ceil(centre + half + margin)) + 1, cols)
        total = 0.0
        moment = 0.0
        for j in range(j0, j1):
            # The float64 of a float32 share: the value a precomputed float32 share map
            # (follow_gap's input) holds.
            qq = _share_at(q, rgb, start, step, is_surface, inv_dd, i, j_off + j)
            if qq >= q_floor:
                total += qq
                moment += qq * j
        widths[i] = total * su
        if total >= min_total:
            centre = moment / total
            half = max(0.5 * total, 0.5)
            below = 0
        else:
            below += 1
        centres[i] = centre
        n = i + 1
        if below >= end_rows:
            break
    return n, widths, centres


_EMPTY = GapTrace(np.zeros(0), np.zeros(0), np.zeros(0), None)


def _line_zero(v: np.ndarray, w: np.ndarray) -> float | None:
    """Where the least-squares line through (v, w) reaches ``-HIDDEN_WIDTH_PX``, if it falls
    towards +v (a narrowing gap); ``None`` for fewer than 5 rows."""
    if len(v) < 5:
        return None
    return line_zero_crossing(v, w, level=-HIDDEN_WIDTH_PX)


def gap_apex(v: np.ndarray, width_px: np.ndarray) -> float | None:
    """``v`` [size] of the apex of a traced wedge-shaped gap (rows from the bottom up).

    The last row where the gap is at least ``MIN_WIDTH_PX`` wide is where it was seen last;
    above it the wedge is narrower than the noise. A line fitted to the width over the
    ``FIT_DEPTH_FRAC`` below that row (rows at least ``FIT_MIN_WIDTH_PX`` wide) reaches
    ``-HIDDEN_WIDTH_PX`` at the apex, which is kept within ``MAX_EXTRAPOLATION_FRAC`` above
    the last row seen (a rounded crotch, a U rather than a V, gives a flat fit and no
    extrapolation). A seam or a fold's shadow can continue a gap as a thin line of about
    constant width up the garment's body; a wedge cannot: so the apex also stays within
    ``LINE_TOL_FRAC`` of where the line through the gap's wide part (rows at least
    ``WIDE_PX`` wide, its upper ``WIDE_DEPTH_FRAC``) reaches zero. ``None`` when no row
    shows the gap.
    """
    v = np.ascontiguousarray(v, dtype=np.float64)
    w = np.ascontiguousarray(width_px, dtype=np.float64)
    found, v_seen, fit_rows, has_wide, v_wide, wide_fit_rows = _apex_rows(
        v,
        w,
        MIN_WIDTH_PX,
        FIT_DEPTH_FRAC,
        FIT_MIN_WIDTH_PX,
        WIDE_PX,
        WIDE_DEPTH_FRAC,
        REWIDEN_FACTOR,
    )
    if not found:
        return None
    zero = _line_zero(v[fit_rows], w[fit_rows])
    apex = v_seen if zero is None else min(max(zero, v_seen), v_seen + MAX_EXTRAPOLATION_FRAC)
    if has_wide:
        zero = _line_zero(v[wide_fit_rows], w[wide_fit_rows])
        if zero is not None:
            apex = min(apex, max(zero, v_wide) + LINE_TOL_FRAC)
    return float(apex)


@numba.njit(cache=True, nogil=True)
def _apex_rows(
    v: np.ndarray,
    w: np.ndarray,
    min_width: float,
    fit_depth: float,
    fit_min_width: float,
    wide_px: float,
    wide_depth: float,
    rewiden: float,
) -> tuple[bool, float, np.ndarray, bool, float, np.ndarray]:  # pragma: no cover - compiled
    """The rows of :func:`gap_apex`'s two line fits (compiled: in numpy, some twenty calls on
    arrays of a few dozen rows): ``(found, v_seen, fit_rows, has_wide, v_wide,
    wide_fit_rows)``.

    ``v_seen`` is the last row at least ``min_width`` wide; the fit rows lie at most
    ``fit_depth`` below it, at or before it, at least ``fit_min_width`` wide. The wide part
    runs from the first row at least ``wide_px`` wide to the last before the first narrower
    one, cut where, over its upper ``wide_depth``, the width exceeds ``rewiden`` times its
    running minimum plus 1 (then it ends at the minimum before that); its fit rows are those
    within ``wide_depth`` below its end ``v_wide``."""
    n = v.shape[0]
    empty = np.empty(0, np.int64)
    top = -1
    for i in range(n):
        if w[i] >= min_width:
            top = i
    if top < 0:
        return False, 0.0, empty, False, 0.0, empty
    v_seen = v[top]
    rows = np.empty(n, np.int64)
    m = 0
    for i in range(top + 1):
        if v[i] >= v_seen - fit_depth and w[i] >= fit_min_width:
            rows[m] = i
            m += 1
    fit_rows = rows[:m].copy()
    first = -1
    for i in range(n):
        if w[i] >= wide_px:
            first = i
            break
    if first < 0:
        return True, v_seen, fit_rows, False, 0.0, empty
    end = n - 1
    for i in range(first, n):
        if not w[i] >= wide_px:
            end = i - 1
            break
    # np.searchsorted(v, v[end] - wide_depth), side left: binary search as numpy's.
    key = v[end] - wide_depth
    lo, hi = 0, n
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        if v[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    start = max(first, lo)
    run_min = np.inf
    for i in range(start, end + 1):
        run_min = min(run_min, w[i])
        if w[i] > rewiden * run_min + 1.0:
            # End at the narrowest row before the first that widened (first minimum).
            best = start
            for j in range(start + 1, i):
                if w[j] < w[best]:
                    best = j
            end = best
            break
    v_wide = v[end]
    m = 0
    for i in range(first, end + 1):
        if v[i] >= v_wide - wide_depth:
            rows[m] = i
            m += 1
    return True, v_seen, fit_rows, True, v_wide, rows[:m].copy()


def crotch_from_image(
    image_rgb: np.ndarray,
    coverage: np.ndarray,
    frame: Frame2D,
    *,
    scale: float,
    offset_xy: tuple[float, float],
    v_start: float,
    v_max: float,
    v_bottom: float | None = None,
) -> GapTrace:
    """Trace the leg gap in the full-resolution photo (strategy in the module docstring).

    Parameters
    ----------
    image_rgb : (H, W, 3) uint8 array
        The photo.
    coverage : (h, w) uint8 array
        The garment's coverage at the working resolution (255 = garment).
    frame : Frame2D
        The garment frame at the working resolution.
    scale, offset_xy
        Working / full resolution, and the full-resolution position of the working crop's
        top-left pixel corner (:func:`skeleton.thinning.lowres_to_fullres`).
    v_start : float
        A level [size] where the gap is open: just above the legs' hems.
    v_max : float
        The crotch lies below this [size] (the waist).
    v_bottom : float, optional
        The band's lowest level [size] (below the hems, where the surface is seen); default
        0.08 below ``v_start``.
    """
    v_lo = v_start - 0.08 if v_bottom is None else min(v_bottom, v_start - 0.08)
    band = _band_grid(frame, scale, offset_xy, v_lo=v_lo, v_start=v_start, v_max=v_max)
    if band is None:
        return _EMPTY
    rgb, gar, sur = _band_samples(image_rgb, coverage, band)
    n_gar, n_sur = int(np.count_nonzero(gar)), int(np.count_nonzero(sur))
    if n_gar < 30 or n_sur < 12:
        return _EMPTY
    model = BlendModel.fit(_clusters(rgb, sur, n_sur, 4), _clusters(rgb, gar, n_gar, 3))
    # A garment whose own colours read as surface (a grey print on a grey floor) makes the
    # share meaningless: then the photo says nothing about the gap.
    g_px = _subsample(rgb, gar, n_gar, GUARD_SAMPLES)
    g_share = model.surface_share(g_px).reshape(g_px.shape[:-1])
    if np.count_nonzero(g_share >= 0.5) > MAX_GARMENT_AS_SURFACE * len(g_px):
        return _EMPTY
    return _trace_in_band(rgb, model, band, v_start)


@dataclass(frozen=True)
class _BandGrid:
    """The sampling grid of :func:`crotch_from_image` around the garment's axis.

    ``v`` (rows) and ``u`` (columns) [size]; ``su``, ``sv`` the column and row steps
    [full-res px]; ``size_px`` the garment's size at full resolution; ``lx``, ``ly`` the
    grid's points at the working resolution and ``fx``, ``fy`` at full resolution
    (float32 maps for ``cv2.remap``)."""

    v: np.ndarray
    u: np.ndarray
    su: float
    sv: float
    size_px: float
    lx: np.ndarray
    ly: np.ndarray
    fx: np.ndarray
    fy: np.ndarray


def _band_grid(
    frame: Frame2D,
    scale: float,
    offset_xy: tuple[float, float],
    *,
    v_lo: float,
    v_start: float,
    v_max: float,
) -> _BandGrid | None:
    """The grid from ``v_lo`` up to ``v_max`` over the band's half-width either side of
    the axis, or ``None`` when it would have fewer than 8 rows or columns."""
    if v_max <= v_start:
        return None
    size_px = frame.size / scale
    # About one full-resolution pixel across the axis (the gap's blends must be sampled),
    # two along it (the width changes slowly along the gap).
    su = max(1.0, size_px / MAX_SIZE_STEPS)
    sv = ROW_STEP_FACTOR * su
    v = np.arange(v_lo, v_max + 1e-9, sv / size_px)
    u = np.arange(-BAND_HALF_WIDTH_FRAC, BAND_HALF_WIDTH_FRAC + 1e-9, su / size_px)
    if len(v) < 8 or len(u) < 8:
        return None
    # Grid points at working resolution, then at full resolution.
    vv, uu = (v * frame.size).astype(np.float32), (u * frame.size).astype(np.float32)
    ox, oy = float(frame.origin[0]), float(frame.origin[1])
    (upx, upy), (rx, ry) = frame.up.astype(float), frame.right.astype(float)
    lx = np.add.outer(vv * np.float32(upx) + np.float32(ox), uu * np.float32(rx))
    ly = np.add.outer(vv * np.float32(upy) + np.float32(oy), uu * np.float32(ry))
    inv = np.float32(1.0 / scale)
    fx = (lx + np.float32(0.5)) * inv + np.float32(offset_xy[0] - 0.5)
    fy = (ly + np.float32(0.5)) * inv + np.float32(offset_xy[1] - 0.5)
    return _BandGrid(v, u, su, sv, size_px, lx, ly, fx, fy)


def _band_samples(
    image_rgb: np.ndarray, coverage: np.ndarray, band: _BandGrid
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The photo's float32 RGB on the band's grid, and which samples are surely garment and
    surely surface (bool).

    Garment colours come from the working mask (not only its fully covered pixels: the alpha
    matte gives a print's motifs partial coverage), away from the axis, where a gap that the
    segmentation filled would pass its surface off as garment."""
    rgb = cv2.remap(
        np.asarray(image_rgb), band.fx, band.fy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    ).astype(np.float32)
    cov = np.asarray(coverage, dtype=np.uint8)
    sure_garment = cv2.erode((cov >= 128).view(np.uint8), _CROSS3, iterations=2)
    sure_surface = 1 - cv2.dilate((cov > 0).view(np.uint8), _CROSS3)
    gar = cv2.remap(sure_garment, band.lx, band.ly, cv2.INTER_NEAREST, borderValue=0) > 0
    gar &= (np.abs(band.u) > GARMENT_MIN_U_FRAC)[None, :]
    sur = cv2.remap(sure_surface, band.lx, band.ly, cv2.INTER_NEAREST, borderValue=0) > 0
    return rgb, gar, sur


def _trace_in_band(rgb: np.ndarray, model: BlendModel, band: _BandGrid, v_start: float) -> GapTrace:
    """:func:`trace_gap` on the band's samples with the surface shares computed where the
    trace looks (the same values as computing them all first).

    Strategy: across the band on the rows where the gap starts
    (:func:`find_gap_start`), then in a corridor around the gap, wide enough for its start
    (:func:`follow_gap`)."""
    v, u, su, sv, size_px = band.v, band.u, band.su, band.sv, band.size_px
    start_row = int(np.argmin(np.abs(v - v_start)))
    step_px = (su, sv)
    last = min(len(v), start_row + _start_rows(size_px, step_px))
    start = _gap_start(
        _NO_Q,
        rgb[start_row:last],
        model.start,
        model.step,
        model.is_surface,
        u,
        size_px,
        step_px,
    )
    if start is None:
        return _EMPTY
    k, a, b = start
    first = start_row + k
    half_cols = max(round(CORRIDOR_FRAC * size_px / su), (b - a + 1) // 2 + 4)
    mid = (a + b) // 2
    j0, j1 = max(mid - half_cols, 0), min(mid + half_cols + 1, len(u))
    n, widths, centres = _follow_kernel(
        np.zeros((0, 0), np.float32),
        rgb[first:],
        model.start,
        model.step,
        model.is_surface,
        j0,
        j1 - j0,
        a - j0,
        b - j0,
        float(su),
        float(Q_FLOOR),
        float(MIN_WIDTH_PX),
        _end_rows(size_px, step_px),
    )
    return _gap_trace(n, widths, centres, v[first:], u[j0:j1])


def make_gap_probe(
    image_rgb: np.ndarray,
    coverage: np.ndarray,
    *,
    scale: float,
    offset_xy: tuple[float, float],
) -> GapProbe:
    """A :data:`skeleton.leg_parts.GapProbe` reading the crotch from ``image_rgb``
    (:func:`crotch_from_image`), for :func:`skeleton.leg_parts.assign_legged_parts`."""

    def probe(
        frame: Frame2D, v_low: float, v_gap: float, v_max: float
    ) -> tuple[float, float] | None:
        # Start just above the hems, where the gap is widest.
        trace = crotch_from_image(
            image_rgb,
            coverage,
            frame,
            scale=scale,
            offset_xy=offset_xy,
            v_start=v_low + 0.03,
            v_max=v_max,
            v_bottom=v_low - 0.06,
        )
        if trace.apex_v is None:
            return None
        # The gap's centre where it was seen last (a gap off the axis: legs splayed unevenly).
        seen = np.flatnonzero(trace.width_px >= MIN_WIDTH_PX)
        return float(trace.centre_u[seen[-1]]), trace.apex_v

    return probe
