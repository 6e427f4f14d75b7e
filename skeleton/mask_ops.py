"""Small binary-mask operations of the segmentation and the pipeline, compiled.

Why: at the working resolution (a few hundred pixels a side) a mask operation costs little
work, but OpenCV's versions carry fixed costs that dominate there: ``cv2.floodFill`` needs a
padded copy of the mask and a second, larger mask of its own, and
``cv2.connectedComponentsWithStats`` spends twice as long on its statistics as on the
labelling itself. The segmentation fills holes and picks components half a dozen times per
image, so these are compiled loops:

* :func:`fill_holes`: the background regions not 4-connected to the image border become
  foreground, exactly what the flood fill from a padded corner gives, found on runs of
  background pixels along the rows rather than pixel by pixel;
* :func:`component_stats`: the ``stats`` and ``centroids`` arrays of
  ``cv2.connectedComponentsWithStats`` from a label image (left, top, width, height, area;
  the centroid as the float64 sum of coordinates over the area, as OpenCV divides them);
* :func:`cc_stats8`: OpenCV's 8-connected BBDT labelling (its labels are kept as they are,
  so every tie between components breaks as OpenCV's does) with the statistics of
  :func:`component_stats`; :func:`largest_component` keeps the largest component.

Tests compare every function with the OpenCV call it replaces on random masks and garments.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np


def fill_holes(u8: np.ndarray) -> np.ndarray:
    """``(h, w)`` uint8 0/1: ``u8`` (any non-zero = foreground) with its holes filled (the
    background regions not 4-connected to the image border)."""
    m = np.ascontiguousarray(u8)
    if m.dtype == np.bool_:
        m = m.view(np.uint8)
    out = np.empty(m.shape, dtype=np.uint8)
    _fill_holes(m, out)
    return out


@numba.njit(cache=True, nogil=True)
def _find(parent: np.ndarray, i: int) -> int:
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@numba.njit(cache=True, nogil=True)
def _fill_holes(m: np.ndarray, out: np.ndarray) -> None:
    """Background runs along the rows, joined where runs of neighbouring rows share a column
    (4-connectivity) by a union-find; runs whose set touches the image border stay
    background, the others (holes) are filled. A few hundred runs instead of a flood over
    thousands of pixels."""
    h, w = m.shape
    cap = h * ((w + 1) // 2 + 1)
    run_start = np.empty(cap, dtype=np.int32)
    run_end = np.empty(cap, dtype=np.int32)
    run_row = np.empty(cap, dtype=np.int32)
    parent = np.empty(cap, dtype=np.int32)
    n = 0
    prev_lo = 0
    for r in range(h):
        lo = n
        c = 0
        while c < w:
            if m[r, c] != 0:
                out[r, c] = 1
                c += 1
                continue
            start = c
            while c < w and m[r, c] == 0:
                out[r, c] = 0
                c += 1
            run_start[n] = start
            run_end[n] = c - 1
            run_row[n] = r
            parent[n] = n
            n += 1
        i, j = prev_lo, lo
        while i < lo and j < n:
            if run_end[i] < run_start[j]:
                i += 1
            elif run_end[j] < run_start[i]:
                j += 1
            else:
                a, b = _find(parent, i), _find(parent, j)
                if a != b:
                    parent[max(a, b)] = min(a, b)
                if run_end[i] < run_end[j]:
                    i += 1
                else:
                    j += 1
        prev_lo = lo
    outside = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        if run_row[k] == 0 or run_row[k] == h - 1 or run_start[k] == 0 or run_end[k] == w - 1:
            outside[_find(parent, k)] = True
    for k in range(n):
        if not outside[_find(parent, k)]:
            for c in range(run_start[k], run_end[k] + 1):
                out[run_row[k], c] = 1


def component_stats(labels: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(stats, centroids)`` of ``cv2.connectedComponentsWithStats`` for the label image
    ``labels`` (int32, values ``0..n-1``): ``(n, 5)`` int32 left, top, width, height, area and
    ``(n, 2)`` float64 centroids (x, y)."""
    stats = np.empty((n, 5), dtype=np.int32)
    centroids = np.empty((n, 2), dtype=np.float64)
    _stats(np.ascontiguousarray(labels, dtype=np.int32), stats, centroids)
    return stats, centroids


