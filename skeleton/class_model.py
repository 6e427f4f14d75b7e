"""A small learned read-out of the outline fit: which family the garment is, and how sure.

Why: the outline fit (:mod:`skeleton.outline_model`) gives every class a residual both ways
up; the rules read it through a few hand-set ratios (:data:`FAMILY_OVERRULE_RATIO`, the class
check's tolerance). Where the cue rule misreads a family (a t-shirt whose sleeves lie along
its body read as a skirt, wide shorts read as a top, a long pencil skirt read as trousers),
the ten residuals together often still say which class it is, in a pattern no single ratio
captures. A multinomial logistic regression on them, trained on the generator's ground truth
(``benchmarks/train_class_model.py``, extended generator seed roots 20000-20009, none of which
any benchmark or tuning set uses), reads that pattern; it overrules the rule's family only
when it is sure (:data:`OVERRULE_PROBABILITY`), so that the rule's sharper cues stand
elsewhere (real photos differ from rendered garments; on the tuning photos the model alone
got 24-26 of 36 classes, the rule 28).

Features (all scale-free): for each class, ``log(r_c / r_min + 1e-3)`` with ``r_c`` the class's
residual the better way up and ``r_min`` the best class's; and ``log(r_c_worse / r_c)``, how
much worse the class fits the other way up.

Measured: docs/skeleton.md, "Legs, skirts and the class (issue 13, session 9)".
"""

from __future__ import annotations

import numpy as np

from skeleton.class_model_weights import FEATURE_MEAN, FEATURE_SCALE, WEIGHTS
from skeleton.garment_classes import TOP_CLASSES, GarmentClass, garment_family
from skeleton.outline_model import CLASSES, OutlineFit

#: The model's family (tops summed) must be at least this probable to overrule the rule's.
#: Tuning roots 1000-3000 of the extended generator (591 garments, no class given), rule
#: alone 505 right: 0.7 gave 524, 0.8 522, 0.9 509; the tuning photos 28/36 at each.
OVERRULE_PROBABILITY = 0.8
#: The model's share of one top within the tops (long / (long + short)) must be at least
#: this for the model to overrule the sleeve rule's top (:func:`sleeves_by_model`).
#: Training roots 20000-20009 (775 tops read as tops): rule 702 right, 0.5 770, 0.7 766,
#: 0.8 763; tuning roots 1000-3000 (233): rule 213, 0.5 233, 0.7 231, 0.8 228. Not 0.5:
#: on real photos the model is less sure than on rendered garments (tuning t-shirts up to
#: 0.35 long), and a margin keeps the rule where the two tops fit alike.
SLEEVE_OVERRULE_PROBABILITY = 0.7


def fit_features(residual: np.ndarray) -> np.ndarray:
    """The model's features (``2 * len(CLASSES)``,) from an :class:`OutlineFit`'s
    ``residual`` (``len(CLASSES)`` x 2)."""
    r = np.maximum(np.asarray(residual, dtype=float), 1e-9)
    best_way, worse_way = r.min(axis=1), r.max(axis=1)
    return np.concatenate([np.log(best_way / best_way.min() + 1e-3), np.log(worse_way / best_way)])


def class_probabilities(fit: OutlineFit) -> dict[GarmentClass, float]:
    """Each class's probability by the learned model."""
    z = (fit_features(fit.residual) - np.asarray(FEATURE_MEAN)) / np.asarray(FEATURE_SCALE)
    w = np.asarray(WEIGHTS)  # (features + 1, classes): the last row is the bias
    logits = z @ w[:-1] + w[-1]
    p = np.exp(logits - logits.max())
    p /= p.sum()
    return {cls: float(p[k]) for k, cls in enumerate(CLASSES)}


