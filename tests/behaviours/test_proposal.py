"""ProposeAction on a real skeleton of the dry-run garment: the plan's step proposed, shown and
counted; no skeleton or no credible match leaves no action (the wait then counts a proposal
error); preemption discards a late proposal."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from py_trees.common import Status

from baxter.dry_run_backend import DryRunBackend
from behaviours import blackboard_keys as K
from behaviours.perception import default_extract
from behaviours.proposal import ProposeAction, default_propose
from behaviours.workflow_state import GarmentTally, ShownAction
from plans.dialogue import ProposalUpdate
from plans.plan import FoldingPlan, load_plan
from skeleton.errors import FoldtreeError
from skeleton.graph import SkeletonGraph
from tests.behaviours.conftest import JOB
from tests.behaviours.leaf_rig import ShowingChannel, board_client, run_to_end

PLANS = Path(__file__).resolve().parents[2] / "plans"


@pytest.fixture
def plan() -> FoldingPlan:
    return load_plan(PLANS / "short_sleeve_top_2step.json")


@pytest.fixture
def skeleton(dry_run: DryRunBackend) -> SkeletonGraph:
    return default_extract(dry_run.capture_image(), JOB.garment_class)


def _propose(
    channel: ShowingChannel,
    plan: FoldingPlan,
    skeleton: SkeletonGraph | None,
    *,
    step: int = 1,
    **kwargs: object,
) -> tuple[ProposeAction, GarmentTally]:
    board = board_client([K.PLAN, K.SKELETON, K.STEP, K.CURRENT_JOB, K.TALLY, K.CURRENT_ACTION])
    board.set(K.PLAN, plan)
    board.set(K.SKELETON, skeleton)
    board.set(K.STEP, step)
    board.set(K.CURRENT_JOB, JOB)
    board.set(K.CURRENT_ACTION, "the previous step's action")
    tally = GarmentTally(JOB, plan_steps=len(plan.actions), started_s=0.0)
    board.set(K.TALLY, tally)
    leaf = ProposeAction(channel=channel, **kwargs)  # type: ignore[arg-type]
    leaf.setup()
    return leaf, tally


def _current_action() -> ShownAction | None:
    action: ShownAction | None = board_client([K.CURRENT_ACTION]).get(K.CURRENT_ACTION)
    return action


def test_the_plans_step_is_proposed_on_the_skeleton_shown_and_counted(
    channel: ShowingChannel, plan: FoldingPlan, skeleton: SkeletonGraph
) -> None:
    leaf, tally = _propose(channel, plan, skeleton, step=1)
    assert run_to_end(leaf) == Status.SUCCESS
    action = _current_action()
    expected, _ = default_propose(plan, skeleton, 1)
    assert action == expected and action is not None
    assert action.step == 1 and action.source == "proposal"
    assert action.lift_height_m == pytest.approx(plan.actions[1].lift_height_m)
    assert action.pick_node is not None and action.pick_xy == skeleton.node(action.pick_node).xy
    assert tally.proposals_shown == 1
    (shown,) = channel.of_type(ProposalUpdate)
    assert shown == action.to_update(JOB.index)
    assert leaf.feedback_message.startswith(
        f"proposed step 1: node {action.pick_node} -> {action.place_node}"
    )


def test_without_a_skeleton_nothing_is_proposed_and_the_reason_is_given(
    channel: ShowingChannel, plan: FoldingPlan
) -> None:
    leaf, tally = _propose(channel, plan, None)
    assert run_to_end(leaf) == Status.SUCCESS
    assert _current_action() is None  # the previous step's action is not shown again
    assert tally.proposals_shown == 1  # shown as "nothing credible": counted as shown
    assert channel.of_type(ProposalUpdate) == []
    assert leaf.feedback_message == "no credible proposal: there is no skeleton"


def test_a_skeleton_of_another_shape_gives_no_credible_proposal(
    channel: ShowingChannel, skeleton: SkeletonGraph
) -> None:
    trousers = load_plan(PLANS / "trousers_2step.json")  # node ids the top's skeleton lacks
    action, reason = default_propose(trousers, skeleton, 0)
    assert action is None and reason


def test_preempting_a_proposal_discards_it(
    channel: ShowingChannel, plan: FoldingPlan, skeleton: SkeletonGraph
) -> None:
    gate, finished = threading.Event(), threading.Event()

    def slow(p: FoldingPlan, s: SkeletonGraph, step: int) -> tuple[ShownAction | None, str]:
        gate.wait(10.0)
        finished.set()
        return default_propose(p, s, step)

    leaf, tally = _propose(channel, plan, skeleton, propose=slow)
    try:
        leaf.tick_once()
        assert leaf.status == Status.RUNNING and leaf.feedback_message == "proposing the action"
        leaf.stop(Status.INVALID)
        gate.set()
        assert finished.wait(10.0)
    finally:
        leaf.shutdown()
    assert _current_action() is None and tally.proposals_shown == 0
    assert channel.published == []


def test_propose_action_needs_a_channel() -> None:
    with pytest.raises(FoldtreeError, match="needs an operator channel"):
        ProposeAction(channel=None).setup()
