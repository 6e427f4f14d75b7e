"""The photo's leg gap settling a dispute between a legged reading and a skirt."""

from __future__ import annotations

import numpy as np

from skeleton.garment_classes import GarmentClass
from skeleton.outline_model import CLASSES, OutlineFit
from skeleton.photo_gap_check import (
    SHORTS_MAX_GAP_SHARE,
    SKIRT_MAX_GAP_SHARE,
    is_legs_or_skirt_dispute,
    legs_by_gap_share,
    photo_class_check,
    photo_confirms,
)
from skeleton.pipeline import extract_skeleton
from skeleton.synthetic import generate_garment

SKIRT, SHORTS, TROUSERS = GarmentClass.SKIRT, GarmentClass.SHORTS, GarmentClass.TROUSERS


def _fit(**residuals: float) -> OutlineFit:
    residual = np.full((len(CLASSES), 2), 0.2)
    for name, value in residuals.items():
        residual[CLASSES.index(GarmentClass(name)), 0] = value
    return OutlineFit(residual=residual, turn_deg=np.zeros_like(residual))


def test_a_dispute_needs_the_fit_not_to_side_with_the_rule() -> None:
    fit = _fit(skirt=0.010, shorts=0.009)
    assert is_legs_or_skirt_dispute(SKIRT, SHORTS, fit)  # the fit prefers the given shorts
    assert not is_legs_or_skirt_dispute(SHORTS, SKIRT, fit)  # the fit sides with the rule
    fit = _fit(skirt=0.007, trousers=0.011)
    assert is_legs_or_skirt_dispute(TROUSERS, SKIRT, fit)  # a long skirt read by its aspect


def test_no_dispute_when_a_top_fits_best_or_the_rule_saw_a_gap() -> None:
    assert not is_legs_or_skirt_dispute(
        SKIRT, SHORTS, _fit(skirt=0.010, shorts=0.009, long_sleeve_top=0.005)
    )
    # The rule read shorts from a gap on the masks: a silent photo does not make it a skirt.
    assert not is_legs_or_skirt_dispute(SHORTS, SKIRT, _fit(skirt=0.007, shorts=0.011))
    assert not is_legs_or_skirt_dispute(TROUSERS, SHORTS, _fit(shorts=0.007, trousers=0.011))


def test_what_the_photo_gap_confirms() -> None:
    assert photo_confirms(SKIRT, 0.0) and not photo_confirms(SKIRT, 0.2)
    assert photo_confirms(SHORTS, 0.2) and not photo_confirms(SHORTS, 0.0)
    assert not photo_confirms(SHORTS, SHORTS_MAX_GAP_SHARE + 0.05)  # a skirt's folds
    assert photo_confirms(TROUSERS, 0.7) and not photo_confirms(TROUSERS, 0.01)


def test_generated_wide_shorts_whose_gap_the_masks_lose_pass_their_class_check() -> None:
    # Extended generator, tuning seed root 1000, shorts #19: the rule reads a skirt (no gap
    # on the working masks), the fit prefers shorts, the photo shows the gap.
    # (The seed as plans.proposal_eval.heldout_garment_rng draws it.)
    rng = np.random.default_rng([1000, list(GarmentClass).index(SHORTS), 19])
    g = generate_garment(SHORTS, rng, variety="extended")
    skeleton = extract_skeleton(g.image_rgb, garment_class=SHORTS)
    assert skeleton.shape_class is SHORTS


def test_with_no_class_given_the_photo_gap_settles_the_class_too() -> None:
    rng = np.random.default_rng([1000, list(GarmentClass).index(SHORTS), 19])
    g = generate_garment(SHORTS, rng, variety="extended")
    assert extract_skeleton(g.image_rgb).garment_class is SHORTS


def test_shorts_whose_photo_shows_long_legs_are_trousers() -> None:
    assert legs_by_gap_share(SHORTS, SHORTS_MAX_GAP_SHARE + 0.01) is TROUSERS
    assert legs_by_gap_share(SHORTS, 0.3) is SHORTS
    assert legs_by_gap_share(SKIRT, 0.9) is SKIRT  # only a legged reading's length is read
    assert legs_by_gap_share(TROUSERS, 0.1) is TROUSERS


def test_flared_trousers_read_as_shorts_by_masks_and_fit_are_inferred_trousers() -> None:
    # Extended generator, tuning seed root 1000, trousers #5: as wide as long with the gap
    # closed on the masks (rule and fit read shorts); the photo's gap runs 0.7 of the height.
    rng = np.random.default_rng([1000, list(GarmentClass).index(TROUSERS), 5])
    garment = generate_garment(TROUSERS, rng, variety="extended")
    assert extract_skeleton(garment.image_rgb).garment_class is TROUSERS


