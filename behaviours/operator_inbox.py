"""The tree's single reader of the operator channel, and the stop branch it feeds.

Why one reader: several leaves wait on the operator at different times, and decisions may arrive
while none is waiting (the operator presses "Propose Action" while the robot is still folding).
:class:`OperatorInbox` runs first on every tick, moves every delivered decision onto the
blackboard queue in arrival order, and raises the stop flag on STOP. Waiting leaves consume from
that queue, so no decision is lost or handed out twice, and STOP is seen within one tick
wherever the tree is.
"""

from __future__ import annotations

import collections
import logging
import time
from collections.abc import Callable
from typing import Any

import py_trees
from py_trees.common import Status

from behaviours import blackboard_keys as K
from behaviours.operator_channel import OperatorChannel
from behaviours.worker import get_or, register_keys
from plans.dialogue import DecisionKind, PromptUpdate, WaitingFor
from skeleton.errors import FoldtreeError

_log = logging.getLogger(__name__)


class OperatorInbox(py_trees.behaviour.Behaviour):
    """Moves operator decisions from the channel onto the blackboard; always SUCCESS.

    Writes: ``PENDING_DECISIONS``, ``STOP_REQUESTED``, ``OPERATOR_CONNECTED``.
    """

    def __init__(self, name: str = "Operator inbox", *, channel: OperatorChannel | None) -> None:
        super().__init__(name=name)
        self._channel = channel
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(
            self.blackboard, writes=(K.PENDING_DECISIONS, K.STOP_REQUESTED, K.OPERATOR_CONNECTED)
        )
        self._was_connected = True

    def setup(self, **kwargs: Any) -> None:
        if self._channel is None:
            raise FoldtreeError("the operator inbox needs an operator channel; none was given")
        self.blackboard.set(K.PENDING_DECISIONS, collections.deque())
        self.blackboard.set(K.STOP_REQUESTED, False)
        self.blackboard.set(K.OPERATOR_CONNECTED, self._channel.is_connected())

    def update(self) -> Status:
        channel = self._channel
        if channel is None:
            self.feedback_message = "no operator channel"
            return Status.FAILURE
        pending = get_or(self.blackboard, K.PENDING_DECISIONS, None)
        if pending is None:
            pending = collections.deque()
            self.blackboard.set(K.PENDING_DECISIONS, pending)
        connected = channel.is_connected()
        if connected != self._was_connected:
            _log.info("operator %s", "reconnected" if connected else "disconnected")
            self._was_connected = connected
        self.blackboard.set(K.OPERATOR_CONNECTED, connected)
        received = 0
        while (decision := channel.poll()) is not None:
            received += 1
            if decision.kind is DecisionKind.STOP:
                _log.warning("operator pressed STOP (seq %d)", decision.seq)
                self.blackboard.set(K.STOP_REQUESTED, True)
            else:
                pending.append(decision)
        state = "connected" if connected else "paused: operator disconnected"
        self.feedback_message = f"{state}; {len(pending)} pending, {received} new"
        return Status.SUCCESS


class HaltRobot(py_trees.behaviour.Behaviour):
    """The stop branch: waits until the fold being executed has braked, then SUCCESS.

    The motion leaf was already preempted (its ``terminate`` set the stop event); this leaf only
    waits for the braking trajectory to end, so the run ends with the robot at rest. Like every
    wait it has a timeout: when the backend does not report rest within ``brake_timeout_s`` (of
    the injected ``clock``), the leaf writes why to ``HALT_FAILURE`` and still returns SUCCESS.
    Why not FAILURE: the stop branch sits first in a selector, and a failing stop branch would
    let the selector resume folding; the run must end either way, and the runner reports it
    as *failed* with this message (check the robot) instead of hanging.

    Reads: ``MOTION_FUTURE``, ``CURRENT_JOB``. Writes: ``HALT_FAILURE``.
    """

    def __init__(
        self,
        name: str = "Halt robot",
        *,
        channel: OperatorChannel | None,
        clock: Callable[[], float] = time.monotonic,
        brake_timeout_s: float = 30.0,
    ) -> None:
        super().__init__(name=name)
        if not brake_timeout_s > 0:
            raise FoldtreeError(f"brake_timeout_s must be > 0 s, got {brake_timeout_s!r}")
        self._channel = channel
        self._clock = clock
        self._brake_timeout_s = brake_timeout_s
        self._since_s = 0.0
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(
            self.blackboard, reads=(K.MOTION_FUTURE, K.CURRENT_JOB), writes=(K.HALT_FAILURE,)
        )

    def initialise(self) -> None:
        self._since_s = self._clock()
        self.blackboard.set(K.HALT_FAILURE, "")
        if self._channel is not None:
            job = get_or(self.blackboard, K.CURRENT_JOB, None)
            self._channel.publish(
                PromptUpdate(
                    garment_index=job.index if job is not None else 0,
                    step=0,
                    waiting_for=WaitingFor.NOTHING,
                    message="stopped by the operator",
                )
            )

    def update(self) -> Status:
        future = get_or(self.blackboard, K.MOTION_FUTURE, None)
        if future is not None and not future.done():
            waited = self._clock() - self._since_s
            if waited > self._brake_timeout_s:
                self.feedback_message = (
                    f"stopped by the operator, but the robot did not report rest within "
                    f"{self._brake_timeout_s:.0f} s: check the robot (its own e-stop) before "
                    "going near it"
                )
                _log.error(self.feedback_message)
                self.blackboard.set(K.HALT_FAILURE, self.feedback_message)
                return Status.SUCCESS
            self.feedback_message = "stopped by the operator: robot braking"
            return Status.RUNNING
        self.feedback_message = "stopped by the operator: robot at rest"
        return Status.SUCCESS
