"""The compiled k-means steps equal OpenCV's k-means and numpy's farthest-point loop."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.errors import InputError
from skeleton.kmeans import (
    _compact,
    farthest_point_seeds,
    lloyd_compact,
    lloyd_from_labels,
    median_farthest_seeds,
    nearest_seed_labels,
)


def _samples(rng: np.random.Generator, n: int) -> np.ndarray:
    blobs = rng.integers(0, 3, (n, 1)) * rng.uniform(5, 40)
    return (rng.normal(size=(n, 3)) * rng.uniform(1, 30) + blobs).astype(np.float32)


@pytest.mark.parametrize("seed", range(6))
def test_lloyd_equals_opencv_kmeans_with_initial_labels(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for trial in range(60):
        n, k = int(rng.integers(20, 400)), int(rng.integers(2, 7))
        x = _samples(rng, n)
        if trial % 3 == 0:
            x = np.round(x)  # ties between samples and between distances
        labels = rng.integers(0, k, n).astype(np.int32)
        if trial % 4 == 0:
            labels[labels == k - 1] = 0  # an empty cluster to refill
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 8, 0.1)
        _, cv_labels, cv_centres = cv2.kmeans(
            x, k, labels.reshape(-1, 1).copy(), criteria, 1, cv2.KMEANS_USE_INITIAL_LABELS
        )
        centres, ours = lloyd_from_labels(x, labels, k, max_iter=8, eps=0.1)
        np.testing.assert_array_equal(ours, cv_labels.ravel())
        np.testing.assert_array_equal(centres, cv_centres)


def test_farthest_point_seeds_equal_the_numpy_loop() -> None:
    rng = np.random.default_rng(11)
    for _ in range(100):
        x = _samples(rng, int(rng.integers(5, 300)))
        first = np.median(x, axis=0).astype(np.float32)
        expected = [first]
        d2 = np.sum((x - first) ** 2, axis=1)
        for _k in range(1, 6):
            i = int(np.argmax(d2))
            if d2[i] < 4.0:
                break
            expected.append(x[i])
            d2 = np.minimum(d2, np.sum((x - x[i]) ** 2, axis=1))
        seeds = farthest_point_seeds(x, first, 6, min_sq_dist=4.0)
        np.testing.assert_array_equal(seeds, np.array(expected, dtype=np.float32))


def test_seeding_stops_when_every_sample_is_near_a_seed() -> None:
    x = np.array([[0, 0, 0], [0.5, 0, 0], [0, 1, 0], [30, 0, 0]], np.float32)
    seeds = farthest_point_seeds(x, x[0], 5, min_sq_dist=4.0)
    np.testing.assert_array_equal(seeds, x[[0, 3]])


def test_labels_out_of_range_are_refused() -> None:
    x = np.zeros((4, 3), np.float32)
    with pytest.raises(InputError, match=r"one label in 0\.\.2 per sample"):
        lloyd_from_labels(x, np.array([0, 1, 2, 3]), 3, max_iter=8, eps=0.1)


def test_median_farthest_seeds_start_at_the_numpy_median() -> None:
    rng = np.random.default_rng(21)
    for n in (1, 2, 7, 100, 321):
        x = _samples(rng, n)
        seeds = median_farthest_seeds(x, 6, min_sq_dist=4.0)
        median = np.median(x, axis=0).astype(np.float32)
        np.testing.assert_array_equal(seeds[0], median)
        np.testing.assert_array_equal(seeds, farthest_point_seeds(x, median, 6, min_sq_dist=4.0))


def test_lloyd_compact_equals_lloyd_and_a_single_seed_is_its_own_centre() -> None:
    rng = np.random.default_rng(22)
    x = _samples(rng, 200)
    seeds = x[:4].copy()
    labels = (np.arange(200) % 4).astype(np.int32)
    centres, expected = lloyd_from_labels(x, labels.copy(), 4, max_iter=8, eps=0.1)
    kept_centres, kept = lloyd_compact(x, labels.copy(), seeds, max_iter=8, eps=0.1)
    used = np.unique(expected)
    np.testing.assert_array_equal(kept_centres, centres[used])
    np.testing.assert_array_equal(kept, np.searchsorted(used, expected))
    one, zeros = lloyd_compact(x, np.zeros(200, np.int32), seeds[:1], max_iter=8, eps=0.1)
    np.testing.assert_array_equal(one, seeds[:1])
    assert not zeros.any()


def test_compact_drops_an_empty_cluster_and_renumbers() -> None:
    centres = np.arange(12, dtype=np.float32).reshape(4, 3)
    labels = np.array([0, 3, 3, 0, 1], np.int32)  # cluster 2 empty
    kept, renumbered = _compact(centres, labels, 4)
    np.testing.assert_array_equal(kept, centres[[0, 1, 3]])
    np.testing.assert_array_equal(renumbered, [0, 2, 2, 0, 1])


def test_nearest_seed_labels_equal_argmin_of_the_expanded_distances() -> None:
    rng = np.random.default_rng(23)
    for trial in range(300):
        n, k = int(rng.integers(1, 400)), int(rng.integers(1, 7))
        x = _samples(rng, n)
        if trial % 3 == 0:
            x = np.round(x)  # equal distances: the first seed wins
        c = x[rng.integers(0, n, k)]
        d2 = (x * x).sum(axis=1)[:, None] - 2.0 * (x @ c.T) + (c * c).sum(axis=1)[None, :]
        expected = np.argmin(np.maximum(d2, 0.0), axis=1)
        np.testing.assert_array_equal(nearest_seed_labels(x, c), expected)
