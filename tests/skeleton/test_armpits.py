"""A top's armpit line, each side measured on its own (skeleton.armpits)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.armpits import (
    ARMPIT_MIN_BELOW_NECK_FRAC,
    TRACE_STOPPED_MARGIN,
    WEDGE_MAX_OFF_EDGE,
    armpit_level,
    armpit_sides,
    sleeves_hang_apart,
    sleeves_lie_along_body,
)
from skeleton.garment_frame import Frame2D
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


#: A long sleeve lying along the body, a 4 px gap beside it from 30 px below the shoulder
#: to the cuff (``(out, down)`` px from the body's top corner, as ``top_mask`` takes them).
ALONG_BODY_SLEEVE = [
    (-2.0, 0.0),
    (4.0, 4.0),
    (4.0, 30.0),
    (5.0, 30.0),
    (5.0, 160.0),
    (28.0, 160.0),
    (28.0, 6.0),
    (-2.0, -2.0),
]


def test_sleeves_lie_along_the_body_where_both_gaps_beside_it_show() -> None:
    # No row of the sleeve is wider than the body there (the sleeves are part of the lower
    # rows' width), so no armpit is read; the gaps beside the body run 0.8 size down.
    along = top_mask(ALONG_BODY_SLEEVE, fill=None)
    frame, v_top, v_bottom = frame_and_run(along, upright=True)
    assert armpit_sides(along, frame, v_top, v_bottom) == (None, None)
    assert not sleeves_hang_apart(along, frame, v_top, v_bottom)
    assert sleeves_lie_along_body(along, frame, v_top, v_bottom)
    # The left gap closed, as a segmentation may: one side is not enough.
    closed = [
        (CX - 56.0, TOP),
        (CX - 50.0, TOP),
        (CX - 50.0, TOP + 160.0),
        (CX - 56.0, TOP + 160.0),
    ]
    one_side = top_mask(ALONG_BODY_SLEEVE, fill=closed)
    frame, v_top, v_bottom = frame_and_run(one_side, upright=True)
    assert not sleeves_lie_along_body(one_side, frame, v_top, v_bottom)
    skirt = np.zeros((240, 320), np.uint8)
    cv2.fillPoly(skirt, [np.array([[120, 40], [200, 40], [250, 200], [70, 200]], np.int32)], 1)
    frame, v_top, v_bottom = frame_and_run(skirt.astype(bool))
    assert not sleeves_lie_along_body(skirt.astype(bool), frame, v_top, v_bottom)


def _closed_notch_top() -> tuple[np.ndarray, Frame2D, float, float, float]:
    """A top whose right notch's top 12 px (0.08 size) are closed, its frame and run, and
    the true apex's ``v``."""
    apex = (CX + 50.0, TOP + 40.0)
    fill = [apex, (apex[0], apex[1] + 12.0), (apex[0] + 11.0, apex[1] + 12.0)]
    mask = top_mask(HANGING_SLEEVE, fill=fill)
    frame, v_top, v_bottom = frame_and_run(mask, upright=True)
    return mask, frame, v_top, v_bottom, v_of(frame, (CX, apex[1]))


@pytest.mark.parametrize(
    ("photo_above", "taken"),
    [(0.05, True), (-0.05, False), (10.0, False)],
)
def test_the_photo_raises_a_notch_only_above_the_masks_reading_and_below_the_neck(
    photo_above: float, taken: bool
) -> None:
    # The probe is asked once per side with a notch, in a frame moved sideways onto the
    # notch (the body's edge is 50 px = 0.35 size from the axis), from below where the
    # mask's notch shows up to just under the neck. Its apex is the side's armpit only
    # where it lies higher than the mask's (closing hides only the notch's top).
    mask, frame, v_top, v_bottom, _ = _closed_notch_top()
    mask_sides = armpit_sides(mask, frame, v_top, v_bottom)
    asked: list[tuple[Frame2D, float, float, float]] = []

    def probe(f: Frame2D, v_low: float, v_gap: float, v_max: float) -> tuple[float, float]:
        asked.append((f, v_low, v_gap, v_max))
        side = 0 if frame.uv(f.origin)[0] < 0 else 1
        return (0.0, float(mask_sides[side]) + photo_above)

    level = armpit_level(mask, frame, v_top, v_bottom, gap_probe=probe)
    assert len(asked) == 2
    for f, v_low, v_gap, v_max in asked:
        u_notch = abs(float(frame.uv(f.origin)[0]))
        assert 0.3 < u_notch < 0.45
        assert v_low < v_gap < v_max == pytest.approx(v_top - ARMPIT_MIN_BELOW_NECK_FRAC)
    expected = [float(v) + (photo_above if taken else 0.0) for v in mask_sides]
    assert level == pytest.approx(sum(expected) / 2)


