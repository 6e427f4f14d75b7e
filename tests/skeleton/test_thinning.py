"""Lee thinning on the garment's bounding box equals scikit-image's plain call."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage.morphology import skeletonize

from skeleton.errors import InputError
from skeleton.thinning import crop_and_downscale, downscale_mask, lowres_to_fullres, thin_lee


def _reference_masks() -> list[np.ndarray]:
    plus = np.zeros((41, 41), np.uint8)
    plus[17:24, 4:37] = 1
    plus[4:37, 17:24] = 1
    ell = np.zeros((40, 30), np.uint8)
    ell[3:36, 3:10] = 1
    ell[29:36, 3:27] = 1
    ring = np.zeros((50, 50), np.uint8)
    cv2.circle(ring, (25, 25), 18, 1, 6)
    shirt = np.zeros((90, 120), np.uint8)
    pts = np.array([[40, 10], [80, 10], [110, 30], [98, 45], [85, 35], [85, 85], [35, 85],
                    [35, 35], [22, 45], [10, 30]], np.int32)  # fmt: skip
    cv2.fillPoly(shirt, [pts], 1)
    edge = np.zeros((20, 20), np.uint8)
    edge[0:20, 0:6] = 1  # touches the image border
    return [plus, ell, ring, shirt, edge]


@pytest.mark.parametrize("mask", _reference_masks(), ids=["plus", "L", "ring", "shirt", "edge"])
def test_thin_lee_matches_skimage_lee_on_reference_shapes(mask: np.ndarray) -> None:
    expected = skeletonize(mask > 0, method="lee") > 0
    np.testing.assert_array_equal(thin_lee(mask), expected)


def test_thin_lee_of_empty_mask_is_empty() -> None:
    assert not thin_lee(np.zeros((10, 10), np.uint8)).any()


def test_thin_lee_rejects_colour_images() -> None:
    with pytest.raises(InputError, match="2-D"):
        thin_lee(np.zeros((5, 5, 3), np.uint8))


def test_downscale_keeps_longest_side_and_maps_centres_back() -> None:
    mask = np.zeros((480, 640), bool)
    mask[100:300, 200:500] = True
    small, scale = downscale_mask(mask, max_side_px=128)
    assert max(small.shape) == 128
    ys, xs = np.nonzero(small)
    full = lowres_to_fullres(np.array([[xs.min(), ys.min()], [xs.max(), ys.max()]]), scale)
    np.testing.assert_allclose(full, [[200, 100], [499, 299]], atol=3.0)


def test_crop_and_downscale_offsets_map_back_to_the_garment() -> None:
    mask = np.zeros((480, 640), bool)
    mask[100:300, 200:500] = True
    cov, scale, offset = crop_and_downscale(mask, max_side_px=100)
    small = cov >= 128
    assert max(small.shape) <= 100
    ys, xs = np.nonzero(small)
    full = lowres_to_fullres(np.array([[xs.min(), ys.min()], [xs.max(), ys.max()]]), scale, offset)
    np.testing.assert_allclose(full, [[200, 100], [499, 299]], atol=3.0)
