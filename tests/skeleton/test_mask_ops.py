"""The compiled mask operations equal the OpenCV calls they replace."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.mask_ops import (
    cc_stats8,
    component_stats,
    drop_open_gaps,
    drop_open_regions,
    fill_holes,
    largest_component,
    pick_component,
    settle_coverage,
)
from skeleton.synthetic import generate_garment


def _flood_fill_holes(u8: np.ndarray) -> np.ndarray:
    """The reference: flood the background from a padded corner (4-connected)."""
    h, w = u8.shape
    padded = np.zeros((h + 2, w + 2), np.uint8)
    padded[1:-1, 1:-1] = u8 != 0
    cv2.floodFill(padded, np.zeros((h + 4, w + 4), np.uint8), (0, 0), 2)
    return (padded[1:-1, 1:-1] != 2).astype(np.uint8)


def _random_masks(seed: int, count: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    masks = []
    for i in range(count):
        h, w = (int(v) for v in rng.integers(1, 60, 2))
        m = (rng.random((h, w)) < rng.uniform(0.2, 0.8)).astype(np.uint8)
        if i % 3 == 0:  # blobs with holes rather than speckle
            m = cv2.dilate(m, np.ones((3, 3), np.uint8))
        masks.append(m)
    masks += [np.zeros((5, 7), np.uint8), np.ones((6, 4), np.uint8), np.ones((1, 1), np.uint8)]
    return masks


def test_fill_holes_equals_the_flood_fill_on_random_masks() -> None:
    for m in _random_masks(1, 400):
        out = fill_holes(m)
        assert out.dtype == np.uint8
        np.testing.assert_array_equal(out, _flood_fill_holes(m))


def test_fill_holes_fills_a_ring_and_keeps_a_notch_open() -> None:
    m = np.zeros((9, 9), np.uint8)
    m[2:7, 2:7] = 1
    m[4, 4] = 0  # a hole
    m[4, 6] = 0  # a notch reaching the outside
    out = fill_holes(m.astype(bool))
    assert out[4, 4] == 1 and out[4, 6] == 0
    assert int(out.sum()) == int(m.sum()) + 1


def test_fill_holes_on_garment_masks_with_diagonal_gaps() -> None:
    """A hole joined to the outside only diagonally is still a hole (4-connectivity)."""
    m = np.ones((5, 5), np.uint8)
    m[0, 0] = m[1, 1] = 0  # (1, 1) meets the outside (0, 0) at a corner only
    out = fill_holes(m)
    assert out[1, 1] == 1 and out[0, 0] == 0
    np.testing.assert_array_equal(out, _flood_fill_holes(m))
    for seed in range(6):
        gm = generate_garment(list(GarmentClass)[seed % 5], np.random.default_rng(seed))
        mask = cv2.resize(gm.mask.astype(np.uint8), (160, 120), interpolation=cv2.INTER_NEAREST)
        np.testing.assert_array_equal(fill_holes(mask), _flood_fill_holes(mask))


@pytest.mark.parametrize("seed", [2, 3])
def test_cc_stats8_equals_opencv_connected_components_with_stats(seed: int) -> None:
    for m in _random_masks(seed, 300):
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(m, connectivity=8)
        n2, labels2, stats2, centroids2 = cc_stats8(m)
        assert n2 == n
        np.testing.assert_array_equal(labels2, labels)
        np.testing.assert_array_equal(stats2, stats)
        np.testing.assert_array_equal(centroids2, centroids)  # NaN where a label is empty


def test_largest_component_is_the_largest_opencv_component_the_first_of_equal_areas() -> None:
    for m in _random_masks(4, 300):
        n, labels = cv2.connectedComponents(m, connectivity=8)
        if n <= 2:
            expected = m != 0
        else:
            areas = np.bincount(labels.ravel(), minlength=n)
            expected = labels == 1 + int(np.argmax(areas[1:]))
        out = largest_component(m)
        assert out.dtype == np.bool_
        np.testing.assert_array_equal(out, expected)
    two_equal = np.zeros((3, 7), np.uint8)
    two_equal[1, 1:3] = two_equal[1, 4:6] = 1
    assert largest_component(two_equal)[1].tolist() == [0, 1, 1, 0, 0, 0, 0]


def test_component_stats_of_a_given_label_image() -> None:
    labels = np.array([[0, 1, 1], [2, 1, 0], [2, 2, 0]], np.int32)
    stats, centroids = component_stats(labels, 3)
    np.testing.assert_array_equal(stats[1], [1, 0, 2, 2, 3])
    np.testing.assert_array_equal(stats[2], [0, 1, 2, 2, 3])
    np.testing.assert_allclose(centroids[2], [1 / 3, 5 / 3])


def _reference_pick(u8: np.ndarray) -> tuple[np.ndarray, int]:
    """The reference: the same scoring in numpy on OpenCV's component statistics."""
    h, w = u8.shape
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(u8, connectivity=8)
    if n <= 1:
        return np.zeros_like(u8), 0
    st = stats[1:].astype(np.float64)
    x, y, cw, ch, area = st[:, 0], st[:, 1], st[:, 2], st[:, 3], st[:, 4]
    off = np.hypot(centroids[1:, 0] - w / 2, centroids[1:, 1] - h / 2) / np.hypot(w, h)
    sides_all = (x == 0).astype(int) + (y == 0) + (x + cw == w) + (y + ch == h)
    score = area * (1.0 - off) * np.where(sides_all >= 3, 0.6, 1.0)
    i = int(np.argmax(score))
    return (labels == i + 1).astype(np.uint8), int(sides_all[i])


