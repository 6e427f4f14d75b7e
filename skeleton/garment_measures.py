"""Compiled measurements of a garment's outline points and mask, for the garment frame, the
class rule and the part rules.

Why: the class rule and the orientation cue (:func:`skeleton.class_inference.shape_features`,
``_gap_fraction``) ask a dozen small questions of the same few hundred outline points in
garment coordinates (the width of a band of ``v``, the lowest point left and right of the
axis, the highest point near it) and sample the mask along a ray. In numpy each question is
several calls on small arrays, whose overhead (~1-2 us per call) is the whole cost; here each is
one compiled pass. The answers are exact: minima, maxima and comparisons of the same float64
values, and ray samples computed with numpy's elementwise arithmetic (``start + t * d``,
rounded half to even as ``np.rint``).
"""

from __future__ import annotations

import numba
import numpy as np


def inside_point(mask: np.ndarray, x: float, y: float) -> bool:
    """Whether the pixel nearest to ``(x, y)`` (rounded half to even, as ``np.rint``) lies
    in the image and in ``mask``."""
    xi, yi = round(float(x)), round(float(y))
    h, w = mask.shape
    return bool(0 <= xi < w and 0 <= yi < h and mask[yi, xi])


@numba.njit(cache=True, nogil=True)
def first_inside_on_ray(
    mask: np.ndarray, sx: float, sy: float, dx: float, dy: float, t0: float, dt: float, n: int
) -> int:  # pragma: no cover - compiled
    """Index of the first of the samples ``(sx + t * dx, sy + t * dy)``, ``t = t0 + i * dt``
    for ``i < n``, that lies inside ``mask`` (uint8), or -1."""
    h, w = mask.shape
    for i in range(n):
        t = t0 + i * dt
        xi = int(np.rint(sx + t * dx))
        yi = int(np.rint(sy + t * dy))
        if 0 <= xi < w and 0 <= yi < h and mask[yi, xi] > 0:
            return i
    return -1


