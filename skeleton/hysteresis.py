"""The segmentation's foreground decision by hysteresis on the distance maps, compiled.

Why: in numpy and OpenCV calls, :func:`skeleton.segmentation._threshold` is a dozen array
passes (Otsu's threshold on a uint8 copy of the distances, two comparisons, a morphological
opening, a connected-components labelling and two label look-ups), each small at the working
resolution but each with its overhead. The same result in fewer passes:

* :func:`otsu_doubled`: Otsu's threshold of ``clip(2 d, 0, 255)`` as uint8 (as
  ``cv2.threshold(..., THRESH_OTSU)`` computes it: float64 class means over the 256-bin
  histogram, the first maximum of the between-class variance wins);
* :func:`hysteresis_mask` (and :func:`open_and_seed`, its second half, for weak pixels found
  otherwise): the weak pixels (both distances above their thresholds, compared in float32 as
  numpy compares a float32 map with a Python float), opened with a 3x3 cross and labelled
  by OpenCV, and of them the 8-connected regions that contain a strong pixel (beyond the
  high threshold), kept in one compiled pass over the labels.

Tests compare both with the OpenCV version on random maps.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np

_CROSS3 = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


def otsu_doubled(d: np.ndarray) -> float:
    """Otsu's threshold (``0..255``) of ``np.clip(d * 2, 0, 255).astype(np.uint8)`` for a
    non-negative float32 map ``d``."""
    hist = np.zeros(256, dtype=np.int64)
    _hist_doubled(np.ascontiguousarray(d, dtype=np.float32), hist)
    return float(_otsu(hist, d.size))


@numba.njit(cache=True, nogil=True)
def _hist_doubled(d: np.ndarray, hist: np.ndarray) -> None:
    """The histogram in four interleaved copies, summed at the end: consecutive pixels of
    equal value would otherwise wait on each other's increment."""
    flat = d.ravel()
    n = flat.shape[0]
    part = np.zeros((4, 256), dtype=np.int64)
    two = np.float32(2.0)
    zero = np.float32(0.0)
    top = np.float32(255.0)
    i = 0
    while i + 4 <= n:
        for j in range(4):
            v = min(max(flat[i + j] * two, zero), top)
            part[j, np.int64(v)] += 1
        i += 4
    while i < n:
        part[0, np.int64(min(max(flat[i] * two, zero), top))] += 1
        i += 1
    for b in range(256):
        hist[b] = part[0, b] + part[1, b] + part[2, b] + part[3, b]


@numba.njit(cache=True, nogil=True)
def _otsu(hist: np.ndarray, total: int) -> int:
    """OpenCV's ``getThreshVal_Otsu_8u`` on a histogram."""
    scale = 1.0 / total
    mu = 0.0
    for i in range(256):
        mu += i * np.float64(hist[i])
    mu *= scale
    mu1 = 0.0
    q1 = 0.0
    max_sigma = 0.0
    max_val = 0
    eps = np.float64(np.finfo(np.float32).eps)
    for i in range(256):
        p_i = hist[i] * scale
        mu1 *= q1
        q1 += p_i
        q2 = 1.0 - q1
        if min(q1, q2) < eps or max(q1, q2) > 1.0 - eps:
            continue
        mu1 = (mu1 + i * p_i) / q1
        mu2 = (mu - q1 * mu1) / q2
        sigma = q1 * q2 * (mu1 - mu2) * (mu1 - mu2)
        if sigma > max_sigma:
            max_sigma = sigma
            max_val = i
    return max_val


def hysteresis_mask(
    d_norm: np.ndarray,
    d_abs: np.ndarray,
    spread: float,
    t_low: float,
    t_high: float | None,
) -> np.ndarray:
    """``(h, w)`` uint8 0/1: pixels with ``d_norm > spread`` and ``d_abs > t_low``, opened with
    a 3x3 cross; when ``t_high`` is given, only their 8-connected regions that contain a pixel
    with ``d_abs > t_high``."""
    weak = ((d_norm > np.float32(spread)) & (d_abs > np.float32(t_low))).astype(np.uint8)
    return open_and_seed(weak, d_abs, t_high)


def open_and_seed(weak: np.ndarray, d_abs: np.ndarray, t_high: float | None) -> np.ndarray:
    """The weak pixels ``weak`` (uint8 0/1) opened with a 3x3 cross, and when ``t_high`` is
    given only their 8-connected regions that contain a pixel with ``d_abs > t_high``
    (the second half of :func:`hysteresis_mask`; OpenCV opens and labels, one compiled pass
    keeps the labels with a strong pixel)."""
    opened = np.asarray(cv2.morphologyEx(weak, cv2.MORPH_OPEN, _CROSS3), dtype=np.uint8)
    if t_high is None:
        return opened
    n, labels = cv2.connectedComponents(opened, connectivity=8)
    if n <= 1:
        return opened
    out = np.empty(opened.shape, dtype=np.uint8)
    _keep_seeded(
        labels, int(n), np.ascontiguousarray(d_abs, dtype=np.float32), np.float32(t_high), out
    )
    return out


@numba.njit(cache=True, nogil=True)
def _keep_seeded(
    labels: np.ndarray, n: int, d_abs: np.ndarray, t_high: np.float32, out: np.ndarray
) -> None:
    h, w = labels.shape
    seeded = np.zeros(n, dtype=np.bool_)
    for r in range(h):
        for c in range(w):
            if d_abs[r, c] > t_high:
                seeded[labels[r, c]] = True
    seeded[0] = False
    for r in range(h):
        for c in range(w):
            out[r, c] = 1 if seeded[labels[r, c]] else 0
