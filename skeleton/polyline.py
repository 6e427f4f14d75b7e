"""Polyline arithmetic on skeleton paths (and small least-squares line fits), compiled, with
numpy's exact floating-point results.

Why: the pipeline measures and extends a few dozen short paths per garment (branch lengths for
pruning, the arc length along an end branch, straight extensions to the outline, the reported
edge lengths). Each numpy expression such as ``np.linalg.norm(np.diff(path, axis=0),
axis=1).sum()`` is 4-6 numpy calls on arrays of a few dozen points, where the call overhead
(~1-2 us each) is the whole cost. These kernels do the same arithmetic in one compiled call.

They return the *same bits* as the numpy expressions they replace, because the skeleton's JSON
(edge lengths, node positions) must not change with them:

* a segment's length is ``sqrt(dx * dx + dy * dy)`` (what ``np.linalg.norm(..., axis=1)``
  computes for two columns; not ``hypot``);
* a sum over segments follows numpy's pairwise summation (:func:`pairwise_sum`: blocks of up to
  128 summed with 8 interleaved accumulators, larger ranges halved), not a running sum;
* a cumulative sum is the running sum (``np.cumsum``);
* evenly spaced points are ``start + i * ((stop - start) / (num - 1))`` with the last set to
  ``stop``, or ``start + (i / (num - 1)) * (stop - start)`` when a coordinate does not change
  (``np.linspace``'s two branches).

``tests/skeleton/test_polyline.py`` compares every kernel with its numpy expression.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _block_sum(a: np.ndarray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """numpy's sum of a block of at most 128 values: 8 interleaved accumulators."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    stop = n - n % 8
    while i < stop:
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True, nogil=True)
def pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """``a[lo:lo + n].sum()`` of a float64 array in numpy's order (pairwise summation: a
    range of more than 128 values is split in two at a multiple of 8 below its middle).

    Written without recursion (a cached self-recursive numba function crashes when it is
    loaded from the cache): the ranges are kept on a stack, and partial sums are combined
    in the same tree as numpy's recursion."""
    if n <= 128:
        return _block_sum(a, lo, n)
    # Post-order walk of the split tree: (lo, n, state) with state 0 = not split yet,
    # 1 = left done; partial sums on their own stack.
    los = np.empty(64, np.int64)
    ns = np.empty(64, np.int64)
    states = np.empty(64, np.int64)
    sums = np.empty(64, np.float64)
    top = 0
    n_sums = 0
    los[0], ns[0], states[0] = lo, n, 0
    while top >= 0:
        cl, cn, st = los[top], ns[top], states[top]
        if cn <= 128:
            sums[n_sums] = _block_sum(a, cl, cn)
            n_sums += 1
            top -= 1
            continue
        n2 = cn // 2
        n2 -= n2 % 8
        if st == 0:
            states[top] = 1
            top += 1
            los[top], ns[top], states[top] = cl, n2, 0
        elif st == 1:
            states[top] = 2
            top += 1
            los[top], ns[top], states[top] = cl + n2, cn - n2, 0
        else:
            right = sums[n_sums - 1]
            left = sums[n_sums - 2]
            n_sums -= 2
            sums[n_sums] = left + right
            n_sums += 1
            top -= 1
    return sums[0]


