"""``foldtree run --resume``: continue a run that a STOP, a failure or a crash ended, in its
folder.

Why a fresh process rather than resuming inside the tree: after an emergency stop the people at
the robot check the cloth and the arm first; a new process from the same folder is the safe
restart. The garments the earlier run finished, in order, are read back from their
``result.json`` and counted with the new ones; the garment it interrupted, and any after it, is
folded again from the start. The decisions of the carried garments stay in
``decisions.jsonl``, exactly once (:mod:`trees.decision_recorder`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from behaviours.workflow_state import GarmentJob, GarmentOutcome
from plans.json_text import parse_json
from skeleton.errors import InputError, SchemaError
from trees.run_files import garment_dir
from trees.run_journal import read_journal
from trees.run_options import RunSettings


@dataclass(frozen=True)
class EarlierRun:
    """What a resumed run carries over: the finished garments (a prefix of the run's jobs)
    and how many decisions the record held when the last of them finished."""

    carried: tuple[GarmentOutcome, ...]
    decisions: int


def _check_same_run(out_dir: Path, journal: dict[str, object], settings: RunSettings) -> None:
    differ = settings.differences(journal.get("settings"))
    if differ:
        raise InputError(
            f"cannot resume the run in {out_dir} with other settings ({'; '.join(differ)}): "
            "give the earlier run's --class, --plan (the same actions and reference), "
            "--garments, --repeats, --seed, --backend, --operator and wait timeouts, or a new "
            "--out for a new run"
        )


def _read_outcome(path: Path, job: GarmentJob) -> tuple[GarmentOutcome, int]:
    """The garment of a ``result.json`` and the decision count recorded with it."""
    try:
        doc = parse_json(path.read_text(encoding="utf-8"), source=path.name)
        outcome = GarmentOutcome.from_json_dict(doc)
        decisions = int(doc.get("decisions_recorded", 0))
    except (
        OSError,
        ValueError,
        KeyError,
        TypeError,
        IndexError,
        AttributeError,
        SchemaError,
    ) as exc:
        raise InputError(
            f"cannot resume: {path} is unreadable ({type(exc).__name__}: {exc}); move that "
            "garment's folder away to fold it again"
        ) from None
    if outcome.job != job:
        raise InputError(
            f"cannot resume: {path} is garment {outcome.job.to_json_dict()}, but this run's "
            f"garment {job.index} is {job.to_json_dict()}"
        )
    return outcome, decisions


def earlier_run(out_dir: Path, jobs: Sequence[GarmentJob], settings: RunSettings) -> EarlierRun:
    """The garments of ``jobs`` an earlier run in ``out_dir`` finished, in order up to the
    first it did not (a garment a STOP interrupted, ``"stopped": true``, is not finished).

    Why the settings check: a resumed run must be the same run (class, plan content, items,
    repeats, seed, backend, operator, timeouts), or its report would add up garments of two
    different experiments.

    Raises
    ------
    InputError
        No earlier run in ``out_dir``, other settings than the earlier run's, or a
        ``result.json`` that cannot be read or belongs to another garment.
    """
    _check_same_run(out_dir, read_journal(out_dir), settings)
    carried: list[GarmentOutcome] = []
    decisions = 0
    for job in jobs:
        path = garment_dir(out_dir, job) / "result.json"
        if not path.is_file():
            break
        outcome, recorded = _read_outcome(path, job)
        if outcome.stopped:
            break
        carried.append(outcome)
        decisions = recorded
    return EarlierRun(tuple(carried), decisions)
