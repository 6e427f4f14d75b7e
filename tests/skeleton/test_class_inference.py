"""The class rule: legs, skirts and tops told apart by their shape (skeleton.class_inference)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.class_inference import (
    LONG_SLEEVE_MIN_REACH,
    gap_cover,
    leg_gap_fraction,
    shape_features,
    silhouette,
    top_class,
)
from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import estimate_frame
from skeleton.pipeline import extract_skeleton
from skeleton.synthetic import generate_garment


@pytest.mark.parametrize("cls", list(GarmentClass))
def test_class_is_inferred_from_shape_and_skeleton(cls: GarmentClass) -> None:
    n = 15
    right = 0
    for seed in range(2000, 2000 + n):
        gm = generate_garment(cls, np.random.default_rng(seed))
        right += extract_skeleton(gm.image_rgb, mask=gm.mask).garment_class is cls
    assert right >= n - 1


def _polygon_mask(points: list[tuple[int, int]], shape: tuple[int, int] = (240, 240)) -> np.ndarray:
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.array(points, np.int32)], 1)
    return mask.astype(bool)


def test_a_skirt_tapers_to_its_waist_and_a_tee_widens_at_its_sleeves() -> None:
    skirt = _polygon_mask([(90, 40), (150, 40), (190, 200), (50, 200)])
    # A T shape: body 60 px wide from y=80 down, sleeves 160 px wide from y=40 to 80.
    tee = _polygon_mask(
        [(40, 40), (200, 40), (200, 80), (150, 80), (150, 200), (90, 200), (90, 80), (40, 80)]
    )
    s_skirt = silhouette(skirt, estimate_frame(skirt))
    s_tee = silhouette(tee, estimate_frame(tee))
    assert s_skirt.shoulder_rise < 0.05
    assert s_tee.shoulder_rise > 0.4


def test_the_aspect_is_height_over_width_in_the_garment_frame() -> None:
    tall = _polygon_mask([(80, 20), (160, 20), (160, 220), (80, 220)])
    assert silhouette(tall, estimate_frame(tall)).aspect == pytest.approx(200 / 80, rel=0.05)


def test_a_far_sleeve_end_beside_the_body_is_a_hem_corner_of_a_short_sleeved_top() -> None:
    far = LONG_SLEEVE_MIN_REACH + 0.2
    assert top_class(far, protrusion=0.4) is GarmentClass.LONG_SLEEVE_TOP
    assert top_class(far, protrusion=0.02) is GarmentClass.SHORT_SLEEVE_TOP
    assert top_class(LONG_SLEEVE_MIN_REACH - 0.2, protrusion=0.4) is GarmentClass.SHORT_SLEEVE_TOP


def test_a_hole_in_the_strict_mask_is_covered_where_a_leg_gap_is_open() -> None:
    legs = _polygon_mask(
        [(60, 20), (180, 20), (180, 220), (130, 220), (120, 110), (110, 220), (60, 220)]
    )
    skirt = _polygon_mask([(90, 20), (150, 20), (190, 220), (50, 220)])
    holed = skirt.copy()
    holed[100 : 220 - 8, 115:125] = False  # a slit-like hole down the middle, closed at the hem
    f_legs, f_skirt = estimate_frame(legs), estimate_frame(skirt)
    assert gap_cover(legs, legs, f_legs, 80.0) < 0.1
    assert gap_cover(holed, skirt, f_skirt, 80.0) > 0.95


@pytest.mark.parametrize("cls", [GarmentClass.TROUSERS, GarmentClass.SHORTS, GarmentClass.SKIRT])
def test_leg_gap_fraction_is_the_gap_of_the_shape_features(cls: GarmentClass) -> None:
    for seed in range(3):
        gm = generate_garment(cls, np.random.default_rng(seed))
        frame = estimate_frame(gm.mask)
        for f in (frame, frame.flipped()):
            assert leg_gap_fraction(gm.mask, f) == shape_features(gm.mask, f).gap


def test_a_neckline_is_a_wide_scoop_and_the_gap_between_legs_a_slit() -> None:
    from skeleton.class_inference import CROTCH_MAX_NOTCH_ASPECT, notch_aspect, outline_uv

    # A body with a 60 px wide, 20 px deep neckline, and a pair of shorts upside down (the
    # legs up) with a 6 px wide, 50 px deep slit between them.
    tee = _polygon_mask(
        [(60, 60), (90, 60), (120, 80), (150, 60), (180, 60), (180, 200), (60, 200)]
    )
    shorts_up = _polygon_mask(
        [(60, 40), (117, 40), (120, 90), (123, 40), (180, 40), (180, 160), (60, 160)]
    )
    for mask, slit in ((tee, False), (shorts_up, True)):
        frame = estimate_frame(mask)
        aspect = notch_aspect(mask, frame, outline_uv(mask, frame, None))
        assert (aspect < CROTCH_MAX_NOTCH_ASPECT) is slit, aspect


@pytest.mark.parametrize("cls", [GarmentClass.SHORTS, GarmentClass.TROUSERS])
def test_legged_garments_lying_upside_down_are_read_as_legged(cls: GarmentClass) -> None:
    # Upside down the gap between the legs sits where a neckline would: the slit's shape
    # says it is no neckline.
    right = 0
    for seed in range(2100, 2110):
        gm = generate_garment(cls, np.random.default_rng(seed), rotation_deg=180.0)
        sk = extract_skeleton(gm.image_rgb, mask=gm.mask)
        right += sk.garment_class is cls
    assert right >= 8
