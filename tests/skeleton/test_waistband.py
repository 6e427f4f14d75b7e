"""The waistband read from the photo tells a straight skirt's waist from its hem (waistband)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D
from skeleton.pipeline import extract_skeleton
from skeleton.waistband import read_waistband, waistband_end

H, W = 240, 200
TOP, BOTTOM, LEFT, RIGHT = 30, 210, 40, 160


def _straight_skirt(
    *, seam_at_top: bool | None, stripes: bool = False, checks: bool = False
) -> np.ndarray:
    """A plain rectangle of cloth on a grey table: a dark seam 12 px inside one end (the
    waistband's lower edge), or none; optionally striped across, or checked everywhere but
    in a plain band along the top (no seam)."""
    rng = np.random.default_rng(3)
    img = np.full((H, W, 3), 120.0)
    img[TOP:BOTTOM, LEFT:RIGHT] = (40.0, 90.0, 170.0)
    if checks:
        yy, xx = np.mgrid[0:H, 0:W]
        dark = ((yy // 5) + (xx // 5)) % 2 == 0
        dark[: TOP + 14] = False
        img[dark & (yy < BOTTOM) & (xx >= LEFT) & (xx < RIGHT)] = (200.0, 200.0, 60.0)
    if stripes:
        rows = np.arange(TOP, BOTTOM)
        dark = rows[(rows // 6) % 2 == 0]
        img[dark, LEFT:RIGHT] *= 0.6
    if seam_at_top is not None:
        y = TOP + 12 if seam_at_top else BOTTOM - 13
        img[y : y + 2, LEFT:RIGHT] *= 0.7
    img += rng.normal(0.0, 2.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def _coverage_and_frame(up: tuple[float, float]) -> tuple[np.ndarray, Frame2D]:
    cov = np.zeros((H, W), np.uint8)
    cov[TOP:BOTTOM, LEFT:RIGHT] = 255
    size = math.sqrt((BOTTOM - TOP) * (RIGHT - LEFT))
    origin = np.array([(LEFT + RIGHT - 1) / 2, (TOP + BOTTOM - 1) / 2])
    return cov, Frame2D(origin=origin, up=np.asarray(up, dtype=float), size=size)


@pytest.mark.parametrize(("seam_at_top", "expected"), [(True, 1), (False, -1)])
def test_a_seam_inside_one_end_of_a_straight_skirt_is_its_waist(
    seam_at_top: bool, expected: int
) -> None:
    cov, frame = _coverage_and_frame((0.0, -1.0))
    img = _straight_skirt(seam_at_top=seam_at_top)
    assert waistband_end(img, cov, frame, scale=1.0, offset_xy=(0.0, 0.0)) == expected
    # The same garment read the other way up names the other end.
    assert waistband_end(img, cov, frame.flipped(), scale=1.0, offset_xy=(0.0, 0.0)) == -expected


def test_plain_cloth_without_a_band_names_no_end() -> None:
    cov, frame = _coverage_and_frame((0.0, -1.0))
    img = _straight_skirt(seam_at_top=None)
    assert waistband_end(img, cov, frame, scale=1.0, offset_xy=(0.0, 0.0)) == 0


def test_stripes_across_the_cloth_do_not_fake_a_waistband() -> None:
    cov, frame = _coverage_and_frame((0.0, -1.0))
    img = _straight_skirt(seam_at_top=True, stripes=True)
    top, _bottom, middle = read_waistband(img, cov, frame, scale=1.0, offset_xy=(0.0, 0.0)).steps
    assert middle > 0.5 * top  # the stripes step as strongly in the middle as at the seam
    assert waistband_end(img, cov, frame, scale=1.0, offset_xy=(0.0, 0.0)) == 0


def test_a_working_resolution_below_the_photo_reads_the_same_end() -> None:
    # The photo at twice the working mask's resolution, as the pipeline hands it over.
    cov, frame = _coverage_and_frame((0.0, -1.0))
    img = _straight_skirt(seam_at_top=False)
    big = np.repeat(np.repeat(img, 2, axis=0), 2, axis=1)
    assert waistband_end(big, cov, frame, scale=0.5, offset_xy=(0.0, 0.0)) == -1


def test_a_plain_band_where_the_checks_stop_is_the_waist() -> None:
    # Checks step at every row, at both ends and in the middle alike: no seam reads. The
    # pattern stopping inside one end does.
    cov, frame = _coverage_and_frame((0.0, -1.0))
    img = _straight_skirt(seam_at_top=None, checks=True)
    reading = read_waistband(img, cov, frame, scale=1.0, offset_xy=(0.0, 0.0))
    s_top, s_bottom, s_middle = reading.spreads
    assert s_top < 0.35 * s_middle
    assert s_bottom >= 0.7 * s_middle
    assert reading.end() == 1
    assert waistband_end(img, cov, frame.flipped(), scale=1.0, offset_xy=(0.0, 0.0)) == -1


@pytest.mark.parametrize("seam_at_top", [True, False])
def test_the_pipeline_puts_a_straight_skirts_waist_at_its_waistband(seam_at_top: bool) -> None:
    # A rectangle is the same either way up; the seam alone says where the waist is.
    rng = np.random.default_rng(7)
    img = np.full((480, 640, 3), 200.0)
    top, bottom, left, right = 80, 400, 200, 440
    img[top:bottom, left:right] = (40.0, 90.0, 170.0)
    y = top + 22 if seam_at_top else bottom - 24
    img[y : y + 3, left:right] *= 0.7
    img = np.clip(img + rng.normal(0.0, 2.0, img.shape), 0, 255).astype(np.uint8)
    sk = extract_skeleton(img, garment_class=GarmentClass.SKIRT)
    waist = next(n for n in sk.nodes if n.part == "waist")
    assert (waist.xy[1] < 240) == seam_at_top
