"""What a run shows on stderr: a progress bar (on a terminal) and one line per operator
decision, per finished garment and per change of the operator's link.

Why on stderr: stdout carries the run's one-line summary, which scripts read.
"""

from __future__ import annotations

import time
from typing import TextIO

from behaviours.workflow_state import GarmentOutcome
from plans.dialogue import Decision, OperatorUpdate, ProgressUpdate, PromptUpdate, WaitingFor


class ConsoleProgress:
    """A progress bar on stderr and one line per operator decision."""

    def __init__(self, stream: TextIO, *, total: int, label: str = "") -> None:
        self._stream = stream
        self._total = total
        self._label = label
        self._done = 0
        self._status = ""
        self._tty = bool(getattr(stream, "isatty", lambda: False)())
        self._last_draw = 0.0
        self._bar_visible = False
        self._garment: int | None = None

    def _clear(self) -> None:
        if self._tty and self._bar_visible:
            self._stream.write("\r\x1b[2K")
            self._bar_visible = False

    def line(self, text: str) -> None:
        self._clear()
        self._stream.write(text + "\n")
        self._stream.flush()
        self.draw(force=True)

    def on_decision(self, decision: Decision) -> None:
        fields = {k: v for k, v in decision.to_json_dict().items() if k not in ("kind", "seq")}
        extra = " ".join(f"{k}={v}" for k, v in fields.items())
        where = "" if self._garment is None else f" (garment {self._garment})"
        self.line(f"decision #{decision.seq}{where}: {decision.kind.value} {extra}".rstrip())

    def on_update(self, update: OperatorUpdate) -> None:
        if isinstance(update, ProgressUpdate):
            self._status = (
                f"garment {update.garment_index} step {update.step}: {update.phase} "
                f"{update.fraction:.0%}"
            )
            self.draw()
        elif isinstance(update, PromptUpdate):
            self._garment = update.garment_index
            if update.waiting_for is WaitingFor.NOTHING:
                self._status = update.message
            else:
                self._status = f"garment {update.garment_index}: waiting for {update.waiting_for}"
            self.draw()

    def garment_done(self, outcome: GarmentOutcome) -> None:
        self._done += 1
        rep = "accepted" if outcome.representation_accepted else "REJECTED"
        self.line(
            f"garment {outcome.job.index} ({outcome.job.item}, repeat {outcome.job.repeat + 1}): "
            f"representation {rep}, proposals {outcome.proposals_correct}/{outcome.plan_steps}, "
            f"{sum(e.executed for e in outcome.executed)}/{len(outcome.executed)} folds "
            f"completed, {outcome.duration_s:.1f} s"
        )

    def draw(self, *, force: bool = False) -> None:
        if not self._tty:
            return
        now = time.monotonic()
        if not force and now - self._last_draw < 0.1:
            return
        self._last_draw = now
        width = 24
        filled = round(width * self._done / max(1, self._total))
        bar = "#" * filled + "-" * (width - filled)
        text = f"{self._label}[{bar}] {self._done}/{self._total} {self._status}"
        self._stream.write("\r\x1b[2K" + text[:160])
        self._stream.flush()
        self._bar_visible = True

    def finish(self) -> None:
        self._clear()
        self._stream.flush()
