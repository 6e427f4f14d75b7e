"""Deterministic k-means of a few hundred 3-D colour samples, compiled.

Why: the segmentation clusters its border samples once or twice per image (a handful of
clusters, ~320 samples). OpenCV's ``cv2.kmeans`` costs little, but the farthest-point
initialisation around it is, in numpy, a dozen small array passes per cluster. Both run here
as compiled loops:

* :func:`farthest_point_seeds`: the first seed is given (the samples' median), each next seed
  is the sample farthest from all seeds so far, until ``k`` seeds or every sample lies within
  ``sqrt(min_sq_dist)`` of one;
* :func:`lloyd_from_labels`: Lloyd's iterations from initial labels, step for step what
  ``cv2.kmeans(..., attempts=1, flags=cv2.KMEANS_USE_INITIAL_LABELS)`` with a criteria of
  ``(EPS + MAX_ITER, max_iter, eps)`` does (OpenCV 4/5 ``modules/core/src/kmeans.cpp``):
  centres from the labels (float32 sums, then scaled by ``1 / count``), an empty cluster takes
  the sample farthest from the centre of the largest one, stop after ``max(max_iter, 2)``
  centre updates or when no centre moved more than ``eps``, otherwise relabel every sample to
  its nearest centre (float32 squared distances, the first of equals wins); the last update
  does not relabel. Tests compare labels and centres with OpenCV's on random data.
"""

from __future__ import annotations

import numba
import numpy as np

from skeleton.errors import InputError


def farthest_point_seeds(
    x: np.ndarray, first: np.ndarray, k: int, *, min_sq_dist: float
) -> np.ndarray:
    """``(k', 3) float32`` seeds, ``1 <= k' <= k``, starting with ``first`` (see the module
    docstring). ``x``: ``(n, 3)`` float32 samples."""
    xs = np.ascontiguousarray(x, dtype=np.float32)
    idx = _farthest(xs, np.asarray(first, dtype=np.float32), k, np.float32(min_sq_dist))
    seeds = np.empty((1 + len(idx), 3), dtype=np.float32)
    seeds[0] = first
    seeds[1:] = xs[idx]
    return seeds