def model_reading(fit: OutlineFit, rule: GarmentClass | None) -> GarmentClass | None:
    """The class reading ``rule`` (trousers, shorts, skirt, or ``None`` for a top whose
    sleeves are measured later) unless the model is sure of another: a class of the legs
    and skirts with at least :data:`OVERRULE_PROBABILITY`, or the tops together
    (``None``: the sleeves then decide which top); a top of the rule's is also overruled
    when the model is that sure the garment is no top (legs and skirt together), by the
    likeliest of those classes.

    Why the tops' complement: whether the garment is a top at all is the rule's first
    question, and the model answers it as surely for legs and skirt together as for the two
    tops together; a pencil skirt or trousers with their legs together, drawn tall and
    narrow, may split the model between trousers and skirt (0.57 and 0.29) while giving the
    tops 0.1, and the rule, reading a hem's flare as shoulders, called it a top. Tuning
    roots 1000-3000 and 20000-20002 (1200 garments): of the 10 garments read as tops to
    which the model gives the tops less than 1 - 0.8, 8 were no top (7 now right, a skirt
    now read as trousers) and 2 long-sleeved tops whose sleeves lie along the body (read
    as such again by :func:`skeleton.pipeline._long_sleeves_along_body`); no tuning photo
    is read so."""
    p = class_probabilities(fit)
    top = sum(p[c] for c in TOP_CLASSES)
    best = max((c for c in CLASSES if c not in TOP_CLASSES), key=p.__getitem__)
    if top >= OVERRULE_PROBABILITY:
        return None
    if p[best] >= OVERRULE_PROBABILITY:
        return best
    if (rule is None or rule in TOP_CLASSES) and 1.0 - top >= OVERRULE_PROBABILITY:
        return best
    return rule


def sleeves_by_model(fit: OutlineFit, rule: GarmentClass) -> GarmentClass:
    """The top (long- or short-sleeved) the model reads when it is at least
    :data:`SLEEVE_OVERRULE_PROBABILITY` sure of it among the two tops; else the sleeve
    rule's ``rule`` (:func:`skeleton.class_inference.top_class`).

    Why: the rule measures two sleeve ends the part assignment picked, and a long sleeve
    lying along the body defeats it (its end lies beside the hem, no farther out than the
    torso it lies on, so it reads as a hem corner: 83 of 508 generated long-sleeved tops on
    the training roots read short); the whole outline still shows it (a body as wide as
    torso and both arms, no sleeve stubs at the shoulders), which the two tops' residuals
    tell apart."""
    p = class_probabilities(fit)
    short, long = p[GarmentClass.SHORT_SLEEVE_TOP], p[GarmentClass.LONG_SLEEVE_TOP]
    share = long / max(short + long, 1e-12)
    if share >= SLEEVE_OVERRULE_PROBABILITY:
        return GarmentClass.LONG_SLEEVE_TOP
    if 1.0 - share >= SLEEVE_OVERRULE_PROBABILITY:
        return GarmentClass.SHORT_SLEEVE_TOP
    return rule


def model_shape_class(fit: OutlineFit, *, given: GarmentClass, seen: GarmentClass) -> GarmentClass:
    """The class the shape suggests for the plans' class check: the rules' ``seen``, unless
    the model is at least :data:`OVERRULE_PROBABILITY` sure (summed over the family) of
    another family than ``given``'s; then that family's likeliest class.

    Why only to reject: on the tuning roots the model's own-class acceptances add nothing
    the rules do not already accept (320/355 garments either way), while its sure
    rejections halve the other classes' garments a legs or skirt plan accepts (102 -> 61 of
    1418), with none of the own class's lost."""
    p = class_probabilities(fit)
    by_family: dict[str, float] = {}
    for cls, prob in p.items():
        by_family[garment_family(cls)] = by_family.get(garment_family(cls), 0.0) + prob
    sure = max(by_family, key=by_family.__getitem__)
    if sure == garment_family(given) or by_family[sure] < OVERRULE_PROBABILITY:
        return seen
    return max((c for c in CLASSES if garment_family(c) == sure), key=p.__getitem__)
