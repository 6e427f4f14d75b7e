"""Table-I-style reports of folding runs, and the atomic file writes the runs use.

Table I of the paper gives, per garment item and folding plan, the *representation accuracy*
(repetitions whose skeleton the user accepted / repetitions) and the *proposal accuracy*
(proposals the user sent to the robot unchanged / repetitions x plan steps; a rejected
representation makes all of that repetition's proposals wrong, as the user redefined the whole
plan). :func:`item_rows` counts exactly that from :class:`GarmentOutcome` values.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baxter.atomic_file import write_atomic
from baxter.fold_fidelity import MIN_FOLD_IOU
from behaviours.workflow_state import ExecutedAction, GarmentOutcome

#: Table I of the paper: (class, plan steps, item) -> (representation, proposal) accuracy.
PAPER_TABLE1: dict[tuple[str, int, str], tuple[str, str]] = {
    ("short_sleeve_top", 2, "purple"): ("3/3", "6/6"),
    ("short_sleeve_top", 2, "green"): ("3/3", "6/6"),
    ("short_sleeve_top", 2, "white"): ("2/3", "4/6"),
    ("short_sleeve_top", 4, "purple"): ("3/3", "12/12"),
    ("short_sleeve_top", 4, "green"): ("3/3", "11/12"),
    ("short_sleeve_top", 4, "white"): ("2/3", "8/12"),
    ("long_sleeve_top", 3, "large"): ("2/3", "6/9"),
    ("long_sleeve_top", 3, "small"): ("3/3", "8/9"),
    ("trousers", 2, "pois"): ("1/3", "2/6"),
    ("trousers", 2, "white"): ("3/3", "6/6"),
}


@dataclass(frozen=True)
class ItemRow:
    """One row of the table: an item folded ``repetitions`` times with one plan."""

    garment_class: str
    plan: str
    plan_steps: int
    item: str
    repetitions: int
    representations_correct: int
    proposals_correct: int
    executed_ok: int
    executed_total: int
    execution_failures: int = 0
    #: of the execution failures, folds whose result lay far from the ideal fold
    poor_folds: int = 0

    @property
    def proposals_total(self) -> int:
        return self.repetitions * self.plan_steps

    @property
    def representation(self) -> str:
        return f"{self.representations_correct}/{self.repetitions}"

    @property
    def proposal(self) -> str:
        return f"{self.proposals_correct}/{self.proposals_total}"

    def paper(self) -> tuple[str, str] | None:
        return PAPER_TABLE1.get((self.garment_class, self.plan_steps, self.item))


def item_rows(outcomes: Iterable[GarmentOutcome], *, plan: str, plan_steps: int) -> list[ItemRow]:
    """Group outcomes by item (in first-seen order) into table rows."""
    groups: dict[str, list[GarmentOutcome]] = {}
    for o in outcomes:
        groups.setdefault(o.job.item, []).append(o)
    rows = []
    for item, outs in groups.items():
        executed = [e for o in outs for e in o.executed]
        rows.append(
            ItemRow(
                garment_class=outs[0].job.garment_class.value,
                plan=plan,
                plan_steps=plan_steps,
                item=item,
                repetitions=len(outs),
                representations_correct=sum(o.representation_accepted for o in outs),
                proposals_correct=sum(o.proposals_correct for o in outs),
                executed_ok=sum(e.executed for e in executed),
                executed_total=len(executed),
                execution_failures=sum(bool(e.failure) for e in executed),
                poor_folds=sum(_is_poor(e) for e in executed),
            )
        )
    return rows


def _is_poor(e: ExecutedAction) -> bool:
    return e.fold_iou is not None and e.fold_iou < MIN_FOLD_IOU


def _total(rows: Sequence[ItemRow]) -> tuple[str, str]:
    rep = sum(r.representations_correct for r in rows), sum(r.repetitions for r in rows)
    prop = sum(r.proposals_correct for r in rows), sum(r.proposals_total for r in rows)
    return f"{rep[0]}/{rep[1]}", f"{prop[0]}/{prop[1]}"


def _pct(fraction: str) -> str:
    a, b = (int(v) for v in fraction.split("/"))
    return f"{100.0 * a / b:.0f}%" if b else "-"


def render_markdown(
    rows: Sequence[ItemRow],
    *,
    title: str,
    with_paper: bool = False,
    notes: Sequence[str] = (),
) -> str:
    """The table as Markdown (with the paper's numbers beside ours when asked), followed by
    ``notes`` (one paragraph each, e.g. which garment a STOP interrupted)."""
    head = ["Class", "Folding plan", "Item", "Representation accuracy", "Proposal accuracy"]
    head += ["Folds executed", "Execution failures", "Far from the ideal fold"]
    if with_paper:
        head += ["Paper: representation", "Paper: proposal"]
    lines = [f"# {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    previous = None
    for r in rows:
        group = (r.garment_class, r.plan)
        cells = [
            r.garment_class.replace("_", " ") if group != previous else "",
            f"{r.plan_steps} ({r.plan})" if group != previous else "",
            r.item,
            r.representation,
            r.proposal,
            f"{r.executed_ok}/{r.executed_total}",
            str(r.execution_failures),
            str(r.poor_folds),
        ]
        previous = group
        if with_paper:
            paper = r.paper()
            cells += list(paper) if paper else ["-", "-"]
        lines.append("| " + " | ".join(cells) + " |")
    rep, prop = _total(rows)
    executed = sum(r.executed_ok for r in rows), sum(r.executed_total for r in rows)
    failures = sum(r.execution_failures for r in rows)
    total = [
        "**total**",
        "",
        "",
        f"{rep} ({_pct(rep)})",
        f"{prop} ({_pct(prop)})",
        f"{executed[0]}/{executed[1]}",
        str(failures),
        str(sum(r.poor_folds for r in rows)),
    ]
    if with_paper:
        papers = [r.paper() for r in rows]
        if all(papers):
            prep = (
                sum(int(p[0].split("/")[0]) for p in papers if p),
                sum(int(p[0].split("/")[1]) for p in papers if p),
            )
            pprop = (
                sum(int(p[1].split("/")[0]) for p in papers if p),
                sum(int(p[1].split("/")[1]) for p in papers if p),
            )
            a, b = f"{prep[0]}/{prep[1]}", f"{pprop[0]}/{pprop[1]}"
            total += [f"{a} ({_pct(a)})", f"{b} ({_pct(b)})"]
        else:
            total += ["", ""]
    lines.append("| " + " | ".join(total) + " |")
    lines += [
        "",
        "Representation accuracy: repetitions whose skeleton the operator accepted. Proposal "
        "accuracy: proposals sent to the robot unchanged, out of repetitions x plan steps (a "
        "rejected representation makes all of that repetition's proposals wrong, as in the "
        "paper). Folds executed: folds the robot carried out to the end, cloth in the gripper, "
        "out of the folds it was sent. Execution failures: folds that could not be planned, "
        "grasped nothing, dropped the cloth or folded it far from the ideal geometric fold "
        f"(silhouette IoU below {MIN_FOLD_IOU}, the last column); they are never counted as "
        "executed (and, as in the paper, not in the accuracies).",
        "",
    ]
    for note in notes:
        lines += [note, ""]
    return "\n".join(lines)


def render_csv(rows: Sequence[ItemRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "garment_class",
            "plan",
            "plan_steps",
            "item",
            "repetitions",
            "representations_correct",
            "proposals_correct",
            "proposals_total",
            "folds_completed",
            "folds_executed",
            "execution_failures",
            "poor_folds",
            "paper_representation",
            "paper_proposal",
        ]
    )
    for r in rows:
        paper = r.paper() or ("", "")
        w.writerow(
            [
                r.garment_class,
                r.plan,
                r.plan_steps,
                r.item,
                r.repetitions,
                r.representations_correct,
                r.proposals_correct,
                r.proposals_total,
                r.executed_ok,
                r.executed_total,
                r.execution_failures,
                r.poor_folds,
                *paper,
            ]
        )
    return buf.getvalue()


def write_png(path: str | Path, image_rgb: np.ndarray) -> Path:
    """Encode an RGB image as PNG and write it atomically."""
    import cv2

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(image_rgb[..., ::-1]))
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise OSError(f"could not encode {path} as PNG")
    return write_atomic(path, buf.tobytes())


def write_report(
    out_dir: str | Path,
    rows: Sequence[ItemRow],
    *,
    title: str,
    with_paper: bool = False,
    notes: Sequence[str] = (),
) -> tuple[Path, Path]:
    """``out_dir/report.md`` and ``out_dir/report.csv`` (atomic writes)."""
    out = Path(out_dir)
    text = render_markdown(rows, title=title, with_paper=with_paper, notes=notes)
    md = write_atomic(out / "report.md", text)
    cs = write_atomic(out / "report.csv", render_csv(rows))
    return md, cs
