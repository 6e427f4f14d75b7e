"""``foldtree run --resume``: continue a run that a STOP or a failure ended, in its folder.

Why a fresh process rather than resuming inside the tree: after an emergency stop the people at
the robot check the cloth and the arm first; a new process from the same folder is the safe
restart. The garments the earlier run finished are read back from their ``result.json`` and
counted with the new ones; the garment it interrupted is folded again from the start.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from behaviours.workflow_state import GarmentJob, GarmentOutcome
from skeleton.errors import InputError
from trees.run_files import RunRecord, garment_dir, write_run_files
from trees.run_options import RunOptions, RunSummary


def _read_run_file(out_dir: Path) -> dict[str, object]:
    run_file = out_dir / "run.json"
    if not run_file.is_file():
        raise InputError(
            f"nothing to resume in {out_dir}: it holds no run.json (run without --resume to "
            "start a run there)"
        )
    try:
        earlier = json.loads(run_file.read_text(encoding="utf-8"))
        if not isinstance(earlier, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot resume: {run_file} is unreadable ({exc})") from None
    return earlier


def _check_same_run(out_dir: Path, earlier: dict[str, object], options: RunOptions, n: int) -> None:
    now = {
        "garment_class": options.garment_class.value,
        "plan": options.plan_name,
        "plan_steps": len(options.plan.actions),
        "seed": options.seed,
        "garments": n,
        "backend": options.backend,
    }
    differ = [
        f"{k} {earlier.get(k)!r} then, {v!r} now" for k, v in now.items() if earlier.get(k) != v
    ]
    if differ:
        raise InputError(
            f"cannot resume the run in {out_dir} with other settings ({'; '.join(differ)}): "
            "give the earlier run's --class, --plan, --garments, --repeats, --seed and "
            "--backend, or a new --out for a new run"
        )


def _read_outcome(path: Path, job: GarmentJob) -> GarmentOutcome:
    try:
        outcome = GarmentOutcome.from_json_dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        raise InputError(
            f"cannot resume: {path} is unreadable ({type(exc).__name__}: {exc}); move that "
            "garment's folder away to fold it again"
        ) from None
    if outcome.job != job:
        raise InputError(
            f"cannot resume: {path} is garment {outcome.job.to_json_dict()}, but this run's "
            f"garment {job.index} is {job.to_json_dict()}"
        )
    return outcome


def finished_garments(
    out_dir: Path, jobs: Sequence[GarmentJob], options: RunOptions
) -> list[GarmentOutcome]:
    """The garments of ``jobs`` an earlier run in ``out_dir`` finished.

    Why this check: a resumed run must be the same run (class, plan, items, repeats, seed,
    backend), or its report would add up garments of two different experiments. A garment the
    STOP interrupted (``"stopped": true``) is not finished: it is folded again from the start.

    Raises
    ------
    InputError
        No earlier run in ``out_dir``, other settings than the earlier run's, or a
        ``result.json`` that cannot be read or belongs to another garment.
    """
    earlier = _read_run_file(out_dir)
    _check_same_run(out_dir, earlier, options, len(jobs))
    carried = []
    for job in jobs:
        path = garment_dir(out_dir, job) / "result.json"
        if not path.is_file():
            continue
        outcome = _read_outcome(path, job)
        if not outcome.stopped:
            carried.append(outcome)
    return carried


def nothing_to_resume(
    options: RunOptions, out_dir: Path, carried: Sequence[GarmentOutcome], garments: int
) -> RunSummary:
    """A resumed run whose garments were all finished: the files are rewritten, nothing runs."""
    decisions = out_dir / "decisions.jsonl"
    count = decisions.read_text(encoding="utf-8").count("\n") if decisions.is_file() else 0
    message = f"nothing to resume: all {garments} garments were finished earlier"
    record = RunRecord(
        status="completed",
        message=message,
        garments=garments,
        garments_finished=len(carried),
        garments_carried_over=len(carried),
        garment_stopped=None,
        wall_time_s=0.0,
        decisions_recorded=count,
        tree_changes=0,
    )
    rows = write_run_files(options, out_dir, carried, record)
    return RunSummary(
        status="completed",
        message=message,
        outcomes=tuple(carried),
        rows=tuple(rows),
        wall_time_s=0.0,
        out_dir=out_dir,
    )
