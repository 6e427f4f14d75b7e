"""Canonical indices: the same part gets the same index whatever the pose, size and colour."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from skeleton.canonical import (
    LONG_SLEEVE_MIN_REACH,
    axis_runs,
    crotch_apex,
    estimate_frame,
    gap_cover,
    leg_opening,
    silhouette,
    top_class,
)
from skeleton.garment_classes import PARTS, GarmentClass
from skeleton.pipeline import extract_skeleton
from skeleton.synthetic import generate_garment


def _part_errors(cls: GarmentClass, **kw: object) -> list[float]:
    """Distance of canonical node k to the ground-truth part PARTS[cls][k], / garment size."""
    seed = int(kw.pop("seed"))  # type: ignore[call-overload]
    gm = generate_garment(cls, np.random.default_rng(seed), **kw)  # type: ignore[arg-type]
    sk = extract_skeleton(gm.image_rgb, mask=gm.mask, garment_class=cls)
    size = float(np.sqrt(gm.mask.sum()))
    out = []
    for k, part in enumerate(PARTS[cls]):
        assert sk.nodes[k].part == part
        gt = np.asarray(gm.parts_xy[part])
        out.append(float(np.hypot(*(np.asarray(sk.nodes[k].xy) - gt))) / size)
    return out


@pytest.mark.parametrize("deg", [-30.0, -15.0, 0.0, 15.0, 30.0])
def test_frame_angle_follows_the_garment_rotation(deg: float) -> None:
    gm = generate_garment(GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(3), rotation_deg=deg)
    frame = estimate_frame(gm.mask)
    assert abs(np.degrees(frame.angle_rad) - deg) < 6.0


_SETTINGS = settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


@_SETTINGS
@given(
    cls=st.sampled_from(list(GarmentClass)),
    seed=st.integers(0, 10_000),
    deg=st.floats(-30, 30),
    cx=st.floats(0.4, 0.6),
    cy=st.floats(0.4, 0.6),
    size_scale=st.floats(0.8, 1.15),
)
def test_canonical_node_k_is_part_k_under_rotation_translation_and_scale(
    cls: GarmentClass, seed: int, deg: float, cx: float, cy: float, size_scale: float
) -> None:
    errors = _part_errors(
        cls, seed=seed, rotation_deg=deg, centre_xy=(640 * cx, 480 * cy), size_scale=size_scale
    )
    assert max(errors) <= 0.1, dict(zip(PARTS[cls], errors, strict=True))


@_SETTINGS
@given(
    cls=st.sampled_from(list(GarmentClass)),
    colour=st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255)),
    pattern=st.sampled_from(["plain", "stripes", "dots", "print"]),
)
def test_recolouring_does_not_change_the_indexing(
    cls: GarmentClass, colour: tuple[int, int, int], pattern: str
) -> None:
    # Same seed, same pose: only colour and pattern change, so the mask (given) is the same and
    # the skeleton must be identical node for node.
    a = generate_garment(cls, np.random.default_rng(7), rotation_deg=12.0)
    b = generate_garment(
        cls,
        np.random.default_rng(7),
        rotation_deg=12.0,
        colour_rgb=colour,
        pattern=pattern,  # type: ignore[arg-type]
    )
    sa = extract_skeleton(a.image_rgb, mask=a.mask, garment_class=cls)
    sb = extract_skeleton(b.image_rgb, mask=a.mask, garment_class=cls)
    assert [n.xy for n in sa.nodes] == [n.xy for n in sb.nodes]
    assert sa.adjacency().tolist() == sb.adjacency().tolist()


@pytest.mark.parametrize(
    ("cls", "min_rate"),
    [
        (GarmentClass.SHORT_SLEEVE_TOP, 0.95),
        (GarmentClass.LONG_SLEEVE_TOP, 0.95),
        (GarmentClass.SKIRT, 0.95),
        (GarmentClass.TROUSERS, 0.95),
        (GarmentClass.SHORTS, 0.95),
    ],
)
def test_every_semantic_part_has_a_node_within_ten_percent_of_the_garment_size(
    cls: GarmentClass, min_rate: float
) -> None:
    n = 30
    hits = 0
    for seed in range(1000, 1000 + n):
        gm = generate_garment(cls, np.random.default_rng(seed))
        sk = extract_skeleton(gm.image_rgb, mask=gm.mask, garment_class=cls)
        xy = np.array([nd.xy for nd in sk.nodes])
        size = np.sqrt(gm.mask.sum())
        hits += all(
            np.hypot(*(xy - np.asarray(p)).T).min() <= 0.1 * size for p in gm.parts_xy.values()
        )
    assert hits / n >= min_rate


@pytest.mark.parametrize("cls", list(GarmentClass))
def test_class_is_inferred_from_shape_and_skeleton(cls: GarmentClass) -> None:
    n = 15
    right = 0
    for seed in range(2000, 2000 + n):
        gm = generate_garment(cls, np.random.default_rng(seed))
        right += extract_skeleton(gm.image_rgb, mask=gm.mask).garment_class is cls
    assert right >= n - 1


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


@pytest.mark.parametrize(("cls", "seed"), [(GarmentClass.SHORTS, 1028), (GarmentClass.SKIRT, 1024)])
def test_frame_of_a_nearly_isotropic_garment_follows_its_rotation(
    cls: GarmentClass, seed: int
) -> None:
    # Regression: with equal second moments the principal axis is arbitrary, and the symmetry
    # search around it missed the true axis by ~50 deg.
    gm = generate_garment(cls, np.random.default_rng(seed))
    frame = estimate_frame(gm.mask)
    assert abs(np.degrees(frame.angle_rad) - gm.rotation_deg) < 6.0


def test_frame_maps_stacked_points_exactly_as_one_by_one() -> None:
    # The part assignment maps a node list in one Frame2D.uv call and relies on getting the
    # same bits as mapping each node alone.
    from skeleton.canonical import Frame2D

    rng = np.random.default_rng(8)
    for _ in range(300):
        a = rng.uniform(-np.pi, np.pi)
        frame = Frame2D(
            rng.uniform(0, 112, 2), np.array([np.sin(a), -np.cos(a)]), rng.uniform(20, 100)
        )
        pts = rng.uniform(0, 112, (int(rng.integers(1, 60)), 2))
        stacked = frame.uv(pts)
        assert all(np.array_equal(stacked[i], frame.uv(p)) for i, p in enumerate(pts))


def test_flipped_frame_maps_points_to_exactly_the_negated_coordinates() -> None:
    # orient_frame measures both orientations from one mapping of the outline.
    from skeleton.canonical import Frame2D

    rng = np.random.default_rng(9)
    for _ in range(300):
        a = rng.uniform(-np.pi, np.pi)
        frame = Frame2D(
            rng.uniform(0, 112, 2), np.array([np.sin(a), -np.cos(a)]), rng.uniform(20, 100)
        )
        pts = rng.integers(0, 112, (int(rng.integers(1, 500)), 2)).astype(float)
        assert np.array_equal(frame.flipped().uv(pts), -frame.uv(pts))


def _polygon_mask(points: list[tuple[int, int]], shape: tuple[int, int] = (240, 240)) -> np.ndarray:
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.array(points, np.int32)], 1)
    return mask.astype(bool)


def test_a_skirt_tapers_to_its_waist_and_a_tee_widens_at_its_sleeves() -> None:
    skirt = _polygon_mask([(90, 40), (150, 40), (190, 200), (50, 200)])
    # A T shape: body 60 px wide from y=80 down, sleeves 160 px wide from y=40 to 80.
    tee = _polygon_mask(
        [(40, 40), (200, 40), (200, 80), (150, 80), (150, 200), (90, 200), (90, 80), (40, 80)]
    )
    s_skirt = silhouette(skirt, estimate_frame(skirt))
    s_tee = silhouette(tee, estimate_frame(tee))
    assert s_skirt.shoulder_rise < 0.05
    assert s_tee.shoulder_rise > 0.4


def test_the_aspect_is_height_over_width_in_the_garment_frame() -> None:
    tall = _polygon_mask([(80, 20), (160, 20), (160, 220), (80, 220)])
    assert silhouette(tall, estimate_frame(tall)).aspect == pytest.approx(200 / 80, rel=0.05)


def test_a_far_sleeve_end_beside_the_body_is_a_hem_corner_of_a_short_sleeved_top() -> None:
    far = LONG_SLEEVE_MIN_REACH + 0.2
    assert top_class(far, protrusion=0.4) is GarmentClass.LONG_SLEEVE_TOP
    assert top_class(far, protrusion=0.02) is GarmentClass.SHORT_SLEEVE_TOP
    assert top_class(LONG_SLEEVE_MIN_REACH - 0.2, protrusion=0.4) is GarmentClass.SHORT_SLEEVE_TOP


def test_a_hole_in_the_strict_mask_is_covered_where_a_leg_gap_is_open() -> None:
    legs = _polygon_mask(
        [(60, 20), (180, 20), (180, 220), (130, 220), (120, 110), (110, 220), (60, 220)]
    )
    skirt = _polygon_mask([(90, 20), (150, 20), (190, 220), (50, 220)])
    holed = skirt.copy()
    holed[100 : 220 - 8, 115:125] = False  # a slit-like hole down the middle, closed at the hem
    f_legs, f_skirt = estimate_frame(legs), estimate_frame(skirt)
    assert gap_cover(legs, legs, f_legs, 80.0) < 0.1
    assert gap_cover(holed, skirt, f_skirt, 80.0) > 0.95
