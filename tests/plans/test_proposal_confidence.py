"""The proposals' confidence: the probability that an action is right, from what the
extraction measured (plans.proposal_confidence)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from plans.plan import FoldAction, FoldingPlan
from plans.proposal import REVIEW_BELOW_CONFIDENCE, ProposedAction, propose
from plans.proposal_confidence import FEATURES, action_features, probability_right
from plans.proposal_confidence_weights import FEATURE_MEAN, FEATURE_SCALE, WEIGHTS
from skeleton.garment_classes import GarmentClass
from skeleton.graph import SkeletonGraph
from tests.plans.plan_testdata import shirt

SLEEVES_IN = (FoldAction(1, 3, 0.12), FoldAction(2, 3, 0.12))


def _plan() -> FoldingPlan:
    return FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), SLEEVES_IN, name="sleeves")


def _measured(
    sk: SkeletonGraph,
    *,
    moved_part: str | None = None,
    moved_size: float = 0.0,
    ways: tuple[float, float] = (0.02, 0.2),
    other_class: float = 0.08,
) -> SkeletonGraph:
    """``sk`` with the outline's measurements: a well-fitting model (residual 0.02) that
    reads every part at its node, but ``moved_part`` ``moved_size`` garment sizes to the
    right; ``ways``: the residuals this way up and turned over; ``other_class``: the best
    other class's residual."""
    readings = {n.part: n.xy for n in sk.nodes if n.part is not None}
    if moved_part is not None:
        x, y = readings[moved_part]
        readings[moved_part] = (x + moved_size * sk.frame.size_px, y)
    return replace(
        sk,
        outline_residual=min(ways),
        outline_way_residuals=ways,
        outline_residual_other_class=other_class,
        outline_parts_xy=readings,
    )


FAMILIES = ("top", "legged", "skirt")


def test_the_weights_module_has_a_model_per_family_matching_the_features() -> None:
    for family in FAMILIES:
        assert len(FEATURE_MEAN[family]) == len(FEATURE_SCALE[family]) == len(FEATURES)
        assert len(WEIGHTS[family]) == len(FEATURES) + 1
        assert all(s > 0 for s in FEATURE_SCALE[family])


def test_a_skeleton_without_the_outlines_measurements_keeps_the_readings_agreement() -> None:
    plan, sk = _plan(), shirt()
    assert action_features(plan, sk, 0, 1, 3, {1: 1.0, 3: 1.0}) is None
    # Read from JSON: no residuals, so the model has nothing to weigh.
    p = propose(plan, sk)
    assert all(a.confidence == pytest.approx(1.0) for a in p.actions)


def test_confidence_falls_as_the_node_strays_from_the_outline_models_reading() -> None:
    plan, sk = _plan(), shirt()
    part = plan.reference.node(plan.actions[0].pick_node).part
    confidences = []
    for off in (0.0, 0.1, 0.2, 0.4):
        p = propose(plan, _measured(sk, moved_part=part, moved_size=off))
        confidences.append(p.actions[0].confidence)
    assert confidences == sorted(confidences, reverse=True)
    assert confidences[0] - confidences[-1] > 0.2


def test_an_outline_that_fits_both_ways_up_makes_the_proposal_less_sure() -> None:
    plan, sk = _plan(), shirt()
    sure = propose(plan, _measured(sk, ways=(0.02, 0.2))).confidence
    alike = propose(plan, _measured(sk, ways=(0.02, 0.021))).confidence
    other_way = propose(plan, _measured(sk, ways=(0.04, 0.02))).confidence
    assert sure > alike > other_way


def test_an_outline_that_fits_another_class_as_well_makes_the_proposal_less_sure() -> None:
    plan, sk = _plan(), shirt()
    clear = propose(plan, _measured(sk, other_class=0.10)).confidence
    close = propose(plan, _measured(sk, other_class=0.02)).confidence
    assert clear > close


def test_the_confidence_never_changes_which_action_is_proposed() -> None:
    plan, sk = _plan(), shirt()
    plain = propose(plan, sk)
    for measured in (
        _measured(sk),
        _measured(sk, ways=(0.05, 0.01), other_class=0.01),
        _measured(sk, moved_part="chest", moved_size=0.05),
    ):
        p = propose(plan, measured)
        assert p.node_map == plain.node_map
        assert [(a.pick_xy, a.place_xy) for a in p.actions] == [
            (a.pick_xy, a.place_xy) for a in plain.actions
        ]


@pytest.mark.parametrize("family", FAMILIES)
def test_the_confidence_is_a_probability(family: str) -> None:
    mean = np.asarray(FEATURE_MEAN[family])
    scale = np.asarray(FEATURE_SCALE[family])
    sign = np.sign(np.asarray(WEIGHTS[family][:-1]))
    for k in range(-6, 7):
        assert 0.0 <= probability_right(mean + k * scale, family) <= 1.0
    assert probability_right(mean + 1e6 * sign * scale, family) == pytest.approx(1.0)
    assert probability_right(mean - 1e6 * sign * scale, family) == pytest.approx(0.0)


def test_an_action_below_the_review_threshold_needs_review() -> None:
    def action(confidence: float) -> ProposedAction:
        return ProposedAction(0, 1, (0.0, 0.0), 3, (1.0, 1.0), 0.1, confidence)

    assert action(REVIEW_BELOW_CONFIDENCE - 0.01).needs_review
    assert not action(REVIEW_BELOW_CONFIDENCE).needs_review
    plan, sk = _plan(), shirt()
    far = propose(plan, _measured(sk, moved_part="left_sleeve_end", moved_size=0.5))
    assert far.actions[0].needs_review
    assert not propose(plan, _measured(sk)).actions[0].needs_review
