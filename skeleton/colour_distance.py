"""Per-pixel distances to the background model's colour clusters, compiled.

Why: the segmentation's background model (:mod:`skeleton.segmentation`, step 2) is a handful of
Lab clusters fitted to the image border, each with its own covariance, and a quadratic
lightness field that removes gradients and vignetting. Every pixel needs its distance to the
nearest cluster twice, in Lab units and in the cluster's own standard deviations
(Mahalanobis). Written with numpy, that is a lightness field over the image, ten monomial
planes and a matrix product, each a pass over memory with its temporaries; here one compiled
loop per image row computes the corrected lightness, then per cluster the two squared
distances and their running minima, in float32 along contiguous rows (which the compiler
turns into SIMD code). Differences are taken directly (``x - c``), not expanded into
monomials, so no cancellation error creeps in near a cluster's centre.

Coordinates of the lightness field: ``xn = (x - w / 2) / max(w, h)``, ``yn = (y - h / 2) /
max(w, h)`` with x the column and y the row [px]; the field is ``coef . (1, xn, yn, xn^2,
yn^2, xn yn)`` clipped to ``+-limit``.
"""

from __future__ import annotations

import numba
import numpy as np


def lightness_field_design(xn: np.ndarray, yn: np.ndarray) -> np.ndarray:
    """``(..., 6)`` rows ``(1, xn, yn, xn^2, yn^2, xn yn)`` of the lightness field's fit."""
    return np.stack([np.ones_like(xn), xn, yn, xn * xn, yn * yn, xn * yn], axis=-1)


