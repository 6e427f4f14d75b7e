"""Record the decisions of any run as JSON Lines, for :class:`ReplayOperator`.

Why a channel wrapper: the tree only ever consumes decisions through
:meth:`OperatorChannel.poll`, so wrapping the channel records exactly what the tree received, in
the order it received it, whether the operator was scripted, a headset over TCP or a replay.

The file is streamed to ``<path>.partial`` (flushed per line, so a crash keeps what happened)
and moved to ``<path>`` atomically on :meth:`DecisionRecorder.close`.
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

from behaviours.operator_channel import OperatorChannel
from plans.dialogue import Decision, OperatorUpdate
from skeleton.errors import InputError


class DecisionRecorder:
    """Appends decisions to a JSONL file."""

    def __init__(self, path: str | Path, *, append: bool = False) -> None:
        """``append``: keep the decisions already in ``path`` (a resumed run) and add to them;
        ``count`` then includes them. The file itself is only replaced at :meth:`close`, so an
        earlier run's record survives a crash of this one."""
        self.path = Path(path)
        self._partial = self.path.with_name(self.path.name + ".partial")
        earlier = ""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if append and self.path.exists():
                earlier = self.path.read_text(encoding="utf-8")
                if earlier and not earlier.endswith("\n"):
                    earlier += "\n"  # a line cut off by a crash stays its own (bad) line
            self._file = open(self._partial, "w", encoding="utf-8")  # noqa: SIM115 - closed in close()
            self._file.write(earlier)
        except OSError as exc:
            raise InputError(
                f"cannot write decision file {self.path}: {exc.strerror or exc}"
            ) from None
        self._lock = threading.Lock()
        self.count = earlier.count("\n")

    def record(self, decision: Decision) -> None:
        line = json.dumps(decision.to_json_dict(), separators=(",", ":"))
        with self._lock:
            if self._file.closed:
                return
            self._file.write(line + "\n")
            self._file.flush()
            self.count += 1

    def close(self) -> None:
        with self._lock:
            if self._file.closed:
                return
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            os.replace(self._partial, self.path)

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

    @property
    def inner(self) -> OperatorChannel:
        return self._inner

    def poll(self) -> Decision | None:
        decision = self._inner.poll()
        if decision is not None:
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