@numba.njit(cache=True, nogil=True)
def _stats(labels: np.ndarray, stats: np.ndarray, centroids: np.ndarray) -> None:
    n = stats.shape[0]
    big = np.int64(2**31 - 1)
    left = np.full(n, big, dtype=np.int64)
    top = np.full(n, big, dtype=np.int64)
    right = np.full(n, -big - 1, dtype=np.int64)
    bottom = np.full(n, -big - 1, dtype=np.int64)
    area = np.zeros(n, dtype=np.int64)
    sx = np.zeros(n, dtype=np.int64)
    sy = np.zeros(n, dtype=np.int64)
    h, w = labels.shape
    # Per run of equal labels along a row (a mask is mostly long runs).
    for r in range(h):
        c = 0
        while c < w:
            q = labels[r, c]
            start = c
            c += 1
            while c < w and labels[r, c] == q:
                c += 1
            left[q] = min(left[q], start)
            right[q] = max(right[q], c - 1)
            top[q] = min(top[q], r)
            bottom[q] = max(bottom[q], r)
            run = c - start
            area[q] += run
            sx[q] += (start + c - 1) * run // 2
            sy[q] += r * run
    for q in range(n):
        a = np.float64(area[q])
        centroids[q, 0] = np.float64(sx[q]) / a if area[q] else np.nan
        centroids[q, 1] = np.float64(sy[q]) / a if area[q] else np.nan
        if area[q]:
            stats[q, 0] = left[q]
            stats[q, 1] = top[q]
            stats[q, 2] = right[q] - left[q] + 1
            stats[q, 3] = bottom[q] - top[q] + 1
        else:
            # OpenCV's (4.x-5.x) values for a label without pixels (the background of an
            # all-foreground mask).
            stats[q, 0] = -1
            stats[q, 1] = big
            stats[q, 2] = 0
            stats[q, 3] = 0
        stats[q, 4] = area[q]


