"""The files a run writes into its ``--out`` folder, all atomically.

* ``garments/NNN_ITEM_rR/result.json``, ``before.png``, ``after.png`` (and ``new_plan.json``
  when the operator defined a new plan) per garment, from a writer thread
  (:class:`GarmentWriter`) so that encoding images never delays a tick;
* ``report.md``, ``report.csv`` and ``run.json`` at the end (:func:`write_run_files`).

``decisions.jsonl`` is the :class:`~trees.decision_recorder.DecisionRecorder`'s.
"""

from __future__ import annotations

import concurrent.futures
import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from behaviours.workflow_state import GarmentJob, GarmentOutcome
from skeleton.errors import FoldtreeError
from skeleton.graph import SkeletonGraph
from trees.report import ItemRow, item_rows, write_atomic, write_png, write_report
from trees.run_options import RunOptions, RunStatus

_log = logging.getLogger(__name__)


def garment_dir(out_dir: Path, job: GarmentJob) -> Path:
    """The folder of one garment's files: ``garments/NNN_ITEM_rR``."""
    return out_dir / "garments" / f"{job.index:03d}_{job.item}_r{job.repeat + 1}"


def write_garment(out_dir: Path, outcome: GarmentOutcome) -> Path:
    """``result.json``, ``before.png``, ``after.png`` of one garment (atomic writes)."""
    folder = garment_dir(out_dir, outcome.job)
    doc = outcome.to_json_dict()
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
    """Writes finished garments (:func:`write_garment`) in one thread, in the order given."""

    def __init__(self, out_dir: Path) -> None:
        self._out_dir = out_dir
        self._pool = concurrent.futures.ThreadPoolExecutor(
            max_workers=1, thread_name_prefix="writer"
        )
        self._writes: list[concurrent.futures.Future[Path]] = []

    def submit(self, outcome: GarmentOutcome) -> None:
        """Queue ``outcome``'s files; returns at once (called from the tick)."""
        self._writes.append(self._pool.submit(write_garment, self._out_dir, outcome))

    def close(self) -> None:
        """Wait for every queued write; raises the first write's error."""
        try:
            for write in self._writes:
                write.result()
        finally:
            self._pool.shutdown(wait=True)


@dataclass(frozen=True)
class RunRecord:
    """What ``run.json`` says about a run besides its settings."""

    status: RunStatus
    message: str
    garments: int
    garments_finished: int
    garments_carried_over: int
    garment_stopped: int | None
    wall_time_s: float
    decisions_recorded: int
    tree_changes: int


def write_run_files(
    options: RunOptions,
    out_dir: Path,
    results: Sequence[GarmentOutcome],
    record: RunRecord,
    *,
    notes: Sequence[str] = (),
) -> list[ItemRow]:
    """``report.md``, ``report.csv`` and ``run.json`` (atomic writes); returns the rows."""
    plan = options.plan
    rows = [*options.extra_report_rows]
    rows += item_rows(results, plan=options.plan_name, plan_steps=len(plan.actions))
    title = options.title or (
        f"foldtree run: {options.garment_class.value}, {len(plan.actions)}-step plan "
        f"{options.plan_name!r}, operator {options.operator_label}"
    )
    write_report(out_dir, rows, title=title, notes=notes)
    doc = {
        "status": record.status,
        "message": record.message,
        "garment_class": options.garment_class.value,
        "plan": options.plan_name,
        "plan_steps": len(plan.actions),
        "operator": options.operator_label,
        "backend": options.backend,
        "seed": options.seed,
        "garments": record.garments,
        "garments_finished": record.garments_finished,
        "garments_carried_over": record.garments_carried_over,
        "garment_stopped": record.garment_stopped,
        "wall_time_s": record.wall_time_s,
        "decisions_recorded": record.decisions_recorded,
        "tree_changes": record.tree_changes,
    }
    write_atomic(out_dir / "run.json", json.dumps(doc, indent=1) + "\n")
    return rows
