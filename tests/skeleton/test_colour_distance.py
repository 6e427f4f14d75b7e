"""The compiled background-cluster distances equal a plain numpy evaluation of the model."""

from __future__ import annotations

import numpy as np

from skeleton.colour_distance import (
    cluster_inverse_covariances,
    far_from_every_cluster,
    grid_nearest_counts,
    grid_sq_mahalanobis,
    lightness_field_design,
    nearest_centre_distances,
    nearest_cluster_distances,
    normalised_coords,
)


def _model(rng: np.random.Generator, k: int) -> tuple[np.ndarray, ...]:
    feat = (rng.random((23, 31, 3)) * 80 - 20).astype(np.float32)
    coef = rng.normal(0, 5, 6).astype(np.float32)
    centres = (rng.random((k, 3)) * 60).astype(np.float32)
    a = rng.normal(size=(k, 3, 3))
    inv_cov = (np.matmul(a, a.transpose(0, 2, 1)) + 0.1 * np.eye(3)).astype(np.float32)
    return feat, coef, centres, inv_cov


def _corrected(feat: np.ndarray, coef: np.ndarray, limit: float) -> np.ndarray:
    h, w = feat.shape[:2]
    xn, yn = normalised_coords(np.arange(h * w), h, w)
    field = np.clip(lightness_field_design(xn, yn) @ coef.astype(np.float64), -limit, limit)
    x = feat.reshape(-1, 3).astype(np.float64)
    x[:, 0] -= field
    return x


def test_nearest_distances_match_numpy_reference() -> None:
    rng = np.random.default_rng(3)
    feat, coef, centres, inv_cov = _model(rng, 4)
    limit = 6.0
    x = _corrected(feat, coef, limit)
    dev = x[None] - centres.astype(np.float64)[:, None]  # (k, n, 3)
    e2 = (dev**2).sum(axis=2)
    m2 = (np.matmul(dev, inv_cov.astype(np.float64)) * dev).sum(axis=2)
    d_norm, d_abs = nearest_cluster_distances(feat, coef, limit, centres, inv_cov)
    h, w = feat.shape[:2]
    np.testing.assert_allclose(d_abs, np.sqrt(e2.min(axis=0)).reshape(h, w), rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(d_norm, np.sqrt(m2.min(axis=0)).reshape(h, w), rtol=1e-4, atol=1e-3)


def test_the_field_is_clipped_and_changes_only_lightness() -> None:
    rng = np.random.default_rng(4)
    feat, _, centres, inv_cov = _model(rng, 1)
    huge = np.array([100.0, 0, 0, 0, 0, 0], np.float32)  # a constant field far over the limit
    _, d_clipped = nearest_cluster_distances(feat, huge, 2.0, centres, inv_cov)
    shifted = feat.copy()
    shifted[..., 0] -= 2.0
    no_field = np.zeros(6, np.float32)
    _, d_shifted = nearest_cluster_distances(shifted, no_field, 2.0, centres, inv_cov)
    np.testing.assert_allclose(d_clipped, d_shifted, rtol=1e-5, atol=1e-4)


def test_grid_distances_are_the_per_cluster_values_on_the_grid() -> None:
    rng = np.random.default_rng(5)
    feat, coef, centres, inv_cov = _model(rng, 3)
    rows, cols = range(5, 18, 2), range(7, 24, 3)
    out = grid_sq_mahalanobis(feat, coef, 4.0, centres, inv_cov, rows, cols)
    assert out.shape == (3, len(rows), len(cols))
    h, w = feat.shape[:2]
    x = _corrected(feat, coef, 4.0).reshape(h, w, 3)
    for q in range(3):
        for i, r in enumerate(rows):
            for j, c in enumerate(cols):
                e = x[r, c] - centres[q]
                assert abs(out[q, i, j] - e @ inv_cov[q] @ e) <= 1e-3 * (1 + abs(out[q, i, j]))


def test_grid_counts_are_the_bincount_of_the_nearest_cluster_within_the_limit() -> None:
    rng = np.random.default_rng(6)
    for k in (1, 3, 5):
        feat, coef, centres, inv_cov = _model(rng, k)
        inv_cov *= np.float32(0.02)  # some pixels within the limit, some beyond
        rows, cols = range(2, 21, 2), range(1, 30, 2)
        d = grid_sq_mahalanobis(feat, coef, 4.0, centres, inv_cov, rows, cols)
        for max_sq in (4.0, 16.0, 81.0):
            close = d.min(axis=0) <= max_sq
            expected = np.bincount(d.argmin(axis=0)[close], minlength=k)
            counts = grid_nearest_counts(feat, coef, 4.0, centres, inv_cov, rows, cols, max_sq)
            np.testing.assert_array_equal(counts, expected)


def test_cluster_inverse_covariances_match_numpy() -> None:
    rng = np.random.default_rng(7)
    floor = np.diag([9.0, 2.25, 2.25])
    for k in (1, 2, 6):
        m = 300
        x = (rng.random((m, 3)) * 50).astype(np.float32)
        labels = np.arange(m) % k
        field = rng.normal(0, 3, m).astype(np.float32)
        xc = x.astype(np.float64)
        xc[:, 0] -= field
        expected = []
        for q in range(k):
            dev = xc[labels == q] - xc[labels == q].mean(axis=0)
            expected.append(np.linalg.inv(dev.T @ dev / len(dev) + floor))
        out = cluster_inverse_covariances(x, labels, k, field, floor)
        np.testing.assert_allclose(out, np.array(expected), rtol=1e-10, atol=1e-14)


def test_centre_distances_and_the_far_mask_equal_the_full_maps() -> None:
    rng = np.random.default_rng(8)
    for k in (1, 4, 6):
        feat, coef, centres, inv_cov = _model(rng, k)
        inv_cov *= np.float32(0.05)
        d_norm, d_abs = nearest_cluster_distances(feat, coef, 5.0, centres, inv_cov)
        d_abs2, light = nearest_centre_distances(feat, coef, 5.0, centres)
        np.testing.assert_array_equal(d_abs2, d_abs)
        h, w = feat.shape[:2]
        expected_light = _corrected(feat, coef, 5.0)[:, 0].reshape(h, w)
        np.testing.assert_allclose(light, expected_light, rtol=1e-5, atol=1e-4)
        for min_abs in (0.0, float(np.median(d_abs)), 1e9):
            for min_norm in (0.5, 4.0):
                expected = ((d_norm > min_norm) & (d_abs > min_abs)).astype(np.uint8)
                far = far_from_every_cluster(
                    feat, light, centres, inv_cov, d_abs2, min_abs, min_norm
                )
                np.testing.assert_array_equal(far, expected)
