"""The operator inbox (the tree's one reader of the channel) and the stop branch's halt."""

from __future__ import annotations

import concurrent.futures
import logging
from collections import deque
from types import SimpleNamespace

import py_trees
import pytest
from py_trees.common import Status

from behaviours import blackboard_keys as K
from behaviours.operator_channel import InProcessChannel
from behaviours.operator_inbox import HaltRobot, OperatorInbox
from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptUpdate, WaitingFor
from skeleton.errors import FoldtreeError

A = DecisionKind
bb = py_trees.blackboard.Blackboard


def _inbox(channel: InProcessChannel | None) -> OperatorInbox:
    inbox = OperatorInbox(channel=channel)
    if channel is not None:
        inbox.setup()
    return inbox


def test_decisions_move_to_the_queue_in_order_and_stop_raises_the_flag() -> None:
    channel = InProcessChannel()
    inbox = _inbox(channel)
    assert bb.get(K.STOP_REQUESTED) is False and list(bb.get(K.PENDING_DECISIONS)) == []
    for seq, kind in enumerate([A.MOVE_NODE, A.STOP, A.ACCEPT_REPRESENTATION]):
        channel.submit(Decision(kind, seq, node_id=0, xy=(1.0, 1.0)))
    inbox.tick_once()
    assert inbox.status == Status.SUCCESS
    assert [d.kind for d in bb.get(K.PENDING_DECISIONS)] == [A.MOVE_NODE, A.ACCEPT_REPRESENTATION]
    assert bb.get(K.STOP_REQUESTED) is True
    assert inbox.feedback_message == "connected; 2 pending, 3 new"
    inbox.tick_once()  # nothing new: the queue is kept for the waits
    assert len(bb.get(K.PENDING_DECISIONS)) == 2 and "0 new" in inbox.feedback_message


def test_the_link_state_is_written_every_tick_and_each_change_logged_once(
    caplog: pytest.LogCaptureFixture,
) -> None:
    channel = InProcessChannel()
    inbox = _inbox(channel)
    assert bb.get(K.OPERATOR_CONNECTED) is True
    with caplog.at_level(logging.INFO, logger="behaviours.operator_inbox"):
        inbox.tick_once()
        channel.set_connected(False)
        inbox.tick_once()
        inbox.tick_once()
        assert bb.get(K.OPERATOR_CONNECTED) is False
        assert inbox.feedback_message.startswith("paused: operator disconnected")
        channel.set_connected(True)
        inbox.tick_once()
        inbox.tick_once()
    assert bb.get(K.OPERATOR_CONNECTED) is True
    assert [r.getMessage() for r in caplog.records] == [
        "operator disconnected",
        "operator reconnected",
    ]


def test_a_missing_queue_is_recreated() -> None:
    channel = InProcessChannel()
    inbox = _inbox(channel)
    bb.unset(K.PENDING_DECISIONS)
    channel.submit(Decision(A.PROPOSE_ACTION, 0))
    inbox.tick_once()
    queue = bb.get(K.PENDING_DECISIONS)
    assert isinstance(queue, deque) and [d.kind for d in queue] == [A.PROPOSE_ACTION]


def test_without_a_channel_setup_fails_with_a_reason_and_update_fails() -> None:
    inbox = OperatorInbox(channel=None)
    with pytest.raises(
        FoldtreeError, match=r"^the operator inbox needs an operator channel; none was given$"
    ):
        inbox.setup()
    inbox.tick_once()
    assert inbox.status == Status.FAILURE and inbox.feedback_message == "no operator channel"


T0 = 100.0  # the clock does not start at 0


def _halt(now: list[float], shown: list[OperatorUpdate], *, job: bool = True) -> HaltRobot:
    halt = HaltRobot(
        channel=InProcessChannel(on_update=shown.append), clock=lambda: now[0], brake_timeout_s=5.0
    )
    if job:
        bb.set(K.CURRENT_JOB, SimpleNamespace(index=4))
    else:
        bb.unset(K.CURRENT_JOB)
    return halt


