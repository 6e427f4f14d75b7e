"""The replay operator: re-runs a recorded session decision by decision.

Why: a recorded run (``foldtree run --record``, or any channel wrapped in
:class:`trees.decision_recorder.RecordingChannel`) is a reproducible experiment; replaying it
drives the tree through exactly the same branches without a human.

File format: JSON Lines, one ``Decision.to_json_dict()`` per line (blank lines allowed), after
an optional first line ``{"run_settings": {...}}`` naming the run the decisions came from
(:data:`RUN_SETTINGS_KEY`; ``foldtree run`` checks it before replaying). On each
new prompt the replay submits the next decisions up to and including the first one that answers
that prompt (e.g. MOVE_NODE, MOVE_NODE, ACCEPT_REPRESENTATION), so decisions reach the tree in
the order they were recorded; a prompt again (its next ``attempt``) gets the decisions that
followed in the recording. Sequence numbers are re-stamped, so a file stitched from several
sessions replays fine.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptUpdate, WaitingFor
from plans.json_text import parse_json
from plans.operators.base import OperatorModel
from skeleton.errors import InputError, SchemaError

_log = logging.getLogger(__name__)

#: The key of a decision file's first line that records the settings of its run.
RUN_SETTINGS_KEY = "run_settings"

#: The decisions that end each prompt (STOP ends any).
ANSWERS: dict[WaitingFor, frozenset[DecisionKind]] = {
    WaitingFor.REPRESENTATION: frozenset(
        {
            DecisionKind.ACCEPT_REPRESENTATION,
            DecisionKind.REJECT_REPRESENTATION,
            DecisionKind.PROPOSE_ACTION,  # accepts the representation (and asks for a proposal)
        }
    ),
    WaitingFor.PROPOSE_REQUEST: frozenset({DecisionKind.PROPOSE_ACTION}),
    WaitingFor.PROPOSAL_DECISION: frozenset(
        {DecisionKind.SEND_ACTION_TO_ROBOT, DecisionKind.RESET_ACTION}
    ),
    # a reset while defining makes the tree prompt again: the decisions after it answer that
    WaitingFor.OPERATOR_ACTION: frozenset(
        {DecisionKind.SEND_ACTION_TO_ROBOT, DecisionKind.RESET_ACTION}
    ),
    WaitingFor.NEW_PLAN: frozenset({DecisionKind.SAVE_PLAN}),
    WaitingFor.GARMENT_PLACED: frozenset({DecisionKind.GARMENT_PLACED}),
}


def read_decisions(path: str | Path) -> list[Decision]:
    """Parse a decision file; errors name the file and line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read decision file {p}: {exc.strerror or exc}") from None
    decisions: list[Decision] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        doc = parse_json(line, source=f"{p}:{lineno}")
        if not isinstance(doc, dict):
            raise SchemaError(f"{p}:{lineno}: expected a JSON object per line, got {line[:80]!r}")
        if lineno == 1 and RUN_SETTINGS_KEY in doc:
            continue
        try:
            decisions.append(Decision.from_json_dict(doc))
        except InputError as exc:
            raise SchemaError(f"{p}:{lineno}: {exc}") from None
    if not decisions:
        raise SchemaError(f"{p}: the decision file holds no decisions")
    return decisions


class ReplayOperator(OperatorModel):
    """Submits recorded decisions as the tree prompts for them."""

    def __init__(self, decisions: Sequence[Decision], *, source: str = "") -> None:
        super().__init__()
        self._decisions = list(decisions)
        self._cursor = 0
        self._source = source or "<memory>"
        self._answered: set[tuple[int, int, WaitingFor, int]] = set()

    @staticmethod
    def from_file(path: str | Path) -> ReplayOperator:
        return ReplayOperator(read_decisions(path), source=str(path))

    @property
    def remaining(self) -> int:
        return len(self._decisions) - self._cursor

    def on_update(self, update: OperatorUpdate) -> None:
        if not isinstance(update, PromptUpdate) or update.waiting_for is WaitingFor.NOTHING:
            return
        key = (update.garment_index, update.step, update.waiting_for, update.attempt)
        if key in self._answered:
            return
        self._answered.add(key)
        answers = ANSWERS[update.waiting_for]
        if self._cursor >= len(self._decisions):
            _log.warning(
                "replay %s is exhausted; nothing answers %s of garment %d step %d",
                self._source,
                update.waiting_for,
                update.garment_index,
                update.step,
            )
            return
        while self._cursor < len(self._decisions):
            decision = self._decisions[self._cursor]
            self._cursor += 1
            self.send(replace(decision, seq=self.next_seq()))
            if decision.kind in answers or decision.kind is DecisionKind.STOP:
                break
