"""The oracle with partial ground truth (a labelled photo hides parts) and its tolerance."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from plans.dialogue import GroundTruthUpdate, ProposalUpdate, SkeletonUpdate
from plans.operators.factory import make_operator
from plans.operators.oracle import OracleOperator
from plans.plan import FoldingPlan, load_plan
from skeleton.errors import InputError

PLANS = Path(__file__).resolve().parents[2] / "plans"


@pytest.fixture
def plan() -> FoldingPlan:
    return load_plan(PLANS / "short_sleeve_top_2step.json")


def _truth(plan: FoldingPlan) -> dict[str, tuple[float, float]]:
    """The reference garment's own parts: the garment is the reference itself."""
    return {nd.part: nd.xy for nd in plan.reference.nodes if nd.part is not None}


def _oracle(
    plan: FoldingPlan, truth: dict[str, tuple[float, float]], **kw: float | None
) -> OracleOperator:
    oracle = OracleOperator(plan, **kw)
    oracle.observe(GroundTruthUpdate(0, plan.garment_class.value, truth))
    oracle.observe(SkeletonUpdate(0, plan.reference))
    return oracle


def _shown(plan: FoldingPlan, step: int, *, shift_px: float = 0.0) -> ProposalUpdate:
    action = plan.actions[step]
    pick = plan.reference.node(action.pick_node).xy
    place = plan.reference.node(action.place_node).xy
    return ProposalUpdate(
        0, step, action.pick_node, action.place_node, (pick[0] + shift_px, pick[1]), place, 0.1, 0.9
    )


def test_a_proposal_onto_the_right_parts_is_right_and_one_far_off_is_wrong(
    plan: FoldingPlan,
) -> None:
    oracle = _oracle(plan, _truth(plan))
    assert oracle.proposal_is_right(_shown(plan, 0))
    size = plan.reference.frame.size_px
    assert not oracle.proposal_is_right(_shown(plan, 0, shift_px=0.3 * size))


def test_the_tolerance_given_is_the_one_proposals_are_judged_by(plan: FoldingPlan) -> None:
    # a pick 0.15 garment sizes off its part: wrong at the default 0.10, right at 0.20
    size = plan.reference.frame.size_px
    shown = _shown(plan, 0, shift_px=0.15 * size)
    assert not _oracle(plan, _truth(plan)).proposal_is_right(shown)
    lenient = make_operator("oracle", plan=plan, node_tolerance=0.2)
    assert isinstance(lenient, OracleOperator)
    lenient.observe(GroundTruthUpdate(0, plan.garment_class.value, _truth(plan)))
    lenient.observe(SkeletonUpdate(0, plan.reference))
    assert lenient.proposal_is_right(shown)


def test_a_tolerance_in_pixels_judges_proposals_and_representations(plan: FoldingPlan) -> None:
    # the same pick 0.15 garment sizes off: wrong within 0.10 sizes' pixels, right within 0.20
    size = plan.reference.frame.size_px
    shown = _shown(plan, 0, shift_px=0.15 * size)
    assert not _oracle(plan, _truth(plan), node_tolerance_px=0.1 * size).proposal_is_right(shown)
    lenient_oracle = make_operator("oracle", plan=plan, node_tolerance_px=0.2 * size)
    assert isinstance(lenient_oracle, OracleOperator)
    lenient_oracle.observe(GroundTruthUpdate(0, plan.garment_class.value, _truth(plan)))
    lenient_oracle.observe(SkeletonUpdate(0, plan.reference))
    assert lenient_oracle.proposal_is_right(shown)
    # the skeleton's nodes judged against truth shifted by 0.15 sizes: usable within 0.2
    moved = {k: (x + 0.15 * size, y) for k, (x, y) in _truth(plan).items()}
    assert _oracle(plan, moved, node_tolerance_px=0.2 * size).representation_is_usable(0)
    assert not _oracle(plan, moved, node_tolerance_px=0.1 * size).representation_is_usable(0)
    with pytest.raises(InputError, match="node_tolerance_px"):
        OracleOperator(plan, node_tolerance_px=0.0)


def test_a_step_whose_part_has_no_ground_truth_is_not_judged_wrong(plan: FoldingPlan) -> None:
    truth = _truth(plan)
    pick_part = plan.reference.node(plan.actions[0].pick_node).part
    assert pick_part is not None
    del truth[pick_part]  # hidden on the photo: nobody labelled it
    oracle = _oracle(plan, truth)
    size = plan.reference.frame.size_px
    assert oracle.proposal_is_right(_shown(plan, 0, shift_px=0.3 * size))
    assert oracle.representation_is_usable(0)


def test_an_action_defined_for_a_hidden_part_stays_inside_the_image(plan: FoldingPlan) -> None:
    truth = _truth(plan)
    pick_part = plan.reference.node(plan.actions[0].pick_node).part
    assert pick_part is not None
    del truth[pick_part]
    # this garment's frame lies at the image's right edge: the reference position carried
    # over by frame, plus a garment size of offset, falls outside the image
    w, h = plan.reference.image_size
    frame = plan.reference.frame
    shifted = replace(frame, origin_xy=(w - 1.0, frame.origin_xy[1]))
    far = replace(plan, actions=(replace(plan.actions[0], pick_offset_uv=(1.0, 0.0)),))
    oracle = OracleOperator(far)
    oracle.observe(GroundTruthUpdate(0, plan.garment_class.value, truth))
    oracle.observe(SkeletonUpdate(0, replace(plan.reference, frame=shifted)))
    assert shifted.to_image((1.0, 0.0))[0] > w  # where the frame alone would put it
    x, y = oracle.target_xy(0, far.actions[0], pick=True)
    assert 0 <= x <= w - 1 and 0 <= y <= h - 1