def test_a_silent_photo_leaves_the_masks_armpits() -> None:
    mask, frame, v_top, v_bottom, _ = _closed_notch_top()
    left, right = armpit_sides(mask, frame, v_top, v_bottom)
    assert left is not None and right is not None
    level = armpit_level(mask, frame, v_top, v_bottom, gap_probe=lambda *_: None)
    assert level == pytest.approx(0.5 * (left + right))


#: A short sleeve hanging steeply, its inner edge lying against the body down to 50 px below
#: the shoulder line: the wedge between them is closed on the mask (no notch shows), and
#: the sleeve's rows end at the opening's inner corner, below the true armpit.
SLEEVE_AGAINST_BODY = [(-2.0, 0.0), (35.0, 15.0), (20.0, 50.0), (0.0, 50.0)]


def _wedge_top() -> tuple[np.ndarray, Frame2D, float, float]:
    mask = top_mask(SLEEVE_AGAINST_BODY)
    frame, v_top, v_bottom = frame_and_run(mask, upright=True)
    return mask, frame, v_top, v_bottom


@pytest.mark.parametrize(
    ("off_edge", "apex_dy", "taken"),
    [
        (0.01, 25.0, True),  # the wedge's apex, on the body's edge
        (WEDGE_MAX_OFF_EDGE + 0.04, 25.0, False),  # wandered off the edge: a fold, the floor
        (0.01, None, False),  # ran on to where it was told to stop
        (0.01, 60.0, False),  # below the mask's reading
    ],
)
def test_a_short_sleeves_closed_wedge_is_read_from_the_photo_only_where_it_ends_like_an_apex(
    off_edge: float, apex_dy: float | None, taken: bool
) -> None:
    # No notch shows on the mask: the probe is asked on the body's edge (50 px = 0.35 size
    # from the axis), from just under the mask's armpit up to just under the neck.
    mask, frame, v_top, v_bottom = _wedge_top()
    mask_left, mask_right = armpit_sides(mask, frame, v_top, v_bottom)
    assert mask_left is not None and mask_right is not None
    assert mask_left < v_of(frame, (CX, TOP + 40.0))  # read at the opening's corner, low
    asked: list[tuple[Frame2D, float, float]] = []

    def probe(f: Frame2D, v_low: float, _v_gap: float, v_max: float) -> tuple[float, float]:
        asked.append((f, v_low, v_max))
        apex = (
            v_max - 0.5 * TRACE_STOPPED_MARGIN
            if apex_dy is None
            else v_of(frame, (CX, TOP + apex_dy))
        )
        return (off_edge, apex)

    level = armpit_level(mask, frame, v_top, v_bottom, gap_probe=probe, closed_wedges=True)
    assert len(asked) == 2
    for f, v_low, v_max in asked:
        assert 0.3 < abs(float(frame.uv(f.origin)[0])) < 0.4
        assert v_low < min(mask_left, mask_right) + 0.01
        assert v_max == pytest.approx(v_top - ARMPIT_MIN_BELOW_NECK_FRAC)
    if taken:
        assert level == pytest.approx(v_of(frame, (CX, TOP + 25.0)))
    else:
        assert level == pytest.approx(0.5 * (mask_left + mask_right))


def test_without_closed_wedges_a_side_with_no_notch_is_not_asked() -> None:
    mask, frame, v_top, v_bottom = _wedge_top()
    asked: list[float] = []

    def probe(_f: Frame2D, v_low: float, _v_gap: float, _v_max: float) -> tuple[float, float]:
        asked.append(v_low)
        return (0.0, v_top - 0.2)

    left, right = armpit_sides(mask, frame, v_top, v_bottom)
    assert left is not None and right is not None
    level = armpit_level(mask, frame, v_top, v_bottom, gap_probe=probe)
    assert not asked
    assert level == pytest.approx(0.5 * (left + right))
