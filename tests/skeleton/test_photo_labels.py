"""Labelled photos' points as our part names: the way up, and legs whose crotch is hidden."""

from __future__ import annotations

from pathlib import Path

import pytest

from skeleton.photo_labels import XY, LabelledPhoto, read_labelled_photos, truth_parts

#: Trousers lying upright (waist at the top of the image), labelled as LABELS.md says:
#: image-left and image-right are the viewer's.
UPRIGHT: dict[str, XY] = {
    "waist_center": (200.0, 60.0),
    "left_waist": (120.0, 62.0),
    "right_waist": (280.0, 58.0),
    "crotch": (202.0, 260.0),
    "left_leg_end": (140.0, 600.0),
    "right_leg_end": (262.0, 598.0),
}


def _photo(points: dict[str, XY], folder: str = "pants") -> LabelledPhoto:
    return LabelledPhoto("pants/x.jpg", folder, "tuning", 700.0, dict(points))


def _upside_down(points: dict[str, XY]) -> dict[str, XY]:
    """The same garment turned by 180 degrees in a 400x660 image (the labels' left and right
    are the viewer's, so they swap with the turn)."""
    turned = {k: (400.0 - x, 660.0 - y) for k, (x, y) in points.items()}
    swap = {"left": "right", "right": "left"}
    return {
        (swap[k.split("_")[0]] + k[k.index("_") :] if k.split("_")[0] in swap else k): v
        for k, v in turned.items()
    }


@pytest.mark.parametrize("turn", ["upright", "upside down"])
@pytest.mark.parametrize("folder", ["pants", "shorts"])
def test_a_hidden_crotch_still_names_the_legs_as_the_crotch_would(turn: str, folder: str) -> None:
    labels = UPRIGHT if turn == "upright" else _upside_down(UPRIGHT)
    seen = truth_parts(_photo(labels, folder))
    hidden = truth_parts(_photo({k: v for k, v in labels.items() if k != "crotch"}, folder))
    assert {"left_leg_end", "right_leg_end"} <= set(seen)
    assert hidden == {k: v for k, v in seen.items() if k != "crotch"}
    # the garment's own left leg: the viewer's left upright, the viewer's right upside down
    garment_left = seen["left_leg_end"]
    viewer_left = labels["left_leg_end"]
    assert (garment_left == viewer_left) == (turn == "upright")


def test_without_crotch_and_waist_centre_the_waist_corners_give_the_way_up() -> None:
    labels = _upside_down(UPRIGHT)
    with_all = truth_parts(_photo(labels))
    corners_only = {k: v for k, v in labels.items() if k not in ("crotch", "waist_center")}
    got = truth_parts(_photo(corners_only))
    assert got["left_leg_end"] == with_all["left_leg_end"]
    assert got["right_leg_end"] == with_all["right_leg_end"]


def test_legs_stay_unjudged_when_nothing_shows_the_way_up() -> None:
    # no crotch and one leg end hidden: the middle of the legs is unknown
    labels = {k: v for k, v in UPRIGHT.items() if k not in ("crotch", "right_leg_end")}
    assert truth_parts(_photo(labels)) == {"waist": UPRIGHT["waist_center"]}


def test_every_labelled_pair_of_leg_ends_is_judged(real_photos_dir: Path) -> None:
    """On the real photos, trousers and shorts with both leg ends labelled get both leg
    parts, the ones whose crotch is hidden too."""
    legged = [p for p in read_labelled_photos(real_photos_dir) if p.folder in ("pants", "shorts")]
    both = [p for p in legged if {"left_leg_end", "right_leg_end"} <= set(p.points)]
    assert any("crotch" not in p.points for p in both)  # the case this is about occurs
    for photo in both:
        parts = truth_parts(photo)
        assert {"left_leg_end", "right_leg_end"} <= set(parts), photo.file