@numba.njit(cache=True, nogil=True)
def _segment_lengths(
    path: np.ndarray, lo: int, hi: int, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``out[i - lo]`` = length of segment ``path[i] -> path[i + 1]`` for ``lo <= i < hi - 1``."""
    for i in range(lo, hi - 1):
        dx = path[i + 1, 0] - path[i, 0]
        dy = path[i + 1, 1] - path[i, 1]
        out[i - lo] = np.sqrt(dx * dx + dy * dy)


@numba.njit(cache=True, nogil=True)
def _length(path: np.ndarray) -> float:  # pragma: no cover - compiled
    n = path.shape[0]
    if n < 2:
        return 0.0
    seg = np.empty(n - 1, np.float64)
    _segment_lengths(path, 0, n, seg)
    return pairwise_sum(seg, 0, n - 1)


@numba.njit(cache=True, nogil=True)
def _lengths(points: np.ndarray, bounds: np.ndarray) -> np.ndarray:  # pragma: no cover
    m = bounds.shape[0] - 1
    out = np.zeros(m, np.float64)
    seg = np.empty(max(points.shape[0], 1), np.float64)
    for k in range(m):
        lo, hi = bounds[k], bounds[k + 1]
        if hi - lo >= 2:
            _segment_lengths(points, lo, hi, seg)
            out[k] = pairwise_sum(seg, 0, hi - lo - 1)
    return out


@numba.njit(cache=True, nogil=True)
def _cumulative(path: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    n = path.shape[0]
    cum = np.empty(n, np.float64)
    cum[0] = 0.0
    total = 0.0
    for i in range(n - 1):
        dx = path[i + 1, 0] - path[i, 0]
        dy = path[i + 1, 1] - path[i, 1]
        total += np.sqrt(dx * dx + dy * dy)
        cum[i + 1] = total
    return cum


@numba.njit(cache=True, nogil=True)
def linspace2(
    x0: float, y0: float, x1: float, y1: float, num: int
) -> np.ndarray:  # pragma: no cover - compiled
    """``np.linspace((x0, y0), (x1, y1), num)`` inside compiled code (see the module
    docstring for its two branches)."""
    out = np.empty((num, 2), np.float64)
    div = num - 1
    dx, dy = x1 - x0, y1 - y0
    if div > 0:
        sx, sy = dx / div, dy / div
        if sx == 0.0 or sy == 0.0:
            for i in range(num):
                out[i, 0] = (i / div) * dx + x0
                out[i, 1] = (i / div) * dy + y0
        else:
            for i in range(num):
                out[i, 0] = i * sx + x0
                out[i, 1] = i * sy + y0
        out[num - 1, 0] = x1
        out[num - 1, 1] = y1
    else:
        for i in range(num):
            out[i, 0] = i * dx + x0
            out[i, 1] = i * dy + y0
    return out


def polyline_length(path: np.ndarray) -> float:
    """Length [px] of an (N, 2) float64 path: ``np.linalg.norm(np.diff(path, axis=0),
    axis=1).sum()`` (0 for fewer than two points), bit for bit."""
    return float(_length(np.ascontiguousarray(path, dtype=np.float64)))


def polyline_lengths(points: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Lengths of several paths stacked in ``points`` (M, 2): path ``k`` is
    ``points[bounds[k]:bounds[k + 1]]``; each as :func:`polyline_length`."""
    return np.asarray(
        _lengths(
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(bounds, dtype=np.int64),
        )
    )


def cumulative_length(path: np.ndarray) -> np.ndarray:
    """Arc length at every vertex of an (N, 2) path, starting at 0:
    ``np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])``."""
    return np.asarray(_cumulative(np.ascontiguousarray(path, dtype=np.float64)))


def linspace_points(
    start: np.ndarray | tuple[float, float], stop: np.ndarray | tuple[float, float], num: int
) -> np.ndarray:
    """``np.linspace(start, stop, num)`` for two 2-D points: (num, 2) float64, bit for bit."""
    return np.asarray(
        linspace2(float(start[0]), float(start[1]), float(stop[0]), float(stop[1]), int(num))
    )


@numba.njit(cache=True, nogil=True)
def _centred(
    x: np.ndarray, y: np.ndarray
) -> tuple[float, float, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    n = x.shape[0]
    xm = pairwise_sum(x, 0, n) / n
    ym = pairwise_sum(y, 0, n) / n
    return xm, ym, x - xm, y - ym


def mean_centred(x: np.ndarray, y: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
    """``(float(x.mean()), float(y.mean()), x - x.mean(), y - y.mean())``, bit for bit: the
    centring step of the small least-squares line fits, whose dot products stay numpy's.

    Compiled for two non-empty 1-D float64 arrays (numpy's mean is then its pairwise sum
    divided by the count); other inputs (float32 sums accumulate in float32) take numpy."""
    if x.dtype == np.float64 and y.dtype == np.float64 and x.ndim == y.ndim == 1 and len(x):
        xm, ym, dx, dy = _centred(np.ascontiguousarray(x), np.ascontiguousarray(y))
        return float(xm), float(ym), dx, dy
    xm_f, ym_f = float(x.mean()), float(y.mean())
    return xm_f, ym_f, x - xm_f, y - ym_f


def line_zero_crossing(x: np.ndarray, y: np.ndarray, *, level: float = 0.0) -> float | None:
    """Where the least-squares line through ``(x, y)`` reaches ``y = level``, if it falls
    towards +x (slope below -1e-6); ``None`` for a rising, flat or degenerate fit.

    Why: the apex of a narrowing wedge (a leg gap, the notch under a sleeve) is where its
    width, fitted by a line, reaches zero. Closed form: ``np.polyfit``'s general solver costs
    more than the rest of the fit."""
    xm, ym, dx, dy = mean_centred(x, y)
    var = float(dx @ dx)
    if var < 1e-12:
        return None
    slope = float(dx @ dy) / var
    if slope >= -1e-6:
        return None
    return xm - (ym - level) / slope


def linspace_values(start: float, stop: float, num: int) -> list[float]:
    """``np.linspace(start, stop, num).tolist()`` for two floats, bit for bit, in plain Python
    (numpy's call costs ~7 us for a handful of values): ``i * step + start`` with the last set
    to ``stop``, or ``(i / (num - 1)) * (stop - start) + start`` when the step is 0."""
    start, stop = float(start), float(stop)
    if num <= 0:
        return []
    if num == 1:
        return [0 * (stop - start) + start]
    div = num - 1
    delta = stop - start
    step = delta / div
    if step == 0:
        values = [(i / div) * delta + start for i in range(num)]
    else:
        values = [i * step + start for i in range(num)]
    values[-1] = stop
    return values
