"""A top the shape rules miss: a neckline over a body its sleeves do not widen.

Why: under a top's plan the class check reads a top by what widens it, the sleeves, and by
its outline on the fit's coarse grid; a top whose sleeves do not widen it loses both. A
dress (no class of ours: a user folds it as a top, hem to neck, sleeves to the chest when it
has any) is a long body with straps or short sleeves: 1.5 times as tall as wide it is
trousers by its aspect, flared it is a skirt to the rule and to the outline models, which
have no dress. Long sleeves lying along the body end at the hem: the outline narrows upward
like a skirt's or a pair of shorts', and the masks close the slit beside the body. What
such a top still shows, and a skirt or a pair of trousers does not, is a neckline at the top
of the axis as deep as a top's for its *width* (a neckline scales with the shoulders; a
long body dilutes it as a share of the height), a scoop, over a body no wider above than at
the hem, without legs: no gap between legs at the bottom, nor a slit at the top as deep as
one (legs lying upside down, :data:`NECKLINE_MAX_DIP`).

Measured on the extended tuning roots 1000-3000 (40 per class; the garments a top's plan
rejected, read by this test): a neckline of 0.03 / 0.04 / 0.05 of the width passes 6 / 5 / 5,
all long-sleeved tops (3 of them under the long-sleeve plan, their own; the others then go by
their sleeves, and read long); requiring a long body as well (1.1 times as tall as wide)
passes 1 / 0 / 0 and none of the long sleeves. The tuning photos' sleeveless dresses dip
0.033, 0.112 and 0.013 of their width (the last one's back neckline fills the front's); the
nearest other garment, a skirt whose waist dips, 0.028.
"""

from __future__ import annotations

import math

import numpy as np

from skeleton.class_inference import (
    LEGGED_MIN_GAP,
    notch_aspect,
    outline_uv,
    shape_features_from_uv,
)
from skeleton.garment_frame import Frame2D

#: The neckline's depth at the top of the axis, as a share of the garment's width (its
#: widest extent across the axis).
NECKLINE_MIN_DIP_OF_WIDTH = 0.03
#: A notch at the top deeper than this share of the height is the gap between two legs of a
#: garment lying upside down, not a neckline (the tuning photos' trousers 0.34-0.54 and
#: shorts 0.2-0.24 under a top's frame; tops and dresses below 0.07).
NECKLINE_MAX_DIP = 0.15
#: The neckline is a scoop at least this many times as wide at half depth as deep, and at
#: least a working pixel deep (:func:`skeleton.class_inference.notch_aspect`; the pipeline
#: reads a neckline so where the legs' gap turned a top over, NECKLINE_MIN_NOTCH_ASPECT).
#: Why: a sub-pixel dip is the outline's noise at a cuff or a waistband (a long-sleeved top
#: lying across the frame, its sleeves spread along the axis, tuning root 1000).
NECKLINE_MIN_NOTCH_ASPECT = 1.2
#: The upper half at most as wide as the bottom band: a dress hangs straight or flares,
#: sleeves along the body end at the hem; a top whose sleeves widen its upper half is a top
#: by its sleeves already.
BODY_MAX_WIDTH_RATIO = 1.0


def shows_top_by_neckline(
    mask: np.ndarray, frame: Frame2D, *, boundary: np.ndarray | None = None
) -> bool:
    """Whether the mask, ``frame``'s up as the top's up, shows a top by its neckline alone:
    a notch at the top of the axis of :data:`NECKLINE_MIN_DIP_OF_WIDTH` of the width,
    shallower than :data:`NECKLINE_MAX_DIP` of the height, a scoop
    (:data:`NECKLINE_MIN_NOTCH_ASPECT`), over a body no wider above than at the hem
    (:data:`BODY_MAX_WIDTH_RATIO`) without a leg gap
    (:data:`skeleton.class_inference.LEGGED_MIN_GAP`).

    ``mask``: (H, W) bool working mask; ``boundary``: its outline points, when the caller
    has them."""
    uv = outline_uv(mask, frame, boundary)
    f = shape_features_from_uv(mask, frame, uv)
    width = max(float(np.ptp(uv[:, 0])), 1e-6)
    return bool(
        f.gap < LEGGED_MIN_GAP
        and f.width_ratio <= BODY_MAX_WIDTH_RATIO
        and f.neck_dip < NECKLINE_MAX_DIP
        and f.neck_dip * f.height / width >= NECKLINE_MIN_DIP_OF_WIDTH
        and NECKLINE_MIN_NOTCH_ASPECT <= notch_aspect(mask, frame, uv) < math.inf
    )


__all__ = [
    "BODY_MAX_WIDTH_RATIO",
    "NECKLINE_MAX_DIP",
    "NECKLINE_MIN_DIP_OF_WIDTH",
    "NECKLINE_MIN_NOTCH_ASPECT",
    "shows_top_by_neckline",
]
