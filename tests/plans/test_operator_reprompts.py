"""Scripted operators answer every prompt they are shown, a prompt again too (its next
``attempt``: a reminder, a reset while defining), but never the same prompt twice (a re-send
after a reconnect); the noisy operator's mistakes flip verdicts only."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from behaviours.operator_channel import InProcessChannel
from plans.dialogue import Decision, DecisionKind, PromptUpdate, WaitingFor
from plans.operators.base import OperatorModel
from plans.operators.factory import make_operator
from plans.operators.noisy import NoiseProfile, NoisyOperator
from plans.operators.oracle import OracleOperator
from plans.operators.replay import ReplayOperator
from plans.plan import FoldingPlan, load_plan

PLANS = Path(__file__).resolve().parents[2] / "plans"


@pytest.fixture
def plan() -> FoldingPlan:
    return load_plan(PLANS / "short_sleeve_top_2step.json")


class Asked:
    """Shows prompts to a model attached to an in-process channel; returns what it answered."""

    def __init__(self, model: OperatorModel) -> None:
        self._model = model
        self._channel = InProcessChannel()
        model.attach(self._channel.submit)

    def __call__(self, prompt: PromptUpdate) -> list[DecisionKind]:
        self._model.on_update(prompt)
        self._model.tick(0.0)
        kinds = []
        while (decision := self._channel.poll()) is not None:
            kinds.append(decision.kind)
        return kinds


def _prompt(waiting_for: WaitingFor, attempt: int = 0) -> PromptUpdate:
    return PromptUpdate(garment_index=0, step=0, waiting_for=waiting_for, attempt=attempt)


@pytest.mark.parametrize("spec", ["oracle", "noisy:mistake=0"])
def test_a_model_answers_a_prompt_again_but_not_a_resent_one(spec: str, plan: FoldingPlan) -> None:
    answered = Asked(make_operator(spec, plan=plan))
    first = _prompt(WaitingFor.PROPOSE_REQUEST)
    assert answered(first) == [DecisionKind.PROPOSE_ACTION]
    assert answered(first) == []  # re-sent after a reconnect: answered already
    assert answered(_prompt(WaitingFor.PROPOSE_REQUEST, attempt=1)) == [DecisionKind.PROPOSE_ACTION]


def _d(kind: DecisionKind) -> Decision:
    return Decision(kind=kind, seq=0)


def test_the_replay_answers_a_prompt_again_with_the_decisions_that_followed() -> None:
    replay = ReplayOperator(
        [
            _d(DecisionKind.DEFINE_ACTION),
            _d(DecisionKind.RESET_ACTION),  # the recorded operator changed their mind ...
            _d(DecisionKind.DEFINE_ACTION),  # ... and was prompted again
            _d(DecisionKind.SEND_ACTION_TO_ROBOT),
        ]
    )
    answered = Asked(replay)
    define = WaitingFor.OPERATOR_ACTION
    assert answered(_prompt(define)) == [DecisionKind.DEFINE_ACTION, DecisionKind.RESET_ACTION]
    assert answered(_prompt(define)) == []
    assert answered(_prompt(define, attempt=1)) == [
        DecisionKind.DEFINE_ACTION,
        DecisionKind.SEND_ACTION_TO_ROBOT,
    ]


def test_noisy_mistakes_flip_verdicts_but_never_the_send_of_a_defined_action(
    plan: FoldingPlan,
) -> None:
    def always_wrong() -> NoisyOperator:
        return NoisyOperator(
            OracleOperator(plan),
            profile=NoiseProfile(mistake_rate=1.0),
            rng=np.random.default_rng(0),
        )

    # the oracle sees no skeleton for the garment: it would reject the representation
    assert Asked(always_wrong())(_prompt(WaitingFor.REPRESENTATION)) == [
        DecisionKind.ACCEPT_REPRESENTATION
    ]
    # a reset instead of the send would discard the operator's own action and stall the wait
    defined = Asked(always_wrong())(_prompt(WaitingFor.OPERATOR_ACTION))
    assert defined == [DecisionKind.DEFINE_ACTION, DecisionKind.SEND_ACTION_TO_ROBOT]


def test_the_oracle_keeps_only_the_current_garments_view(plan: FoldingPlan) -> None:
    from plans.dialogue import GroundTruthUpdate

    oracle = OracleOperator(plan)
    for garment in range(50):
        oracle.observe(
            GroundTruthUpdate(garment, "short_sleeve_top", {"chest": (1.0, float(garment))})
        )
        oracle.is_new_prompt(
            PromptUpdate(garment_index=garment, step=0, waiting_for=WaitingFor.REPRESENTATION)
        )
    # a run of hundreds of garments must not keep every garment's skeleton and truth
    assert list(oracle._truth) == [49]
    assert {key[0] for key in oracle._answered} == {49}