def normalised_coords(flat_idx: np.ndarray, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """``(xn, yn)`` float32 of the flat pixel indices ``flat_idx`` of an ``(h, w)`` image."""
    s = np.float32(1.0 / max(w, h))
    ys, xs = np.divmod(np.asarray(flat_idx), w)
    xn = (xs.astype(np.float32) - np.float32(w / 2)) * s
    yn = (ys.astype(np.float32) - np.float32(h / 2)) * s
    return xn, yn


def _model_args(
    feat: np.ndarray,
    field_coef: np.ndarray,
    field_limit: float,
    centres: np.ndarray,
    inv_cov: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.float32, np.ndarray, np.ndarray]:
    """The background model as the kernels take it: contiguous float32 (one compiled
    specialisation, whatever dtype the caller's arrays have)."""
    return (
        np.ascontiguousarray(feat, dtype=np.float32),
        np.asarray(field_coef, dtype=np.float32),
        np.float32(field_limit),
        np.ascontiguousarray(centres, dtype=np.float32),
        np.ascontiguousarray(inv_cov, dtype=np.float32),
    )


def nearest_cluster_distances(
    feat: np.ndarray,
    field_coef: np.ndarray,
    field_limit: float,
    centres: np.ndarray,
    inv_cov: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Distances of every pixel to the nearest cluster, after the lightness correction.

    Parameters
    ----------
    feat : (h, w, 3) float32
        Lab features (lightness weighted).
    field_coef : (6,) float
        The lightness field's coefficients (see the module docstring).
    field_limit : float
        The field is clipped to ``+-field_limit``.
    centres : (k, 3) float
        Cluster centres.
    inv_cov : (k, 3, 3) float
        Inverse covariance of each cluster (symmetric).

    Returns
    -------
    d_norm : (h, w) float32
        Mahalanobis distance to the nearest cluster (in that cluster's standard deviations).
    d_abs : (h, w) float32
        Euclidean distance to the nearest cluster centre [Lab units].
    """
    h, w = feat.shape[:2]
    d_norm = np.empty((h, w), dtype=np.float32)
    d_abs = np.empty((h, w), dtype=np.float32)
    _distances(*_model_args(feat, field_coef, field_limit, centres, inv_cov), d_norm, d_abs)
    return d_norm, d_abs


@numba.njit(cache=True, nogil=True)
def _field(coef: np.ndarray, xn: np.float32, yn: np.float32, limit: np.float32) -> np.float32:
    """The clipped lightness field at normalised coordinates ``(xn, yn)`` (float32)."""
    f = (
        coef[0]
        + coef[1] * xn
        + coef[2] * yn
        + coef[3] * xn * xn
        + coef[4] * yn * yn
        + coef[5] * xn * yn
    )
    return min(max(f, -limit), limit)


@numba.njit(cache=True, nogil=True)
def _quad_form(a: np.ndarray, e0: np.float32, e1: np.float32, e2: np.float32) -> np.float32:
    """``e' A e`` of a 3x3 matrix ``a`` (float32, the off-diagonal pairs summed once)."""
    return (
        a[0, 0] * e0 * e0
        + a[1, 1] * e1 * e1
        + a[2, 2] * e2 * e2
        + (a[0, 1] + a[1, 0]) * e0 * e1
        + (a[0, 2] + a[2, 0]) * e0 * e2
        + (a[1, 2] + a[2, 1]) * e1 * e2
    )


@numba.njit(cache=True, nogil=True)
def _distances(
    feat: np.ndarray,
    coef: np.ndarray,
    limit: np.float32,
    centres: np.ndarray,
    inv_cov: np.ndarray,
    d_norm: np.ndarray,
    d_abs: np.ndarray,
) -> None:
    h, w = d_norm.shape
    k = centres.shape[0]
    s = np.float32(1.0) / np.float32(max(w, h))
    half_w = np.float32(w / 2)
    half_h = np.float32(h / 2)
    x0 = np.empty(w, dtype=np.float32)
    x1 = np.empty(w, dtype=np.float32)
    x2 = np.empty(w, dtype=np.float32)
    best_e = np.empty(w, dtype=np.float32)
    best_m = np.empty(w, dtype=np.float32)
    inf = np.float32(np.inf)
    for r in range(h):
        yn = (np.float32(r) - half_h) * s
        for c in range(w):
            xn = (np.float32(c) - half_w) * s
            x0[c] = feat[r, c, 0] - _field(coef, xn, yn, limit)
            x1[c] = feat[r, c, 1]
            x2[c] = feat[r, c, 2]
            best_e[c] = inf
            best_m[c] = inf
        for j in range(k):
            c0, c1, c2 = centres[j, 0], centres[j, 1], centres[j, 2]
            a = inv_cov[j]
            for c in range(w):
                e0 = x0[c] - c0
                e1 = x1[c] - c1
                e2 = x2[c] - c2
                e = e0 * e0 + e1 * e1 + e2 * e2
                m = _quad_form(a, e0, e1, e2)
                best_e[c] = min(best_e[c], e)
                best_m[c] = min(best_m[c], m)
        for c in range(w):
            d_abs[r, c] = np.sqrt(max(best_e[c], np.float32(0.0)))
            d_norm[r, c] = np.sqrt(max(best_m[c], np.float32(0.0)))


def grid_sq_mahalanobis(
    feat: np.ndarray,
    field_coef: np.ndarray,
    field_limit: float,
    centres: np.ndarray,
    inv_cov: np.ndarray,
    rows: range,
    cols: range,
) -> np.ndarray:
    """``(k, len(rows), len(cols))`` float32 squared Mahalanobis distances to every cluster of
    the pixels on a grid of rows and columns (the same lightness correction as
    :func:`nearest_cluster_distances`)."""
    k = len(centres)
    out = np.empty((k, len(rows), len(cols)), dtype=np.float32)
    _grid(
        *_model_args(feat, field_coef, field_limit, centres, inv_cov),
        rows.start,
        rows.step,
        cols.start,
        cols.step,
        out,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _grid(
    feat: np.ndarray,
    coef: np.ndarray,
    limit: np.float32,
    centres: np.ndarray,
    inv_cov: np.ndarray,
    r0: int,
    r_step: int,
    c0: int,
    c_step: int,
    out: np.ndarray,
) -> None:
    h, w = feat.shape[:2]
    k, nr, nc = out.shape
    s = np.float32(1.0) / np.float32(max(w, h))
    half_w = np.float32(w / 2)
    half_h = np.float32(h / 2)
    for i in range(nr):
        r = r0 + i * r_step
        yn = (np.float32(r) - half_h) * s
        for j in range(nc):
            c = c0 + j * c_step
            xn = (np.float32(c) - half_w) * s
            v0 = feat[r, c, 0] - _field(coef, xn, yn, limit)
            v1 = feat[r, c, 1]
            v2 = feat[r, c, 2]
            for q in range(k):
                e0 = v0 - centres[q, 0]
                e1 = v1 - centres[q, 1]
                e2 = v2 - centres[q, 2]
                out[q, i, j] = _quad_form(inv_cov[q], e0, e1, e2)
