"""``run.json``: the run's journal, written when the run starts, after every garment and at the
end, each time atomically.

Why from the start: a run is a data-collection session; after a crash (``kill -9``, a power
cut) ``--resume`` needs the run's settings to continue it, and a look into the folder shows how
far it got (``"status": "running"``, ``garments_finished``). The garments themselves are their
``result.json`` files (:mod:`trees.run_files`); the journal never claims one before it is
written.
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from plans.json_text import parse_json
from skeleton.errors import InputError
from trees.report import write_atomic
from trees.run_options import RunOptions, RunSettings, RunStatus


@dataclass(frozen=True)
class RunRecord:
    """What ``run.json`` says about a run besides its settings."""

    status: RunStatus | Literal["running"]
    message: str
    garments: int
    garments_finished: int
    garments_carried_over: int
    garment_stopped: int | None
    wall_time_s: float
    decisions_recorded: int
    tree_changes: int


class RunJournal:
    """Keeps ``run.json`` up to date (thread safe: the garment writer calls it too)."""

    def __init__(self, options: RunOptions, settings: RunSettings, out_dir: Path) -> None:
        self._options = options
        self._settings = settings
        self._path = out_dir / "run.json"
        self._lock = threading.Lock()
        self._finished = 0
        self._carried = 0

    def start(self, *, carried: int) -> None:
        """The run begins: ``carried`` garments were finished by an earlier run here."""
        with self._lock:
            self._finished = self._carried = carried
            self._write_locked(self._running())

    def garment_written(self) -> None:
        """One more garment's files are on disk."""
        with self._lock:
            self._finished += 1
            self._write_locked(self._running())

    def finish(self, record: RunRecord) -> None:
        """The run's last word (status, message, counts)."""
        with self._lock:
            self._write_locked(record)

    def _running(self) -> RunRecord:
        return RunRecord(
            status="running",
            message="",
            garments=self._settings.garments,
            garments_finished=self._finished,
            garments_carried_over=self._carried,
            garment_stopped=None,
            wall_time_s=0.0,
            decisions_recorded=0,
            tree_changes=0,
        )

    def _write_locked(self, record: RunRecord) -> None:
        options, settings = self._options, self._settings
        doc: dict[str, Any] = {
            "status": record.status,
            "message": record.message,
            "garment_class": settings.garment_class,
            "plan": settings.plan,
            "plan_steps": settings.plan_steps,
            "operator": options.operator_label,
            "backend": settings.backend,
            "seed": settings.seed,
            "garments": record.garments,
            "garments_finished": record.garments_finished,
            "garments_carried_over": record.garments_carried_over,
            "garment_stopped": record.garment_stopped,
            "wall_time_s": record.wall_time_s,
            "decisions_recorded": record.decisions_recorded,
            "tree_changes": record.tree_changes,
            "settings": settings.to_json_dict(),
        }
        write_atomic(self._path, json.dumps(doc, indent=1) + "\n")


def read_journal(out_dir: Path) -> dict[str, Any]:
    """The ``run.json`` of an earlier run in ``out_dir``.

    Raises
    ------
    InputError
        There is none, or it cannot be read.
    """
    path = out_dir / "run.json"
    if not path.is_file():
        raise InputError(
            f"nothing to resume in {out_dir}: it holds no run.json (run without --resume to "
            "start a run there)"
        )
    try:
        doc = parse_json(path.read_text(encoding="utf-8"), source=str(path))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot resume: {path} is unreadable ({exc})") from None
    if not isinstance(doc, dict):
        raise InputError(f"cannot resume: {path} is not a JSON object")
    return doc
