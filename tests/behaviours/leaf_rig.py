"""Helpers for ticking one behaviour leaf by hand: a fake clock, an in-process channel that
remembers what the leaf showed the operator, a blackboard client that sets up what the leaf
reads and reads back what it wrote."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any

import py_trees
from py_trees.common import Access, Status

from behaviours.operator_channel import InProcessChannel
from plans.dialogue import OperatorUpdate


class FakeClock:
    """A monotonic clock the test advances by hand [s]."""

    def __init__(self, start_s: float = 1000.0) -> None:
        self.now_s = start_s

    def __call__(self) -> float:
        return self.now_s

    def advance(self, dt_s: float) -> None:
        self.now_s += dt_s


class ShowingChannel(InProcessChannel):
    """An in-process channel that keeps every update the tree published, in order."""

    def __init__(self) -> None:
        self.published: list[OperatorUpdate] = []
        super().__init__(on_update=self.published.append)

    def of_type(self, kind: type) -> list[Any]:
        return [u for u in self.published if isinstance(u, kind)]


def board_client(keys: Iterable[str], *, name: str = "test") -> py_trees.blackboard.Client:
    """A client with write access to ``keys`` (writing also allows reading)."""
    client = py_trees.blackboard.Client(name=name)
    for key in keys:
        client.register_key(key=key, access=Access.WRITE)
    return client


def tick_until_done(
    leaf: py_trees.behaviour.Behaviour,
    *,
    timeout_s: float = 30.0,
    on_tick: Callable[[], None] | None = None,
) -> Status:
    """Tick ``leaf`` until it is no longer RUNNING (yielding to its worker between ticks)."""
    deadline = time.monotonic() + timeout_s
    leaf.tick_once()
    while leaf.status == Status.RUNNING:
        if time.monotonic() > deadline:
            raise AssertionError(
                f"{leaf.name!r} still RUNNING after {timeout_s} s: {leaf.feedback_message}"
            )
        time.sleep(0.001)
        if on_tick is not None:
            on_tick()
        leaf.tick_once()
    return leaf.status


def run_to_end(leaf: py_trees.behaviour.Behaviour, *, timeout_s: float = 30.0) -> Status:
    """:func:`tick_until_done`, then shut the leaf's worker down (also when it raises)."""
    try:
        return tick_until_done(leaf, timeout_s=timeout_s)
    finally:
        leaf.shutdown()
