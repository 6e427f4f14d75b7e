"""``foldtree experiment table1 --photos DIR``: Algorithm 1 on labelled photos of real garments.

Why: Table I in simulation measures our perception on our own generator's garments; the honest
automation figure is on real garments. Here every labelled photo of a folder laid out like
``../shared/data/real_garments`` (``manifest.csv``, ``keypoints.csv``, ``boxes.csv``; see
:mod:`skeleton.photo_labels`) is one garment: the camera sees the photo, the dry-run robot
(real planning, no physics) executes the folds, and the oracle operator judges the robot by
the photo's labels, as the paper's user judged it by eye. Per class, the plan is defined on
one reference photo as a user would (:mod:`plans.photo_plans`) and replicated on the others.

The photo as the camera's image: each photo gets a straight-down camera of its own size
whose scale lays the garment's box, longer side :data:`PHOTO_GARMENT_LENGTH_M`, around the
workcell's garment centre, so that the folds are planned where the simulation's would be.
Each photo is a run of its own (``OUT/<folder>/<photo>/``, with its result, decisions and
episode), since its camera is its own; ``OUT/report.md`` sums them per class.
"""

from __future__ import annotations

import io
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from baxter.backend import GarmentLayout
from baxter.dry_run_backend import DryRunBackend, workcell_camera, workcell_garment_centre_m
from plans.operators.factory import make_operator
from plans.photo_plans import CLASSES, TOLERANCE_FRAC_OF_DIAGONAL, reference_plan
from plans.plan import FoldingPlan
from skeleton.camera import CameraModel
from skeleton.errors import FoldtreeError, InputError
from skeleton.graph import XY, SkeletonGraph
from skeleton.photo_labels import HALVES, LabelledPhoto, read_labelled_photos, truth_parts
from skeleton.pipeline import extract_skeleton, load_image
from trees.episodes.options import RecordingOptions
from trees.garment_items import ItemSpec
from trees.report import ItemRow, render_markdown, write_atomic, write_report
from trees.run import RunSummary, run_main_job
from trees.run_options import RunOptions

#: The length the photo's garment box is laid at [m] (its longer side): inside the reach
#: depth the simulated workcell fits its garments to (0.48 m), with a margin.
PHOTO_GARMENT_LENGTH_M = 0.44
#: The photo camera's height above the table [m] (a scale, not a lens: any height gives the
#: same image with the matching focal length).
PHOTO_CAMERA_HEIGHT_M = 1.5


def photo_camera(width_px: int, height_px: int, box_px: tuple[float, ...]) -> CameraModel:
    """A straight-down camera of the photo's size that lays its garment box (longer side
    :data:`PHOTO_GARMENT_LENGTH_M`) centred on the workcell's garment centre."""
    x0, y0, x1, y1 = box_px
    long_px = max(x1 - x0, y1 - y0)
    if not long_px > 0:
        raise InputError(f"garment box {box_px} is empty")
    table_z = workcell_camera().table_height_m
    metres_per_px = PHOTO_GARMENT_LENGTH_M / long_px
    fov_y_deg = float(
        np.degrees(2 * np.arctan(0.5 * height_px * metres_per_px / PHOTO_CAMERA_HEIGHT_M))
    )

    def camera(target_xy: tuple[float, float]) -> CameraModel:
        return CameraModel.overhead(
            width=width_px,
            height=height_px,
            fov_y_deg=fov_y_deg,
            p_world_eye=(target_xy[0], target_xy[1], table_z + PHOTO_CAMERA_HEIGHT_M),
            p_world_target=(target_xy[0], target_xy[1], table_z),
            table_height_m=table_z,
        )

    # straight down, the image is a translation of the table: one correction centres the box
    gx, gy = workcell_garment_centre_m()
    first = camera((gx, gy))
    bx, by, _ = first.pixel_to_table(((x0 + x1) / 2, (y0 + y1) / 2))
    return camera((2 * gx - bx, 2 * gy - by))


class PhotoStage:
    """:class:`~baxter.backend.GarmentStage` that lays a labelled photo in the dry run: the
    camera sees the photo, the garment is its box, the ground truth its labelled parts."""

    def __init__(self, backend: DryRunBackend, photo: LabelledPhoto, image_rgb: np.ndarray):
        self._backend = backend
        self._image = image_rgb
        self._parts = truth_parts(photo)
        x0, y0, x1, y1 = (round(v) for v in photo.box_px)
        mask = np.zeros(image_rgb.shape[:2], dtype=bool)
        mask[max(0, y0) : y1 + 1, max(0, x0) : x1 + 1] = True
        self._mask = mask

    def lay_garment(self, garment: GarmentLayout) -> Mapping[str, XY] | None:
        return self._backend.show_garment(self._image, self._mask, self._parts)


@dataclass(frozen=True)
class PhotoTable1Result:
    """What :func:`run_table1_photos` did: one row per class (its photos summed), the
    references chosen (folder -> photo file), the Markdown table, wall time [s], status."""

    rows: tuple[ItemRow, ...]
    references: dict[str, str]
    table: str
    wall_time_s: float
    status: str = "completed"
    message: str = ""


def _extract(photo: LabelledPhoto, image_rgb: np.ndarray) -> SkeletonGraph | None:
    """The photo's skeleton as its class (None: extraction failed), as the run extracts it."""
    try:
        return extract_skeleton(image_rgb, garment_class=CLASSES[photo.folder][0])
    except FoldtreeError:
        return None


def _skeleton_of(root: Path) -> Callable[[LabelledPhoto], SkeletonGraph | None]:
    return lambda photo: _extract(photo, load_image(root / photo.file))


