"""A worker leaf turns any exception of its work into FAILURE with a message (the run then ends
with its report instead of a traceback), and shutdown never hangs on work that does not end."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import pytest
from py_trees.common import Status

from behaviours import worker
from behaviours.worker import WorkerBehaviour


class Leaf(WorkerBehaviour):
    def __init__(self, work: Callable[[], Any]) -> None:
        super().__init__("leaf")
        self._work = work

    def start_work(self) -> Callable[[], Any]:
        return self._work

    def on_done(self, result: Any) -> Status:
        return Status.SUCCESS


def _run(leaf: Leaf) -> Status:
    leaf.setup()
    deadline = time.monotonic() + 5.0
    leaf.tick_once()
    while leaf.status == Status.RUNNING and time.monotonic() < deadline:
        assert leaf.future is not None
        leaf.future.exception(timeout=1.0)  # wait for the work, not for a clock
        leaf.tick_once()
    return leaf.status


@pytest.mark.parametrize("error", [MemoryError("207 GiB"), ValueError("bug"), KeyError("k")])
def test_an_unexpected_exception_in_the_work_is_a_failure_with_a_message(
    error: Exception,
) -> None:
    def work() -> None:
        raise error

    leaf = Leaf(work)
    assert _run(leaf) == Status.FAILURE
    assert f"unexpected {type(error).__name__}" in leaf.feedback_message
    leaf.shutdown()


def test_shutdown_returns_even_when_the_work_never_ends(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(worker, "SHUTDOWN_WAIT_S", 0.2)
    release = threading.Event()
    leaf = Leaf(lambda: release.wait(30.0))
    leaf.setup()
    leaf.tick_once()
    assert leaf.status == Status.RUNNING
    t0 = time.monotonic()
    leaf.shutdown()
    assert time.monotonic() - t0 < 2.0
    release.set()
