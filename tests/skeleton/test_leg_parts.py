"""The parts of trousers and shorts: leg openings and the crotch (skeleton.leg_parts)."""

from __future__ import annotations

import cv2
import networkx as nx
import numpy as np
import pytest

from skeleton.canonical import assign_parts
from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D, axis_runs, estimate_frame
from skeleton.leg_parts import crotch_apex, leg_opening
from skeleton.pipeline import SkeletonOptions, build_graph, extract_skeleton
from skeleton.synthetic import generate_garment
from skeleton.thinning import crop_and_downscale


def _legs_coverage(*, half_angle: float, apex_y: float) -> np.ndarray:
    """A 60x80 px block split from ``apex_y`` down by a thin V gap, as area coverage (uint8)."""
    ss = 16
    h, w = 80 * ss, 60 * ss
    ys, xs = np.mgrid[0:h, 0:w].astype(float) / ss
    inside = (xs > 5) & (xs < 55) & (ys > 5) & (ys < 75)
    gap = (ys > apex_y) & (np.abs(xs - 30.0) < (ys - apex_y) * np.tan(half_angle))
    fine = ((inside & ~gap) * 255).astype(np.uint8)
    return cv2.resize(fine, (60, 80), interpolation=cv2.INTER_AREA)


def test_crotch_apex_finds_the_top_of_a_leg_gap_narrower_than_a_pixel() -> None:
    cov = _legs_coverage(half_angle=np.radians(2.0), apex_y=30.0)
    frame = estimate_frame(cov >= 128)
    strict = cov >= 230
    v_gap = axis_runs(strict, frame)[0][1]
    apex = crotch_apex(cov, frame, v_gap)
    v_true = float(frame.uv(np.array([30.0 - 0.5, 30.0 - 0.5]))[1])
    # The thresholded mask sees the gap start many pixels too low; the apex is within 1 px.
    assert (v_true - v_gap) * frame.size > 3.0
    assert abs(apex - v_true) * frame.size < 1.0


def test_crotch_apex_keeps_the_gap_top_when_the_legs_are_wide_apart() -> None:
    cov = _legs_coverage(half_angle=np.radians(25.0), apex_y=30.0)
    frame = estimate_frame(cov >= 128)
    v_gap = axis_runs(cov >= 230, frame)[0][1]
    assert abs(crotch_apex(cov, frame, v_gap) - v_gap) * frame.size < 1.0


def test_leg_opening_is_the_middle_of_the_hem_not_its_corner() -> None:
    cov = _legs_coverage(half_angle=np.radians(25.0), apex_y=40.0)
    mask = cov >= 128
    frame = estimate_frame(mask)
    v_gap = axis_runs(cov >= 230, frame)[0][1]
    left = leg_opening(mask, frame, v_gap, -1.0)
    right = leg_opening(mask, frame, v_gap, 1.0)
    assert left is not None and right is not None
    # Hem of the left leg: from x=5 to where the gap meets the bottom edge.
    inner = 30.0 - (75.0 - 40.0) * np.tan(np.radians(25.0))
    assert abs(left[0] - 0.5 * (5.0 + inner)) < 1.5 and left[1] > 72.0
    assert abs(right[0] - (59.0 - 0.5 * (5.0 + inner))) < 1.5 and right[1] > 72.0


def test_a_slanted_short_leg_opens_between_its_corners_even_above_the_crotch() -> None:
    # Running shorts, wider than long: the hems slant up from the crotch (y=60) to side
    # slits whose corners (y=48) lie above the crotch, so the leg below the crotch is a sliver
    # at the inner corner; the opening's middle lies between the two corners.
    poly = np.array([[10, 5], [110, 5], [115, 48], [62, 62], [60, 58], [58, 62], [5, 48]])
    mask = np.zeros((70, 120), np.uint8)
    cv2.fillPoly(mask, [poly.astype(np.int32)], 1)
    frame = estimate_frame(mask > 0)
    left = leg_opening(mask > 0, frame, float(frame.uv(np.array([60.0, 58.0]))[1]), -1.0)
    right = leg_opening(mask > 0, frame, float(frame.uv(np.array([60.0, 58.0]))[1]), 1.0)
    assert left is not None and right is not None
    assert np.hypot(*(left - (31.5, 55.0))) < 4.0
    assert np.hypot(*(right - (88.5, 55.0))) < 4.0


def _trousers_graph(seed: int) -> tuple[np.ndarray, nx.MultiGraph, Frame2D]:
    gm = generate_garment(GarmentClass.TROUSERS, np.random.default_rng(seed))
    low, _, _ = crop_and_downscale(gm.mask, max_side_px=112)
    mask_low = low > 0
    g, frame = build_graph(mask_low, SkeletonOptions())
    return mask_low, g, frame


def test_crotch_goes_where_the_gap_probe_saw_it() -> None:
    mask_low, g, frame = _trousers_graph(7)
    seen = (0.02, 0.1)
    parts = assign_parts(g, mask_low, frame, GarmentClass.TROUSERS, gap_probe=lambda *_args: seen)
    xy = np.asarray(g.nodes[parts["crotch"]]["xy"])
    assert frame.uv(xy) == pytest.approx(seen, abs=1e-6)


def test_without_an_answer_from_the_probe_the_crotch_is_the_masks() -> None:
    mask_low, g, frame = _trousers_graph(7)
    mask_low2, g2, frame2 = _trousers_graph(7)
    parts = assign_parts(g, mask_low, frame, GarmentClass.TROUSERS, gap_probe=lambda *_args: None)
    parts2 = assign_parts(g2, mask_low2, frame2, GarmentClass.TROUSERS)
    assert np.allclose(g.nodes[parts["crotch"]]["xy"], g2.nodes[parts2["crotch"]]["xy"])


def test_a_flared_legs_end_is_the_middle_of_its_hem_not_its_outer_corner() -> None:
    # Extended generator, tuning root 1000, trousers #24: flared legs whose hems run across
    # the garment; along each leg's leaning axis the farthest pixels are the outer corners.
    cls = GarmentClass.TROUSERS
    rng = np.random.default_rng([1000, list(GarmentClass).index(cls), 24])
    garment = generate_garment(cls, rng, variety="extended")
    skeleton = extract_skeleton(garment.image_rgb, garment_class=cls)
    size_px = float(np.sqrt(np.count_nonzero(garment.mask)))
    for part in ("left_leg_end", "right_leg_end"):
        node = next(n for n in skeleton.nodes if n.part == part)
        assert np.hypot(*np.subtract(node.xy, garment.parts_xy[part])) < 0.1 * size_px
