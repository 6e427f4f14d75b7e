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
def _field_terms(coef: np.ndarray, w: int, h: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per column, the field's terms in ``xn`` alone (``coef[1] xn``, ``coef[3] xn xn``,
    ``coef[5] xn``), so that a row's field is a SIMD loop with the float32 operations and
    order of :func:`_field`."""
    s = np.float32(1.0) / np.float32(max(w, h))
    half_w = np.float32(w / 2)
    t1 = np.empty(w, dtype=np.float32)
    t3 = np.empty(w, dtype=np.float32)
    t5 = np.empty(w, dtype=np.float32)
    for c in range(w):
        xn = (np.float32(c) - half_w) * s
        t1[c] = coef[1] * xn
        t3[c] = coef[3] * xn * xn
        t5[c] = coef[5] * xn
    return t1, t3, t5


@numba.njit(cache=True, nogil=True)
def _corrected_row(
    feat: np.ndarray,
    r: int,
    coef: np.ndarray,
    limit: np.float32,
    terms: tuple[np.ndarray, np.ndarray, np.ndarray],
    x0: np.ndarray,
) -> None:
    """Row ``r``'s lightness minus the clipped field into ``x0`` (:func:`_field`'s value:
    the same terms summed in the same order)."""
    h, w = feat.shape[:2]
    s = np.float32(1.0) / np.float32(max(w, h))
    yn = (np.float32(r) - np.float32(h / 2)) * s
    t1, t3, t5 = terms
    b = coef[2] * yn
    d = coef[4] * yn * yn
    c0 = coef[0]
    for c in range(w):
        f = c0 + t1[c] + b + t3[c] + d + t5[c] * yn
        x0[c] = feat[r, c, 0] - min(max(f, -limit), limit)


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
    terms = _field_terms(coef, w, h)
    x0 = np.empty(w, dtype=np.float32)
    x1 = np.empty(w, dtype=np.float32)
    x2 = np.empty(w, dtype=np.float32)
    best_e = np.empty(w, dtype=np.float32)
    best_m = np.empty(w, dtype=np.float32)
    inf = np.float32(np.inf)
    for r in range(h):
        _corrected_row(feat, r, coef, limit, terms, x0)
        for c in range(w):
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
    _grid_kernel(
        *_model_args(feat, field_coef, field_limit, centres, inv_cov),
        rows.start,
        rows.step,
        cols.start,
        cols.step,
        out,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _grid_kernel(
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


def grid_nearest_counts(
    feat: np.ndarray,
    field_coef: np.ndarray,
    field_limit: float,
    centres: np.ndarray,
    inv_cov: np.ndarray,
    rows: range,
    cols: range,
    max_sq: float,
) -> np.ndarray:
    """``(k,)`` int64: per cluster, how many pixels of the grid of ``rows`` and ``cols`` have it
    as their nearest cluster (squared Mahalanobis distance, the first of equals wins) within
    ``max_sq``. The same as ``np.bincount(d.argmin(0)[d.min(0) <= max_sq], minlength=k)`` of
    :func:`grid_sq_mahalanobis`'s ``d``, without the ``(k, rows, cols)`` array (``max_sq`` is
    compared in float32, as numpy compares a float32 array with a Python float)."""
    counts = np.zeros(len(centres), dtype=np.int64)
    _grid_counts(
        *_model_args(feat, field_coef, field_limit, centres, inv_cov),
        rows.start,
        rows.step,
        len(rows),
        cols.start,
        cols.step,
        len(cols),
        np.float32(max_sq),
        counts,
    )
    return counts


@numba.njit(cache=True, nogil=True)
def _grid_counts(
    feat: np.ndarray,
    coef: np.ndarray,
    limit: np.float32,
    centres: np.ndarray,
    inv_cov: np.ndarray,
    r0: int,
    r_step: int,
    nr: int,
    c0: int,
    c_step: int,
    nc: int,
    max_sq: np.float32,
    counts: np.ndarray,
) -> None:
    """Row by row as :func:`_distances`: the corrected features of a grid row in buffers,
    then per cluster a running minimum and its cluster over the row (SIMD selects)."""
    h, w = feat.shape[:2]
    k = centres.shape[0]
    s = np.float32(1.0) / np.float32(max(w, h))
    half_w = np.float32(w / 2)
    half_h = np.float32(h / 2)
    x0 = np.empty(nc, dtype=np.float32)
    x1 = np.empty(nc, dtype=np.float32)
    x2 = np.empty(nc, dtype=np.float32)
    best = np.empty(nc, dtype=np.float32)
    best_q = np.empty(nc, dtype=np.int64)
    inf = np.float32(np.inf)
    for i in range(nr):
        r = r0 + i * r_step
        yn = (np.float32(r) - half_h) * s
        for j in range(nc):
            c = c0 + j * c_step
            xn = (np.float32(c) - half_w) * s
            x0[j] = feat[r, c, 0] - _field(coef, xn, yn, limit)
            x1[j] = feat[r, c, 1]
            x2[j] = feat[r, c, 2]
            best[j] = inf
            best_q[j] = 0
        for q in range(k):
            e0c, e1c, e2c = centres[q, 0], centres[q, 1], centres[q, 2]
            a = inv_cov[q]
            for j in range(nc):
                m = _quad_form(a, x0[j] - e0c, x1[j] - e1c, x2[j] - e2c)
                # Strictly smaller: the first of equal distances wins, as in argmin.
                if m < best[j]:
                    best[j] = m
                    best_q[j] = q
        for j in range(nc):
            if best[j] <= max_sq:
                counts[best_q[j]] += 1


def cluster_inverse_covariances(
    samples: np.ndarray, labels: np.ndarray, k: int, field: np.ndarray, floor: np.ndarray
) -> np.ndarray:
    """``(k, 3, 3)`` float64 inverses of the clusters' covariances plus ``floor``.

    ``samples``: ``(m, 3)`` features of the border samples; ``labels``: ``(m,)`` their
    clusters (``0..k-1``); ``field``: ``(m,)`` the lightness field at each sample, removed
    from its lightness first. Means and covariances are float64 (the population covariance,
    over at least one sample); the 3x3 inverse is the adjugate over the determinant.

    Why compiled: with numpy this is a one-hot matrix, two matrix products over all clusters
    and samples and a batched LAPACK inverse, a dozen calls that each cost more in overhead
    than in arithmetic on a few hundred samples."""
    out = np.empty((k, 3, 3), dtype=np.float64)
    _inv_cov(
        np.ascontiguousarray(samples, dtype=np.float32),
        np.ascontiguousarray(labels, dtype=np.int64),
        np.ascontiguousarray(field, dtype=np.float32),
        np.ascontiguousarray(floor, dtype=np.float64),
        out,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _inv_cov(
    x: np.ndarray, labels: np.ndarray, field: np.ndarray, floor: np.ndarray, out: np.ndarray
) -> None:
    k = out.shape[0]
    m = x.shape[0]
    mean = np.zeros((k, 3), dtype=np.float64)
    count = np.zeros(k, dtype=np.float64)
    for i in range(m):
        q = labels[i]
        mean[q, 0] += np.float64(x[i, 0]) - np.float64(field[i])
        mean[q, 1] += np.float64(x[i, 1])
        mean[q, 2] += np.float64(x[i, 2])
        count[q] += 1.0
    for q in range(k):
        count[q] = max(count[q], 1.0)
        for j in range(3):
            mean[q, j] /= count[q]
    cov = np.zeros((k, 3, 3), dtype=np.float64)
    for i in range(m):
        q = labels[i]
        d0 = np.float64(x[i, 0]) - np.float64(field[i]) - mean[q, 0]
        d1 = np.float64(x[i, 1]) - mean[q, 1]
        d2 = np.float64(x[i, 2]) - mean[q, 2]
        cov[q, 0, 0] += d0 * d0
        cov[q, 0, 1] += d0 * d1
        cov[q, 0, 2] += d0 * d2
        cov[q, 1, 1] += d1 * d1
        cov[q, 1, 2] += d1 * d2
        cov[q, 2, 2] += d2 * d2
    for q in range(k):
        a = np.empty((3, 3), dtype=np.float64)
        for i in range(3):
            for j in range(i, 3):
                a[i, j] = cov[q, i, j] / count[q] + floor[i, j]
                a[j, i] = cov[q, i, j] / count[q] + floor[j, i]
        c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
        c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
        c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
        det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
        inv_det = 1.0 / det
        out[q, 0, 0] = c00 * inv_det
        out[q, 1, 0] = c01 * inv_det
        out[q, 2, 0] = c02 * inv_det
        out[q, 0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * inv_det
        out[q, 1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * inv_det
        out[q, 2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * inv_det
        out[q, 0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * inv_det
        out[q, 1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * inv_det
        out[q, 2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * inv_det


def nearest_centre_distances(
    feat: np.ndarray, field_coef: np.ndarray, field_limit: float, centres: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``d_abs`` of :func:`nearest_cluster_distances` alone (the same float32 values), and
    the lightness after the field's correction, ``(h, w)`` float32 each (the input of
    :func:`far_from_every_cluster`)."""
    h, w = feat.shape[:2]
    d_abs = np.empty((h, w), dtype=np.float32)
    light = np.empty((h, w), dtype=np.float32)
    feat32, coef, limit, c32, _ = _model_args(
        feat, field_coef, field_limit, centres, np.zeros((0, 3, 3), np.float32)
    )
    _centre_distances(feat32, coef, limit, c32, d_abs, light)
    return d_abs, light


