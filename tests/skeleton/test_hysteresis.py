"""The compiled hysteresis threshold equals the OpenCV pipeline it replaces."""

from __future__ import annotations

import cv2
import numpy as np

from skeleton.hysteresis import hysteresis_mask, otsu_doubled

_CROSS3 = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


def _reference_otsu(d: np.ndarray) -> float:
    v = np.clip(d * 2.0, 0, 255).astype(np.uint8)
    t, _ = cv2.threshold(v, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return float(t)


def _reference_mask(
    d_norm: np.ndarray, d_abs: np.ndarray, spread: float, t_low: float, t_high: float | None
) -> np.ndarray:
    weak = ((d_norm > spread) & (d_abs > t_low)).astype(np.uint8)
    weak = cv2.morphologyEx(weak, cv2.MORPH_OPEN, _CROSS3)
    if t_high is None:
        return weak
    n, labels = cv2.connectedComponents(weak, connectivity=8)
    has_strong = np.zeros(n, dtype=bool)
    has_strong[labels[(d_abs > t_high) & (weak > 0)]] = True
    has_strong[0] = False
    return has_strong[labels].astype(np.uint8)


def test_otsu_equals_opencv_on_random_distance_maps() -> None:
    rng = np.random.default_rng(0)
    for i in range(300):
        h, w = (int(v) for v in rng.integers(1, 50, 2))
        d = rng.gamma(2.0, rng.uniform(1, 40), (h, w)).astype(np.float32)
        if i % 10 == 0:
            d[:] = 7.0  # one grey level
        assert otsu_doubled(d) == _reference_otsu(d)


def test_hysteresis_equals_opening_and_labelling() -> None:
    rng = np.random.default_rng(1)
    for i in range(300):
        h, w = (int(v) for v in rng.integers(1, 50, 2))
        d_norm = (rng.random((h, w)) * 8).astype(np.float32)
        noise = (rng.random((h, w)) * 40).astype(np.float32)
        d_abs = cv2.GaussianBlur(noise, (0, 0), 1.5)
        t_low = float(rng.uniform(8, 20))
        t_high = None if i % 4 == 0 else t_low + float(rng.uniform(0, 8))
        expected = _reference_mask(d_norm, d_abs, 4.0, t_low, t_high)
        np.testing.assert_array_equal(hysteresis_mask(d_norm, d_abs, 4.0, t_low, t_high), expected)


def test_a_weak_region_without_a_strong_pixel_is_dropped() -> None:
    d_abs = np.zeros((12, 20), np.float32)
    d_abs[2:8, 2:8] = 12.0  # weak only
    d_abs[2:8, 11:18] = 12.0
    d_abs[4, 14] = 30.0  # one strong pixel
    d_norm = np.full(d_abs.shape, 9.0, np.float32)
    out = hysteresis_mask(d_norm, d_abs, 4.0, 10.0, 20.0)
    assert not out[2:8, 2:8].any()
    assert out[3:7, 12:17].all()  # (the opening rounds the corners)
