"""Operator models: factory specs, replay files (round trip, malformed), recorder, noisy, oracle."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from behaviours.operator_channel import (
    Decision,
    DecisionKind,
    InProcessChannel,
    PromptUpdate,
    WaitingFor,
)
from skeleton.errors import InputError, SchemaError
from trees.operators.factory import make_operator
from trees.operators.recorder import DecisionRecorder, RecordingChannel
from trees.operators.replay import ReplayOperator, read_decisions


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
