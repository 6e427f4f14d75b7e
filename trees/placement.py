"""Who says "garment placed" on a real cell when the operator does not: Enter on the terminal
of the run, or nobody (at once, for a fake camera).

Why a channel in front of the operator's: the tree's "Operator confirms garment placed" wait
(:class:`behaviours.operator_waits.WaitForGarmentPlaced`) takes its answer from the operator
channel like every other wait, so it is recorded, replayed and shown the same way. A headset
or the console page sends GARMENT_PLACED itself (``staging.confirm = "operator"``); a scripted
operator (oracle, noisy, replay) plays the person who judges the skeleton, not the one who lays
the garment, so with it the confirmation comes from here: the person at the terminal presses
Enter (``enter``), or it is given as soon as the tree asks (``auto``).
"""

from __future__ import annotations

import itertools
import logging
import sys
import threading
from collections import deque
from typing import TextIO

from behaviours.operator_channel import OperatorChannel
from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptUpdate, WaitingFor

_log = logging.getLogger(__name__)

PLACEMENT_MODES: tuple[str, ...] = ("operator", "enter", "auto")


class PlacementConfirmer(OperatorChannel):
    """``inner`` with GARMENT_PLACED answers added for its "garment placed" prompts: at once
    (``mode="auto"``) or when a line (Enter) arrives on ``stdin`` (``mode="enter"``); every
    other decision and update passes through."""

    def __init__(
        self,
        inner: OperatorChannel,
        *,
        mode: str,
        stdin: TextIO | None = None,
        stderr: TextIO | None = None,
    ) -> None:
        if mode not in ("enter", "auto"):
            raise ValueError(f"placement mode {mode!r} is not 'enter' or 'auto'")
        self._inner = inner
        self._mode = mode
        self._stdin = stdin if stdin is not None else sys.stdin
        self._stderr = stderr if stderr is not None else sys.stderr
        self._lock = threading.Lock()
        self._answers: deque[Decision] = deque()
        self._waiting: PromptUpdate | None = None
        self._seq = itertools.count()
        self._reader: threading.Thread | None = None

    @property
    def inner(self) -> OperatorChannel:
        return self._inner

    def poll(self) -> Decision | None:
        with self._lock:
            if self._answers:
                return self._answers.popleft()
        return self._inner.poll()

    def publish(self, update: OperatorUpdate) -> None:
        self._inner.publish(update)
        if not isinstance(update, PromptUpdate):
            return
        with self._lock:
            if update.waiting_for is not WaitingFor.GARMENT_PLACED:
                self._waiting = None
                return
            self._waiting = update
        if self._mode == "auto":
            self._confirm()
            return
        self._stderr.write(f"foldtree: {update.message}; press Enter when it lies flat\n")
        self._stderr.flush()
        self._start_reader()

    def _confirm(self) -> bool:
        """Answer the "garment placed" prompt shown now (``False`` when none is)."""
        with self._lock:
            prompt, self._waiting = self._waiting, None
            if prompt is None:
                return False
            self._answers.append(
                Decision(
                    DecisionKind.GARMENT_PLACED, seq=next(self._seq), prompt_id=prompt.prompt_id
                )
            )
        return True

    def _start_reader(self) -> None:
        if self._reader is not None:
            return
        self._reader = threading.Thread(target=self._read, name="garment-placed-enter", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        """Every line on stdin answers the prompt shown (lines without one are ignored)."""
        for _line in self._stdin:
            if not self._confirm():
                _log.info("Enter pressed while no garment is awaited: ignored")
        _log.info("stdin closed: Enter can no longer confirm a garment placed")

    def is_connected(self) -> bool:
        return self._inner.is_connected()

    def latest_updates(self) -> list[OperatorUpdate]:
        return self._inner.latest_updates()

    def refuse(self, decision: Decision, reason: str) -> None:
        if decision.kind is DecisionKind.GARMENT_PLACED and decision.source is None:
            _log.warning("garment placed refused: %s", reason)
            return
        self._inner.refuse(decision, reason)


def with_placement(channel: OperatorChannel, mode: str) -> OperatorChannel:
    """``channel`` with the confirmations of ``mode`` (``operator``: the channel itself)."""
    return channel if mode == "operator" else PlacementConfirmer(channel, mode=mode)
