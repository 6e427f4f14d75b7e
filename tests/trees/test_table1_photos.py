"""``foldtree experiment table1 --photos``: Algorithm 1 on labelled photos, judged by the labels."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import pytest

from skeleton.photo_labels import read_labelled_photos
from trees.cli import main
from trees.photo_experiment import PHOTO_GARMENT_LENGTH_M, photo_camera

#: A small labelled set: a few photos of two classes (a run of all 71 takes ~30 s).
SUBSET = {"skirt": 5, "tshirt": 4}


def _subset(src: Path, dst: Path, *, swap: tuple[str, str, str] | None = None) -> Path:
    """The first photos of each SUBSET folder with their labels, in ``dst``; ``swap``
    ``(file, a, b)`` exchanges the labelled points ``a`` and ``b`` of one photo."""
    dst.mkdir(parents=True, exist_ok=True)
    with open(src / "manifest.csv", newline="") as fh:
        manifest = list(csv.DictReader(fh))
    keep = []
    for folder, n in SUBSET.items():
        keep += [r["file"] for r in manifest if r["class"] == folder][:n]
    for name in ("manifest.csv", "boxes.csv", "keypoints.csv"):
        with open(src / name, newline="") as fh:
            reader = csv.DictReader(fh)
            rows = [r for r in reader if r["file"] in keep]
            fields = reader.fieldnames or []
        if name == "keypoints.csv" and swap is not None:
            file, a, b = swap
            for r in rows:
                if r["file"] == file and r["point"] in (a, b):
                    r["point"] = b if r["point"] == a else a
        with open(dst / name, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=fields)
            writer.writeheader()
            writer.writerows(rows)
    for file in keep:
        (dst / file).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(src / file, dst / file)
    return dst


def _proposals_correct(out: Path, file: str) -> int:
    folder, name = file.split("/")
    with open(out / folder / Path(name).stem / "report.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    return int(row["proposals_correct"])


def _run(photos: Path, out: Path) -> int:
    return main(["experiment", "table1", "--photos", str(photos), "--out", str(out), "--no-record"])


@pytest.fixture(scope="module")
def labelled_run(real_photos_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("photos")
    photos = _subset(real_photos_dir, base / "set")
    assert _run(photos, base / "out") == 0
    return base


def test_every_photo_but_the_references_is_one_garment_of_the_report(labelled_run: Path) -> None:
    photos = read_labelled_photos(labelled_run / "set")
    references = dict(
        line.split() for line in (labelled_run / "out" / "references.txt").read_text().splitlines()
    )
    assert set(references) == set(SUBSET)
    with open(labelled_run / "out" / "report.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert sum(int(r["repetitions"]) for r in rows) == len(photos) - len(references)
    others = [p for p in photos if p.file not in references.values()]
    # each photo ran on its own (its camera is its own), its proposals summed into its class
    for folder in SUBSET:
        mine = [p for p in others if p.folder == folder]
        total = sum(int(r["proposals_correct"]) for r in rows if r["garment_class"] == folder)
        assert total == sum(_proposals_correct(labelled_run / "out", p.file) for p in mine)
    # the dry-run robot folds every proposal it is sent: the folds are planned where the
    # simulation's would be (the photo laid at the workcell's garment centre)
    assert all(r["folds_executed"] == r["folds_completed"] for r in rows)
    assert sum(int(r["folds_executed"]) for r in rows) > 0


def test_the_oracle_judges_by_the_labels(labelled_run: Path, real_photos_dir: Path) -> None:
    """A skirt proposal the oracle accepted is reset once the photo's hem and waist labels
    are swapped: the judgement comes from the labels, not from the robot's own skeleton."""
    photos = read_labelled_photos(labelled_run / "set")
    references = (labelled_run / "out" / "references.txt").read_text()
    accepted = [
        p.file
        for p in photos
        if p.folder == "skirt"
        and p.file not in references
        and _proposals_correct(labelled_run / "out", p.file) == 1
    ]
    assert accepted, "no skirt proposal was right on the labelled subset"
    file = accepted[0]
    photos_dir = _subset(
        real_photos_dir, labelled_run / "swapped", swap=(file, "hem_center", "waist_center")
    )
    out = labelled_run / "swapped_out"
    assert _run(photos_dir, out) == 0
    assert _proposals_correct(out, file) == 0


def test_a_photo_camera_lays_the_garment_box_at_the_workcell_garment_centre() -> None:
    from baxter.dry_run_backend import workcell_garment_centre_m

    box = (31.0, 53.0, 366.0, 446.0)
    cam = photo_camera(400, 533, box)
    centre = cam.pixel_to_table(((box[0] + box[2]) / 2, (box[1] + box[3]) / 2))
    assert centre[:2] == pytest.approx(workcell_garment_centre_m(), abs=1e-6)
    top, bottom = cam.pixel_to_table((200, box[1])), cam.pixel_to_table((200, box[3]))
    assert math.dist(top, bottom) == pytest.approx(PHOTO_GARMENT_LENGTH_M, rel=1e-6)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--backend", "pybullet"], "dry-run robot"),
        (["--plans-dir", "plans"], "leave --plans-dir out"),
        # one recorded run's decisions cannot judge every photo's run
        (["--operator", "replay:decisions.jsonl"], "a replay file holds the decisions of one"),
    ],
)
def test_photos_refuse_options_that_do_not_apply(
    tmp_path: Path, extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["experiment", "table1", "--photos", str(tmp_path), "--out", str(tmp_path / "o")]
    assert main([*argv, *extra]) == 2
    assert message in capsys.readouterr().err


def test_a_folder_without_labels_is_refused_naming_the_missing_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _run(tmp_path, tmp_path / "o") == 2
    assert "manifest.csv: not found" in capsys.readouterr().err
