"""A top's armpit line, each side measured on its own (skeleton.armpits)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.armpits import armpit_level, armpit_sides, sleeves_hang_apart
from tests.skeleton.top_masks import (
    CX,
    HANGING_SLEEVE,
    NARROWING_SLEEVE,
    TOP,
    frame_and_run,
    top_mask,
    v_of,
)


def test_chest_of_a_top_whose_sleeves_narrow_towards_the_armpits_is_on_the_armpit_line() -> None:
    mask = top_mask(NARROWING_SLEEVE)
    frame, v_top, v_bottom = frame_and_run(mask)
    v_armpits = v_of(frame, (CX, TOP + 45.0))
    v_chest = armpit_level(mask, frame, v_top, v_bottom)
    assert v_chest is not None
    # A rule on the whole width (both sleeves 30 % beyond the body) puts it 0.09 size higher.
    assert abs(v_chest - v_armpits) < 0.03


@pytest.mark.parametrize("closed_px", [0.0, 6.0, 12.0])
def test_armpit_apex_is_found_when_the_top_of_the_notch_under_a_sleeve_is_closed(
    closed_px: float,
) -> None:
    # A segmentation's closing fills the narrow top of the V between a hanging sleeve and
    # the body; the apex is extrapolated from the width of the notch that is left.
    apex = (CX + 50.0, TOP + 40.0)
    fill = [apex, (apex[0], apex[1] + closed_px), (apex[0] + closed_px * 0.92, apex[1] + closed_px)]
    mask = top_mask(HANGING_SLEEVE, fill=fill if closed_px else None)
    frame, v_top, v_bottom = frame_and_run(mask)
    v_apex = v_of(frame, (CX, apex[1]))
    left, right = armpit_sides(mask, frame, v_top, v_bottom)
    assert left is not None and right is not None
    assert abs(left - v_apex) < 0.02
    # 12 px closed is 0.08 size: the visible notch starts that much lower.
    assert abs(right - v_apex) < 0.02


def test_a_sleeve_lying_along_the_body_leaves_the_chest_to_the_other_armpit() -> None:
    along_body = [(-2.0, 0.0), (6.0, 2.0), (6.0, 100.0), (0.0, 100.0)]
    mask = top_mask(NARROWING_SLEEVE, left_sleeve=along_body)
    frame, v_top, v_bottom = frame_and_run(mask, upright=True)
    left, right = armpit_sides(mask, frame, v_top, v_bottom)
    assert left is None
    assert right is not None
    assert abs(right - v_of(frame, (CX, TOP + 45.0))) < 0.03
    assert armpit_level(mask, frame, v_top, v_bottom) == pytest.approx(right)


def test_no_armpit_when_neither_sleeve_is_spread() -> None:
    along_body = [(-2.0, 0.0), (6.0, 2.0), (6.0, 100.0), (0.0, 100.0)]
    mask = top_mask(along_body)
    frame, v_top, v_bottom = frame_and_run(mask)
    assert armpit_sides(mask, frame, v_top, v_bottom) == (None, None)
    assert armpit_level(mask, frame, v_top, v_bottom) is None


def test_sleeves_hang_apart_only_where_both_show_a_notch_beside_the_body() -> None:
    # Hanging sleeves leave a V between each sleeve and the body (rows that leave the mask
    # and re-enter it); a spread short sleeve shows no notch, nor does a skirt's trapezoid.
    hanging = top_mask(HANGING_SLEEVE)
    frame, v_top, v_bottom = frame_and_run(hanging)
    assert sleeves_hang_apart(hanging, frame, v_top, v_bottom)
    short = top_mask(NARROWING_SLEEVE)
    frame, v_top, v_bottom = frame_and_run(short)
    assert not sleeves_hang_apart(short, frame, v_top, v_bottom)
    one_side = top_mask(HANGING_SLEEVE, left_sleeve=NARROWING_SLEEVE)
    frame, v_top, v_bottom = frame_and_run(one_side, upright=True)
    assert not sleeves_hang_apart(one_side, frame, v_top, v_bottom)
    skirt = np.zeros((240, 320), np.uint8)
    trapezoid = np.array([[120, 40], [200, 40], [250, 200], [70, 200]], np.int32)
    cv2.fillPoly(skirt, [trapezoid], 1)
    frame, v_top, v_bottom = frame_and_run(skirt.astype(bool))
    assert not sleeves_hang_apart(skirt.astype(bool), frame, v_top, v_bottom)
