"""The parts of a top: chest on the armpit line, neck and hem on the axis (skeleton.canonical)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from skeleton.canonical import (
    Frame2D,
    armpit_level,
    armpit_sides,
    axis_runs,
    estimate_frame,
)
from skeleton.garment_classes import GarmentClass
from skeleton.pipeline import extract_skeleton
from skeleton.synthetic import generate_garment

_SUPERSAMPLE = 4
_CX, _TOP = 160.0, 40.0  # body centre x and shoulder line y [px] of the hand-made tops


def _top_mask(
    right_sleeve: list[tuple[float, float]],
    left_sleeve: list[tuple[float, float]] | None = None,
    *,
    fill: list[tuple[float, float]] | None = None,
) -> np.ndarray:
    """A 320x240 top: a 100x150 px body with a neckline, and sleeves given as polygons in
    ``(out, down)`` px from the body's top corner on their side (the left one mirrored;
    ``None`` = the right one mirrored). ``fill``: an extra polygon in image px. Drawn at 4x
    and reduced by area, then thresholded, as a segmentation's coverage is."""
    k = _SUPERSAMPLE
    big = np.zeros((240 * k, 320 * k), np.uint8)
    body = [
        (_CX - 50, _TOP),
        (_CX - 12, _TOP),
        (_CX, _TOP + 10),
        (_CX + 12, _TOP),
        (_CX + 50, _TOP),
        (_CX + 50, _TOP + 150),
        (_CX - 50, _TOP + 150),
    ]
    polys = [body]
    for sign, sleeve in ((1.0, right_sleeve), (-1.0, left_sleeve or right_sleeve)):
        polys.append([(_CX + sign * (50 + dx), _TOP + dy) for dx, dy in sleeve])
    if fill is not None:
        polys.append(fill)
    for p in polys:
        cv2.fillPoly(big, [np.rint(np.array(p) * k).astype(np.int32)], 255)
    coverage = cv2.resize(big, (320, 240), interpolation=cv2.INTER_AREA)
    return np.asarray(coverage >= 128)


def _frame_and_run(mask: np.ndarray, *, upright: bool = False) -> tuple[Frame2D, float, float]:
    frame = estimate_frame(mask)
    if upright:  # the garment's true frame (an asymmetric mask tilts the estimated one)
        frame = Frame2D(frame.origin, np.array([0.0, -1.0]), frame.size)
    v_top, v_bottom = max(axis_runs(mask, frame), key=lambda r: r[0] - r[1])
    return frame, v_top, v_bottom


def _v(frame: Frame2D, xy: tuple[float, float]) -> float:
    return float(frame.uv(np.array(xy, dtype=float))[1])


#: A short sleeve whose opening slants down and in to just outside the body, as simulated
#: cloth lies: rows near the armpit reach only a little beyond the body.
_NARROWING_SLEEVE = [(-2.0, 0.0), (45.0, 8.0), (8.0, 42.0), (0.0, 45.0)]
#: A long sleeve hanging down, with a narrow V between it and the body below the armpit.
_HANGING_SLEEVE = [(-2.0, 0.0), (100.0, 120.0), (85.0, 132.0), (0.0, 40.0)]


def test_chest_of_a_top_whose_sleeves_narrow_towards_the_armpits_is_on_the_armpit_line() -> None:
    mask = _top_mask(_NARROWING_SLEEVE)
    frame, v_top, v_bottom = _frame_and_run(mask)
    v_armpits = _v(frame, (_CX, _TOP + 45.0))
    v_chest = armpit_level(mask, frame, v_top, v_bottom)
    assert v_chest is not None
    # The whole-width rule (both sleeves 30 % beyond the body) put it 0.09 size higher.
    assert abs(v_chest - v_armpits) < 0.03


