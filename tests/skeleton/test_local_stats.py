"""The compiled local lightness deviation equals OpenCV's box filters."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.local_stats import lightness_std, nearest_rank
from skeleton.segmentation import _DEFAULT_OPTIONS, _lab, downscale_image
from skeleton.synthetic import generate_garment


def _reference(lab: np.ndarray, l_scale: float, radius: int) -> np.ndarray:
    grey = np.ascontiguousarray(lab[..., 0]) * np.float32(l_scale)
    k = (2 * radius + 1, 2 * radius + 1)
    mean = cv2.boxFilter(grey, -1, k)
    mean_sq = cv2.boxFilter(grey * grey, -1, k)
    return np.sqrt(np.maximum(mean_sq - mean * mean, 0.0))


@pytest.mark.parametrize("radius", [1, 3, 4])
def test_lightness_std_equals_box_filters_on_random_images(radius: int) -> None:
    rng = np.random.default_rng(radius)
    for _ in range(60):
        h, w = (int(v) for v in rng.integers(radius + 1, 50, 2))
        lab = (rng.random((h, w, 3)) * 100).astype(np.float32)
        out = lightness_std(lab, 1 / 0.7, radius)
        np.testing.assert_array_equal(out, _reference(lab, 1 / 0.7, radius))


def test_lightness_std_equals_box_filters_on_garment_photos() -> None:
    for seed in range(5):
        gm = generate_garment(list(GarmentClass)[seed], np.random.default_rng(seed))
        small, _ = downscale_image(gm.image_rgb, 224)
        lab = _lab(small, _DEFAULT_OPTIONS)
        np.testing.assert_array_equal(lightness_std(lab, 1 / 0.7, 3), _reference(lab, 1 / 0.7, 3))


def test_nearest_rank_equals_partition_on_random_values() -> None:
    rng = np.random.default_rng(9)
    for trial in range(500):
        n = int(rng.integers(1, 2000))
        v = rng.gamma(2.0, 5.0, n).astype(np.float32)
        if trial % 3 == 0:
            v = np.round(v)  # ties
        if trial % 5 == 0:
            v = -v  # negative values order too
        q = float(rng.choice([0.0, 0.5, 0.95, 1.0, rng.random()]))
        mask = rng.random(n) < 0.5
        for sel, m in ((v, None), (v[mask], mask)):
            if sel.size == 0:
                assert np.isnan(nearest_rank(v, q, m))
                continue
            i = min(sel.size - 1, max(0, round(q * (sel.size - 1))))
            assert nearest_rank(v, q, m) == np.partition(sel, i)[i]
