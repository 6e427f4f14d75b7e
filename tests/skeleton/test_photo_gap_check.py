"""The photo's leg gap settling a dispute between a legged reading and a skirt."""

from __future__ import annotations

import numpy as np

from skeleton.garment_classes import GarmentClass
from skeleton.outline_model import CLASSES, OutlineFit
from skeleton.photo_gap_check import (
    SHORTS_MAX_GAP_SHARE,
    is_legs_or_skirt_dispute,
    legs_by_gap_share,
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
