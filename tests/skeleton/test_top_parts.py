"""The parts of a top: chest on the armpit line, neck and hem on the axis (skeleton.top_parts)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D
from skeleton.pipeline import extract_skeleton
from skeleton.synthetic import generate_garment
from skeleton.top_parts import CHEST_DEPTH_PRIOR, _closed_notch_chest_level, _hidden_chest_level
from tests.skeleton.top_masks import CX, NARROWING_SLEEVE, SUPERSAMPLE, TOP, top_mask


def test_pipeline_puts_the_chest_node_of_a_narrowing_sleeved_top_at_the_armpits() -> None:
    mask = top_mask(NARROWING_SLEEVE)
    image = np.zeros((*mask.shape, 3), np.uint8)
    image[mask] = (120, 60, 150)
    sk = extract_skeleton(image, mask=mask, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    chest = sk.node_by_part("chest")
    assert chest is not None
    u, v = sk.frame.to_garment(chest.xy)
    _, v_armpits = sk.frame.to_garment((CX, TOP + 45.0))
    assert abs(u) < 0.02
    assert abs(v - v_armpits) < 0.03


@pytest.mark.parametrize("cls", [GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP])
def test_neck_and_hem_of_a_top_lie_on_its_axis(cls: GarmentClass) -> None:
    # Lee's stem often ends beside the axis (up to 0.06 size to one side); a re-used end is
    # moved onto the axis point, so the hem is the centre of the hem edge.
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
    and reduced by area like :func:`top_mask`)."""
    k, r = SUPERSAMPLE, corner_px * SUPERSAMPLE
    big = np.zeros((240 * k, 320 * k), np.uint8)
    x0, x1, y0, y1 = int(CX - 50) * k, int(CX + 50) * k, int(TOP) * k, int(TOP + 150) * k
    cv2.rectangle(big, (x0 + r, y0), (x1 - r, y1), 255, -1)
    cv2.rectangle(big, (x0, y0 + r), (x1, y1 - r), 255, -1)
    for cx, cy in ((x0 + r, y0 + r), (x1 - r, y0 + r), (x0 + r, y1 - r), (x1 - r, y1 - r)):
        cv2.circle(big, (cx, cy), r, 255, -1)
    neck = np.array([[CX - 12, TOP], [CX, TOP + 12], [CX + 12, TOP]]) * k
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
    flare = [(CX - 50, TOP + 90), (CX + 50, TOP + 90), (CX + 80, TOP + 150),
             (CX - 80, TOP + 150)]  # fmt: skip
    mask = top_mask([(0, 0), (30, 18), (22, 34), (0, 26)], fill=flare)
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
    flare = [(CX - 50, TOP + 80), (CX + 50, TOP + 80), (CX + 50 + flare_px, TOP + 150),
             (CX - 50 - flare_px, TOP + 150)]  # fmt: skip
    uv = _parts_uv(top_mask(right, left, fill=flare), GarmentClass.SHORT_SLEEVE_TOP)
    for side in ("left_sleeve_end", "right_sleeve_end"):
        assert uv[side][1] > uv["chest"][1] - 0.25, side
    assert uv["left_sleeve_end"][0] < -0.3 and uv["right_sleeve_end"][0] > 0.3
    assert uv["neck"][1] > uv["chest"][1] > uv["hem"][1]


def _frame_up() -> Frame2D:
    """An upright frame: origin (100, 100) px, size 100 px (v = (100 - y) / 100)."""
    return Frame2D(np.array([100.0, 100.0]), np.array([0.0, -1.0]), 100.0)


def test_a_deep_armpit_line_rises_to_the_model_level_only_when_the_model_is_higher() -> None:
    # Run from the neck at v = 0.7 to the hem at v = -0.7. A measured armpit 0.45 below the
    # neck (v = 0.25) may lie under a notch closed above it: the model's chest at v = 0.5
    # (y = 50) is taken; a model chest lower than the measured line never is (closing hides
    # only the notch's top), nor one when the measured line is shallow.
    frame, run = _frame_up(), (0.7, -0.7)
    model_high = {"chest": (100.0, 50.0)}
    model_low = {"chest": (100.0, 90.0)}
    assert _closed_notch_chest_level(0.25, frame, run, model_high) == pytest.approx(0.5)
    assert _closed_notch_chest_level(0.25, frame, run, model_low) == pytest.approx(0.25)
    assert _closed_notch_chest_level(0.45, frame, run, model_high) == pytest.approx(0.45)
    assert _closed_notch_chest_level(0.25, frame, run, None) == pytest.approx(0.25)


