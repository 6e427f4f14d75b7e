"""Real CC0 photos from ../shared: masks, skeletons and per-class structure."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.graph import SkeletonGraph
from skeleton.photo_labels import FOLDER_CLASS, read_labelled_photos, truth_parts
from skeleton.pipeline import extract_skeleton, load_image

pytestmark = pytest.mark.photos

_CLASS_OF = {
    "tshirt": GarmentClass.SHORT_SLEEVE_TOP,
    "longsleeve": GarmentClass.LONG_SLEEVE_TOP,
    "pants": GarmentClass.TROUSERS,
    "shorts": GarmentClass.SHORTS,
    "skirt": GarmentClass.SKIRT,
}


def _rows(root: Path) -> list[dict[str, str]]:
    with open(root / "manifest.csv", newline="") as f:
        return list(csv.DictReader(f))


def _uv(sk: SkeletonGraph, part: str) -> np.ndarray:
    node = sk.node_by_part(part)
    assert node is not None
    return np.asarray(sk.frame.to_garment(node.xy))


def _plausible_structure(sk: SkeletonGraph) -> bool:
    cls = sk.garment_class
    if cls in (GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP):
        ls, rs, chest = _uv(sk, "left_sleeve_end"), _uv(sk, "right_sleeve_end"), _uv(sk, "chest")
        neck, hem = _uv(sk, "neck"), _uv(sk, "hem")
        return bool(
            ls[0] < chest[0] - 0.2 and rs[0] > chest[0] + 0.2 and neck[1] > chest[1] > hem[1]
        )
    if cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS):
        ll, rl, crotch = _uv(sk, "left_leg_end"), _uv(sk, "right_leg_end"), _uv(sk, "crotch")
        waist = _uv(sk, "waist")
        return bool(
            ll[0] < rl[0] - 0.1
            and ll[1] < crotch[1] - 0.05
            and rl[1] < crotch[1] - 0.05
            and waist[1] > crotch[1]
        )
    return bool(_uv(sk, "waist")[1] > _uv(sk, "hem")[1] + 0.3)


def test_photos_give_one_plausible_mask_and_a_skeleton(real_photos_dir: Path) -> None:
    rows = _rows(real_photos_dir)
    ok = 0
    for r in rows:
        img = load_image(real_photos_dir / r["file"])
        sk = extract_skeleton(img, garment_class=_CLASS_OF.get(r["class"]))
        frac = sk.mask_area_px / (img.shape[0] * img.shape[1])
        ok += 0.05 < frac < 0.95 and len(sk.edges) >= 1
    assert ok / len(rows) >= 0.95


@pytest.mark.parametrize(
    "folder",
    [
        "longsleeve",
        "pants",
        "skirt",
        "tshirt",
    ],
)
def test_photos_of_each_class_have_the_expected_structure(
    real_photos_dir: Path, folder: str
) -> None:
    rows = [r for r in _rows(real_photos_dir) if r["class"] == folder]
    good = []
    for r in rows:
        sk = extract_skeleton(
            load_image(real_photos_dir / r["file"]), garment_class=_CLASS_OF[folder]
        )
        good.append(_plausible_structure(sk))
    rate = sum(good) / len(good)
    assert rate >= 0.9, f"{folder}: {sum(good)}/{len(good)}"


@pytest.mark.parametrize("folder", sorted(FOLDER_CLASS))
def test_part_nodes_lie_on_the_labelled_parts_of_the_photos(
    real_photos_dir: Path, folder: str
) -> None:
    # Judged against the hand labels (12 % of the box diagonal, as the proposal benchmark),
    # which replace the structural plausibility check for shorts: a running short's hem
    # slants, so the middle of its opening lies about as high as the crotch, which the check
    # forbade. Measured: every folder 0.85-1.0 of its labelled parts, tuning and held-out
    # halves together; the floor leaves a margin of about a photo.
    right, n = 0, 0
    for ph in read_labelled_photos(real_photos_dir):
        if ph.folder != folder:
            continue
        sk = extract_skeleton(load_image(real_photos_dir / ph.file), garment_class=ph.garment_class)
        for part, xy in truth_parts(ph).items():
            node = sk.node_by_part(part)
            n += 1
            right += node is not None and math.dist(node.xy, xy) <= 0.12 * ph.diagonal_px
    assert right >= 0.8 * n, f"{folder}: {right}/{n}"


def test_class_is_inferred_right_on_at_least_80_percent_of_the_photos(
    real_photos_dir: Path,
) -> None:
    # The rule is set on generated garments only; the photos measure how it generalises
    # (measured 50/61, every class at least 8/11: the floor leaves a margin of a photo).
    rows = [r for r in _rows(real_photos_dir) if r["class"] in _CLASS_OF]
    right: dict[str, list[bool]] = {}
    for r in rows:
        got = extract_skeleton(load_image(real_photos_dir / r["file"])).garment_class
        right.setdefault(r["class"], []).append(got is _CLASS_OF[r["class"]])
    per_class = {k: f"{sum(v)}/{len(v)}" for k, v in sorted(right.items())}
    assert sum(sum(v) for v in right.values()) >= 0.8 * len(rows), per_class
    assert all(sum(v) >= 0.6 * len(v) for v in right.values()), per_class
