"""Which way is up: the garment frame's sign from a cue of the garment's class.

Why: :func:`skeleton.garment_frame.estimate_frame` points up towards image -y, which is right
for a garment rotated less than 90 deg and wrong for one lying upside down. The parts of a
class have an order along the axis that says which end is up, when it is clear:

* tops: the sleeves' junction lies above the centroid;
* trousers and shorts: the legs split below the waist, i.e. the crotch junction lies above the
  bottom of the leg gap (the gap is measured on the strict mask, checked on the loose one);
* skirts: the waist is narrower than the hem.

A weak cue leaves the frame as it is.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from skeleton.class_inference import leg_gap_from_uv, outline_uv, shape_features_from_uv
from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D
from skeleton.top_parts import top_chest_xy


def orient_frame(
    g: nx.MultiGraph,
    mask: np.ndarray,
    frame: Frame2D,
    cls: GarmentClass,
    *,
    strict_mask: np.ndarray | None = None,
    boundary: np.ndarray | None = None,
    strict_boundary: np.ndarray | None = None,
) -> Frame2D:
    """Flip the up sign when the class cue clearly says the garment lies upside down.

    ``boundary`` / ``strict_boundary``: :func:`boundary_points` of the masks, if known.
    """
    flipped = frame.flipped()
    if cls in (GarmentClass.SKIRT,):
        uv = outline_uv(mask, frame, boundary)
        f_up = shape_features_from_uv(mask, frame, uv)
        f_down = shape_features_from_uv(mask, flipped, -uv)
        # A skirt's waist (top) is narrower than its hem: width_ratio < 1 when upright.
        if f_up.width_ratio > 1.15 and f_down.width_ratio < 1.0 / 1.15:
            return flipped
        return frame
    if cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS):
        m, mb = (mask, boundary) if strict_mask is None else (strict_mask, strict_boundary)
        uv = outline_uv(m, frame, mb)
        up_gap, down_gap = leg_gap_from_uv(m, frame, uv), leg_gap_from_uv(m, flipped, -uv)
        if not down_gap > up_gap + 0.15:
            return frame
        if strict_mask is None:
            return flipped
        # The strict mask keeps a narrow leg gap open, but shading can notch it too (a fold
        # down a white waistband): then the ray from the centroid leaves it early and the
        # waist looks like a gap. The loose mask has no such notch; it must not show the
        # legs' gap the other way round.
        uv = outline_uv(mask, frame, boundary)
        loose_up, loose_down = leg_gap_from_uv(mask, frame, uv), leg_gap_from_uv(mask, flipped, -uv)
        return frame if loose_up > loose_down + 0.15 else flipped
    # Tops: the sleeves' junction lies above the centroid.
    chest_xy = top_chest_xy(g, frame)
    if chest_xy is not None and frame.uv(chest_xy)[1] < -0.15:
        return flipped
    return frame
