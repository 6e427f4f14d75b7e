"""The in-process operator channel: exactly-once decisions, non-blocking, state on reconnect."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from behaviours.operator_channel import InProcessChannel
from plans.dialogue import (
    CameraImageUpdate,
    Decision,
    DecisionKind,
    OperatorUpdate,
    PromptUpdate,
    WaitingFor,
)
from skeleton.errors import InputError


def test_decision_json_round_trip() -> None:
    d = Decision(
        DecisionKind.DEFINE_ACTION,
        7,
        pick_node=1,
        place_node=3,
        lift_height_m=0.12,
        pick_xy=(1.5, 2.5),
    )
    assert Decision.from_json_dict(d.to_json_dict()) == d


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"seq": 1}, "'kind'"),
        ({"kind": "dance", "seq": 1}, "'dance'"),
        ({"kind": "stop", "seq": "1"}, "'seq'"),
        ({"kind": "move_node", "seq": 1, "node_id": 2, "xy": [1]}, "'xy'"),
        ({"kind": "define_action", "seq": 1, "pick_node": 1.5}, "'pick_node'"),
        ({"kind": "set_lift_height", "seq": 1, "lift_height_m": "high"}, "'lift_height_m'"),
    ],
)
def test_malformed_decision_names_the_field(doc: dict[str, object], message: str) -> None:
    with pytest.raises(InputError, match=message):
        Decision.from_json_dict(doc)  # type: ignore[arg-type]


def test_resent_decision_is_delivered_once() -> None:
    ch = InProcessChannel()
    d = Decision(DecisionKind.ACCEPT_REPRESENTATION, 0)
    assert ch.submit(d)
    assert not ch.submit(d)  # re-sent after a reconnect
    assert ch.poll() == d
    assert ch.poll() is None


def test_decisions_from_many_threads_are_each_delivered_once() -> None:
    """Four senders, each numbering its own decisions and sending each twice: every one of
    the 2000 arrives exactly once, each sender's in its order."""
    ch = InProcessChannel()
    seqs = list(range(2000))
    accepted = [0] * 4

    def worker(sender: int) -> None:
        for s in seqs[sender::4]:
            d = Decision(DecisionKind.MOVE_NODE, s, node_id=0, xy=(float(sender), 0.0))
            accepted[sender] += ch.submit(d, sender=sender)
            accepted[sender] += ch.submit(d, sender=sender)  # the re-send is dropped

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    got: list[Decision] = []
    while (d := ch.poll()) is not None:
        got.append(d)
    assert sorted(d.seq for d in got) == seqs  # all 2000, none twice
    assert accepted == [500] * 4
    for sender in range(4):
        mine = [d.seq for d in got if d.xy == (float(sender), 0.0)]
        assert mine == seqs[sender::4]  # in the order sent


def test_one_sender_cannot_poison_another_and_stop_is_never_dropped() -> None:
    ch = InProcessChannel()
    assert ch.submit(Decision(DecisionKind.RESET_ACTION, 2**53 - 1), sender="hostile")
    assert ch.submit(Decision(DecisionKind.PROPOSE_ACTION, 0), sender="operator")
    assert ch.submit(Decision(DecisionKind.STOP, 5), sender="hostile")  # below its highest
    kinds = [d.kind for d in iter(ch.poll, None)]
    assert kinds == [DecisionKind.RESET_ACTION, DecisionKind.PROPOSE_ACTION, DecisionKind.STOP]


def test_a_decision_for_a_prompt_that_is_not_shown_is_refused_naming_both() -> None:
    ch = InProcessChannel()
    ch.publish(PromptUpdate(0, 0, WaitingFor.REPRESENTATION, prompt_id=ch.new_prompt_id()))
    stale = Decision(DecisionKind.ACCEPT_REPRESENTATION, 0, prompt_id=12345)
    reason = ch.accept(stale, "headset")
    assert reason is not None and "answers prompt 12345" in reason
    assert ch.poll() is None
    # its seq counts as received: the sender must not send it again
    assert "dropped as a re-send" in str(ch.accept(stale, "headset"))


def test_prompt_ids_never_repeat_across_channels() -> None:
    a, b = InProcessChannel(), InProcessChannel()
    ids = [a.new_prompt_id() for _ in range(100)] + [b.new_prompt_id() for _ in range(100)]
    assert len(set(ids)) == 200 and all(0 < i < 2**53 for i in ids)


def test_reconnect_resends_latest_update_of_each_kind() -> None:
    seen: list[OperatorUpdate] = []
    ch = InProcessChannel(on_update=seen.append)
    ch.set_connected(False)
    ch.publish(PromptUpdate(0, 0, WaitingFor.REPRESENTATION))
    ch.publish(PromptUpdate(0, 1, WaitingFor.PROPOSE_REQUEST))
    ch.publish(CameraImageUpdate(np.zeros((2, 2, 3), np.uint8), 1.0))
    assert seen == []  # nothing reaches a disconnected operator
    assert not ch.is_connected()
    ch.set_connected(True)
    prompts = [u for u in seen if isinstance(u, PromptUpdate)]
    assert prompts == [PromptUpdate(0, 1, WaitingFor.PROPOSE_REQUEST)]
    assert sum(isinstance(u, CameraImageUpdate) for u in seen) == 1