def cc_stats8(u8: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """``cv2.connectedComponentsWithStats(u8, connectivity=8)``'s ``(n, labels, stats,
    centroids)``: OpenCV's BBDT labels, the statistics of :func:`component_stats`."""
    n, labels = cv2.connectedComponentsWithAlgorithm(u8, 8, cv2.CV_32S, cv2.CCL_BBDT)
    stats, centroids = component_stats(labels, int(n))
    return int(n), labels, stats, centroids


def largest_component(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected component of ``mask`` (non-zero = foreground) as a bool array
    (the lowest label of equal areas wins); ``mask != 0`` when it has at most one."""
    n, labels, stats, _ = cc_stats8(mask.astype(np.uint8))
    if n <= 2:
        return mask.astype(bool)
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return np.asarray(labels == best)


def pick_component(u8: np.ndarray) -> tuple[np.ndarray, int]:
    """The 8-connected component of ``u8`` (uint8 0/1) that scores highest as a garment
    (its area, times ``1 - `` its centroid's distance from the image centre over the
    diagonal, times 0.6 when its box touches three or four image sides; the first of equal
    scores wins), as uint8 0/1, and the number of sides its box touches. All zeros and 0 when
    ``u8`` is empty."""
    n, labels = cv2.connectedComponentsWithAlgorithm(u8, 8, cv2.CV_32S, cv2.CCL_BBDT)
    out = np.empty(labels.shape, dtype=np.uint8)
    sides = _pick(labels, int(n), out)
    return out, int(sides)


@numba.njit(cache=True, nogil=True)
def _pick(labels: np.ndarray, n: int, out: np.ndarray) -> int:
    h, w = labels.shape
    if n <= 1:
        out[:, :] = 0
        return 0
    stats = np.empty((n, 5), dtype=np.int32)
    centroids = np.empty((n, 2), dtype=np.float64)
    _stats(labels, stats, centroids)
    diag = np.hypot(np.float64(w), np.float64(h))
    best = -1
    best_score = 0.0
    best_sides = 0
    for q in range(1, n):
        x, y, cw, ch = stats[q, 0], stats[q, 1], stats[q, 2], stats[q, 3]
        off = np.hypot(centroids[q, 0] - w / 2, centroids[q, 1] - h / 2) / diag
        sides = (x == 0) + (y == 0) + (x + cw == w) + (y + ch == h)
        score = np.float64(stats[q, 4]) * (1.0 - off) * (0.6 if sides >= 3 else 1.0)
        if best < 0 or score > best_score:
            best, best_score, best_sides = q, score, sides
    for r in range(h):
        for c in range(w):
            out[r, c] = 1 if labels[r, c] == best else 0
    return best_sides


def drop_open_regions(comp: np.ndarray, cand: np.ndarray, min_px: int) -> tuple[np.ndarray, bool]:
    """``comp`` (uint8 0/1) without the 4-connected regions of ``cand`` (uint8 0/1) of at
    least ``min_px`` pixels, and whether any was dropped (``comp`` itself when none was)."""
    out = comp.copy()
    dropped = _drop_regions(np.ascontiguousarray(cand, dtype=np.uint8), min_px, out)
    return (out, True) if dropped else (comp, False)


@numba.njit(cache=True, nogil=True)
def _drop_regions(cand: np.ndarray, min_px: int, out: np.ndarray) -> bool:
    h, w = cand.shape
    seen = np.zeros((h, w), dtype=np.uint8)
    region = np.empty(h * w, dtype=np.int64)
    dropped = False
    for r0 in range(h):
        for c0 in range(w):
            if cand[r0, c0] == 0 or seen[r0, c0]:
                continue
            seen[r0, c0] = 1
            region[0] = r0 * w + c0
            n = 1
            i = 0
            while i < n:
                r = region[i] // w
                c = region[i] - r * w
                i += 1
                if r > 0 and cand[r - 1, c] and not seen[r - 1, c]:
                    seen[r - 1, c] = 1
                    region[n] = (r - 1) * w + c
                    n += 1
                if r < h - 1 and cand[r + 1, c] and not seen[r + 1, c]:
                    seen[r + 1, c] = 1
                    region[n] = (r + 1) * w + c
                    n += 1
                if c > 0 and cand[r, c - 1] and not seen[r, c - 1]:
                    seen[r, c - 1] = 1
                    region[n] = r * w + c - 1
                    n += 1
                if c < w - 1 and cand[r, c + 1] and not seen[r, c + 1]:
                    seen[r, c + 1] = 1
                    region[n] = r * w + c + 1
                    n += 1
            if n >= min_px:
                dropped = True
                for j in range(n):
                    r = region[j] // w
                    out[r, region[j] - r * w] = 0
    return dropped


def settle_coverage(
    coverage: np.ndarray, kept: np.ndarray, filled: np.ndarray, strict_level: int
) -> tuple[np.ndarray, np.ndarray]:
    """The working coverage and the strict mask of :class:`skeleton.pipeline.WorkingMask`:
    ``coverage`` (uint8) with the filled holes of the kept blob (``filled`` and not
    ``kept``) at 255 and other blobs' pixels (``>= 128`` outside ``filled``) at 0, and the
    holes-filled mask of the result's pixels ``>= strict_level`` (bool). One pass and a fill
    instead of six array operations."""
    cov = np.empty(coverage.shape, dtype=np.uint8)
    strict = np.empty(coverage.shape, dtype=np.uint8)
    _settle(
        np.ascontiguousarray(coverage, dtype=np.uint8),
        np.ascontiguousarray(kept, dtype=np.bool_).view(np.uint8),
        np.ascontiguousarray(filled, dtype=np.bool_).view(np.uint8),
        strict_level,
        cov,
        strict,
    )
    out = np.empty(coverage.shape, dtype=np.uint8)
    _fill_holes(strict, out)
    return cov, out.view(np.bool_)


@numba.njit(cache=True, nogil=True)
def _settle(
    coverage: np.ndarray,
    kept: np.ndarray,
    filled: np.ndarray,
    strict_level: int,
    cov: np.ndarray,
    strict: np.ndarray,
) -> None:
    h, w = coverage.shape
    for r in range(h):
        for c in range(w):
            v = coverage[r, c]
            if filled[r, c] and not kept[r, c]:
                v = 255
            elif v >= 128 and not filled[r, c]:
                v = 0
            cov[r, c] = v
            strict[r, c] = 1 if v >= strict_level else 0


def drop_open_gaps(comp: np.ndarray, raw: np.ndarray, min_px: int) -> tuple[np.ndarray, bool]:
    """``comp`` (uint8 0/1) without the 4-connected regions of at least ``min_px`` pixels
    that it adds to ``raw`` (uint8 0/1) and that are background connected to the image border
    in ``raw`` (not its holes), and whether any was dropped (``comp`` itself when none was):
    :func:`drop_open_regions` of ``comp & ~raw & ~fill_holes(raw)``, in one compiled call."""
    c = np.ascontiguousarray(comp, dtype=np.uint8)
    out = np.empty(c.shape, dtype=np.uint8)
    dropped = _drop_gaps(c, np.ascontiguousarray(raw, dtype=np.uint8), min_px, out)
    return (out, True) if dropped else (comp, False)


@numba.njit(cache=True, nogil=True)
def _drop_gaps(comp: np.ndarray, raw: np.ndarray, min_px: int, out: np.ndarray) -> bool:
    h, w = comp.shape
    added = False
    for r in range(h):
        for c in range(w):
            if comp[r, c] and not raw[r, c]:
                added = True
    if not added:
        return False
    filled = np.empty((h, w), dtype=np.uint8)
    _fill_holes(raw, filled)
    cand = np.empty((h, w), dtype=np.uint8)
    for r in range(h):
        for c in range(w):
            cand[r, c] = 1 if (comp[r, c] and not raw[r, c] and not filled[r, c]) else 0
            out[r, c] = comp[r, c]
    return _drop_regions(cand, min_px, out)
