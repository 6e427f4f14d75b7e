"""Which way is up: the garment frame's sign from a cue of the garment's class.

Why: :func:`skeleton.garment_frame.estimate_frame` points up towards image -y, which is right
for a garment rotated less than 90 deg and wrong for one lying upside down. The parts of a
class have an order along the axis that says which end is up, when it is clear:

* tops: the neckline dips into the outline at the top of the axis, the hem does not (else:
  the sleeves' junction lies above the centroid);
* trousers and shorts: the legs split below the waist, i.e. the crotch junction lies above the
  bottom of the leg gap (the gap is measured on the strict mask, checked on the loose one);
* skirts: the waist is narrower than the hem.

A garment may lie at any angle, so each cue is compared both ways up with a small margin;
only a cue that is the same both ways (a pencil skirt, legs whose gap shows at neither end)
leaves the frame pointing to image -y.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from skeleton.class_inference import (
    SHORTS_MIN_GAP,
    TOP_MIN_NECK_DIP,
    TOP_NECKLINE_DIP,
    leg_gap_from_uv,
    neck_dip_from_uv,
    outline_uv,
    shape_features_from_uv,
)
from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D, mask_points
from skeleton.leg_parts import GapProbe, photo_inseam
from skeleton.top_parts import top_chest_xy

#: A skirt is turned when its top is this much wider than its bottom (and the other way
#: round narrower): nearly symmetric, as a garment may lie at any angle; a pencil skirt,
#: equally wide at both ends, keeps the image's up.
SKIRT_FLIP_RATIO = 1.03
#: Trousers and shorts are turned when the other end shows a leg gap (at least the class
#: rule's ``SHORTS_MIN_GAP`` of the height: a waistband's notch on real shorts reaches 0.08)
#: this much longer than this end's, and this end shows none; or, when both ends show one
#: (the centroid of long legs lies in their gap, and the gap is measured from its top),
#: ``LEGS_CLEAR_MARGIN`` longer.
LEGS_FLIP_MARGIN = 0.03
LEGS_CLEAR_MARGIN = 0.15
#: When the masks show the legs' gap at neither end, the photo's view decides: a gap at least
#: this long [size] at one end only makes that end the legs' end.
PHOTO_MIN_INSEAM = 0.05
#: A top lies with its neck where the outline dips more at the top of the axis, when the two
#: ends' dips differ by this share of the height (generated necklines dip 0.02-0.16, hems at
#: most 0.01) and the dip is a neckline by the class rule: ``TOP_NECKLINE_DIP`` to turn the
#: garment over (a real shirt's curved hem dips up to 0.05), ``TOP_MIN_NECK_DIP`` to keep it ...
TOP_DIP_MARGIN = 0.015
#: ... else it is turned when the sleeves' junction lies this far [size] below the centroid.
TOP_CHEST_LOW = 0.15


def orient_frame(
    g: nx.MultiGraph,
    mask: np.ndarray,
    frame: Frame2D,
    cls: GarmentClass,
    *,
    strict_mask: np.ndarray | None = None,
    boundary: np.ndarray | None = None,
    strict_boundary: np.ndarray | None = None,
    gap_probe: GapProbe | None = None,
) -> Frame2D:
    """Flip the up sign when the class cue clearly says the garment lies upside down.

    ``boundary`` / ``strict_boundary``: :func:`boundary_points` of the masks, if known.
    ``gap_probe``: the photo's view of the legs' gap (trousers and shorts; see
    :func:`skeleton.leg_parts.photo_inseam`), asked unless the masks show the gap at the
    bottom end alone.
    """
    flipped = frame.flipped()
    if cls in (GarmentClass.SKIRT,):
        return flipped if skirt_way_from_outline(mask, frame, boundary) < 0 else frame
    if cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS):
        m, mb = (mask, boundary) if strict_mask is None else (strict_mask, strict_boundary)
        uv = outline_uv(m, frame, mb)
        up_gap, down_gap = leg_gap_from_uv(m, frame, uv), leg_gap_from_uv(m, flipped, -uv)
        gap_there = down_gap >= SHORTS_MIN_GAP and down_gap > up_gap + LEGS_FLIP_MARGIN
        if not (gap_there and (up_gap < SHORTS_MIN_GAP or down_gap > up_gap + LEGS_CLEAR_MARGIN)):
            if gap_probe is None or (up_gap >= SHORTS_MIN_GAP and down_gap < SHORTS_MIN_GAP):
                return frame
            return _legs_end_from_photo(mask, m, frame, gap_probe)
        if strict_mask is None:
            return flipped
        # The strict mask keeps a narrow leg gap open, but shading can notch it too (a fold
        # down a white waistband): then the ray from the centroid leaves it early and the
        # waist looks like a gap. The loose mask has no such notch; it must not show the
        # legs' gap the other way round.
        uv = outline_uv(mask, frame, boundary)
        loose_up, loose_down = leg_gap_from_uv(mask, frame, uv), leg_gap_from_uv(mask, flipped, -uv)
        return frame if loose_up > loose_down + LEGS_FLIP_MARGIN else flipped
    # Tops: the neckline dips into the outline, the hem does not.
    return _top_way_up(g, mask, frame, boundary)


def skirt_way_from_outline(mask: np.ndarray, frame: Frame2D, boundary: np.ndarray | None) -> int:
    """A skirt's way up by its outline: -1 when its top end is :data:`SKIRT_FLIP_RATIO`
    wider than its bottom and the bottom as much narrower (lying upside down: the waist is
    narrower than the hem), +1 when the other way round, 0 when the outline cannot say (a
    straight skirt, equally wide at both ends; the photo's waistband may,
    :mod:`skeleton.waistband`)."""
    uv = outline_uv(mask, frame, boundary)
    f_up = shape_features_from_uv(mask, frame, uv)
    f_down = shape_features_from_uv(mask, frame.flipped(), -uv)
    if f_up.width_ratio > SKIRT_FLIP_RATIO and f_down.width_ratio < 1.0 / SKIRT_FLIP_RATIO:
        return -1
    if f_down.width_ratio > SKIRT_FLIP_RATIO and f_up.width_ratio < 1.0 / SKIRT_FLIP_RATIO:
        return 1
    return 0


def _legs_end_from_photo(
    mask: np.ndarray, strict: np.ndarray, frame: Frame2D, gap_probe: GapProbe
) -> Frame2D:
    """``frame`` or its flip: turned over when the photo shows the legs' gap (at least
    :data:`PHOTO_MIN_INSEAM` long) at the top end only. Why "only": on real photos the probe
    reads a waistband's folds and a fly as a gap, up to 0.9 size; on generated garments it
    never saw a gap at the waist."""
    flipped = frame.flipped()
    uv_all = frame.uv(mask_points(mask))
    here = photo_inseam(frame, strict, uv_all, gap_probe)
    there = photo_inseam(flipped, strict, -uv_all, gap_probe)
    if here is None and there is not None and there >= PHOTO_MIN_INSEAM:
        return flipped
    return frame


def top_shallow_neckline_below(
    mask: np.ndarray, frame: Frame2D, boundary: np.ndarray | None
) -> bool:
    """Whether the bottom end of ``frame``'s axis dips like a shallow neckline: at least
    ``TOP_MIN_NECK_DIP`` of the height, :data:`TOP_DIP_MARGIN` more than the top end, but
    less than the ``TOP_NECKLINE_DIP`` that turns a top over on its own.

    Why: a real shirt's curved hem dips up to 0.05, so a dip that shallow does not turn a
    top by itself (:func:`_top_way_up` keeps the image's up); but a generated long sleeve
    lying upside down, its neckline partly filled by the segmentation of a patterned cloth,
    shows just such a dip at its bottom end (0.037-0.045 on 4 of the 7 upside-down tops of
    the tuning roots), and the whole outline's fit then says the same. The caller lets the
    fit decide at a lower margin then (two weak cues agreeing)."""
    uv = outline_uv(mask, frame, boundary)
    dip_here = neck_dip_from_uv(mask, frame, uv)
    dip_there = neck_dip_from_uv(mask, frame.flipped(), -uv)
    shallow = TOP_MIN_NECK_DIP <= dip_there < TOP_NECKLINE_DIP
    return shallow and dip_there > dip_here + TOP_DIP_MARGIN


def _top_way_up(
    g: nx.MultiGraph, mask: np.ndarray, frame: Frame2D, boundary: np.ndarray | None
) -> Frame2D:
    """``frame`` or its flip, for a top (rule in :func:`orient_frame`)."""
    flipped = frame.flipped()
    uv = outline_uv(mask, frame, boundary)
    dip_here, dip_there = neck_dip_from_uv(mask, frame, uv), neck_dip_from_uv(mask, flipped, -uv)
    if dip_there >= TOP_NECKLINE_DIP and dip_there > dip_here + TOP_DIP_MARGIN:
        return flipped
    if dip_here >= TOP_MIN_NECK_DIP and dip_here > dip_there + TOP_DIP_MARGIN:
        return frame
    # No neckline either way (a V-neck the mask filled): the sleeves' junction lies above
    # the centroid.
    chest_xy = top_chest_xy(g, frame)
    if chest_xy is not None and frame.uv(chest_xy)[1] < -TOP_CHEST_LOW:
        return flipped
    return frame
