"""Generated skirts, trousers and shorts wear a waistband and often a stitched hem
(garment_trims, synthetic)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.garment_trims import BAND_KINDS, Trims, draw_trims, edge_heights, paint_trims
from skeleton.synthetic import SyntheticGarment, generate_garment


def test_edge_heights_of_a_square_are_its_top_and_bottom() -> None:
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    top, bottom = edge_heights(square, np.array([-0.5, 0.0, 0.5, 2.0]))
    np.testing.assert_allclose(top[:3], 1.0)
    np.testing.assert_allclose(bottom[:3], -1.0)
    assert np.isnan(top[3]) and np.isnan(bottom[3])


@pytest.mark.parametrize("cls", list(GarmentClass))
def test_only_garments_with_a_waist_draw_trims(cls: GarmentClass) -> None:
    trims = draw_trims(np.random.default_rng(0), cls)
    waisted = cls in (GarmentClass.SKIRT, GarmentClass.TROUSERS, GarmentClass.SHORTS)
    assert (trims is not None) == waisted
    if trims is not None:
        assert trims.kind in BAND_KINDS
        assert 0.025 <= trims.width_m <= 0.07


def test_the_band_follows_the_waist_and_leaves_the_middle_alone() -> None:
    rect = np.array([[-0.2, -0.3], [0.2, -0.3], [0.2, 0.3], [-0.2, 0.3]])
    xs = np.linspace(-0.25, 0.25, 101, dtype=np.float32)
    ys = np.linspace(0.35, -0.35, 141, dtype=np.float32)
    u, v = np.meshgrid(xs, ys)
    colour = np.array([100.0, 150.0, 200.0], np.float32)
    img = np.broadcast_to(colour, (*u.shape, 3)).astype(np.float32)
    trims = Trims(
        kind="shade",
        width_m=0.05,
        band_shade=0.8,
        band_colour=None,
        seam_shade=0.7,
        seam_w_m=0.004,
        top_stitch_shade=1.0,
        gather_amp=0.0,
        gather_period_m=0.02,
        loops=0,
        button=False,
        cords=False,
        hem_line_m=None,
        hem_shade=1.0,
    )
    out = paint_trims(img, u, v, trims, rect, colour, px_per_m=200.0)
    row = {round(float(y), 3): i for i, y in enumerate(ys)}
    col = 50  # u = 0
    np.testing.assert_allclose(out[row[0.28], col], colour * 0.8, rtol=1e-5)  # in the band
    np.testing.assert_allclose(out[row[0.0], col], colour)  # the middle is the cloth's
    np.testing.assert_allclose(out[row[-0.28], col], colour)  # no hem line drawn
    assert out[row[0.25], col].sum() < out[row[0.28], col].sum()  # the seam is darker


def test_extended_skirts_wear_trims_and_the_rest_of_the_scene_is_unchanged() -> None:
    def draw(**kw: object) -> SyntheticGarment:
        return generate_garment(
            GarmentClass.SKIRT,
            np.random.default_rng([5, 4, 1]),
            variety="extended",
            rotation_deg=0.0,
            pattern="plain",
            **kw,  # type: ignore[arg-type]
        )

    dressed, again, bare = draw(), draw(), draw(trims=False)
    assert dressed.trims is not None and bare.trims is None
    np.testing.assert_array_equal(dressed.image_rgb, again.image_rgb)  # one seed, one scene
    changed = (dressed.image_rgb != bare.image_rgb).any(axis=2)
    assert changed.any()
    # Only the trims' pixels change: the garment, its place and the scene are the same.
    np.testing.assert_array_equal(dressed.mask, bare.mask)
    assert changed.sum() < 0.3 * dressed.mask.sum()
    # (the anti-aliased edge and a slight blur reach a pixel or two outside the mask)
    near = cv2.dilate(dressed.mask.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    assert not changed[~near].any()
    top = generate_garment(
        GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng([5, 0, 1]), variety="extended"
    )
    assert top.trims is None