def _class_row(folder: str, half: str, rows: list[ItemRow]) -> ItemRow:
    """The photos of one folder's half of the split as one row (a photo is one repetition)."""
    first = rows[0]
    return ItemRow(
        garment_class=folder,
        plan=first.plan,
        plan_steps=first.plan_steps,
        item=f"{half}: {len(rows)} photos",
        repetitions=sum(r.repetitions for r in rows),
        representations_correct=sum(r.representations_correct for r in rows),
        proposals_correct=sum(r.proposals_correct for r in rows),
        executed_ok=sum(r.executed_ok for r in rows),
        executed_total=sum(r.executed_total for r in rows),
        execution_failures=sum(r.execution_failures for r in rows),
        poor_folds=sum(r.poor_folds for r in rows),
    )


def run_table1_photos(
    photos_dir: Path,
    out_dir: Path,
    *,
    operator: str = "oracle",
    recording: RecordingOptions | None = None,
    err: TextIO | None = None,
) -> PhotoTable1Result:
    """Every labelled photo of ``photos_dir`` but each class's reference, one dry run each
    (see the module docstring); the report goes to ``out_dir/report.md`` and ``report.csv``."""
    stream = err if err is not None else sys.stderr
    _check_operator(operator)
    photos = read_labelled_photos(photos_dir)
    if not photos:
        raise InputError(
            f"{photos_dir}: no labelled photo in a class folder ({', '.join(CLASSES)})"
        )
    started = time.monotonic()
    skeleton_of = _skeleton_of(photos_dir)
    rows: list[ItemRow] = []
    references: dict[str, str] = {}
    status, message, index = "completed", "", 0
    for folder in CLASSES:
        mine = [p for p in photos if p.folder == folder]
        if not mine:
            continue
        ref = reference_plan(mine, skeleton_of, require_part_names=True)
        if ref is None:
            stream.write(f"{folder}: no tuning photo can carry the plan; the class is left out\n")
            continue
        reference, plan = ref
        references[folder] = reference.file
        others = [p for p in mine if p is not reference]
        stream.write(
            f"{folder}: plan on {reference.file}, {len(others)} photos "
            f"({time.monotonic() - started:.0f} s so far)\n"
        )
        folder_rows: dict[str, list[ItemRow]] = {half: [] for half in HALVES}
        for photo in others:
            image = load_image(photos_dir / photo.file)
            summary = _run_photo(out_dir, photo, image, plan, index, operator, recording)
            index += 1
            folder_rows[photo.half] += summary.rows
            if summary.status != "completed":
                status, message = summary.status, f"{photo.file}: {summary.message}"
                break
        rows += [_class_row(folder, h, r) for h, r in folder_rows.items() if r]
        if status != "completed":
            stream.write(f"{status}: {message}\n")
            break
    wall = time.monotonic() - started
    title = (
        f"Table I on {sum(r.repetitions for r in rows)} labelled photos ({photos_dir.name}; "
        f"dry-run robot, operator {operator}, {wall / 60:.1f} min)"
    )
    notes = [
        "Each class's plan is defined on one reference photo (listed in references.txt) and "
        "replicated on the class's other photos, one repetition each; the operator judges by "
        "the photos' labels (a pick or place is right within 12% of the garment box's "
        "diagonal of its part). The photos are split into a tuning and a held-out half "
        "(skeleton.photo_labels); perception may have been tuned on the first: the held-out "
        "rows are the honest figure."
    ]
    write_report(out_dir, rows, title=title, notes=notes)
    _write_references(out_dir, references)
    table = render_markdown(rows, title=title, notes=notes)
    return PhotoTable1Result(tuple(rows), references, table, wall, status, message)


def _check_operator(operator: str) -> None:
    """Refuse an operator that cannot judge photo after photo: a replay file holds one run's
    decisions, and here every photo is a run of its own (its own camera, garment and
    skeleton), so the same decisions would be replayed onto each of them."""
    if operator.strip().lower().partition(":")[0] == "replay":
        raise InputError(
            f"--operator {operator}: --photos runs every photo as a run of its own, and a "
            "replay file holds the decisions of one run; judge the photos with --operator "
            "oracle (the default: by the labels), noisy[:OPTIONS] or console, or replay a "
            "recorded run with 'foldtree run --operator replay:FILE'"
        )


def _write_references(out_dir: Path, references: dict[str, str]) -> None:
    write_atomic(out_dir / "references.txt", "".join(f"{k} {v}\n" for k, v in references.items()))


def _run_photo(
    out_dir: Path,
    photo: LabelledPhoto,
    image: np.ndarray,
    plan: FoldingPlan,
    index: int,
    operator: str,
    recording: RecordingOptions | None,
) -> RunSummary:
    h, w = image.shape[:2]
    backend = DryRunBackend(camera=photo_camera(w, h, photo.box_px))
    model = None
    if operator.strip().lower().partition(":")[0] in ("oracle", "noisy"):
        # The scripted judges get the labels' tolerance, in pixels: the benchmark's share of
        # the box diagonal (the run's skeleton need not be known for it); any other operator
        # is built by the run.
        model = make_operator(
            operator,
            rng_seed=index,
            plan=plan,
            node_tolerance_px=TOLERANCE_FRAC_OF_DIAGONAL * photo.diagonal_px,
        )
    stem = Path(photo.file).stem
    try:
        return run_main_job(
            RunOptions(
                garment_class=CLASSES[photo.folder][0],
                plan=plan,
                out_dir=out_dir / photo.folder / stem,
                items=(ItemSpec(stem),),
                operator=operator,
                backend="dry-run",
                title=f"{photo.folder}: {photo.file}",
                first_index=index,
                recording=recording or RecordingOptions(),
            ),
            err=io.StringIO(),  # the experiment prints a line per class, not per garment
            backend=backend,
            stage=PhotoStage(backend, photo, image),
            operator_model=model,
        )
    finally:
        backend.close()
