"""Hand-labelled garment photos: the labelled points, boxes and the tuning/held-out split.

The CC0 photos of ``../shared/data/real_garments`` carry ``keypoints.csv`` (``file, class,
point, x, y, note``: sleeve ends, armpits, shoulders, neck, hem centre and corners for tops and
dresses; waist centre and corners, crotch, leg ends and their corners for trousers and shorts;
waist and hem for skirts; pixels of the original image, x right, y down) and ``boxes.csv``
(each garment's box). This module turns them into our part names (:data:`PARTS` of
:mod:`skeleton.garment_classes`), so that benchmarks and tests judge a skeleton or a proposal
by one rule.

Parts the labels do not name directly: ``chest`` = the point between the armpits (their
middle; with one armpit hidden, that armpit's foot on the neck-hem line). Left and right are
the garment frame's (the viewer's when the garment points up; :class:`skeleton.graph.
GarmentFrame`), so the labels' image-left and image-right swap for a garment lying upside down.
The way up is the line from the bottom label to the top one (hem to neck, crotch to waist);
trousers and shorts whose crotch is hidden take the middle of their two leg ends for it (and
the waist corners' middle for a hidden waist centre), so that their legs are still judged.

The split: per photo folder, files sorted by the SHA-256 of their name, alternately
``"tuning"`` and ``"held-out"``. Tune on the tuning half only; the held-out half is the honest
figure.
"""

from __future__ import annotations

import collections
import csv
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skeleton.errors import InputError
from skeleton.garment_classes import TOP_CLASSES, GarmentClass

XY = tuple[float, float]

#: Photo folder -> the class a skeleton of it is extracted as. Dresses are no class of ours;
#: they are handled as a short-sleeve top (hem to neck).
FOLDER_CLASS: dict[str, GarmentClass] = {
    "tshirt": GarmentClass.SHORT_SLEEVE_TOP,
    "longsleeve": GarmentClass.LONG_SLEEVE_TOP,
    "pants": GarmentClass.TROUSERS,
    "shorts": GarmentClass.SHORTS,
    "skirt": GarmentClass.SKIRT,
    "dress": GarmentClass.SHORT_SLEEVE_TOP,
}
HALVES = ("tuning", "held-out")


@dataclass(frozen=True)
class LabelledPhoto:
    """One photo: ``file`` relative to the data folder, its ``folder`` (class folder),
    ``half`` of the split, the box diagonal [px] and the labelled points [px]."""

    file: str
    folder: str
    half: str
    diagonal_px: float
    points: dict[str, XY]
    #: the garment's box (x0, y0, x1, y1) [px]
    box_px: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    @property
    def garment_class(self) -> GarmentClass:
        return FOLDER_CLASS[self.folder]


def split_key(file: str) -> str:
    """The order that decides the halves: the SHA-256 of the file's name (no folder)."""
    return hashlib.sha256(Path(file).name.encode()).hexdigest()


def read_labelled_photos(root: str | Path) -> list[LabelledPhoto]:
    """Every photo of ``manifest.csv`` under ``root`` in a folder of :data:`FOLDER_CLASS`,
    with its labels; raises :class:`InputError` when a label file is missing."""
    root = Path(root)
    for name in ("manifest.csv", "keypoints.csv", "boxes.csv"):
        if not (root / name).is_file():
            raise InputError(f"{root / name}: not found (a labelled photo folder needs it)")
    with open(root / "boxes.csv", newline="") as fh:
        boxes = {r["file"]: r for r in csv.DictReader(fh)}
    points: dict[str, dict[str, XY]] = collections.defaultdict(dict)
    with open(root / "keypoints.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            points[r["file"]][r["point"]] = (float(r["x"]), float(r["y"]))
    by_folder: dict[str, list[str]] = collections.defaultdict(list)
    with open(root / "manifest.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            if r["class"] in FOLDER_CLASS and r["file"] in boxes:
                by_folder[r["class"]].append(r["file"])
    photos = []
    for folder in sorted(by_folder):
        for k, f in enumerate(sorted(by_folder[folder], key=split_key)):
            b = boxes[f]
            box = (float(b["x0"]), float(b["y0"]), float(b["x1"]), float(b["y1"]))
            diag = math.hypot(box[2] - box[0], box[3] - box[1])
            photos.append(LabelledPhoto(f, folder, HALVES[k % 2], diag, dict(points[f]), box))
    return photos


def _foot_on_line(p: XY, a: XY, b: XY) -> XY:
    ab = np.subtract(b, a)
    t = float(np.dot(np.subtract(p, a), ab) / max(float(np.dot(ab, ab)), 1e-9))
    q = np.add(a, t * ab)
    return (float(q[0]), float(q[1]))


def _mean(points: list[XY]) -> XY:
    return (sum(x for x, _ in points) / len(points), sum(y for _, y in points) / len(points))


def _way_up(p: dict[str, XY], top: str, bottom: str, *, legged: bool) -> np.ndarray | None:
    """The garment's up direction in the image (from its bottom towards its top label), or
    ``None`` when the labels do not show it.

    Trousers and shorts whose crotch is hidden (legs lying together) still show which way
    they lie: the crotch lies on the axis between the waist and the two leg ends, so the leg
    ends' middle stands in for it (as the waist corners' middle stands in for a hidden waist
    centre); their sides are then named as with the crotch."""
    if top in p and bottom in p:
        return np.subtract(p[top], p[bottom])
    if not legged:
        return None
    waist = [p[k] for k in ("left_waist", "right_waist") if k in p]
    legs = [p[k] for k in ("left_leg_end", "right_leg_end") if k in p]
    upper = p[top] if top in p else (_mean(waist) if len(waist) == 2 else None)
    lower = p[bottom] if bottom in p else (_mean(legs) if len(legs) == 2 else None)
    if upper is None or lower is None:
        return None
    return np.subtract(upper, lower)


def truth_parts(photo: LabelledPhoto) -> dict[str, XY]:
    """The labelled positions [px] of our part names (rule in the module docstring); a part
    whose labels are missing (hidden) is left out."""
    p = photo.points
    cls = photo.garment_class
    if cls in TOP_CLASSES:
        top, bottom, sides = "neck_center", "hem_center", ("left_sleeve_end", "right_sleeve_end")
        names = {top: "neck", bottom: "hem"}
    elif cls == GarmentClass.SKIRT:
        top, bottom, sides = "waist_center", "hem_center", None
        names = {top: "waist", bottom: "hem"}
    else:
        top, bottom, sides = "waist_center", "crotch", ("left_leg_end", "right_leg_end")
        names = {top: "waist", bottom: "crotch"}
    out = {part: p[label] for label, part in names.items() if label in p}
    up = _way_up(p, top, bottom, legged=cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS))
    if up is None:
        return out
    # The garment's right of "up" is (-up_y, up_x) with y down; pointing to image-left means
    # the garment lies upside down (seen from the garment, the viewer's sides swap).
    upside_down = -float(up[1]) < 0
    if sides is not None:
        for label, part in zip(sides, sides[::-1] if upside_down else sides, strict=True):
            if label in p:
                out[part] = p[label]
    if cls in TOP_CLASSES:
        la, ra = p.get("left_armpit"), p.get("right_armpit")
        one = la if la is not None else ra
        if la is not None and ra is not None:
            out["chest"] = ((la[0] + ra[0]) / 2, (la[1] + ra[1]) / 2)
        elif one is not None:
            out["chest"] = _foot_on_line(one, p[top], p[bottom])
    return out
