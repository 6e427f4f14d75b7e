"""Record the decisions of any run as JSON Lines, for :class:`ReplayOperator`.

Why a channel wrapper: the tree only ever consumes decisions through
:meth:`OperatorChannel.poll`, so wrapping the channel records exactly what the tree received, in
the order it received it, whether the operator was scripted, a headset over TCP or a replay.

The file journals as the run goes: its first line names the run's settings
(``{"run_settings": {...}}``, see :class:`~trees.run_options.RunSettings`), then one decision per
line, each appended and flushed as the tree receives it, so a crash (``kill -9``) loses at most
the line being written. A resumed run keeps the decisions of the garments it carries over and
moves the rest (those of the garment the crash interrupted, folded again from the start) to
``decisions.discarded.jsonl``: every decision stays in the record exactly once.
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

from behaviours.operator_channel import OperatorChannel
from plans.dialogue import Decision, OperatorUpdate
from plans.operators.replay import RUN_SETTINGS_KEY
from skeleton.errors import InputError
from trees.report import write_atomic


def settings_line(settings: Mapping[str, Any]) -> str:
    """The first line of a decision file: the settings of the run it records."""
    return json.dumps({RUN_SETTINGS_KEY: dict(settings)}, separators=(",", ":")) + "\n"


def read_settings_line(line: str) -> dict[str, Any] | None:
    """The settings of a decision file's first line, ``None`` when it is no settings line."""
    try:
        doc = json.loads(line)
    except (ValueError, RecursionError):
        return None
    if isinstance(doc, dict) and isinstance(doc.get(RUN_SETTINGS_KEY), dict):
        return dict(doc[RUN_SETTINGS_KEY])
    return None


def read_run_settings(path: str | Path) -> dict[str, Any] | None:
    """The run settings a decision file records, ``None`` when it records none (a file written
    by hand) or cannot be read (the replay operator reports that)."""
    try:
        with open(path, encoding="utf-8") as f:
            first = f.readline(1_000_000)
    except (OSError, UnicodeDecodeError):
        return None
    return read_settings_line(first)


def _split_record(text: str) -> tuple[list[str], list[str]]:
    """(the settings line if any, the decision lines) of a decision file's text; a last line
    cut off by a crash counts as a decision line (it is discarded on resume)."""
    lines = [line + "\n" for line in text.split("\n") if line.strip()]
    if lines and read_settings_line(lines[0]) is not None:
        return lines[:1], lines[1:]
    return [], lines


class DecisionRecorder:
    """Appends decisions to a JSONL file, one flushed line each (see the module docstring)."""

    def __init__(
        self,
        path: str | Path,
        *,
        settings: Mapping[str, Any] | None = None,
        keep: int | None = None,
    ) -> None:
        """A new record in ``path`` (its first line ``settings``, when given), or, with
        ``keep``, the record of a resumed run: its first ``keep`` decisions stay, later ones
        move to ``decisions.discarded.jsonl`` beside it; ``count`` counts the kept ones."""
        self.path = Path(path)
        self.discarded_path = self.path.with_name(self.path.stem + ".discarded.jsonl")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            kept = self._keep(keep) if keep is not None else []
            head = [] if settings is None else [settings_line(settings)]
            write_atomic(self.path, "".join(head + kept))
            self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise InputError(
                f"cannot write decision file {self.path}: {exc.strerror or exc}"
            ) from None
        self._lock = threading.Lock()
        self.count = len(kept)

    def _keep(self, keep: int) -> list[str]:
        """The first ``keep`` decision lines of the earlier record; the rest go, once, to the
        discarded file (appended before the record is rewritten: a crash in between repeats
        them there rather than losing them)."""
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return []
        _, lines = _split_record(text)
        if keep > len(lines):
            raise InputError(
                f"cannot resume: {self.path} holds {len(lines)} decisions, but the garments "
                f"finished earlier recorded {keep}; move the folder's garments away to start anew"
            )
        if lines[keep:]:
            with open(self.discarded_path, "a", encoding="utf-8") as f:
                f.writelines(lines[keep:])
                f.flush()
                os.fsync(f.fileno())
        return lines[:keep]

    def record(self, decision: Decision) -> None:
        line = json.dumps(decision.to_json_dict(), separators=(",", ":"))
        with self._lock:
            if self._file.closed:
                return
            self._file.write(line + "\n")
            self._file.flush()
            self.count += 1

    def sync(self) -> None:
        """Make the decisions so far durable (``fsync``): called at garment boundaries."""
        with self._lock:
            if not self._file.closed:
                self._file.flush()
                os.fsync(self._file.fileno())

    def close(self) -> None:
        with self._lock:
            if self._file.closed:
                return
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()

    def __enter__(self) -> DecisionRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class RecordingChannel(OperatorChannel):
    """Passes everything through to ``inner``; records (and reports) each delivered decision.

    ``on_decision`` sees every decision the tree receives, ``on_update`` every update it
    publishes (both in the tree's thread: keep them quick). The runner uses them for its
    progress display.
    """

    def __init__(
        self,
        inner: OperatorChannel,
        *,
        recorder: DecisionRecorder | None = None,
        on_decision: Callable[[Decision], None] | None = None,
        on_update: Callable[[OperatorUpdate], None] | None = None,
    ) -> None:
        self._inner = inner
        self._recorder = recorder
        self._on_decision = on_decision
        self._on_update = on_update
        #: The latest decision the tree received (``None`` before the first).
        self.last_decision: Decision | None = None

    @property
    def inner(self) -> OperatorChannel:
        return self._inner

    def poll(self) -> Decision | None:
        decision = self._inner.poll()
        if decision is not None:
            self.last_decision = decision
            if self._recorder is not None:
                self._recorder.record(decision)
            if self._on_decision is not None:
                self._on_decision(decision)
        return decision

    def publish(self, update: OperatorUpdate) -> None:
        self._inner.publish(update)
        if self._on_update is not None:
            self._on_update(update)

    def is_connected(self) -> bool:
        return self._inner.is_connected()

    def latest_updates(self) -> list[OperatorUpdate]:
        return self._inner.latest_updates()

    def refuse(self, decision: Decision, reason: str) -> None:
        self._inner.refuse(decision, reason)
