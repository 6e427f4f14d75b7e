"""Ticking the Algorithm 1 tree until it ends, and reading how it ended.

The loop lets a scripted operator act (its clock), reports the operator's link going down and
up, ticks, and sleeps ``tick_period_s`` between ticks. Ctrl-C and SIGTERM (:class:`Interrupts`)
are the operator's STOP: the first raises the stop flag (the robot brakes, the tree winds down
and the run ends ``interrupted``); a second one aborts at once (``KeyboardInterrupt``). The
handlers only count: the loop acts on the count between ticks, so no tick is cut in half.

The runner reads and writes the blackboard through its own client (:class:`RunBoard`), like
every behaviour, rather than py_trees' process-wide storage.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from typing import Any

import py_trees
from py_trees.common import Status

from behaviours import blackboard_keys as K
from behaviours.operator_channel import OperatorChannel
from behaviours.worker import get_or, register_keys
from behaviours.workflow_state import GarmentOutcome, GarmentTally
from plans.dialogue import Decision
from trees.console_progress import ConsoleProgress
from trees.operator_wiring import OperatorLink
from trees.run_options import RunStatus

Clock = Callable[[], float]


class RunBoard:
    """The runner's blackboard client: raises STOP, reads the run's results and state."""

    def __init__(self, name: str = "foldtree run") -> None:
        self._client = py_trees.blackboard.Client(name=name)
        register_keys(
            self._client,
            reads=(K.HALT_FAILURE, K.RESULTS, K.TALLY, K.SKELETON, K.BEFORE_IMAGE),
            writes=(K.STOP_REQUESTED,),
        )

    def request_stop(self) -> None:
        self._client.set(K.STOP_REQUESTED, True)

    @property
    def stop_requested(self) -> bool:
        return bool(get_or(self._client, K.STOP_REQUESTED, False))

    @property
    def halt_failure(self) -> str:
        """Why the stop branch could not confirm the robot at rest ("" when it could)."""
        failure = get_or(self._client, K.HALT_FAILURE, None)
        return str(failure) if failure else ""

    @property
    def results(self) -> list[GarmentOutcome]:
        return list(get_or(self._client, K.RESULTS, None) or [])

    @property
    def tally(self) -> GarmentTally | None:
        tally: GarmentTally | None = get_or(self._client, K.TALLY, None)
        return tally

    def get(self, key: str) -> Any:
        return get_or(self._client, key, None)

    def close(self) -> None:
        self._client.unregister(clear=False)


class Interrupts:
    """SIGINT and SIGTERM while a run is on (a context manager; the previous handlers come
    back at its end): the first of them is counted, a second raises ``KeyboardInterrupt``.
    Outside the main thread, where Python delivers no signals, it installs nothing."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.count = 0
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: object) -> None:
        self.count += 1
        if self.count > 1:
            raise KeyboardInterrupt

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()


def tick_until_done(
    tree: py_trees.trees.BehaviourTree,
    *,
    link: OperatorLink,
    channel: OperatorChannel,
    board: RunBoard,
    interrupts: Interrupts,
    progress: ConsoleProgress,
    clock: Clock,
    tick_period_s: float,
) -> None:
    """Tick ``tree`` until its root succeeds or fails (see the module docstring)."""
    stop_sent = False
    link.sync_connection()
    was_connected = channel.is_connected()
    if not was_connected:
        progress.line("waiting for the operator to connect (every wait is paused until then)")
    while True:
        if interrupts.count and not stop_sent:
            progress.line("interrupted: stopping the robot (Ctrl-C again to abort)")
            board.request_stop()
            stop_sent = True
        link.tick(clock())
        connected = channel.is_connected()
        if connected != was_connected:
            # the user sees why the run stands still (and that it goes on)
            progress.line(
                "operator connected: resuming"
                if connected
                else "operator disconnected: the tree is paused (a fold already under way finishes)"
            )
            was_connected = connected
        tree.tick()
        if tree.root.status in (Status.SUCCESS, Status.FAILURE):
            return
        time.sleep(tick_period_s)


def describe_decision(decision: Decision) -> str:
    """``#seq kind`` of a decision, as the progress lines and failure messages show it."""
    return f"#{decision.seq} {decision.kind.value}"


def failure_reason(root: py_trees.behaviour.Behaviour) -> str:
    """Why a failed tree failed: the first failed leaf (in tree order) that is not a branch
    condition, as ``"name: feedback"``.

    Why not ``tree.tip()``: after a wait fails inside one branch of a selector, the selector
    tries its other branch, whose condition (e.g. ``Representation rejected?``) then fails
    last; the tip names that condition, not the wait that timed out.
    """
    conditions = (py_trees.behaviours.CheckBlackboardVariableValue,)
    failed = [
        b
        for b in root.iterate()
        if not b.children and b.status == Status.FAILURE and not isinstance(b, conditions)
    ]
    culprit = failed[0] if failed else root.tip()
    if culprit is None:
        return "failed"
    return f"{culprit.name}: {culprit.feedback_message}"


def how_it_ended(
    root: py_trees.behaviour.Behaviour,
    board: RunBoard,
    *,
    interrupted: bool = False,
    last_decision: Decision | None = None,
) -> tuple[RunStatus, str]:
    """The run's status and message once the tree has ended; a failure names the leaf that
    failed and the last decision the tree received (where an unattended run got stuck)."""
    if root.status == Status.FAILURE:
        last = "none" if last_decision is None else describe_decision(last_decision)
        return "failed", f"{failure_reason(root)}; last decision: {last}"
    if board.halt_failure:
        return "failed", board.halt_failure
    if interrupted:
        return "interrupted", "interrupted (Ctrl-C or SIGTERM)"
    if board.stop_requested:
        return "stopped", "stopped by the operator"
    return "completed", "all garments folded"