def test_pipeline_puts_the_chest_node_of_a_narrowing_sleeved_top_at_the_armpits() -> None:
    mask = _top_mask(_NARROWING_SLEEVE)
    image = np.zeros((*mask.shape, 3), np.uint8)
    image[mask] = (120, 60, 150)
    sk = extract_skeleton(image, mask=mask, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    chest = sk.node_by_part("chest")
    assert chest is not None
    u, v = sk.frame.to_garment(chest.xy)
    _, v_armpits = sk.frame.to_garment((_CX, _TOP + 45.0))
    assert abs(u) < 0.02
    assert abs(v - v_armpits) < 0.03


@pytest.mark.parametrize("closed_px", [0.0, 6.0, 12.0])
def test_armpit_apex_is_found_when_the_top_of_the_notch_under_a_sleeve_is_closed(
    closed_px: float,
) -> None:
    # A segmentation's closing fills the narrow top of the V between a hanging sleeve and
    # the body; the apex is extrapolated from the width of the notch that is left.
    apex = (_CX + 50.0, _TOP + 40.0)
    fill = [apex, (apex[0], apex[1] + closed_px), (apex[0] + closed_px * 0.92, apex[1] + closed_px)]
    mask = _top_mask(_HANGING_SLEEVE, fill=fill if closed_px else None)
    frame, v_top, v_bottom = _frame_and_run(mask)
    v_apex = _v(frame, (_CX, apex[1]))
    left, right = armpit_sides(mask, frame, v_top, v_bottom)
    assert left is not None and right is not None
    assert abs(left - v_apex) < 0.02
    # 12 px closed is 0.08 size: the visible notch starts that much lower.
    assert abs(right - v_apex) < 0.02


def test_a_sleeve_lying_along_the_body_leaves_the_chest_to_the_other_armpit() -> None:
    along_body = [(-2.0, 0.0), (6.0, 2.0), (6.0, 100.0), (0.0, 100.0)]
    mask = _top_mask(_NARROWING_SLEEVE, left_sleeve=along_body)
    frame, v_top, v_bottom = _frame_and_run(mask, upright=True)
    left, right = armpit_sides(mask, frame, v_top, v_bottom)
    assert left is None
    assert right is not None
    assert abs(right - _v(frame, (_CX, _TOP + 45.0))) < 0.03
    assert armpit_level(mask, frame, v_top, v_bottom) == pytest.approx(right)


def test_no_armpit_when_neither_sleeve_is_spread() -> None:
    along_body = [(-2.0, 0.0), (6.0, 2.0), (6.0, 100.0), (0.0, 100.0)]
    mask = _top_mask(along_body)
    frame, v_top, v_bottom = _frame_and_run(mask)
    assert armpit_sides(mask, frame, v_top, v_bottom) == (None, None)
    assert armpit_level(mask, frame, v_top, v_bottom) is None


@pytest.mark.parametrize("cls", [GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP])
def test_neck_and_hem_of_a_top_lie_on_its_axis(cls: GarmentClass) -> None:
    # Lee's stem often ends beside the axis; a re-used end is moved onto the axis point, so
    # the hem is the centre of the hem edge (it was up to 0.06 size to one side).
    worst_u, hem_errors = 0.0, []
    for seed in range(1000, 1012):
        gm = generate_garment(cls, np.random.default_rng(seed))
        sk = extract_skeleton(gm.image_rgb, mask=gm.mask, garment_class=cls)
        for part in ("neck", "hem"):
            node = sk.node_by_part(part)
            assert node is not None
            worst_u = max(worst_u, abs(sk.frame.to_garment(node.xy)[0]))
        hem = sk.node_by_part("hem")
        assert hem is not None
        hem_errors.append(math.dist(hem.xy, gm.parts_xy["hem"]) / sk.frame.size_px)
    assert worst_u < 0.01
    assert float(np.mean(hem_errors)) < 0.02


def _parts_uv(mask: np.ndarray, cls: GarmentClass) -> dict[str, np.ndarray]:
    img = np.dstack([mask.astype(np.uint8) * 200] * 3)
    sk = extract_skeleton(img, mask=mask, garment_class=cls)
    out = {}
    for part in ("left_sleeve_end", "right_sleeve_end", "chest", "neck", "hem"):
        node = sk.node_by_part(part)
        assert node is not None
        out[part] = np.asarray(sk.frame.to_garment(node.xy))
    return out


def _rounded_body(corner_px: int) -> np.ndarray:
    """A 100x150 px body with rounded corners and a neckline, no sleeve showing (drawn at 4x
    and reduced by area like :func:`_top_mask`)."""
    k, r = _SUPERSAMPLE, corner_px * _SUPERSAMPLE
    big = np.zeros((240 * k, 320 * k), np.uint8)
    x0, x1, y0, y1 = int(_CX - 50) * k, int(_CX + 50) * k, int(_TOP) * k, int(_TOP + 150) * k
    cv2.rectangle(big, (x0 + r, y0), (x1 - r, y1), 255, -1)
    cv2.rectangle(big, (x0, y0 + r), (x1, y1 - r), 255, -1)
    for cx, cy in ((x0 + r, y0 + r), (x1 - r, y0 + r), (x0 + r, y1 - r), (x1 - r, y1 - r)):
        cv2.circle(big, (cx, cy), r, 255, -1)
    neck = np.array([[_CX - 12, _TOP], [_CX, _TOP + 12], [_CX + 12, _TOP]]) * k
    cv2.fillPoly(big, [np.rint(neck).astype(np.int32)], 0)
    return np.asarray(cv2.resize(big, (320, 240), interpolation=cv2.INTER_AREA) >= 128)


@pytest.mark.parametrize("corner_px", [10, 20, 30])
def test_sleeves_without_a_skeleton_branch_get_ends_on_their_sides(corner_px: int) -> None:
    # Sleeves lying along the body leave a rounded block: the skeleton is one line from neck
    # to hem and no armpit shows. The sleeve ends must be on the sides (not the neck and the
    # hem, which put two parts on one node), the chest between neck and hem.
    uv = _parts_uv(_rounded_body(corner_px), GarmentClass.LONG_SLEEVE_TOP)
    assert uv["left_sleeve_end"][0] < uv["chest"][0] - 0.3
    assert uv["right_sleeve_end"][0] > uv["chest"][0] + 0.3
    assert uv["neck"][1] > uv["chest"][1] + 0.15 and uv["chest"][1] > uv["hem"][1] + 0.5


def test_short_sleeves_are_not_the_corners_of_a_flared_hem() -> None:
    # Short sleeves out at the shoulders and a hem flaring 30 px beyond the body on each side:
    # the hem's corners stick out farther and lower than the sleeves.
    flare = [(_CX - 50, _TOP + 90), (_CX + 50, _TOP + 90), (_CX + 80, _TOP + 150),
             (_CX - 80, _TOP + 150)]  # fmt: skip
    mask = _top_mask([(0, 0), (30, 18), (22, 34), (0, 26)], fill=flare)
    uv = _parts_uv(mask, GarmentClass.SHORT_SLEEVE_TOP)
    for side in ("left_sleeve_end", "right_sleeve_end"):
        assert uv[side][1] > uv["chest"][1] - 0.25, side  # up at the sleeve, not at the hem
    assert uv["left_sleeve_end"][0] < -0.4 and uv["right_sleeve_end"][0] > 0.4


@pytest.mark.parametrize(
    "left",
    [None, [(0, 0), (25, 15), (18, 30), (0, 24)]],
    ids=["both_sleeves_tiny", "one_sleeve_tiny"],
)
def test_tiny_short_sleeves_over_a_flared_hem_are_not_the_hem_corners(
    left: list[tuple[float, float]] | None,
) -> None:
    # Sleeves of 2-3 px over a hem flaring 30-40 px: Lee's skeleton has no branch to a tiny
    # sleeve but reaches the hem's corners; a short sleeve's end stays up near the armpit line
    # (measured, or where generated tops have their chest when no armpit shows).
    if left is None:
        right = [(0, 0), (3, 5), (3, 20), (0, 20)]
    else:
        right = [(0, 0), (2, 6), (2, 30), (0, 30)]
    flare_px = 40 if left is None else 30
    flare = [(_CX - 50, _TOP + 80), (_CX + 50, _TOP + 80), (_CX + 50 + flare_px, _TOP + 150),
             (_CX - 50 - flare_px, _TOP + 150)]  # fmt: skip
    uv = _parts_uv(_top_mask(right, left, fill=flare), GarmentClass.SHORT_SLEEVE_TOP)
    for side in ("left_sleeve_end", "right_sleeve_end"):
        assert uv[side][1] > uv["chest"][1] - 0.25, side
    assert uv["left_sleeve_end"][0] < -0.3 and uv["right_sleeve_end"][0] > 0.3
    assert uv["neck"][1] > uv["chest"][1] > uv["hem"][1]