def lloyd_from_labels(
    x: np.ndarray, labels: np.ndarray, k: int, *, max_iter: int, eps: float
) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``(k, 3) float32`` and labels ``(n,) int32`` after Lloyd's iterations from
    ``labels`` (values in ``0..k-1``), as ``cv2.kmeans`` with initial labels computes them."""
    xs = np.ascontiguousarray(x, dtype=np.float32)
    lab = np.array(labels, dtype=np.int32).ravel()
    if lab.shape[0] != xs.shape[0] or (lab.size and (lab.min() < 0 or lab.max() >= k)):
        raise InputError(
            f"lloyd_from_labels needs one label in 0..{k - 1} per sample; got {lab.shape[0]} "
            f"labels for {xs.shape[0]} samples"
        )
    max_count = min(max(max_iter, 2), 100)
    centres = _lloyd(xs, lab, k, max_count, float(max(eps, 0.0)) ** 2)
    return centres, lab


@numba.njit(cache=True, nogil=True)
def _sq_dist3(x: np.ndarray, i: int, c0: np.float32, c1: np.float32, c2: np.float32) -> float:
    """Squared distance in float32, summed in the order numpy and OpenCV sum three terms."""
    t0 = x[i, 0] - c0
    t1 = x[i, 1] - c1
    t2 = x[i, 2] - c2
    return float(t0 * t0 + t1 * t1 + t2 * t2)


@numba.njit(cache=True, nogil=True)
def _farthest(x: np.ndarray, first: np.ndarray, k: int, min_sq_dist: np.float32) -> np.ndarray:
    n = x.shape[0]
    d2 = np.empty(n, dtype=np.float32)
    for i in range(n):
        d2[i] = _sq_dist3(x, i, first[0], first[1], first[2])
    chosen = np.empty(max(k - 1, 0), dtype=np.int64)
    m = 0
    for _ in range(1, k):
        best = 0
        for i in range(1, n):
            if d2[i] > d2[best]:
                best = i
        if n == 0 or d2[best] < min_sq_dist:
            break
        chosen[m] = best
        m += 1
        for i in range(n):
            d = np.float32(_sq_dist3(x, i, x[best, 0], x[best, 1], x[best, 2]))
            if d < d2[i]:
                d2[i] = d
    return chosen[:m]


@numba.njit(cache=True, nogil=True)
def _lloyd(x: np.ndarray, labels: np.ndarray, k: int, max_count: int, eps2: float) -> np.ndarray:
    n = x.shape[0]
    centres = np.zeros((k, 3), dtype=np.float32)
    old = np.zeros((k, 3), dtype=np.float32)
    counts = np.zeros(k, dtype=np.int64)
    x0 = np.ascontiguousarray(x[:, 0])
    x1 = np.ascontiguousarray(x[:, 1])
    x2 = np.ascontiguousarray(x[:, 2])
    best = np.empty(n, dtype=np.float32)
    inf = np.float32(np.inf)
    it = 0
    while True:
        max_shift = np.inf if it == 0 else 0.0
        for q in range(k):
            for j in range(3):
                old[q, j] = centres[q, j]
                centres[q, j] = np.float32(0.0)
            counts[q] = 0
        for i in range(n):
            q = labels[i]
            for j in range(3):
                centres[q, j] += x[i, j]
            counts[q] += 1
        for q in range(k):
            if counts[q] == 0:
                _refill_empty(x, labels, centres, counts, q)
        for q in range(k):
            scale = np.float32(1.0) / np.float32(counts[q])
            for j in range(3):
                centres[q, j] *= scale
            if it > 0:
                shift = 0.0
                for j in range(3):
                    t = float(centres[q, j] - old[q, j])
                    shift += t * t
                max_shift = max(max_shift, shift)
        it += 1
        if it == max_count or max_shift <= eps2:
            return centres
        # Relabel cluster by cluster over all samples (SIMD loops; per sample the same
        # float32 distances in the same cluster order, the first of equals winning).
        for i in range(n):
            best[i] = inf
            labels[i] = 0
        for q in range(k):
            c0, c1, c2 = centres[q, 0], centres[q, 1], centres[q, 2]
            for i in range(n):
                t0 = x0[i] - c0
                t1 = x1[i] - c1
                t2 = x2[i] - c2
                d = t0 * t0 + t1 * t1 + t2 * t2
                if best[i] > d:
                    best[i] = d
                    labels[i] = q


@numba.njit(cache=True, nogil=True)
def _refill_empty(
    x: np.ndarray, labels: np.ndarray, centres: np.ndarray, counts: np.ndarray, q: int
) -> None:
    """Cluster ``q`` is empty: it takes the sample farthest from the (unscaled) centre of the
    largest cluster, as OpenCV does."""
    k = counts.shape[0]
    max_k = 0
    for k1 in range(1, k):
        if counts[max_k] < counts[k1]:
            max_k = k1
    scale = np.float32(1.0) / np.float32(counts[max_k])
    b0 = centres[max_k, 0] * scale
    b1 = centres[max_k, 1] * scale
    b2 = centres[max_k, 2] * scale
    max_dist = 0.0
    far = -1
    for i in range(x.shape[0]):
        if labels[i] != max_k:
            continue
        d = _sq_dist3(x, i, b0, b1, b2)
        if max_dist <= d:
            max_dist = d
            far = i
    counts[max_k] -= 1
    counts[q] += 1
    labels[far] = q
    for j in range(3):
        centres[max_k, j] -= x[far, j]
        centres[q, j] += x[far, j]


def median_farthest_seeds(x: np.ndarray, k: int, *, min_sq_dist: float) -> np.ndarray:
    """:func:`farthest_point_seeds` from the samples' per-channel median (``np.median(x,
    axis=0)`` in float32: the middle value, or the float32 mean of the two middle ones), in
    one compiled call. ``x``: ``(n, 3)`` float32, ``n >= 1``."""
    xs = np.ascontiguousarray(x, dtype=np.float32)
    return _median_farthest(xs, k, np.float32(min_sq_dist))


@numba.njit(cache=True, nogil=True)
def _median_farthest(x: np.ndarray, k: int, min_sq_dist: np.float32) -> np.ndarray:
    n = x.shape[0]
    lo, hi = (n - 1) // 2, n // 2
    first = np.empty(3, dtype=np.float32)
    for j in range(3):
        # A selection, not a sort: border samples come in spatial order, nearly sorted,
        # which costs the compiled quicksort several times a random order's time.
        col = np.partition(x[:, j].copy(), hi)
        upper = col[hi]
        if lo == hi:
            first[j] = upper
        else:
            lower = col[0]
            for i in range(1, hi):
                lower = max(lower, col[i])
            first[j] = (lower + upper) / np.float32(2.0)
    idx = _farthest(x, first, k, min_sq_dist)
    seeds = np.empty((1 + idx.shape[0], 3), dtype=np.float32)
    seeds[0] = first
    for i in range(idx.shape[0]):
        seeds[1 + i] = x[idx[i]]
    return seeds


def lloyd_compact(
    x: np.ndarray, labels: np.ndarray, seeds: np.ndarray, *, max_iter: int, eps: float
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`lloyd_from_labels` from ``labels`` (int32 in ``0..len(seeds)-1``, updated in
    place; a single seed is its own centre), then the clusters left empty dropped: centres
    ``(k', 3)`` float32 and labels ``(n,)`` intp in ``0..k'-1`` (kept clusters in order)."""
    xs = np.ascontiguousarray(x, dtype=np.float32)
    k = len(seeds)
    if k > 1:
        max_count = min(max(max_iter, 2), 100)
        centres = _lloyd(xs, labels, k, max_count, float(max(eps, 0.0)) ** 2)
    else:
        centres = np.ascontiguousarray(seeds, dtype=np.float32)
    return _compact(centres, labels, k)


