"""Operator models: factory specs, replay files (round trip, malformed), recorder, noisy, oracle."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from behaviours.operator_channel import InProcessChannel
from plans.dialogue import Decision, DecisionKind, PromptUpdate, WaitingFor
from plans.operators.factory import make_operator
from plans.operators.replay import ReplayOperator, read_decisions
from skeleton.errors import InputError, SchemaError
from trees.decision_recorder import DecisionRecorder, RecordingChannel


def _prompt(waiting_for: WaitingFor, garment: int = 0, step: int = 0) -> PromptUpdate:
    return PromptUpdate(garment_index=garment, step=step, waiting_for=waiting_for)


@pytest.mark.parametrize(
    ("spec", "fragment"),
    [
        ("", "empty"),
        ("human", "unknown operator"),
        ("oracle:fast", "takes no options"),
        ("noisy:mistake=lots", "mistake='lots'"),
        ("noisy:speed=3", "unknown option 'speed'"),
        ("noisy:delay=1-x", "delay='1-x'"),
        ("noisy:mistake=1.5", "not in 0..1"),
        ("noisy:delay=2-1", "min <= max"),
        ("replay:", "give the decision file"),
        ("oracle", "pass plan="),
    ],
)
def test_factory_rejects_bad_spec_with_a_clear_message(spec: str, fragment: str) -> None:
    with pytest.raises(InputError, match=None) as info:
        make_operator(spec)
    assert fragment in str(info.value)


def test_factory_names_the_missing_replay_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.jsonl"
    with pytest.raises(InputError, match=r"nope\.jsonl"):
        make_operator(f"replay:{missing}")


def _write_lines(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_replay_file_error_names_the_line(tmp_path: Path) -> None:
    good = json.dumps({"kind": "accept_representation", "seq": 0})
    path = _write_lines(tmp_path / "d.jsonl", [good, "", '{"kind": "dance", "seq": 1}'])
    with pytest.raises(SchemaError, match=r"d\.jsonl:3: .*'dance'"):
        read_decisions(path)
    _write_lines(path, [good, "{not json"])
    with pytest.raises(SchemaError, match=r"d\.jsonl:2: not valid JSON"):
        make_operator(f"replay:{path}")
    _write_lines(path, ["[1, 2]"])
    with pytest.raises(SchemaError, match=r"d\.jsonl:1: expected a JSON object"):
        read_decisions(path)
    _write_lines(path, [""])
    with pytest.raises(SchemaError, match="no decisions"):
        read_decisions(path)


def test_recorded_decisions_replay_in_order_one_prompt_at_a_time(tmp_path: Path) -> None:
    recorded = [
        Decision(DecisionKind.MOVE_NODE, seq=3, node_id=2, xy=(10.0, 20.0)),
        Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=4),
        Decision(DecisionKind.PROPOSE_ACTION, seq=5),
        Decision(DecisionKind.RESET_ACTION, seq=6),
        Decision(DecisionKind.DEFINE_ACTION, seq=7, pick_node=1, place_node=3, lift_height_m=0.12),
        Decision(DecisionKind.SEND_ACTION_TO_ROBOT, seq=9),
    ]
    # record through a channel, as a run does
    source = InProcessChannel()
    path = tmp_path / "run" / "decisions.jsonl"
    with DecisionRecorder(path) as recorder:
        channel = RecordingChannel(source, recorder=recorder)
        for d in recorded:
            source.submit(d)
        polled = [channel.poll() for _ in recorded]
        assert channel.poll() is None
    assert polled == recorded
    assert not path.with_name("decisions.jsonl.partial").exists()

    replay = make_operator(f"replay:{path}")
    assert isinstance(replay, ReplayOperator)
    target = InProcessChannel(on_update=replay.on_update)
    replay.attach(target.submit)

    def drain() -> list[DecisionKind]:
        out = []
        while (d := target.poll()) is not None:
            out.append(d.kind)
        return out

    target.publish(_prompt(WaitingFor.REPRESENTATION))
    assert drain() == [DecisionKind.MOVE_NODE, DecisionKind.ACCEPT_REPRESENTATION]
    target.publish(_prompt(WaitingFor.REPRESENTATION))  # re-sent prompt: answered already
    assert drain() == []
    target.publish(_prompt(WaitingFor.PROPOSE_REQUEST))
    assert drain() == [DecisionKind.PROPOSE_ACTION]
    target.publish(_prompt(WaitingFor.PROPOSAL_DECISION))
    assert drain() == [DecisionKind.RESET_ACTION]
    target.publish(_prompt(WaitingFor.OPERATOR_ACTION))
    assert drain() == [DecisionKind.DEFINE_ACTION, DecisionKind.SEND_ACTION_TO_ROBOT]
    assert replay.remaining == 0
    # the fields survive the round trip
    assert read_decisions(path)[4].lift_height_m == pytest.approx(0.12)
    assert read_decisions(path)[0].xy == (10.0, 20.0)


# -- oracle and noisy operators -------------------------------------------------------------

PLANS = Path(__file__).resolve().parents[2] / "plans"


class _Harness:
    """An operator attached to an in-process channel; collects what it sends."""

    def __init__(self, operator: object) -> None:
        from plans.operators.base import OperatorModel

        assert isinstance(operator, OperatorModel)
        self.op = operator
        self.channel = InProcessChannel(on_update=operator.on_update)
        operator.attach(self.channel.submit)

    def show(self, update: object) -> None:
        self.channel.publish(update)  # type: ignore[arg-type]

    def sent(self) -> list[Decision]:
        out = []
        while (dec := self.channel.poll()) is not None:
            out.append(dec)
        return out


def _plan_and_truth() -> tuple[object, dict[str, tuple[float, float]]]:
    from plans.plan import load_plan

    plan = load_plan(PLANS / "short_sleeve_top_2step.json")
    truth = {nd.part: nd.xy for nd in plan.reference.nodes if nd.part is not None}
    return plan, truth


def _shown(plan: object, step: int, pick_node: int, place_node: int) -> object:
    from plans.dialogue import ProposalUpdate

    ref = plan.reference  # type: ignore[attr-defined]
    return ProposalUpdate(
        garment_index=0,
        step=step,
        pick_node=pick_node,
        place_node=place_node,
        pick_xy=ref.node(pick_node).xy,
        place_xy=ref.node(place_node).xy,
        lift_height_m=0.1,
        confidence=0.9,
    )


def test_oracle_accepts_a_right_proposal_and_replaces_a_wrong_one() -> None:
    from plans.dialogue import GroundTruthUpdate, SkeletonUpdate

    plan, truth = _plan_and_truth()
    h = _Harness(make_operator("oracle", plan=plan))  # type: ignore[arg-type]
    h.show(GroundTruthUpdate(0, "short_sleeve_top", truth))
    h.show(SkeletonUpdate(0, plan.reference))  # type: ignore[attr-defined]
    h.show(_prompt(WaitingFor.REPRESENTATION))
    assert [x.kind for x in h.sent()] == [DecisionKind.ACCEPT_REPRESENTATION]
    h.show(_prompt(WaitingFor.PROPOSE_REQUEST))
    assert [x.kind for x in h.sent()] == [DecisionKind.PROPOSE_ACTION]
    h.show(_shown(plan, 0, 1, 3))  # left sleeve to chest: what the plan says
    h.show(_prompt(WaitingFor.PROPOSAL_DECISION))
    assert [x.kind for x in h.sent()] == [DecisionKind.SEND_ACTION_TO_ROBOT]

    h.show(_prompt(WaitingFor.PROPOSE_REQUEST, step=1))
    h.sent()
    h.show(_shown(plan, 1, 1, 3))  # step 1 wants the RIGHT sleeve: wrong part
    h.show(_prompt(WaitingFor.PROPOSAL_DECISION, step=1))
    assert [x.kind for x in h.sent()] == [DecisionKind.RESET_ACTION]
    h.show(_prompt(WaitingFor.OPERATOR_ACTION, step=1))
    define, send = h.sent()
    assert (
        define.kind is DecisionKind.DEFINE_ACTION and send.kind is DecisionKind.SEND_ACTION_TO_ROBOT
    )
    assert (define.pick_node, define.place_node) == (2, 3)  # snapped to the right nodes
    assert define.lift_height_m == pytest.approx(0.1)
    h.show(_prompt(WaitingFor.OPERATOR_ACTION, step=1))  # re-sent prompt: answered once only
    assert h.sent() == []


def test_oracle_rejects_a_skeleton_without_the_needed_part_and_defines_the_plan() -> None:
    from plans.dialogue import GroundTruthUpdate, SkeletonUpdate

    plan, truth = _plan_and_truth()
    truth = dict(truth)
    truth["left_sleeve_end"] = (40.0, 300.0)  # far from every skeleton node
    h = _Harness(make_operator("oracle", plan=plan))  # type: ignore[arg-type]
    h.show(GroundTruthUpdate(0, "short_sleeve_top", truth))
    h.show(SkeletonUpdate(0, plan.reference))  # type: ignore[attr-defined]
    h.show(_prompt(WaitingFor.REPRESENTATION))
    assert [x.kind for x in h.sent()] == [DecisionKind.REJECT_REPRESENTATION]
    h.show(_prompt(WaitingFor.NEW_PLAN))
    sent = h.sent()
    assert [x.kind for x in sent] == [
        DecisionKind.DEFINE_ACTION,
        DecisionKind.ADD_ACTION_TO_PLAN,
        DecisionKind.DEFINE_ACTION,
        DecisionKind.ADD_ACTION_TO_PLAN,
        DecisionKind.SAVE_PLAN,
    ]
    first, second = sent[0], sent[2]
    assert first.pick_node is None and first.pick_xy == (40.0, 300.0)  # off-node, from truth
    assert first.place_node == 3 and second.pick_node == 2
    assert [x.seq for x in sent] == sorted({x.seq for x in sent})


def test_noisy_operator_delays_errs_and_disconnects_on_its_injected_clock() -> None:
    from plans.dialogue import GroundTruthUpdate, SkeletonUpdate
    from plans.operators.noisy import NoisyOperator

    plan, truth = _plan_and_truth()
    op = make_operator(
        "noisy:mistake=1,delay=2-2,disconnect=1000,disconnect_s=5",
        plan=plan,  # type: ignore[arg-type]
        rng_seed=3,
    )
    assert isinstance(op, NoisyOperator)
    h = _Harness(op)
    op.tick(0.0)
    h.show(GroundTruthUpdate(0, "short_sleeve_top", truth))
    h.show(SkeletonUpdate(0, plan.reference))  # type: ignore[attr-defined]
    h.show(_prompt(WaitingFor.REPRESENTATION))
    assert h.sent() == []  # not yet: a 2 s response delay
    op.tick(1.0)  # the disconnect process fires (rate 1000/s)
    assert not op.wants_connection
    op.tick(2.5)  # due, but offline: held back
    assert h.sent() == []
    op.tick(6.5)  # reconnected
    assert op.wants_connection
    (decision,) = h.sent()
    assert decision.kind is DecisionKind.REJECT_REPRESENTATION  # mistake rate 1 flips it
    assert op.mistakes == 1 and op.disconnects == 1
