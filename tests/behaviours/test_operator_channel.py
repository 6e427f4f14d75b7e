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
    ch = InProcessChannel()
    seqs = list(range(2000))

    def worker(part: list[int]) -> None:
        for s in part:
            ch.submit(Decision(DecisionKind.MOVE_NODE, s, node_id=0, xy=(0.0, 0.0)))
            ch.submit(Decision(DecisionKind.MOVE_NODE, s, node_id=0, xy=(0.0, 0.0)))

    threads = [threading.Thread(target=worker, args=(seqs[i::4],)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    got = []
    while (d := ch.poll()) is not None:
        got.append(d.seq)
    assert len(got) == len(set(got))  # never twice
    assert got == sorted(got)  # in order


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