@numba.njit(cache=True, nogil=True)
def _compact(centres: np.ndarray, labels: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    counts = np.zeros(k, dtype=np.int64)
    for i in range(labels.shape[0]):
        counts[labels[i]] += 1
    remap = np.full(k, -1, dtype=np.intp)
    m = 0
    for q in range(k):
        if counts[q] > 0:
            remap[q] = m
            m += 1
    out = np.empty(labels.shape[0], dtype=np.intp)
    for i in range(labels.shape[0]):
        out[i] = remap[labels[i]]
    kept = np.empty((m, 3), dtype=np.float32)
    for q in range(k):
        if remap[q] >= 0:
            kept[remap[q]] = centres[q]
    return kept, out


def nearest_seed_labels(x: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """``(n,)`` int32: the nearest of ``seeds`` to each sample by the expanded squared distance
    ``max(|x|^2 - 2 x.c + |c|^2, 0)`` in float32, the first of equals winning: exactly
    ``np.argmin`` of that numpy expression, whose ``x @ c.T`` (BLAS) is kept as numpy computes
    it; the rest is one compiled pass instead of nine array operations."""
    xs = np.ascontiguousarray(x, dtype=np.float32)
    cs = np.ascontiguousarray(seeds, dtype=np.float32)
    dot = np.ascontiguousarray(xs @ cs.T, dtype=np.float32)
    labels = np.empty(xs.shape[0], dtype=np.int32)
    _nearest_seed(xs, cs, dot, labels)
    return labels


@numba.njit(cache=True, nogil=True)
def _nearest_seed(x: np.ndarray, c: np.ndarray, dot: np.ndarray, labels: np.ndarray) -> None:
    n, k = dot.shape
    cc = np.empty(k, dtype=np.float32)
    for q in range(k):
        cc[q] = c[q, 0] * c[q, 0] + c[q, 1] * c[q, 1] + c[q, 2] * c[q, 2]
    two = np.float32(2.0)
    zero = np.float32(0.0)
    for i in range(n):
        xx = x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1] + x[i, 2] * x[i, 2]
        best = np.float32(np.inf)
        best_q = 0
        for q in range(k):
            d = max(xx - two * dot[i, q] + cc[q], zero)
            if q == 0 or d < best:
                best = d
                best_q = q
        labels[i] = best_q
