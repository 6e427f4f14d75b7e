"""Unattended runs finish: a scripted operator who resets while defining an action is prompted
again and answers; a wait a scripted operator never answers ends the run as failed, naming the
wait and the last decision, after its prompt budget."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from py_trees.common import Status

from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptUpdate, WaitingFor
from plans.operators.oracle import OracleOperator
from plans.plan import FoldingPlan, load_plan
from skeleton.garment_classes import GarmentClass
from tests.trees.tree_rig import Rig
from trees.garment_items import default_items
from trees.operator_wiring import SCRIPTED_PROMPT_BUDGET, SCRIPTED_WAIT_TIMEOUT_S
from trees.run import run_main_job
from trees.run_options import RunOptions

PLANS = Path(__file__).resolve().parents[2] / "plans"


class ChangesItsMind(OracleOperator):
    """Resets every proposal, and resets its first definition of each action before sending
    the second (a person who clicked the wrong node)."""

    def decide(self, prompt: PromptUpdate) -> list[Decision]:
        reset = Decision(kind=DecisionKind.RESET_ACTION, seq=0)
        if prompt.waiting_for is WaitingFor.PROPOSAL_DECISION:
            return [reset]
        if prompt.waiting_for is WaitingFor.OPERATOR_ACTION and prompt.attempt == 0:
            return [self.right_action(prompt.garment_index, prompt.step), reset]
        return super().decide(prompt)


class NeverDefines(OracleOperator):
    """Answers like the oracle, but leaves every request to define an action unanswered."""

    def decide(self, prompt: PromptUpdate) -> list[Decision]:
        if prompt.waiting_for is WaitingFor.PROPOSAL_DECISION:
            return [Decision(kind=DecisionKind.RESET_ACTION, seq=0)]
        if prompt.waiting_for is WaitingFor.OPERATOR_ACTION:
            return []
        return super().decide(prompt)


@pytest.fixture
def plan() -> FoldingPlan:
    return load_plan(PLANS / "short_sleeve_top_2step.json")


def test_a_reset_while_defining_prompts_again_and_the_operator_answers(
    tree_rig: Callable[..., Rig], plan: FoldingPlan
) -> None:
    operator = ChangesItsMind(plan)
    rig = tree_rig(operator=operator)
    # no fake time passes: the run must not depend on a timeout's reminder
    assert rig.run_to_end(timeout_s=60.0) == Status.SUCCESS
    (outcome,) = rig.results()
    assert outcome.proposal_errors == 2
    assert [e.action.source for e in outcome.executed] == ["operator", "operator"]
    attempts = [p.attempt for p in rig.prompts() if p.waiting_for is WaitingFor.OPERATOR_ACTION]
    assert attempts == [0, 1, 0, 1]


class StepClock:
    """Time that passes 1 s per reading: waits time out without the test sleeping."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        self.now_s += 1.0
        return self.now_s


@pytest.mark.timeout(120)
def test_a_wait_the_scripted_operator_never_answers_fails_the_run_naming_it(
    tmp_path: Path, plan: FoldingPlan
) -> None:
    shown: list[OperatorUpdate] = []
    operator = NeverDefines(plan)
    watch = operator.on_update

    def on_update(update: OperatorUpdate) -> None:
        shown.append(update)
        watch(update)

    operator.on_update = on_update  # type: ignore[method-assign]
    options = RunOptions(
        garment_class=GarmentClass.SHORT_SLEEVE_TOP,
        plan=plan,
        out_dir=tmp_path / "run",
        items=default_items(1),
        backend="dry-run",
        tick_period_s=0.0,
    )
    summary = run_main_job(options, operator_model=operator, clock=StepClock())
    assert summary.status == "failed"
    assert summary.message.startswith(
        f"Operator defines action: timed out after {SCRIPTED_PROMPT_BUDGET} prompts: no answer "
        f"for operator_action within {SCRIPTED_WAIT_TIMEOUT_S:.1f} s"
    )
    assert summary.message.endswith("; last decision: #2 reset_action")
    prompts = [
        u
        for u in shown
        if isinstance(u, PromptUpdate) and u.waiting_for is WaitingFor.OPERATOR_ACTION
    ]
    assert [p.attempt for p in prompts] == list(range(SCRIPTED_PROMPT_BUDGET))
