"""The compiled 2-D Lee thinning gives exactly scikit-image's result."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from skimage.morphology import skeletonize

from skeleton.garment_classes import GarmentClass
from skeleton.lee import deletable_table, simple_table, thin_lee_compiled
from skeleton.synthetic import generate_garment
from skeleton.thinning import crop_and_downscale


def _skimage_lee(mask: np.ndarray) -> np.ndarray:
    return np.asarray(skeletonize(mask > 0, method="lee") > 0)


def test_tables_keep_isolated_and_end_pixels_and_interior_pixels() -> None:
    deletable = deletable_table()
    assert deletable[0] == 0  # an isolated pixel is an end of nothing: never deleted
    assert deletable[1 << 4] == 0  # one neighbour: an end point
    assert deletable[255] == 0  # full neighbourhood: deleting it opens a hole
    assert deletable[0b00011111] == 1  # lower edge of a blob (rows above and beside full)
    simple = simple_table()
    # Neighbours on two opposite sides only: deleting the pixel splits them.
    assert simple[(1 << 1) | (1 << 6)] == 0
    # Every deletable neighbourhood is simple.
    assert np.all(simple[deletable == 1] == 1)


def test_rectangle_thins_to_its_centre_line_like_skimage() -> None:
    mask = np.zeros((7, 9), bool)
    mask[1:6, 1:8] = True
    out = thin_lee_compiled(mask)
    np.testing.assert_array_equal(out, _skimage_lee(mask))
    assert out[3, 2:7].all() and out.sum() == 5


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    h=st.integers(3, 48),
    w=st.integers(3, 48),
    fill=st.floats(0.2, 0.95),
    smooth=st.booleans(),
)
def test_random_masks_thin_exactly_like_skimage(
    seed: int, h: int, w: int, fill: float, smooth: bool
) -> None:
    rng = np.random.default_rng(seed)
    mask = rng.random((h, w)) < fill
    if smooth:  # blobs with holes and thin necks rather than salt and pepper
        mask = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), 1.5) > 0.45
    np.testing.assert_array_equal(thin_lee_compiled(mask), _skimage_lee(mask))


@pytest.mark.parametrize("cls", list(GarmentClass), ids=lambda c: c.value)
def test_garment_masks_at_working_resolution_thin_exactly_like_skimage(
    cls: GarmentClass,
) -> None:
    for seed in range(3):
        gm = generate_garment(cls, np.random.default_rng(700 + seed))
        coverage, _, _ = crop_and_downscale(gm.mask, max_side_px=112)
        mask = coverage >= 128
        np.testing.assert_array_equal(thin_lee_compiled(mask), _skimage_lee(mask))


def test_masks_touching_the_image_border_and_empty_masks() -> None:
    edge = np.zeros((20, 20), np.uint8)
    edge[0:20, 0:6] = 1
    np.testing.assert_array_equal(thin_lee_compiled(edge), _skimage_lee(edge))
    assert not thin_lee_compiled(np.zeros((4, 5), bool)).any()
    one = np.ones((1, 1), bool)
    np.testing.assert_array_equal(thin_lee_compiled(one), _skimage_lee(one))