@numba.njit(cache=True, nogil=True)
def _centre_distances(
    feat: np.ndarray,
    coef: np.ndarray,
    limit: np.float32,
    centres: np.ndarray,
    d_abs: np.ndarray,
    light: np.ndarray,
) -> None:
    h, w = d_abs.shape
    k = centres.shape[0]
    terms = _field_terms(coef, w, h)
    x1 = np.empty(w, dtype=np.float32)
    x2 = np.empty(w, dtype=np.float32)
    best_e = np.empty(w, dtype=np.float32)
    inf = np.float32(np.inf)
    for r in range(h):
        x0 = light[r]
        _corrected_row(feat, r, coef, limit, terms, x0)
        for c in range(w):
            x1[c] = feat[r, c, 1]
            x2[c] = feat[r, c, 2]
            best_e[c] = inf
        for j in range(k):
            c0, c1, c2 = centres[j, 0], centres[j, 1], centres[j, 2]
            for c in range(w):
                e0 = x0[c] - c0
                e1 = x1[c] - c1
                e2 = x2[c] - c2
                best_e[c] = min(best_e[c], e0 * e0 + e1 * e1 + e2 * e2)
        for c in range(w):
            d_abs[r, c] = np.sqrt(max(best_e[c], np.float32(0.0)))


