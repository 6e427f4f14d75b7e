"""A dress under a top's plan: the test of a top by its neckline on hand-drawn masks."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D
from skeleton.pipeline import extract_skeleton, load_image
from skeleton.top_by_neckline import shows_top_by_neckline

#: (x, y) outlines [px] of working-resolution masks (y down), each 60 px wide at most.
#: Straps, a scoop neckline between them, a body flaring to a hem, twice as tall as wide.
_DRESS = [
    (16, 8),
    (24, 8),
    (29, 15),
    (35, 17),
    (41, 15),
    (46, 8),
    (54, 8),
    (56, 40),
    (54, 50),
    (64, 120),
    (6, 120),
    (16, 50),
    (14, 40),
]
#: A top whose long sleeves lie along its body down to the hem, a little wider than tall.
_SLEEVES_ALONG_BODY = [
    (12, 14),
    (26, 10),
    (31, 17),
    (35, 18),
    (39, 17),
    (44, 10),
    (58, 14),
    (64, 62),
    (6, 62),
]
_SKIRT = [(20, 10), (50, 10), (64, 70), (6, 70)]  # a waist over a flared hem: wider than long
_PENCIL_SKIRT = [(15, 10), (55, 10), (60, 110), (10, 110)]  # long, with a straight waist
_TROUSERS_UPSIDE_DOWN = [(6, 10), (30, 10), (34, 70), (38, 10), (62, 10), (60, 110), (10, 110)]


def _mask(outline: list[tuple[int, int]]) -> tuple[np.ndarray, Frame2D]:
    """The filled outline and its frame: up is up the image, origin the centroid."""
    m = np.zeros((130, 70), np.uint8)
    cv2.fillPoly(m, [np.array(outline, np.int32)], 1)
    ys, xs = np.nonzero(m)
    frame = Frame2D(np.array([xs.mean(), ys.mean()]), np.array([0.0, -1.0]), math.sqrt(len(xs)))
    return m.astype(bool), frame


def test_dress_with_straps_and_a_neckline_is_a_top_by_its_neckline() -> None:
    assert shows_top_by_neckline(*_mask(_DRESS))


def test_top_with_its_sleeves_along_the_body_is_a_top_by_its_neckline() -> None:
    """Shoulders sloping down to the cuffs at the hem: the outline narrows upward as a
    skirt's does, and only the neckline says top."""
    assert shows_top_by_neckline(*_mask(_SLEEVES_ALONG_BODY))


def test_dress_lying_upside_down_is_not_read_so_that_way_up() -> None:
    mask, frame = _mask(_DRESS)
    assert not shows_top_by_neckline(mask, frame.flipped())


@pytest.mark.parametrize(
    "outline",
    [_SKIRT, _PENCIL_SKIRT, _TROUSERS_UPSIDE_DOWN],
    ids=["skirt", "long pencil skirt", "trousers upside down"],
)
def test_skirts_and_legs_are_no_top_by_a_neckline(outline: list[tuple[int, int]]) -> None:
    assert not shows_top_by_neckline(*_mask(outline))


@pytest.mark.photos
@pytest.mark.parametrize(
    "name",
    [
        "dress/cds_82b68a78-d10f-4e21-b869-73d7a4ddd095.jpg",  # flared, read as a skirt
        "dress/cds_824014f4-825b-4bf2-835e-e3b8b7d0f387.jpg",  # crossed straps, read as trousers
    ],
)
def test_sleeveless_dress_under_a_tshirt_plan_reads_as_a_short_sleeved_top(
    real_photos_dir: Path, name: str
) -> None:
    """Tuning-half dresses the t-shirt plan's class check took for a skirt and for trousers
    (their long bodies), though both show a neckline between their straps."""
    image = load_image(real_photos_dir / name)
    sk = extract_skeleton(image, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    assert sk.shape_class is GarmentClass.SHORT_SLEEVE_TOP
    under_long = extract_skeleton(image, garment_class=GarmentClass.LONG_SLEEVE_TOP)
    assert under_long.shape_class is not GarmentClass.LONG_SLEEVE_TOP
