"""A finer look where the class check is ambiguous: does the photo show a leg gap?

Why: legs and skirts are the pair both coarse readings confuse. The cue rule reads the leg
gap on the working masks, which lose a narrow gap (wide short shorts, legs lying together:
read as a skirt), and calls anything 1.5 times as tall as wide trousers (a long pencil skirt);
the outline fit's 24 x 24 grid cannot see a gap narrower than a cell, so short shorts and a
skirt, or trousers with their legs together and a long skirt, fit alike. When the two
readings disagree, the photo at full resolution still shows a gap between legs that the
masks lost (:func:`skeleton.leg_parts.photo_inseam`, the probe of :mod:`skeleton.leg_gap`),
and a skirt has none. Only that disagreement pays for the look (one band of the photo
remapped and traced, at both ends).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from skeleton.class_model import class_probabilities
from skeleton.garment_classes import TOP_CLASSES, GarmentClass
from skeleton.garment_frame import Frame2D, mask_points
from skeleton.leg_parts import GapProbe, photo_inseam
from skeleton.outline_model import OutlineFit

LEGGED = (GarmentClass.TROUSERS, GarmentClass.SHORTS)
#: The photo shows a leg gap when it runs at least this share of the garment's height up
#: from one end.
PHOTO_MIN_GAP_SHARE = 0.05
#: Shorts' legs below the crotch take less than this share of their height (generated
#: 0.1-0.56 of the length; real shorts' inseams are shorter than their rise); a longer
#: "gap" under a shorts plan is trousers' or a skirt's folds.
SHORTS_MAX_GAP_SHARE = 0.6
#: Under the trousers plan, a garment whose photo shows no leg gap is a skirt when the skirt
#: model fits its outline at least this many times better than the trousers model.
#: Garments the trousers plan accepted (extended roots 1000-3000 / training roots
#: 20000-20009): 1.0 rejected 10/28 and 33/83 of the other classes for 1 and 3 own
#: trousers, 1.1 8 and 24 for 0 and 2, 1.2 6 and 17 for none.
SKIRT_OVER_TROUSERS_RATIO = 1.2
#: Under the skirt plan, a garment whose photo shows a leg gap of at least this share of its
#: height (and shorter than shorts' legs, :data:`SHORTS_MAX_GAP_SHARE`), and whose outline
#: the learned read-out gives shorts with at least :data:`SHORTS_OVER_SKIRT_PROBABILITY`, is
#: shorts. Garments the skirt plan accepted (roots as above): gap 0.1 / 0.2 with 0.5: 10 and
#: 18 / 8 and 11 of the other classes rejected for 0 and 4 / 0 and 1 own skirts; 0.2 with
#: 0.6: 6 and 8 for none (a skirt's folds and pleats show gaps of 0.1-0.35 in the photo too,
#: so the gap alone does not decide). Without the upper bound one real skirt of the tuning
#: photos, whose folds run most of its height, was rejected; generated figures the same.
#: A gap of trousers' legs (:data:`SHORTS_MAX_GAP_SHARE` or more) makes the garment trousers
#: in the same way when the read-out gives trousers that probability: roots as above, 3/38
#: and 2/84 more of the other classes rejected, no own skirt; with no class given, a skirt
#: reading so corrected (both rules) 557 -> 561/600 and 1111 -> 1114/1200 of the garments
#: right (legs and skirts confused 27 -> 23, 41 -> 38), none lost.
SKIRT_MAX_GAP_SHARE = 0.2
SHORTS_OVER_SKIRT_PROBABILITY = 0.6


def is_legs_or_skirt_dispute(seen: GarmentClass, given: GarmentClass, fit: OutlineFit) -> bool:
    """Whether the cue rule's reading ``seen`` and the given class are a legged garment and a
    skirt and the outline fit does not side with ``seen`` (it fits ``given`` at least as
    well, and its best class is no top): the readings disagree, and the photo is to decide.

    Which pairs: a skirt read as *trousers* (the rule's aspect cue, which measures no gap)
    and trousers or shorts read as a skirt (no gap on the masks). Not a skirt read as
    shorts: the rule saw a gap on the masks there, and a photo that shows none may only
    have declined to say (a garment whose colours read as the floor's). Not when a top
    fits best: a top whose sleeves the rule reads as legs is no skirt for want of a gap."""
    if fit.best_class() in TOP_CLASSES or fit.prefers(seen, given):
        return False
    if given is GarmentClass.SKIRT:
        return seen is GarmentClass.TROUSERS
    return given in LEGGED and seen is GarmentClass.SKIRT


def photo_gap_share(
    mask: np.ndarray, strict_mask: np.ndarray, frame: Frame2D, probe: GapProbe
) -> float:
    """The longer of the leg gaps the photo shows at the two ends of the garment's axis
    (:func:`skeleton.leg_parts.photo_inseam`), as a share of the garment's height along the
    axis (0 when neither end shows one). Both ends: which end is up is what the class was
    meant to settle; a share: what tells shorts from trousers is how much of the height the
    legs below the crotch take."""
    uv_all = frame.uv(mask_points(mask))
    ends = (
        photo_inseam(frame, strict_mask, uv_all, probe),
        photo_inseam(frame.flipped(), strict_mask, -uv_all, probe),
    )
    height = float(np.ptp(uv_all[:, 1])) if len(uv_all) else 0.0
    inseam = max((e for e in ends if e is not None), default=0.0)
    return inseam / height if height > 0 else 0.0


def legs_by_gap_share(seen: GarmentClass, gap_share: float) -> GarmentClass:
    """The legged class the photo's leg gap (``gap_share``, :func:`photo_gap_share`) says for
    a garment read as ``seen``: shorts whose gap runs at least
    :data:`SHORTS_MAX_GAP_SHARE` of the height are trousers; anything else stays ``seen``.

    Why: the masks' gap and the outline fit both lose the legs' length where the legs lie
    together or flare (trousers then look like wide shorts: as wide as long, the gap closed
    on the masks a third of the way down); how much of the height the legs below the crotch
    take is what tells the two apart, and the photo at full resolution still shows it
    (generated trousers 0.61-0.77 where read as shorts, shorts 0.07-0.49 in all but 3 of
    117)."""
    if seen is GarmentClass.SHORTS and gap_share >= SHORTS_MAX_GAP_SHARE:
        return GarmentClass.TROUSERS
    return seen


def photo_confirms(given: GarmentClass, gap_share: float) -> bool:
    """Whether the photo's leg gap (``gap_share`` of the height, from
    :func:`photo_gap_share`) fits ``given``: none for a skirt (below
    :data:`PHOTO_MIN_GAP_SHARE`), one for trousers, one shorter than
    :data:`SHORTS_MAX_GAP_SHARE` for shorts."""
    if given is GarmentClass.SKIRT:
        return gap_share < PHOTO_MIN_GAP_SHARE
    if given is GarmentClass.SHORTS:
        return PHOTO_MIN_GAP_SHARE <= gap_share < SHORTS_MAX_GAP_SHARE
    return gap_share >= PHOTO_MIN_GAP_SHARE


def photo_class_check(
    shape: GarmentClass, given: GarmentClass, fit: OutlineFit, gap_share: Callable[[], float]
) -> GarmentClass:
    """The class the shape suggests for the plans' class check once the photo's leg gap
    (``gap_share``: :func:`photo_gap_share`, traced only when the outline asks) is asked of a
    garment the rules accepted as ``given`` (``shape is given``); anything else stays
    ``shape``. Under the trousers plan a garment whose photo shows no gap (below
    :data:`PHOTO_MIN_GAP_SHARE`) and whose outline the skirt model fits
    :data:`SKIRT_OVER_TROUSERS_RATIO` times better is a skirt. Under the skirt plan one whose
    photo shows a gap of :data:`SKIRT_MAX_GAP_SHARE`, short enough for shorts' legs (below
    :data:`SHORTS_MAX_GAP_SHARE`), and whose outline the learned read-out calls shorts
    (:data:`SHORTS_OVER_SKIRT_PROBABILITY`) is shorts; one whose gap is as long as trousers'
    legs and whose outline the read-out calls trousers as surely is trousers. The class
    inference asks the same of a skirt reading (``given`` = ``shape`` = skirt).

    Why two cues together: each alone is shared by the two classes. A long pencil skirt
    passes the rule's trousers test by its aspect alone (it measures no gap), and trousers
    with their legs together or flared can fit the skirt model as well; a skirt's folds and
    pleats show short gaps in the photo, and short shorts fit the skirt model as well. A
    garment of the other class shows both; one of the plan's own class rarely does."""
    if shape is not given:
        return shape
    if given is GarmentClass.TROUSERS:
        skirt = fit.class_residual(GarmentClass.SKIRT) * SKIRT_OVER_TROUSERS_RATIO
        if skirt < fit.class_residual(GarmentClass.TROUSERS) and gap_share() < PHOTO_MIN_GAP_SHARE:
            return GarmentClass.SKIRT
    elif given is GarmentClass.SKIRT:
        p = class_probabilities(fit)
        legged = [c for c in LEGGED if p[c] >= SHORTS_OVER_SKIRT_PROBABILITY]
        share = gap_share() if legged else 0.0
        if share >= SKIRT_MAX_GAP_SHARE:
            # The legs' length in the photo says which: shorts', or trousers' (long legs).
            by_gap = legs_by_gap_share(GarmentClass.SHORTS, share)
            return by_gap if by_gap in legged else shape
    return shape