def far_from_every_cluster(
    feat: np.ndarray,
    light: np.ndarray,
    centres: np.ndarray,
    inv_cov: np.ndarray,
    d_abs: np.ndarray,
    min_abs: float,
    min_norm: float,
) -> np.ndarray:
    """``(h, w)`` uint8 0/1: ``(d_norm > min_norm) & (d_abs > min_abs)`` for the ``d_norm``
    of :func:`nearest_cluster_distances` (the same float32 values and float32 comparisons),
    from the outputs ``d_abs`` and ``light`` of :func:`nearest_centre_distances`.

    Why: the Mahalanobis distance is most of the distance maps' arithmetic, and the decision
    needs it only where the Euclidean distance is already beyond ``min_abs`` (the garment,
    a fraction of the image). Those pixels of each row are gathered into buffers first, so
    the per-cluster loops stay SIMD code over the gathered ones only."""
    h, w = feat.shape[:2]
    out = np.empty((h, w), dtype=np.uint8)
    _far(
        np.ascontiguousarray(feat, dtype=np.float32),
        np.ascontiguousarray(light, dtype=np.float32),
        np.ascontiguousarray(centres, dtype=np.float32),
        np.ascontiguousarray(inv_cov, dtype=np.float32),
        np.ascontiguousarray(d_abs, dtype=np.float32),
        np.float32(min_abs),
        np.float32(min_norm),
        out,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _far(
    feat: np.ndarray,
    light: np.ndarray,
    centres: np.ndarray,
    inv_cov: np.ndarray,
    d_abs: np.ndarray,
    min_abs: np.float32,
    min_norm: np.float32,
    out: np.ndarray,
) -> None:
    h, w = out.shape
    k = centres.shape[0]
    cols = np.empty(w, dtype=np.int64)
    x0 = np.empty(w, dtype=np.float32)
    x1 = np.empty(w, dtype=np.float32)
    x2 = np.empty(w, dtype=np.float32)
    best_m = np.empty(w, dtype=np.float32)
    inf = np.float32(np.inf)
    out[:, :] = 0
    for r in range(h):
        n = 0
        for c in range(w):
            if d_abs[r, c] > min_abs:
                cols[n] = c
                x0[n] = light[r, c]
                x1[n] = feat[r, c, 1]
                x2[n] = feat[r, c, 2]
                best_m[n] = inf
                n += 1
        if n == 0:
            continue
        for j in range(k):
            c0, c1, c2 = centres[j, 0], centres[j, 1], centres[j, 2]
            a = inv_cov[j]
            for i in range(n):
                m = _quad_form(a, x0[i] - c0, x1[i] - c1, x2[i] - c2)
                best_m[i] = min(best_m[i], m)
        for i in range(n):
            if np.sqrt(max(best_m[i], np.float32(0.0))) > min_norm:
                out[r, cols[i]] = 1
