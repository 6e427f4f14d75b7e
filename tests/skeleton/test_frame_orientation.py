"""Which way is up: a class cue turns an upside-down garment round (frame_orientation)."""

from __future__ import annotations

import numpy as np

from skeleton.class_inference import leg_gap_fraction
from skeleton.frame_orientation import orient_frame, top_shallow_neckline_below
from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import estimate_frame
from skeleton.pipeline import SkeletonOptions, build_graph


def test_a_notch_down_the_waist_of_the_strict_mask_does_not_turn_trousers_upside_down() -> None:
    # Hand-made shorts-like trousers: a tall waist block over two short legs 4 px apart.
    mask = np.zeros((100, 60), bool)
    mask[5:75, 10:50] = True
    mask[75:95, 10:28] = True
    mask[75:95, 32:50] = True
    g, frame = build_graph(mask, SkeletonOptions())
    assert frame.up[1] < 0  # image up
    # Shading down the middle of a white waistband: the strict mask (pixels fully covered)
    # loses a line from the waist down to just above the centroid.
    strict = mask.copy()
    strict[5 : int(frame.origin[1]) - 2, 29:31] = False
    assert leg_gap_fraction(strict, frame.flipped()) > leg_gap_fraction(strict, frame) + 0.15
    oriented = orient_frame(g, mask, frame, GarmentClass.TROUSERS, strict_mask=strict)
    assert oriented.up @ frame.up > 0
    # The same trousers upside down are still turned round.
    flipped = orient_frame(
        g, mask[::-1], estimate_frame(mask[::-1]), GarmentClass.TROUSERS, strict_mask=mask[::-1]
    )
    assert flipped.up[1] > 0


def test_long_legged_trousers_whose_centroid_lies_in_the_gap_are_turned_the_right_way() -> None:
    # A short waist block over long legs 4 px apart: the centroid lies between the legs.
    mask = np.zeros((100, 60), bool)
    mask[5:30, 10:50] = True
    mask[30:95, 10:28] = True
    mask[30:95, 32:50] = True
    frame = estimate_frame(mask)
    assert not mask[round(frame.origin[1]), round(frame.origin[0])]
    assert leg_gap_fraction(mask, frame) > 0.5 and leg_gap_fraction(mask, frame.flipped()) == 0
    g, _ = build_graph(mask, SkeletonOptions())
    assert orient_frame(g, mask, frame, GarmentClass.TROUSERS).up[1] < 0
    upside_down = mask[::-1].copy()
    g2, frame2 = build_graph(upside_down, SkeletonOptions())
    assert frame2.up[1] < 0  # the class-agnostic frame points to image -y ...
    assert orient_frame(g2, upside_down, frame2, GarmentClass.TROUSERS).up[1] > 0  # ... turned


def _block_with_notch(depth_px: int, *, at_bottom: bool) -> np.ndarray:
    """A tall block (200 x 120 px) with a notch 20 px wide and ``depth_px`` deep in the
    middle of its bottom (or top) edge: a top's body with a neckline."""
    mask = np.zeros((220, 160), bool)
    mask[10:210, 20:140] = True
    if at_bottom:
        mask[210 - depth_px : 210, 70:90] = False
    else:
        mask[10 : 10 + depth_px, 70:90] = False
    return mask


def test_a_shallow_neckline_at_the_bottom_is_read_as_one() -> None:
    mask = _block_with_notch(7, at_bottom=True)  # dips 0.035 of the height
    frame = estimate_frame(mask)
    assert frame.up[1] < 0
    assert top_shallow_neckline_below(mask, frame, None)
    # Seen the other way up, the same dip is at the top: not below.
    assert not top_shallow_neckline_below(mask, frame.flipped(), None)


def test_a_deep_neckline_at_the_bottom_or_a_shallow_one_at_the_top_is_not_a_shallow_one_below() -> (
    None
):
    deep = _block_with_notch(16, at_bottom=True)  # 0.08: turns the top by itself
    frame = estimate_frame(deep)
    assert not top_shallow_neckline_below(deep, frame, None)
    g, _ = build_graph(deep, SkeletonOptions())
    assert orient_frame(g, deep, frame, GarmentClass.LONG_SLEEVE_TOP).up @ frame.up < 0
    on_top = _block_with_notch(7, at_bottom=False)
    assert not top_shallow_neckline_below(on_top, estimate_frame(on_top), None)
    plain = _block_with_notch(0, at_bottom=True)
    assert not top_shallow_neckline_below(plain, estimate_frame(plain), None)
