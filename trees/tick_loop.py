"""Ticking the Algorithm 1 tree until it ends, and reading how it ended.

The loop lets a scripted operator act (its clock), reports the operator's link going down and
up, ticks, and sleeps ``tick_period_s`` between ticks. Ctrl-C is the operator's STOP: the first
raises the stop flag (the robot brakes, the tree winds down and the run ends ``stopped``); a
second one aborts at once.

The runner reads and writes the blackboard through its own client (:class:`RunBoard`), like
every behaviour, rather than py_trees' process-wide storage.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import py_trees
from py_trees.common import Status

from behaviours import blackboard_keys as K
from behaviours.operator_channel import OperatorChannel
from behaviours.worker import get_or, register_keys
from behaviours.workflow_state import GarmentOutcome, GarmentTally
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


def tick_until_done(
    tree: py_trees.trees.BehaviourTree,
    *,
    link: OperatorLink,
    channel: OperatorChannel,
    board: RunBoard,
    progress: ConsoleProgress,
    clock: Clock,
    tick_period_s: float,
) -> None:
    """Tick ``tree`` until its root succeeds or fails (see the module docstring)."""
    stop_requests = 0
    link.sync_connection()
    was_connected = channel.is_connected()
    if not was_connected:
        progress.line("waiting for the operator to connect (every wait is paused until then)")
    while True:
        try:
            link.tick(clock())
            connected = channel.is_connected()
            if connected != was_connected:
                # the user sees why the run stands still (and that it goes on)
                progress.line(
                    "operator connected: resuming"
                    if connected
                    else "operator disconnected: the tree is paused (a fold already "
                    "under way finishes)"
                )
                was_connected = connected
            tree.tick()
            if tree.root.status in (Status.SUCCESS, Status.FAILURE):
                return
            time.sleep(tick_period_s)
        except KeyboardInterrupt:
            stop_requests += 1
            if stop_requests > 1:
                raise
            progress.line("interrupted: stopping the robot (Ctrl-C again to abort)")
            board.request_stop()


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


def how_it_ended(root: py_trees.behaviour.Behaviour, board: RunBoard) -> tuple[RunStatus, str]:
    """The run's status and message once the tree has ended."""
    if root.status == Status.FAILURE:
        return "failed", failure_reason(root)
    if board.halt_failure:
        return "failed", board.halt_failure
    if board.stop_requested:
        return "stopped", "stopped by the operator"
    return "completed", "all garments folded"
