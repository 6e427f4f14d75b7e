"""The run's bookkeeping leaves: the plan and garments put on the board, a garment laid on the
dry-run workcell (its ground truth shown), Table I's errors counted, garments and the run
closed."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest
from py_trees.common import Status

from baxter.backend import GarmentLayout
from baxter.dry_run_backend import DryRunBackend
from behaviours import blackboard_keys as K
from behaviours.bookkeeping import CountError, FinishGarment, FinishRun, InitialiseRun, LayGarment
from behaviours.workflow_state import GarmentOutcome, GarmentTally
from plans.dialogue import GroundTruthUpdate, PromptUpdate, WaitingFor
from plans.plan import FoldingPlan, load_plan
from skeleton.errors import FoldtreeError
from skeleton.graph import XY
from tests.behaviours.conftest import JOB
from tests.behaviours.leaf_rig import (
    FakeClock,
    ShowingChannel,
    board_client,
    run_to_end,
)

PLANS = Path(__file__).resolve().parents[2] / "plans"


@pytest.fixture
def plan() -> FoldingPlan:
    return load_plan(PLANS / "short_sleeve_top_2step.json")


def test_initialise_run_puts_the_plan_its_steps_and_the_garments_on_the_board(
    plan: FoldingPlan,
) -> None:
    second = JOB.__class__(index=1, item="item", repeat=1, garment_class=JOB.garment_class)
    leaf = InitialiseRun(plan=plan, jobs=[JOB, second])
    leaf.setup()
    leaf.tick_once()
    assert leaf.status == Status.SUCCESS
    board = board_client([K.PLAN, K.PLAN_STEPS, K.GARMENT_JOBS, K.RESULTS])
    assert board.get(K.PLAN) is plan
    assert board.get(K.PLAN_STEPS) == [0, 1]
    assert board.get(K.GARMENT_JOBS) == [JOB, second]
    assert board.get(K.RESULTS) == []
    assert leaf.feedback_message == "2-step plan, 2 garment(s)"


def test_initialise_run_refuses_a_missing_or_empty_plan(plan: FoldingPlan) -> None:
    with pytest.raises(FoldtreeError, match="needs a folding plan"):
        InitialiseRun(plan=None, jobs=[JOB]).setup()
    empty = dataclasses.replace(plan, actions=())
    with pytest.raises(FoldtreeError, match="has no actions"):
        InitialiseRun(plan=empty, jobs=[JOB]).setup()


def _lay(stage: object, channel: ShowingChannel, plan: FoldingPlan) -> LayGarment:
    board = board_client([K.CURRENT_JOB, K.PLAN, K.SKELETON_ERROR, K.STEP, K.CURRENT_ACTION])
    board.set(K.CURRENT_JOB, JOB)
    board.set(K.PLAN, plan)
    board.set(K.SKELETON_ERROR, "from the garment before")
    board.set(K.STEP, 1)
    leaf = LayGarment(stage=stage, channel=channel, clock=FakeClock(50.0))  # type: ignore[arg-type]
    leaf.setup()
    return leaf


def test_lay_garment_starts_a_fresh_tally_and_shows_the_ground_truth(
    dry_run: DryRunBackend, channel: ShowingChannel, plan: FoldingPlan
) -> None:
    leaf = _lay(dry_run, channel, plan)
    assert run_to_end(leaf) == Status.SUCCESS
    board = board_client([K.TALLY, K.GROUND_TRUTH, K.SKELETON_ERROR, K.STEP, K.NEW_PLAN_ACTIONS])
    tally: GarmentTally = board.get(K.TALLY)
    assert tally.job == JOB and tally.plan_steps == 2 and tally.started_s == 50.0
    assert tally.executed == [] and tally.representation_accepted is None
    assert board.get(K.SKELETON_ERROR) == "" and board.get(K.STEP) == 0
    assert board.get(K.NEW_PLAN_ACTIONS) == []
    truth = board.get(K.GROUND_TRUTH)
    assert set(truth) == {"neck", "chest", "hem", "left_sleeve_end", "right_sleeve_end"}
    (prompt,) = channel.of_type(PromptUpdate)
    assert prompt.waiting_for is WaitingFor.NOTHING and "laying garment 'item'" in prompt.message
    (shown,) = channel.of_type(GroundTruthUpdate)
    assert shown.points_xy == truth and shown.garment_class == "short_sleeve_top"
    assert leaf.feedback_message == "garment 0 (item, repeat 1) laid"


class PersonAtTheRobot:
    """A real stage: a person lays the garment; nobody knows where its parts are."""

    def __init__(self) -> None:
        self.laid: list[GarmentLayout] = []

    def lay_garment(self, garment: GarmentLayout) -> Mapping[str, XY] | None:
        self.laid.append(garment)
        return None


def test_a_stage_without_ground_truth_shows_none(
    channel: ShowingChannel, plan: FoldingPlan
) -> None:
    person = PersonAtTheRobot()
    leaf = _lay(person, channel, plan)
    assert run_to_end(leaf) == Status.SUCCESS
    assert person.laid == [JOB]
    assert board_client([K.GROUND_TRUTH]).get(K.GROUND_TRUTH) is None
    assert channel.of_type(GroundTruthUpdate) == []


def test_lay_garment_needs_a_stage(channel: ShowingChannel) -> None:
    with pytest.raises(FoldtreeError, match="needs a garment stage"):
        LayGarment(stage=None, channel=channel, clock=FakeClock()).setup()


def test_count_error_counts_each_kind_in_the_tally() -> None:
    board = board_client([K.TALLY])
    tally = GarmentTally(JOB, plan_steps=2, started_s=0.0)
    board.set(K.TALLY, tally)
    proposal = CountError("Proposal error", kind="proposal")
    proposal.tick_once()
    proposal.tick_once()
    representation = CountError("Representation error", kind="representation")
    representation.tick_once()
    assert proposal.status == representation.status == Status.SUCCESS
    assert tally.proposal_errors == 2 and tally.representation_accepted is False
    assert proposal.feedback_message == "proposal error counted (2)"
    assert representation.feedback_message == "representation error counted"


def test_count_error_without_a_garment_fails_and_an_unknown_kind_is_refused() -> None:
    leaf = CountError("Proposal error", kind="proposal")
    leaf.tick_once()
    assert leaf.status == Status.FAILURE and leaf.feedback_message == "no garment is being folded"
    with pytest.raises(FoldtreeError, match="'typo'"):
        CountError("x", kind="typo")  # type: ignore[arg-type]


def test_finish_garment_builds_the_outcome_appends_it_and_hands_it_on() -> None:
    board = board_client(
        [K.TALLY, K.REPRESENTATION_ACCEPTED, K.BEFORE_IMAGE, K.AFTER_IMAGE, K.SKELETON, K.RESULTS]
    )
    tally = GarmentTally(JOB, plan_steps=2, started_s=10.0, proposal_errors=1)
    board.set(K.TALLY, tally)
    board.set(K.REPRESENTATION_ACCEPTED, True)
    before, after = np.zeros((2, 2, 3), np.uint8), np.ones((2, 2, 3), np.uint8)
    board.set(K.BEFORE_IMAGE, before)
    board.set(K.AFTER_IMAGE, after)
    handed: list[GarmentOutcome] = []
    clock = FakeClock(14.5)
    leaf = FinishGarment(clock=clock, on_done=handed.append)
    leaf.tick_once()
    assert leaf.status == Status.SUCCESS
    (kept,) = board.get(K.RESULTS)
    (outcome,) = handed
    assert kept == outcome  # the same counts and actions ...
    assert kept.before_image is None and kept.after_image is None  # ... without the images
    assert outcome.job == JOB and outcome.representation_accepted
    assert outcome.proposals_correct == 1 and outcome.duration_s == pytest.approx(4.5)
    assert outcome.before_image is before and outcome.after_image is after
    assert leaf.feedback_message == ("garment 0: representation accepted, 1/2 proposals correct")


def test_finish_garment_keeps_a_counted_representation_error() -> None:
    board = board_client([K.TALLY, K.REPRESENTATION_ACCEPTED])
    tally = GarmentTally(JOB, plan_steps=2, started_s=0.0, representation_accepted=False)
    board.set(K.TALLY, tally)
    board.set(K.REPRESENTATION_ACCEPTED, True)  # the operator's later verdict does not undo it
    leaf = FinishGarment(clock=FakeClock())
    leaf.tick_once()
    (outcome,) = board_client([K.RESULTS]).get(K.RESULTS)
    assert not outcome.representation_accepted and outcome.proposals_correct == 0


def test_finish_garment_without_a_garment_fails() -> None:
    leaf = FinishGarment(clock=FakeClock())
    leaf.tick_once()
    assert leaf.status == Status.FAILURE and leaf.feedback_message == "no garment is being folded"


def test_finish_run_tells_the_operator_how_many_garments_were_folded(
    channel: ShowingChannel,
) -> None:
    board = board_client([K.RESULTS])
    board.set(K.RESULTS, ["a", "b", "c"])
    leaf = FinishRun(channel=channel)
    leaf.tick_once()
    assert leaf.status == Status.SUCCESS
    (prompt,) = channel.of_type(PromptUpdate)
    assert prompt.message == "run complete: 3 garment(s) folded" and prompt.garment_index == 2
    assert leaf.feedback_message == "run complete: 3 garment(s)"
