"""A dress under a top's plan: a long-bodied top, told from a skirt or legs by its neckline.

Why: the project has no dress class, and a user folds a dress as a top (hem to neck, sleeves
to the chest when it has any): the class check of a top's plan should see a top in it, with
sleeves or without (straps). Its shape rules read the body instead: a garment 1.5 times as
tall as wide is trousers by its aspect, a body narrower above than at its flared hem is a
skirt, and the outline models (which have no dress) fit a skirt best. What a dress shows and
a skirt or a pair of trousers does not is a neckline at the top of the axis, as deep as a
top's for its *width* (a neckline scales with the shoulders; the long body below dilutes it
as a share of the height), over a body that is longer than wide, no wider above than at the
hem, and shows no legs: no gap between legs at the bottom, nor a slit at the top as deep as
one (legs lying upside down, :data:`LONG_TOP_MAX_NECK_DIP`).

Measured on the extended tuning roots 1000-3000 (40 per class; garments of the other classes
that a top's plan rejected, read so by this test): a neckline of 0.02 / 0.025 / 0.03 / 0.04
of the width let 5 / 3 / 1 / 0 of them pass; the sleeveless dresses of the tuning photos
dip 0.033, 0.112 and 0.013 of their width (the last one's back neckline fills the front's).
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

#: A long body: at least this many times as tall as wide (the widest extent across the axis).
LONG_TOP_MIN_ASPECT = 1.1
#: The neckline's depth at the top of the axis, as a share of the garment's width.
LONG_TOP_MIN_NECK_DIP_OF_WIDTH = 0.03
#: A notch at the top deeper than this share of the height is the gap between two legs of a
#: garment lying upside down, not a neckline (the tuning photos' trousers 0.34-0.54 and
#: shorts 0.2-0.24 under a top's frame; tops and dresses below 0.07).
LONG_TOP_MAX_NECK_DIP = 0.15
#: The neckline is a scoop at least this many times as wide at half depth as deep, and at
#: least a working pixel deep (:func:`skeleton.class_inference.notch_aspect`; the pipeline
#: reads a neckline so where the legs' gap turned a top over, NECKLINE_MIN_NOTCH_ASPECT).
#: Why: a sub-pixel dip is the outline's noise at a sleeve's cuff or a waistband (a
#: long-sleeved top lying across the frame, its sleeves spread along the axis, tuning root
#: 1000), where a neckline shows as a notch.
LONG_TOP_MIN_NOTCH_ASPECT = 1.2
#: The upper half at most as wide as the bottom band: a dress hangs straight or flares;
#: a top whose sleeves widen its upper half is a top by its sleeves already.
LONG_TOP_MAX_WIDTH_RATIO = 1.0


def shows_long_bodied_top(
    mask: np.ndarray, frame: Frame2D, *, boundary: np.ndarray | None = None
) -> bool:
    """Whether the mask, ``frame``'s up as the top's up, shows a long-bodied top (a dress):
    a neckline of :data:`LONG_TOP_MIN_NECK_DIP_OF_WIDTH` of the width (and shallower than
    :data:`LONG_TOP_MAX_NECK_DIP` of the height) over a body at least
    :data:`LONG_TOP_MIN_ASPECT` times as tall as wide, no wider above than at the hem
    (:data:`LONG_TOP_MAX_WIDTH_RATIO`), the neckline a scoop
    (:data:`LONG_TOP_MIN_NOTCH_ASPECT`), without a leg gap
    (:data:`skeleton.class_inference.LEGGED_MIN_GAP`).

    ``mask``: (H, W) bool working mask; ``boundary``: its outline points, when the caller
    has them."""
    uv = outline_uv(mask, frame, boundary)
    f = shape_features_from_uv(mask, frame, uv)
    width = max(float(np.ptp(uv[:, 0])), 1e-6)
    aspect = f.height / width
    return bool(
        aspect >= LONG_TOP_MIN_ASPECT
        and f.gap < LEGGED_MIN_GAP
        and f.width_ratio <= LONG_TOP_MAX_WIDTH_RATIO
        and f.neck_dip < LONG_TOP_MAX_NECK_DIP
        and f.neck_dip * aspect >= LONG_TOP_MIN_NECK_DIP_OF_WIDTH
        and LONG_TOP_MIN_NOTCH_ASPECT <= notch_aspect(mask, frame, uv) < math.inf
    )


__all__ = [
    "LONG_TOP_MAX_NECK_DIP",
    "LONG_TOP_MAX_WIDTH_RATIO",
    "LONG_TOP_MIN_ASPECT",
    "LONG_TOP_MIN_NECK_DIP_OF_WIDTH",
    "LONG_TOP_MIN_NOTCH_ASPECT",
    "shows_long_bodied_top",
]