def test_a_hidden_armpit_takes_the_model_level_and_without_a_model_the_prior() -> None:
    frame, run = _frame_up(), (0.7, -0.7)
    sleeves_on_axis = [(-1.0, "left_sleeve_end")]
    level = _hidden_chest_level(frame, run, {"chest": (100.0, 60.0)}, [])
    assert level == pytest.approx(0.4)
    assert _hidden_chest_level(frame, run, None, []) is None
    prior = _hidden_chest_level(frame, run, None, sleeves_on_axis)
    assert prior == pytest.approx(0.7 - CHEST_DEPTH_PRIOR * 1.4)


@pytest.mark.parametrize(
    ("index", "parts"),
    [
        # No armpit shows on either side and the left sleeve lies along the body (no sleeve
        # beside it): the old rule put the chest 0.48 size low and the left end 1.3 away.
        (3, ("chest", "left_sleeve_end")),
    ],
)
def test_a_long_sleeve_lying_along_the_body_gets_its_parts_from_the_outline_model(
    index: int, parts: tuple[str, ...]
) -> None:
    cls = GarmentClass.LONG_SLEEVE_TOP
    # The proposal benchmark's garment `index` of seed root 2000 (a tuning root).
    rng = np.random.default_rng([2000, list(GarmentClass).index(cls), index])
    gm = generate_garment(cls, rng, variety="extended")
    sk = extract_skeleton(gm.image_rgb, garment_class=cls)
    size_px = math.sqrt(np.count_nonzero(gm.mask))
    for part in parts:
        node = sk.node_by_part(part)
        assert node is not None
        assert math.dist(node.xy, gm.parts_xy[part]) / size_px < 0.1, part
        # The rule's own reading stays beside it, for the confidence.
        assert math.dist(node.xy, sk.rule_parts_xy[part]) / size_px > 0.1, part


@pytest.mark.parametrize(("root", "index"), [(1000, 25), (2000, 7), (2000, 17)])
def test_a_long_sleeves_chest_is_read_from_the_photo_where_the_mask_closed_the_notch(
    root: int, index: int
) -> None:
    # Sleeves hanging against the body: the segmentation closed the notches' narrow tops,
    # the mask's armpit line lies 0.4 size below the neck and 0.1-0.3 below the true one
    # (the outline model's level, which was taken instead, lies 0.08-0.11 below it on two).
    # The photo shows the notches' apexes.
    cls = GarmentClass.LONG_SLEEVE_TOP
    # The proposal benchmark's garment `index` of seed root `root` (tuning roots).
    rng = np.random.default_rng([root, list(GarmentClass).index(cls), index])
    gm = generate_garment(cls, rng, variety="extended")
    sk = extract_skeleton(gm.image_rgb, garment_class=cls)
    size_px = math.sqrt(np.count_nonzero(gm.mask))
    chest = sk.node_by_part("chest")
    assert chest is not None
    assert math.dist(chest.xy, gm.parts_xy["chest"]) / size_px < 0.05


def test_a_top_whose_sleeves_hang_apart_keeps_its_class_where_the_outline_fit_reads_a_skirt() -> (
    None
):
    # Long sleeves hanging beside the body make a skirt's trapezoid on the fit's coarse grid
    # (skirt residual 0.011, long sleeve 0.024); the notches under both sleeves say top.
    cls = GarmentClass.LONG_SLEEVE_TOP
    rng = np.random.default_rng([1000, list(GarmentClass).index(cls), 7])
    gm = generate_garment(cls, rng, variety="extended")
    sk = extract_skeleton(gm.image_rgb, garment_class=cls)
    assert sk.shape_class is cls


def test_long_sleeves_lying_along_the_body_keep_their_class_and_fail_a_t_shirts() -> None:
    # The sleeves hang beside the body past the hem with a gap beside it on both sides,
    # no wider than the body: the fit reads trousers and no armpit shows.
    cls = GarmentClass.LONG_SLEEVE_TOP
    rng = np.random.default_rng([3000, list(GarmentClass).index(cls), 0])
    gm = generate_garment(cls, rng, variety="extended")
    assert extract_skeleton(gm.image_rgb, garment_class=cls).shape_class is cls
    as_short = extract_skeleton(gm.image_rgb, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    assert as_short.shape_class is cls
