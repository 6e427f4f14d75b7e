"""The files a run writes into its ``--out`` folder, all atomically.

* ``garments/NNN_ITEM_rR/result.json``, ``before.png``, ``after.png`` (and ``new_plan.json``
  when the operator defined a new plan) per garment, from a writer thread
  (:class:`GarmentWriter`) so that encoding images never delays a tick;
* ``report.md`` and ``report.csv`` at the end (:func:`write_report_files`).

``run.json`` is the :class:`~trees.run_journal.RunJournal`'s, ``decisions.jsonl`` the
:class:`~trees.decision_recorder.DecisionRecorder`'s.
"""

from __future__ import annotations

import concurrent.futures
import json
import logging
from collections.abc import Callable, Sequence
from pathlib import Path

from behaviours.workflow_state import GarmentJob, GarmentOutcome
from skeleton.errors import FoldtreeError
from skeleton.graph import SkeletonGraph
from trees.report import ItemRow, item_rows, write_atomic, write_png, write_report
from trees.run_options import RunOptions

_log = logging.getLogger(__name__)


def garment_dir(out_dir: Path, job: GarmentJob) -> Path:
    """The folder of one garment's files: ``garments/NNN_ITEM_rR``."""
    return out_dir / "garments" / f"{job.index:03d}_{job.item}_r{job.repeat + 1}"


def write_garment(
    out_dir: Path, outcome: GarmentOutcome, *, decisions_recorded: int | None = None
) -> Path:
    """``result.json``, ``before.png``, ``after.png`` of one garment (atomic writes, the
    images first: a garment counts as finished once its ``result.json`` exists).

    ``decisions_recorded``: how many decisions the run's record held when the garment
    finished (a resumed run keeps exactly those, see :mod:`trees.decision_recorder`)."""
    folder = garment_dir(out_dir, outcome.job)
    doc = outcome.to_json_dict()
    if decisions_recorded is not None:
        doc["decisions_recorded"] = decisions_recorded
    if outcome.before_image is not None:
        write_png(folder / "before.png", outcome.before_image)
        doc["before_image"] = "before.png"
    if outcome.after_image is not None:
        write_png(folder / "after.png", outcome.after_image)
        doc["after_image"] = "after.png"
    if outcome.new_plan and outcome.skeleton is not None:
        doc.update(_write_new_plan(folder, outcome, outcome.skeleton))
    write_atomic(folder / "result.json", json.dumps(doc, indent=1) + "\n")
    return folder


def _write_new_plan(
    folder: Path, outcome: GarmentOutcome, skeleton: SkeletonGraph
) -> dict[str, str]:
    """The operator's new plan as ``new_plan.json``; the entries this adds to ``result.json``.

    The operator's plan on a rejected (often badly framed) skeleton may not fit the plan
    format (an offset beyond +-1 garment size): the run goes on, the plan's actions stay in
    ``result.json`` (``"new_plan"``) and ``"new_plan_error"`` says why there is no file.
    """
    from plans.plan import save_plan
    from trees.new_plan import plan_from_actions

    try:
        plan = plan_from_actions(
            outcome.job.garment_class,
            skeleton,
            outcome.new_plan,
            name=f"{outcome.job.item}_r{outcome.job.repeat + 1}_operator_plan",
        )
    except FoldtreeError as exc:
        _log.warning(
            "garment %d: operator's plan not saved as a plan file: %s", outcome.job.index, exc
        )
        return {"new_plan_error": str(exc)}
    save_plan(plan, folder / "new_plan.json")
    return {"new_plan_file": "new_plan.json"}


class GarmentWriter:
    """Writes finished garments (:func:`write_garment`) in one thread, in the order given,
    calling ``before_write`` before and ``after_write`` after each (in that thread): the run
    makes its decision record durable before a garment claims it, and journals the garment
    once its files are on disk."""

    def __init__(
        self,
        out_dir: Path,
        *,
        before_write: Callable[[], None] | None = None,
        after_write: Callable[[], None] | None = None,
    ) -> None:
        self._out_dir = out_dir
        self._before_write = before_write
        self._after_write = after_write
        self._pool = concurrent.futures.ThreadPoolExecutor(
            max_workers=1, thread_name_prefix="writer"
        )
        self._writes: list[concurrent.futures.Future[None]] = []

    def submit(self, outcome: GarmentOutcome, *, decisions_recorded: int | None = None) -> None:
        """Queue ``outcome``'s files; returns at once (called from the tick)."""
        self._writes = [w for w in self._writes if not w.done() or w.exception() is not None]
        self._writes.append(self._pool.submit(self._write, outcome, decisions_recorded))

    def _write(self, outcome: GarmentOutcome, decisions_recorded: int | None) -> None:
        if self._before_write is not None:
            self._before_write()
        write_garment(self._out_dir, outcome, decisions_recorded=decisions_recorded)
        if self._after_write is not None:
            self._after_write()

    def close(self) -> None:
        """Wait for every queued write; raises the first write's error."""
        try:
            for write in self._writes:
                write.result()
        finally:
            self._pool.shutdown(wait=True)


def write_report_files(
    options: RunOptions,
    out_dir: Path,
    results: Sequence[GarmentOutcome],
    *,
    notes: Sequence[str] = (),
) -> list[ItemRow]:
    """``report.md`` and ``report.csv`` (atomic writes); returns the rows."""
    plan = options.plan
    rows = [*options.extra_report_rows]
    rows += item_rows(results, plan=options.plan_name, plan_steps=len(plan.actions))
    title = options.title or (
        f"foldtree run: {options.garment_class.value}, {len(plan.actions)}-step plan "
        f"{options.plan_name!r}, operator {options.operator_label}"
    )
    write_report(out_dir, rows, title=title, notes=notes)
    return rows