def test_halt_waits_for_the_braking_fold_then_succeeds_and_tells_the_operator() -> None:
    now, shown = [T0], []
    halt = _halt(now, shown)
    braking: concurrent.futures.Future[None] = concurrent.futures.Future()
    bb.set(K.MOTION_FUTURE, braking)
    halt.tick_once()
    assert halt.status == Status.RUNNING and halt.feedback_message.endswith("robot braking")
    assert shown == [PromptUpdate(4, 0, WaitingFor.NOTHING, "stopped by the operator")]
    now[0] = T0 + 5.0  # exactly the timeout: still braking
    halt.tick_once()
    assert halt.status == Status.RUNNING
    braking.set_result(None)
    halt.tick_once()
    assert halt.status == Status.SUCCESS and halt.feedback_message.endswith("robot at rest")
    assert bb.get(K.HALT_FAILURE) == ""


def test_halt_gives_up_after_its_timeout_and_says_to_check_the_robot() -> None:
    now, shown = [T0], []
    halt = _halt(now, shown)
    bb.set(K.MOTION_FUTURE, concurrent.futures.Future())  # never done
    halt.tick_once()
    now[0] = T0 + 5.1
    halt.tick_once()
    assert halt.status == Status.SUCCESS  # the run must end either way
    failure = bb.get(K.HALT_FAILURE)
    assert failure == (
        "stopped by the operator, but the robot did not report rest within 5 s: check the "
        "robot (its own e-stop) before going near it"
    )
    assert halt.feedback_message == failure


def test_halt_with_nothing_moving_succeeds_at_once_and_without_a_job_names_garment_0() -> None:
    shown: list[OperatorUpdate] = []
    halt = _halt([T0], shown, job=False)
    bb.set(K.MOTION_FUTURE, None)
    halt.tick_once()
    assert halt.status == Status.SUCCESS
    assert [u.garment_index for u in shown if isinstance(u, PromptUpdate)] == [0]


def test_halt_accepts_a_brake_timeout_below_a_second() -> None:
    assert HaltRobot(channel=None, brake_timeout_s=0.5) is not None


@pytest.mark.parametrize("timeout_s", [0.0, -1.0])
def test_halt_needs_a_positive_brake_timeout(timeout_s: float) -> None:
    with pytest.raises(FoldtreeError, match=r"^brake_timeout_s must be > 0 s, got -?\d"):
        HaltRobot(channel=None, brake_timeout_s=timeout_s)


def test_default_names_are_the_ones_docs_tree_md_and_break_at_use() -> None:
    # `--break-at NAME` and the viewer address nodes by these names
    assert OperatorInbox(channel=None).name == "Operator inbox"
    assert HaltRobot(channel=None).name == "Halt robot"


def test_halt_waits_30_s_by_default_as_docs_tree_md_says(caplog: pytest.LogCaptureFixture) -> None:
    now = [T0]
    halt = HaltRobot(channel=None, clock=lambda: now[0])
    bb.set(K.MOTION_FUTURE, concurrent.futures.Future())  # never done
    halt.tick_once()
    now[0] = T0 + 30.0
    halt.tick_once()
    assert halt.status == Status.RUNNING
    now[0] = T0 + 30.01
    with caplog.at_level(logging.ERROR, logger="behaviours.operator_inbox"):
        halt.tick_once()
    assert halt.status == Status.SUCCESS
    assert "did not report rest within 30 s" in bb.get(K.HALT_FAILURE)
    assert [r.getMessage() for r in caplog.records] == [bb.get(K.HALT_FAILURE)]


def test_stop_is_logged_with_its_seq(caplog: pytest.LogCaptureFixture) -> None:
    channel = InProcessChannel()
    inbox = _inbox(channel)
    channel.submit(Decision(A.STOP, seq=41))
    with caplog.at_level(logging.WARNING, logger="behaviours.operator_inbox"):
        inbox.tick_once()
    assert [r.getMessage() for r in caplog.records] == ["operator pressed STOP (seq 41)"]
