"""The learned read-out of the outline fit (skeleton.class_model)."""

from __future__ import annotations

import numpy as np

from skeleton.class_model import (
    OVERRULE_PROBABILITY,
    SLEEVE_OVERRULE_PROBABILITY,
    class_probabilities,
    fit_features,
    model_reading,
    model_shape_class,
    sleeves_by_model,
)
from skeleton.class_model_weights import FEATURE_MEAN, WEIGHTS
from skeleton.garment_classes import GarmentClass
from skeleton.outline_model import CLASSES, OutlineFit
from skeleton.pipeline import extract_skeleton, outline_fit_of_image
from skeleton.synthetic import generate_garment

SKIRT = GarmentClass.SKIRT


def _fit(residual: np.ndarray) -> OutlineFit:
    return OutlineFit(residual=residual, turn_deg=np.zeros_like(residual))


def test_the_features_do_not_depend_on_the_residuals_scale() -> None:
    rng = np.random.default_rng(3)
    residual = rng.uniform(0.005, 0.2, size=(len(CLASSES), 2))
    assert np.allclose(fit_features(residual), fit_features(7.0 * residual))
    assert fit_features(residual).shape == (len(FEATURE_MEAN),)
    assert len(WEIGHTS) == len(FEATURE_MEAN) + 1 and len(WEIGHTS[0]) == len(CLASSES)


def test_probabilities_sum_to_one() -> None:
    residual = np.full((len(CLASSES), 2), 0.1)
    p = class_probabilities(_fit(residual))
    assert set(p) == set(CLASSES) and abs(sum(p.values()) - 1.0) < 1e-9


def test_the_rule_stands_unless_the_model_is_sure() -> None:
    # Every class fits alike: the model cannot be sure, the rule's reading stands.
    flat = _fit(np.full((len(CLASSES), 2), 0.05))
    assert max(class_probabilities(flat).values()) < OVERRULE_PROBABILITY
    assert model_reading(flat, GarmentClass.SKIRT) is GarmentClass.SKIRT
    assert model_reading(flat, None) is None


def test_an_upside_down_tshirt_the_rule_reads_as_a_skirt_is_a_top() -> None:
    # Extended generator, tuning seed root 1000, t-shirt #8: lying upside down, its wide end
    # (shoulders and sleeves) at the bottom, no neckline on top: the rule's skirt.
    cls = GarmentClass.SHORT_SLEEVE_TOP
    rng = np.random.default_rng([1000, list(GarmentClass).index(cls), 8])
    garment = generate_garment(cls, rng, variety="extended")
    fit = outline_fit_of_image(garment.image_rgb)
    assert model_reading(fit, GarmentClass.SKIRT) is None
    assert extract_skeleton(garment.image_rgb).garment_class is cls


def test_a_sure_model_rejects_another_family_under_a_plan_but_never_its_own() -> None:
    flat = _fit(np.full((len(CLASSES), 2), 0.05))
    assert model_shape_class(flat, given=SKIRT, seen=SKIRT) is SKIRT  # not sure: the rules'
    # The upside-down t-shirt of the test above, under a skirt plan: the rules read a skirt.
    cls = GarmentClass.SHORT_SLEEVE_TOP
    rng = np.random.default_rng([1000, list(GarmentClass).index(cls), 8])
    image = generate_garment(cls, rng, variety="extended").image_rgb
    fit = outline_fit_of_image(image)
    assert model_shape_class(fit, given=SKIRT, seen=SKIRT) is cls
    assert extract_skeleton(image, garment_class=SKIRT).shape_class is cls
    # Under a plan of its own family, the model's sureness changes nothing.
    assert model_shape_class(fit, given=cls, seen=cls) is cls


def test_the_sleeve_rule_stands_where_both_tops_fit_alike() -> None:
    flat = _fit(np.full((len(CLASSES), 2), 0.05))
    p = class_probabilities(flat)
    tops = p[GarmentClass.SHORT_SLEEVE_TOP] + p[GarmentClass.LONG_SLEEVE_TOP]
    assert max(p[GarmentClass.SHORT_SLEEVE_TOP], p[GarmentClass.LONG_SLEEVE_TOP]) < (
        SLEEVE_OVERRULE_PROBABILITY * tops
    )
    for rule in (GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP):
        assert sleeves_by_model(flat, rule) is rule


def test_a_long_sleeve_along_the_body_is_read_from_the_outline() -> None:
    # Extended generator, tuning seed root 1000, long-sleeved top #0: its sleeves hang
    # along the body, the sleeve rule reads their ends as hem corners (a t-shirt).
    cls = GarmentClass.LONG_SLEEVE_TOP
    rng = np.random.default_rng([1000, list(GarmentClass).index(cls), 0])
    image = generate_garment(cls, rng, variety="extended").image_rgb
    fit = outline_fit_of_image(image)
    assert sleeves_by_model(fit, GarmentClass.SHORT_SLEEVE_TOP) is cls
    assert extract_skeleton(image).garment_class is cls
    # Under a t-shirt plan its shape is a long-sleeved top (a mismatch); under its own, too.
    for given in (GarmentClass.SHORT_SLEEVE_TOP, cls):
        assert extract_skeleton(image, garment_class=given).shape_class is cls
    # A t-shirt of the same root stays a t-shirt whatever the rule read.
    tee = GarmentClass.SHORT_SLEEVE_TOP
    rng = np.random.default_rng([1000, list(GarmentClass).index(tee), 0])
    fit = outline_fit_of_image(generate_garment(tee, rng, variety="extended").image_rgb)
    assert sleeves_by_model(fit, GarmentClass.LONG_SLEEVE_TOP) is tee


def test_a_top_of_the_rules_is_overruled_when_the_model_is_sure_it_is_no_top() -> None:
    # The tops fit far worse than trousers and a skirt, which fit alike: no single class is
    # sure, the legs and skirt together are.
    residual = np.full((len(CLASSES), 2), 0.2)
    for cls in (GarmentClass.TROUSERS, SKIRT):
        residual[CLASSES.index(cls)] = (0.01, 0.05)
    fit = _fit(residual)
    p = class_probabilities(fit)
    tops = p[GarmentClass.SHORT_SLEEVE_TOP] + p[GarmentClass.LONG_SLEEVE_TOP]
    assert 1.0 - tops >= OVERRULE_PROBABILITY and max(p.values()) < OVERRULE_PROBABILITY
    best = max((GarmentClass.TROUSERS, GarmentClass.SHORTS, SKIRT), key=p.__getitem__)
    assert model_reading(fit, None) is best
    # A reading of the legs or skirt is not overruled by the sum (the classes disagree).
    assert model_reading(fit, GarmentClass.SHORTS) is GarmentClass.SHORTS