#: Outline fits (residual per class of CLASSES, both ways up) of two extended garments of
#: tuning root 1000 (the pipeline's own fits, rounded): shorts #18, which reads as shorts to
#: the learned read-out, a long pencil skirt, #11, which the skirt model fits best, and
#: trousers #7, lying with their legs together (the skirt model fits best, the read-out
#: says trousers).
WIDE_SHORTS_FIT = [
    [0.0434, 0.0598],
    [0.0637, 0.0479],
    [0.1227, 0.1195],
    [0.0126, 0.0069],
    [0.0155, 0.008],
]
PENCIL_SKIRT_FIT = [
    [0.0261, 0.0207],
    [0.0549, 0.0544],
    [0.011, 0.0109],
    [0.0896, 0.0886],
    [0.0091, 0.0072],
]

TROUSERS_TOGETHER_FIT = [
    [0.0159, 0.0623],
    [0.0686, 0.0176],
    [0.0638, 0.0088],
    [0.0443, 0.0111],
    [0.0257, 0.0062],
]


def _fit_of(residual: list[list[float]]) -> OutlineFit:
    r = np.array(residual)
    return OutlineFit(residual=r, turn_deg=np.zeros_like(r))


def test_under_the_trousers_plan_a_skirt_shaped_outline_with_no_photo_gap_is_a_skirt() -> None:
    fit = _fit_of(PENCIL_SKIRT_FIT)
    assert photo_class_check(TROUSERS, TROUSERS, fit, lambda: 0.0) is SKIRT
    # The photo shows legs: the outline alone does not make trousers a skirt.
    assert photo_class_check(TROUSERS, TROUSERS, fit, lambda: 0.5) is TROUSERS


def test_under_the_skirt_plan_a_shorts_outline_with_a_photo_gap_is_shorts() -> None:
    fit = _fit_of(WIDE_SHORTS_FIT)
    assert photo_class_check(SKIRT, SKIRT, fit, lambda: SKIRT_MAX_GAP_SHARE + 0.05) is SHORTS
    # A skirt's folds show short gaps in the photo: those do not make it shorts.
    assert photo_class_check(SKIRT, SKIRT, fit, lambda: SKIRT_MAX_GAP_SHARE - 0.1) is SKIRT
    # Nor do folds that run longer than shorts' legs could.
    assert photo_class_check(SKIRT, SKIRT, fit, lambda: SHORTS_MAX_GAP_SHARE + 0.1) is SKIRT


def test_under_the_skirt_plan_a_trousers_outline_with_long_legs_in_the_photo_is_trousers() -> None:
    # Trousers lying with their legs together: the skirt model fits best, the read-out says
    # trousers (the residuals of extended root 1000 trousers #7, rounded).
    fit = _fit_of(TROUSERS_TOGETHER_FIT)
    assert photo_class_check(SKIRT, SKIRT, fit, lambda: SHORTS_MAX_GAP_SHARE + 0.02) is TROUSERS
    # A gap of shorts' length does not fit a trousers outline: the skirt stands.
    assert photo_class_check(SKIRT, SKIRT, fit, lambda: SKIRT_MAX_GAP_SHARE + 0.1) is SKIRT


def test_the_photo_is_asked_only_when_the_outline_points_to_the_other_class() -> None:
    def untraced() -> float:
        raise AssertionError("the photo's gap was traced")

    # Trousers the trousers model fits best, a skirt the skirt model fits best: no trace.
    assert photo_class_check(TROUSERS, TROUSERS, _fit(trousers=0.01, skirt=0.02), untraced) is (
        TROUSERS
    )
    assert photo_class_check(SKIRT, SKIRT, _fit_of(PENCIL_SKIRT_FIT), untraced) is SKIRT
    # A garment the rules already rejected, or a plan of another class, stays as read.
    assert photo_class_check(SKIRT, TROUSERS, _fit_of(PENCIL_SKIRT_FIT), untraced) is SKIRT
    assert photo_class_check(SHORTS, SHORTS, _fit_of(WIDE_SHORTS_FIT), untraced) is SHORTS


def test_a_long_pencil_skirt_under_the_trousers_plan_is_a_class_mismatch() -> None:
    # Extended generator, tuning root 1000, skirt #11: as tall as trousers (the rule's
    # aspect cue reads trousers), no leg gap in the photo, the skirt model fits best.
    rng = np.random.default_rng([1000, list(GarmentClass).index(SKIRT), 11])
    g = generate_garment(SKIRT, rng, variety="extended")
    assert extract_skeleton(g.image_rgb, garment_class=TROUSERS).shape_class is SKIRT
    assert extract_skeleton(g.image_rgb, garment_class=SKIRT).shape_class is SKIRT


def test_wide_shorts_under_the_skirt_plan_are_a_class_mismatch() -> None:
    # Extended generator, tuning root 1000, shorts #18: no gap on the working masks (the
    # rule reads a skirt), the photo shows one, the outline reads as shorts.
    rng = np.random.default_rng([1000, list(GarmentClass).index(SHORTS), 18])
    g = generate_garment(SHORTS, rng, variety="extended")
    assert extract_skeleton(g.image_rgb, garment_class=SKIRT).shape_class is SHORTS
    assert extract_skeleton(g.image_rgb, garment_class=SHORTS).shape_class is SHORTS
