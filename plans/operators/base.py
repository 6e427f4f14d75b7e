"""The contract of a scripted operator.

An operator model sits on the operator side of a channel (in-process, or behind the simulated
headset over TCP). It sees every :data:`OperatorUpdate` the tree publishes and answers with
:class:`Decision` objects through the ``submit`` function it was attached to. Models keep their
own ``seq`` counter, strictly increasing, so channels can deduplicate re-sent decisions.

Why ``tick``: response delays and disconnects are part of the noisy operator; they are driven by
an injected clock (``now_s``) rather than sleeping, so tests run at full speed.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

from plans.dialogue import Decision, OperatorUpdate

SubmitFn = Callable[[Decision], bool]


class OperatorModel(ABC):
    def __init__(self) -> None:
        self._submit: SubmitFn | None = None
        self._next_seq = 0

    def attach(self, submit: SubmitFn) -> None:
        """Connect the model to the operator side of a channel."""
        self._submit = submit

    def next_seq(self) -> int:
        seq = self._next_seq
        self._next_seq += 1
        return seq

    def send(self, decision: Decision) -> bool:
        if self._submit is None:
            raise RuntimeError("operator model is not attached to a channel")
        return self._submit(decision)

    @abstractmethod
    def on_update(self, update: OperatorUpdate) -> None:
        """React to what the tree shows; must return quickly (may queue delayed decisions)."""

    def tick(self, now_s: float) -> None:  # noqa: B027 - optional hook
        """Release delayed decisions whose time has come (default: nothing is delayed)."""

    @property
    def wants_connection(self) -> bool:
        """False while the model simulates an operator disconnect."""
        return True