@numba.njit(cache=True, nogil=True)
def band_widths(uv: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:  # pragma: no cover
    """Per band ``k``: ``max(u) - min(u)`` of the points with ``lo[k] <= v <= hi[k]``, or
    ``1e-6`` when the band holds none (``uv``: (N, 2) garment coordinates)."""
    m = lo.shape[0]
    out = np.empty(m, np.float64)
    for k in range(m):
        u_min, u_max = np.inf, -np.inf
        found = False
        for i in range(uv.shape[0]):
            v = uv[i, 1]
            if v >= lo[k] and v <= hi[k]:
                u = uv[i, 0]
                found = True
                if u < u_min:
                    u_min = u
                if u > u_max:
                    u_max = u
        out[k] = u_max - u_min if found else 1e-6
    return out


@numba.njit(cache=True, nogil=True)
def top_near_axis(uv: np.ndarray, half_width: float, default: float) -> float:  # pragma: no cover
    """Highest ``v`` of the points with ``|u| < half_width``, or ``default`` when none."""
    best = -np.inf
    found = False
    for i in range(uv.shape[0]):
        if abs(uv[i, 0]) < half_width:
            found = True
            if uv[i, 1] > best:
                best = uv[i, 1]
    return best if found else default


@numba.njit(cache=True, nogil=True)
def lowest_beside_axis(
    uv: np.ndarray, v_below: float, u_margin: float
) -> tuple[bool, float, float]:  # pragma: no cover - compiled
    """Among the points with ``v < v_below``: whether there are points on both sides
    (``u < -u_margin`` and ``u > u_margin``), and the lowest ``v`` on each side."""
    low_l, low_r = np.inf, np.inf
    has_l, has_r = False, False
    for i in range(uv.shape[0]):
        v = uv[i, 1]
        if not v < v_below:
            continue
        u = uv[i, 0]
        if u < -u_margin:
            has_l = True
            if v < low_l:
                low_l = v
        elif u > u_margin:
            has_r = True
            if v < low_r:
                low_r = v
    return has_l and has_r, low_l, low_r


@numba.njit(cache=True, nogil=True)
def runs_along(
    mask: np.ndarray, ox: float, oy: float, dx: float, dy: float, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Runs of consecutive samples ``(ox + t[i] * dx, oy + t[i] * dy)`` inside ``mask``
    (uint8): the first and last sample index of each run, in order."""
    h, w = mask.shape
    n = t.shape[0]
    starts = np.empty(n, np.int64)
    ends = np.empty(n, np.int64)
    m = 0
    prev = False
    for i in range(n):
        xi = int(np.rint(ox + t[i] * dx))
        yi = int(np.rint(oy + t[i] * dy))
        cur = 0 <= xi < w and 0 <= yi < h and mask[yi, xi] > 0
        if cur and not prev:
            starts[m] = i
        if prev and not cur:
            ends[m] = i - 1
            m += 1
        prev = cur
    if prev:
        ends[m] = n - 1
        m += 1
    return starts[:m], ends[:m]


@numba.njit(cache=True, nogil=True)
def crossing_widths(
    mask: np.ndarray, cx: np.ndarray, cy: np.ndarray, rx: float, ry: float, t: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """Per centre ``k``: how far [px] the mask (uint8) runs from it along ``+r`` plus along
    ``-r``, each the ``t`` of the last sample inside before the first one outside (samples
    ``c + (s * t[i]) * r``, ``s = +-1``; 0 when the centre itself is outside)."""
    h, w = mask.shape
    n = t.shape[0]
    out = np.zeros(cx.shape[0], np.float64)
    for k in range(cx.shape[0]):
        total = 0.0
        for s in (1.0, -1.0):
            first_out = n
            for i in range(n):
                st = s * t[i]
                xi = int(np.rint(cx[k] + st * rx))
                yi = int(np.rint(cy[k] + st * ry))
                if not (0 <= xi < w and 0 <= yi < h and mask[yi, xi] > 0):
                    first_out = i
                    break
            total += t[max(first_out - 1, 0)] * (1.0 if first_out > 0 else 0.0)
        out[k] = total
    return out


@numba.njit(cache=True, nogil=True)
def row_exits(
    inside: np.ndarray, step: float, size: float
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Per row of ``inside`` (rows, n) (samples every ``step`` px outwards from the axis):
    the half-width ``t[exit - 1] / size`` before the first sample outside (0 when the first
    is outside, ``t[n - 1] / size`` when none is), and the gap ``(re - exit) * step / size``
    to the first sample inside after it (``inf`` when there is none)."""
    rows, n = inside.shape
    half = np.empty(rows, np.float64)
    gap = np.empty(rows, np.float64)
    for r in range(rows):
        exit_i = n
        for j in range(n):
            if inside[r, j] == 0:
                exit_i = j
                break
        re_i = -1
        for j in range(exit_i, n):
            if inside[r, j] != 0:
                re_i = j
                break
        t_last = max(exit_i - 1, 0) * step
        half[r] = t_last * (1.0 if exit_i > 0 else 0.0) / size
        gap[r] = (re_i - exit_i) * step / size if re_i >= 0 else np.inf
    return half, gap


@numba.njit(cache=True, nogil=True)
def mask_moments(
    mask: np.ndarray,
) -> tuple[float, float, float, float, float, float]:  # pragma: no cover
    """``(m00, m10, m01, mu20, mu11, mu02)`` of a binary mask (non-zero = 1), equal to
    ``cv2.moments(mask, binaryImage=True)``'s: the raw moments are exact integer sums, and
    the central ones OpenCV's ``m20 - m10 * cx`` etc. with ``cx = m10 * (1 / m00)``
    (compiled: a tenth of the OpenCV call's time on a working-size mask)."""
    h, w = mask.shape
    m00 = 0
    m10 = 0
    m01 = 0
    m20 = 0
    m11 = 0
    m02 = 0
    for y in range(h):
        for x in range(w):
            if mask[y, x]:
                m00 += 1
                m10 += x
                m01 += y
                m20 += x * x
                m11 += x * y
                m02 += y * y
    f00, f10, f01 = float(m00), float(m10), float(m01)
    cx, cy = 0.0, 0.0
    if f00 > 2.220446049250313e-16:
        inv = 1.0 / f00
        cx, cy = f10 * inv, f01 * inv
    return f00, f10, f01, float(m20) - f10 * cx, float(m11) - f10 * cy, float(m02) - f01 * cy


@numba.njit(cache=True, nogil=True)
def pixel_coords(mask: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """(N, 2) float64 ``(x, y)`` of the non-zero pixels of ``mask`` in raster order (as
    ``np.nonzero``; compiled: ``np.nonzero`` of a working-size bool mask takes ~25 us)."""
    h, w = mask.shape
    n = 0
    for y in range(h):
        for x in range(w):
            if mask[y, x]:
                n += 1
    out = np.empty((n, 2), np.float64)
    k = 0
    for y in range(h):
        for x in range(w):
            if mask[y, x]:
                out[k, 0] = x
                out[k, 1] = y
                k += 1
    return out


@numba.njit(cache=True, nogil=True)
def side_region(
    pts: np.ndarray, uv: np.ndarray, side: float, u_above: float, v_lo: float, v_hi: float
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """The points ``pts`` (N, 2) whose garment coordinates ``uv`` satisfy ``side * u >
    u_above`` and ``v_lo <= v < v_hi`` (in order), and their mean (``p.mean(axis=0)``: a
    running sum per coordinate, divided by the count; NaN when none is selected)."""
    n = pts.shape[0]
    keep = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        v = uv[i, 1]
        if side * uv[i, 0] > u_above and v >= v_lo and v < v_hi:
            keep[m] = i
            m += 1
    p = np.empty((m, 2), np.float64)
    sx, sy = 0.0, 0.0
    for k in range(m):
        p[k, 0] = pts[keep[k], 0]
        p[k, 1] = pts[keep[k], 1]
        sx += p[k, 0]
        sy += p[k, 1]
    c = np.empty(2, np.float64)
    c[0] = sx / m if m > 0 else np.nan
    c[1] = sy / m if m > 0 else np.nan
    return p, c


@numba.njit(cache=True, nogil=True)
def sleeve_rows_end(half: np.ndarray, wide_above: float, n_upper: int) -> int:  # pragma: no cover
    """Last row of a top's sleeve in a side profile ``half`` (rows from the neck down), or -1.

    The sleeve's rows run from the widest row among the first ``n_upper`` (the first such,
    as ``np.argmax``), which must be wider than ``wide_above``, down to the row before the
    first three consecutive rows that are not (-1 when the widest row is not wide, or no
    such three rows follow)."""
    top = 0
    best = half[0]
    for i in range(1, n_upper):
        if half[i] > best:
            best = half[i]
            top = i
    if not half[top] > wide_above:
        return -1
    for i in range(top, half.shape[0] - 2):
        if not (half[i] > wide_above or half[i + 1] > wide_above or half[i + 2] > wide_above):
            return i - 1
    return -1


@numba.njit(cache=True, nogil=True)
def notch_rows(
    half: np.ndarray, gap: np.ndarray, body: float, last: int, max_rows: int
) -> tuple[int, int]:  # pragma: no cover - compiled
    """Rows ``a:end`` of the notch under a sleeve whose rows end at ``last``: notch rows have
    a half-width within 0.06 of the body's ``body`` and a gap narrower than 0.3; the notch
    starts within 4 rows of ``last + 1`` and its run is cut to ``max_rows``; ``(-1, -1)``
    when no notch row is near."""
    n = half.shape[0]
    a = last + 1
    first = -1
    for i in range(max(a - 4, 0), min(a + 5, n)):
        if half[i] > 0 and abs(half[i] - body) < 0.06 and gap[i] < 0.3:
            first = i
            break
    if first < 0:
        return -1, -1
    b = first
    while b + 1 < n and (half[b + 1] > 0 and abs(half[b + 1] - body) < 0.06 and gap[b + 1] < 0.3):
        b += 1
    return first, min(b + 1, first + max_rows)


@numba.njit(cache=True, nogil=True)
def mirrored_mean_distance(
    d: np.ndarray, along: np.ndarray, origin: np.ndarray, axes: np.ndarray, dist: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """Per candidate axis ``k``: the mean of ``dist`` (float32) at the outline points mirrored
    about the line (``origin``, ``axes[k]``), each rounded (half to even) and clipped into
    the image. ``d`` (N, 2) = points - origin, ``along`` (N, K) = ``d @ axes.T`` (numpy's
    product, passed in). The arithmetic is numpy's of ``origin + 2.0 * along * axes - d``,
    and the mean a running float32 sum over the points divided by their count, as
    ``dist[yi, xi].mean(axis=0)`` computes it (compiled: the (N, K, 2) temporaries of the
    vectorised pass cost ~0.1 ms per square-ish garment)."""
    n, k_count = along.shape
    h, w = dist.shape
    sums = np.zeros(k_count, np.float32)
    for i in range(n):
        for k in range(k_count):
            twice = 2.0 * along[i, k]
            mx = (origin[0] + twice * axes[k, 0]) - d[i, 0]
            my = (origin[1] + twice * axes[k, 1]) - d[i, 1]
            xi = min(max(int(np.rint(mx)), 0), w - 1)
            yi = min(max(int(np.rint(my)), 0), h - 1)
            sums[k] += dist[yi, xi]
    out = np.empty(k_count, np.float32)
    for k in range(k_count):
        out[k] = sums[k] / np.float32(n)
    return out