def test_pick_component_equals_the_numpy_scoring() -> None:
    for m in _random_masks(4, 300):
        comp, sides = pick_component(m)
        ref, ref_sides = _reference_pick(m)
        np.testing.assert_array_equal(comp, ref)
        assert sides == ref_sides


def test_pick_component_prefers_a_central_blob_to_a_border_strip() -> None:
    m = np.zeros((40, 60), np.uint8)
    m[:, :6] = 1  # a strip along three sides' worth of border
    m[0, :] = m[-1, :] = 1
    m[12:28, 22:44] = 1  # as large, central
    comp, sides = pick_component(m)
    assert comp[20, 30] == 1 and comp[0, 0] == 0 and sides == 0


def test_drop_open_regions_drops_large_four_connected_regions_only() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        h, w = (int(v) for v in rng.integers(2, 40, 2))
        comp = (rng.random((h, w)) < 0.7).astype(np.uint8)
        cand = comp & (rng.random((h, w)) < 0.5).astype(np.uint8)
        min_px = int(rng.integers(1, 8))
        n, labels = cv2.connectedComponents(cand, connectivity=4)
        big = np.bincount(labels.ravel(), minlength=n) >= min_px
        big[0] = False
        expected = comp.copy()
        expected[big[labels]] = 0
        out, dropped = drop_open_regions(comp, cand, min_px)
        assert dropped == bool(big.any())
        np.testing.assert_array_equal(out, expected)


def test_settle_coverage_equals_the_array_operations() -> None:
    rng = np.random.default_rng(6)
    for _ in range(100):
        h, w = (int(v) for v in rng.integers(2, 40, 2))
        coverage = rng.integers(0, 256, (h, w)).astype(np.uint8)
        kept = rng.random((h, w)) < 0.5
        filled = kept | (rng.random((h, w)) < 0.2)
        cov = coverage.copy()
        cov[filled & ~kept] = 255
        cov[(coverage >= 128) & ~filled] = 0
        out, strict = settle_coverage(coverage, kept, filled, 230)
        np.testing.assert_array_equal(out, cov)
        np.testing.assert_array_equal(strict, _flood_fill_holes((cov >= 230).astype(np.uint8)) > 0)
        assert strict.dtype == np.bool_


def test_cross_rings_equal_opencv_with_replicated_border() -> None:
    from skeleton.segmentation import _cross_rings

    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    for m in _random_masks(7, 200):
        inner, outer, cov = _cross_rings(m)
        np.testing.assert_array_equal(inner, cv2.erode(m, cross, borderType=cv2.BORDER_REPLICATE))
        dilated = cv2.dilate(m, cross, borderType=cv2.BORDER_REPLICATE)
        np.testing.assert_array_equal(outer, 1 - dilated)
        np.testing.assert_array_equal(cov, m * np.uint8(255))


def test_drop_open_gaps_drops_only_added_surface_reaching_the_outside() -> None:
    rng = np.random.default_rng(8)
    for _ in range(200):
        h, w = (int(v) for v in rng.integers(2, 40, 2))
        raw = cv2.dilate((rng.random((h, w)) < 0.3).astype(np.uint8), np.ones((2, 2), np.uint8))
        comp = raw | (rng.random((h, w)) < 0.4).astype(np.uint8)
        min_px = int(rng.integers(1, 8))
        cand = comp & (1 - raw) & (1 - _flood_fill_holes(raw))
        expected, expected_dropped = drop_open_regions(comp, cand, min_px)
        out, dropped = drop_open_gaps(comp, raw, min_px)
        assert dropped == expected_dropped
        np.testing.assert_array_equal(out, expected)
    ring = np.zeros((7, 7), np.uint8)
    ring[1:6, 1:6] = 1
    ring[3, 3] = 0  # a hole of raw, filled in comp: stays filled
    filled = ring.copy()
    filled[3, 3] = 1
    out, dropped = drop_open_gaps(filled, ring, 1)
    assert not dropped and out[3, 3] == 1
