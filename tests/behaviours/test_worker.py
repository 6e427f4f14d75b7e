"""WorkerBehaviour: work submitted in initialise(), RUNNING until its future is done, the result
or a FoldtreeError turned into a status, and preemption cancelling the work."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import py_trees
import pytest
from py_trees.common import Access, Status

from behaviours.worker import WorkerBehaviour, get_or, register_keys
from skeleton.errors import FoldtreeError
from tests.behaviours.leaf_rig import tick_until_done

WAIT_S = 10.0


class Gated(WorkerBehaviour):
    """Work that waits for ``gate`` (or for cancel_work), then returns ``result`` or raises
    ``error``."""

    def __init__(self, *, result: Any = "done", error: BaseException | None = None) -> None:
        super().__init__(name="Gated work")
        self.gate = threading.Event()
        self.started = threading.Event()
        self.result = result
        self.error = error
        self.done_with: list[Any] = []
        self.cancelled = 0

    def start_work(self) -> Callable[[], Any]:
        gate, started = self.gate, self.started

        def work() -> Any:
            started.set()
            if not gate.wait(WAIT_S):
                raise AssertionError("the gate never opened")
            if self.error is not None:
                raise self.error
            return self.result

        return work

    def poll_running(self) -> str:
        return "waiting at the gate"

    def on_done(self, result: Any) -> Status:
        self.done_with.append(result)
        self.feedback_message = f"done: {result}"
        return Status.SUCCESS

    def cancel_work(self) -> None:
        self.cancelled += 1
        self.gate.set()


@pytest.fixture
def gated() -> Any:
    leaf = Gated()
    leaf.setup()
    yield leaf
    leaf.gate.set()
    leaf.shutdown()


def test_the_leaf_is_running_until_its_work_is_done_then_succeeds_with_the_result(
    gated: Gated,
) -> None:
    gated.tick_once()
    assert gated.status == Status.RUNNING
    assert gated.started.wait(WAIT_S)
    gated.tick_once()
    assert gated.status == Status.RUNNING and gated.feedback_message == "waiting at the gate"
    gated.gate.set()
    assert tick_until_done(gated) == Status.SUCCESS
    assert gated.done_with == ["done"] and gated.feedback_message == "done: done"


def test_a_foldtree_error_in_the_work_fails_the_leaf_saying_why() -> None:
    leaf = Gated(error=FoldtreeError("the camera is unplugged"))
    leaf.setup()
    try:
        leaf.gate.set()
        assert tick_until_done(leaf) == Status.FAILURE
        assert leaf.feedback_message == "failed: the camera is unplugged"
        assert leaf.done_with == []
    finally:
        leaf.shutdown()


def test_an_unexpected_error_in_the_work_fails_the_leaf_naming_it_and_logs_the_traceback(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """A bug (or exhaustion, e.g. MemoryError) in the work ends the run as failed with a
    report, not with a traceback out of the tick; the traceback is logged, not hidden."""
    leaf = Gated(error=ValueError("a bug"))
    leaf.setup()
    try:
        leaf.gate.set()
        tick_until_done(leaf)
        assert leaf.status == Status.FAILURE
        assert leaf.feedback_message == "failed: Gated work: unexpected ValueError: a bug"
        (record,) = [r for r in caplog.records if r.name == "behaviours.worker"]
        assert record.exc_info is not None and record.exc_info[0] is ValueError
    finally:
        leaf.shutdown()


def test_preempting_a_running_leaf_cancels_its_work_and_forgets_the_result(
    gated: Gated,
) -> None:
    gated.tick_once()
    assert gated.started.wait(WAIT_S)
    gated.stop(Status.INVALID)  # what a parent does when a higher-priority branch takes over
    assert gated.cancelled == 1 and gated.future is None
    assert gated.status == Status.INVALID
    gated.tick_once()  # a new start: new work, the old result never lands
    assert gated.status == Status.RUNNING
    assert tick_until_done(gated) == Status.SUCCESS
    assert gated.done_with == ["done"]


def test_a_leaf_that_finished_is_not_cancelled_when_it_is_reset(gated: Gated) -> None:
    gated.gate.set()
    assert tick_until_done(gated) == Status.SUCCESS
    gated.stop(Status.INVALID)
    assert gated.cancelled == 0


def test_ticking_before_setup_says_to_call_setup() -> None:
    leaf = Gated()
    with pytest.raises(FoldtreeError, match=r"before setup\(\)"):
        leaf.tick_once()


def test_register_keys_gives_read_and_write_access_and_get_or_a_default() -> None:
    client = py_trees.blackboard.Client(name="keys")
    register_keys(client, reads=("/t/read",), writes=("/t/write",))
    assert client.is_registered("/t/read", access=Access.READ)
    assert client.is_registered("/t/write", access=Access.WRITE)
    assert get_or(client, "/t/read", 7) == 7  # not written yet
    client.set("/t/write", 3)
    assert get_or(client, "/t/write", 7) == 3
    with pytest.raises(AttributeError):
        client.set("/t/read", 1)  # read-only
