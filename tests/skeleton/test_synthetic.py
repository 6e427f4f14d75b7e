"""Tests of the synthetic garment generator (shapes in metres and rendered scenes)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skeleton.errors import InputError
from skeleton.garment_classes import PARTS, GarmentClass
from skeleton.garment_shapes import GarmentShape, garment_shape
from skeleton.synthetic import (
    BACKGROUNDS,
    PATTERNS,
    generate_garment,
    place_shape_in_image,
)

CLASSES = list(GarmentClass)


def _segments_intersect(poly: np.ndarray) -> bool:
    """True when two non-adjacent edges of the closed polygon cross (O(N^2), vectorised)."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    n = len(poly)

    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    ai, bi = a[:, None, :], b[:, None, :]
    aj, bj = a[None, :, :], b[None, :, :]
    d1 = orient(ai, bi, aj)
    d2 = orient(ai, bi, bj)
    d3 = orient(aj, bj, ai)
    d4 = orient(aj, bj, bi)
    eps = 1e-12  # collinear neighbours on a straight edge are not a crossing
    cross = (d1 * d2 < -eps) & (d3 * d4 < -eps)
    idx = np.arange(n)
    adjacent = (np.abs(idx[:, None] - idx[None, :]) <= 1) | (
        np.abs(idx[:, None] - idx[None, :]) == n - 1
    )
    return bool(np.any(cross & ~adjacent))


def _signed_distance_px(outline_xy: np.ndarray, xy: tuple[float, float]) -> float:
    contour = outline_xy.astype(np.float32).reshape(-1, 1, 2)
    return float(cv2.pointPolygonTest(contour, (float(xy[0]), float(xy[1])), True))


@pytest.mark.parametrize("garment_class", CLASSES)
def test_shape_is_simple_ccw_polygon_with_every_part(garment_class: GarmentClass) -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        shape = garment_shape(garment_class, rng)
        assert set(shape.parts_m) == set(PARTS[garment_class])
        outline = shape.outline_m
        x, y = outline[:, 0], outline[:, 1]
        assert 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0
        assert not np.allclose(outline[0], outline[-1])
        assert not _segments_intersect(outline)
        spacing = np.linalg.norm(np.diff(np.vstack([outline, outline[:1]]), axis=0), axis=1)
        # Uniform along the outline; only chords across a sharp corner (the crotch) are shorter.
        assert spacing.max() <= 0.021 and spacing.min() >= 0.001
        assert np.median(spacing) == pytest.approx(0.015, abs=0.003)
        # Centred on the area centroid.
        assert np.hypot(*outline.mean(axis=0)) < 0.1


@pytest.mark.parametrize("garment_class", CLASSES)
def test_shape_parts_lie_inside_or_on_the_outline(garment_class: GarmentClass) -> None:
    rng = np.random.default_rng(4)
    for _ in range(10):
        shape = garment_shape(garment_class, rng)
        # 1 px = 1 mm: parts must be inside or within 2 mm of the outline.
        outline_mm = shape.outline_m * 1000.0
        for name, p in shape.parts_m.items():
            d = _signed_distance_px(outline_mm, (p[0] * 1000.0, p[1] * 1000.0))
            assert d >= -2.0, f"{garment_class.value}: {name} is {-d:.1f} mm outside"


@pytest.mark.parametrize(
    ("garment_class", "width_range_m", "height_range_m"),
    [
        (GarmentClass.SHORT_SLEEVE_TOP, (0.5, 0.8), (0.55, 0.8)),
        (GarmentClass.LONG_SLEEVE_TOP, (0.9, 1.5), (0.6, 0.9)),
        (GarmentClass.TROUSERS, (0.4, 0.7), (0.9, 1.1)),
        (GarmentClass.SHORTS, (0.4, 0.7), (0.4, 0.55)),
        (GarmentClass.SKIRT, (0.4, 1.2), (0.4, 0.86)),
    ],
)
def test_shape_proportions_are_realistic(
    garment_class: GarmentClass,
    width_range_m: tuple[float, float],
    height_range_m: tuple[float, float],
) -> None:
    rng = np.random.default_rng(5)
    for _ in range(30):
        w, h = garment_shape(garment_class, rng).extent_m
        assert width_range_m[0] <= w <= width_range_m[1], (garment_class, w)
        assert height_range_m[0] <= h <= height_range_m[1], (garment_class, h)


@pytest.mark.parametrize("garment_class", CLASSES)
def test_left_parts_have_negative_x_in_garment_frame(garment_class: GarmentClass) -> None:
    shape = garment_shape(garment_class, np.random.default_rng(6))
    for name, (x, _) in shape.parts_m.items():
        if name.startswith("left_"):
            assert x < -0.05
            right = shape.parts_m["right_" + name.removeprefix("left_")]
            assert right[0] > 0.05
    up_part = "neck" if "neck" in shape.parts_m else "waist"
    assert shape.parts_m[up_part][1] == max(p[1] for p in shape.parts_m.values())


def test_shape_scales_with_size_scale() -> None:
    a = garment_shape(GarmentClass.TROUSERS, np.random.default_rng(7), size_scale=1.0)
    b = garment_shape(GarmentClass.TROUSERS, np.random.default_rng(7), size_scale=0.5)
    assert b.size_m == pytest.approx(0.5 * a.size_m, rel=1e-9)
    assert b.parts_m["crotch"][1] == pytest.approx(0.5 * a.parts_m["crotch"][1])


def test_shape_rejects_bad_size_scale_and_class() -> None:
    with pytest.raises(InputError, match="size_scale"):
        garment_shape(GarmentClass.SKIRT, np.random.default_rng(0), size_scale=-1.0)
    with pytest.raises(InputError, match="unknown garment class"):
        garment_shape("dress", np.random.default_rng(0))  # type: ignore[arg-type]


def test_shape_validates_missing_parts() -> None:
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    with pytest.raises(InputError, match="lacks"):
        GarmentShape(GarmentClass.SKIRT, square, {"waist": (0.5, 1.0)})
    with pytest.raises(InputError, match="counter-clockwise"):
        GarmentShape(GarmentClass.SKIRT, square[::-1], {"waist": (0, 0), "hem": (0, 0)})


def test_place_shape_rotates_counter_clockwise_on_screen() -> None:
    shape = garment_shape(GarmentClass.SKIRT, np.random.default_rng(8))
    _, parts0 = place_shape_in_image(
        shape, centre_xy=(100.0, 100.0), rotation_deg=0.0, scale_px_per_m=200.0
    )
    _, parts90 = place_shape_in_image(
        shape, centre_xy=(100.0, 100.0), rotation_deg=90.0, scale_px_per_m=200.0
    )
    # Upright: the waist is above the centre (smaller y). Turned 90 deg counter-clockwise on
    # screen, "up" points to image -x: the waist is left of the centre.
    assert parts0["waist"][1] < 100.0
    assert parts90["waist"][0] < 100.0
    assert parts90["waist"][1] == pytest.approx(100.0, abs=1e-6)
    d0 = math.hypot(parts0["waist"][0] - 100, parts0["waist"][1] - 100)
    d90 = math.hypot(parts90["waist"][0] - 100, parts90["waist"][1] - 100)
    assert d0 == pytest.approx(d90)


@pytest.mark.parametrize("garment_class", CLASSES)
def test_generated_parts_lie_on_the_mask(garment_class: GarmentClass) -> None:
    rng = np.random.default_rng(9)
    for _ in range(4):
        g = generate_garment(garment_class, rng, image_size=(320, 240))
        assert set(g.parts_xy) == set(PARTS[garment_class])
        assert g.mask.shape == (240, 320) and g.mask.dtype == bool
        for name, xy in g.parts_xy.items():
            assert _signed_distance_px(g.outline_xy, xy) >= -1.5, name
            x, y = round(xy[0]), round(xy[1])
            window = g.mask[max(0, y - 2) : y + 3, max(0, x - 2) : x + 3]
            assert window.any(), name


@pytest.mark.parametrize("garment_class", CLASSES)
def test_generated_garment_is_fully_inside_the_image(garment_class: GarmentClass) -> None:
    rng = np.random.default_rng(10)
    for _ in range(5):
        g = generate_garment(garment_class, rng)
        assert not g.mask[0].any() and not g.mask[-1].any()
        assert not g.mask[:, 0].any() and not g.mask[:, -1].any()
        assert 0.02 < g.mask.mean() < 0.8
        assert abs(g.rotation_deg) <= 30.0


def test_generation_is_deterministic_for_a_seed() -> None:
    a = generate_garment(GarmentClass.SHORTS, np.random.default_rng(11))
    b = generate_garment(GarmentClass.SHORTS, np.random.default_rng(11))
    c = generate_garment(GarmentClass.SHORTS, np.random.default_rng(12))
    assert np.array_equal(a.image_rgb, b.image_rgb)
    assert np.array_equal(a.mask, b.mask)
    assert a.parts_xy == b.parts_xy
    assert not np.array_equal(a.image_rgb, c.image_rgb)


def test_parts_rotate_and_scale_with_the_garment() -> None:
    kwargs = dict(image_size=(640, 480), centre_xy=(320.0, 240.0), scale_px_per_m=300.0)
    a = generate_garment(
        GarmentClass.LONG_SLEEVE_TOP, np.random.default_rng(13), rotation_deg=0.0, **kwargs
    )
    b = generate_garment(
        GarmentClass.LONG_SLEEVE_TOP, np.random.default_rng(13), rotation_deg=25.0, **kwargs
    )
    assert a.shape.parts_m == b.shape.parts_m
    t = math.radians(25.0)
    for name, (xa, ya) in a.parts_xy.items():
        dx, dy = xa - 320.0, ya - 240.0
        # Counter-clockwise on screen (y down) is a rotation by -t in image coordinates.
        expect = (
            320.0 + dx * math.cos(t) + dy * math.sin(t),
            240.0 - dx * math.sin(t) + dy * math.cos(t),
        )
        assert b.parts_xy[name] == pytest.approx(expect, abs=1e-6)
    area_a = a.mask.sum()
    c = generate_garment(
        GarmentClass.LONG_SLEEVE_TOP,
        np.random.default_rng(13),
        rotation_deg=0.0,
        image_size=(640, 480),
        centre_xy=(320.0, 240.0),
        scale_px_per_m=150.0,
    )
    assert c.mask.sum() == pytest.approx(area_a / 4, rel=0.05)


def test_left_sleeve_end_is_at_smaller_image_x_when_upright() -> None:
    g = generate_garment(GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(14), rotation_deg=0.0)
    assert g.parts_xy["left_sleeve_end"][0] < g.parts_xy["right_sleeve_end"][0]
    assert g.parts_xy["neck"][1] < g.parts_xy["hem"][1]


@pytest.mark.parametrize("pattern", PATTERNS)
def test_patterns_other_than_plain_vary_in_colour_inside_the_garment(pattern: str) -> None:
    g = generate_garment(
        GarmentClass.SKIRT,
        np.random.default_rng(15),
        pattern=pattern,  # type: ignore[arg-type]
        noise_sigma=0.0,
        blur=False,
        colour_rgb=(200, 30, 30),
    )
    inner = cv2.erode(g.mask.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    lab = cv2.cvtColor(g.image_rgb, cv2.COLOR_RGB2LAB)[inner].astype(float)
    # 90th percentile distance from the median colour: small for plain (wrinkle shading only).
    spread = np.percentile(np.linalg.norm(lab - np.median(lab, axis=0), axis=1), 90)
    if pattern == "plain":
        assert spread < 25
    else:
        assert spread > 25


@pytest.mark.parametrize("background", BACKGROUNDS)
def test_every_background_renders_with_texture(background: str) -> None:
    g = generate_garment(
        GarmentClass.TROUSERS,
        np.random.default_rng(16),
        background=background,  # type: ignore[arg-type]
        noise_sigma=0.0,
    )
    assert g.background == background
    assert g.image_rgb.shape == (480, 640, 3) and g.image_rgb.dtype == np.uint8
    bg = g.image_rgb[~g.mask].astype(float)
    assert bg.std(axis=0).max() > 2.0


def test_generator_rejects_bad_options() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="pattern"):
        generate_garment(GarmentClass.SKIRT, rng, pattern="camo")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="background"):
        generate_garment(GarmentClass.SKIRT, rng, background="sky")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="image_size"):
        generate_garment(GarmentClass.SKIRT, rng, image_size=(10, 10))
    with pytest.raises(InputError, match="scale_px_per_m"):
        generate_garment(GarmentClass.SKIRT, rng, scale_px_per_m=-3.0)


@settings(max_examples=40, deadline=None)
@given(
    garment_class=st.sampled_from(CLASSES),
    seed=st.integers(0, 2**31 - 1),
    rotation_deg=st.floats(-30.0, 30.0),
    scale=st.floats(50.0, 2000.0),
    cx=st.floats(-500.0, 1500.0),
    cy=st.floats(-500.0, 1500.0),
)
def test_place_shape_is_a_similarity_that_keeps_left_left(
    garment_class: GarmentClass,
    seed: int,
    rotation_deg: float,
    scale: float,
    cx: float,
    cy: float,
) -> None:
    shape = garment_shape(garment_class, np.random.default_rng(seed))
    outline, parts = place_shape_in_image(
        shape, centre_xy=(cx, cy), rotation_deg=rotation_deg, scale_px_per_m=scale
    )
    # Distances scale by exactly scale_px_per_m; the origin (area centroid) goes to centre_xy.
    d_m = np.linalg.norm(shape.outline_m[1:] - shape.outline_m[:-1], axis=1)
    d_px = np.linalg.norm(outline[1:] - outline[:-1], axis=1)
    assert np.allclose(d_px, scale * d_m, rtol=1e-9, atol=1e-6)
    x, y = outline[:, 0] - cx, outline[:, 1] - cy
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    area = 0.5 * (x * yn - xn * y).sum()
    centroid = np.array(
        [((x + xn) * (x * yn - xn * y)).sum(), ((y + yn) * (x * yn - xn * y)).sum()]
    )
    assert np.allclose(centroid / (6 * area), 0.0, atol=1e-6 * scale)
    # Counter-clockwise with y up is clockwise on screen (y down): negative shoelace area.
    assert area < 0
    # Within +-30 degrees, the viewer's left part is at smaller image x than the right one.
    for name in parts:
        if name.startswith("left_"):
            right = "right_" + name.removeprefix("left_")
            assert parts[name][0] < parts[right][0]


@pytest.mark.parametrize("garment_class", CLASSES)
def test_extended_shapes_are_simple_polygons_with_their_parts_on_them(
    garment_class: GarmentClass,
) -> None:
    rng = np.random.default_rng(21)
    for _ in range(40):
        shape = garment_shape(garment_class, rng, variety="extended")
        outline = shape.outline_m
        assert not _segments_intersect(outline), garment_class
        outline_mm = outline * 1000.0
        for name, p in shape.parts_m.items():
            d = _signed_distance_px(outline_mm, (p[0] * 1000.0, p[1] * 1000.0))
            assert d >= -2.0, f"{garment_class.value}: {name} is {-d:.1f} mm outside"


def test_extended_shorts_include_wide_short_ones_whose_legs_nearly_touch() -> None:
    rng = np.random.default_rng(22)
    shapes = [garment_shape(GarmentClass.SHORTS, rng, variety="extended") for _ in range(60)]
    wide_short = 0
    for s in shapes:
        w, h = s.extent_m
        inseam = s.parts_m["crotch"][1] - max(
            s.parts_m["left_leg_end"][1], s.parts_m["right_leg_end"][1]
        )
        inner_gap = min(abs(x) for x, y in s.outline_m if y < s.parts_m["crotch"][1] - 0.01)
        wide_short += w > 1.2 * h and inseam < 0.1 and inner_gap < 0.01
    assert wide_short >= 5


def test_extended_long_sleeves_include_sleeves_lying_along_the_body() -> None:
    rng = np.random.default_rng(23)
    along = 0
    for _ in range(40):
        s = garment_shape(GarmentClass.LONG_SLEEVE_TOP, rng, variety="extended")
        end, hem = s.parts_m["right_sleeve_end"], s.parts_m["hem"]
        chest = s.parts_m["chest"]
        # The sleeve hangs down beside the body: its end far below the chest, little outward.
        along += (chest[1] - end[1]) > 0.3 and end[0] < 0.45 and end[1] < hem[1] + 0.3
    assert along >= 5


def test_extended_scenes_turn_up_to_180_deg_and_include_low_contrast_and_new_patterns() -> None:
    scenes = [
        generate_garment(
            GarmentClass.SKIRT, np.random.default_rng(k), image_size=(160, 120), variety="extended"
        )
        for k in range(60)
    ]
    rotations = np.array([g.rotation_deg for g in scenes])
    assert rotations.min() < -120 and rotations.max() > 120
    assert {"gingham", "floral"} <= {g.pattern for g in scenes}


def test_standard_variety_draws_the_same_scene_as_the_default() -> None:
    a = generate_garment(GarmentClass.SHORTS, np.random.default_rng(5), image_size=(160, 120))
    b = generate_garment(
        GarmentClass.SHORTS, np.random.default_rng(5), image_size=(160, 120), variety="standard"
    )
    assert np.array_equal(a.image_rgb, b.image_rgb)
    assert abs(a.rotation_deg) <= 30.0


def test_generator_rejects_an_unknown_variety() -> None:
    with pytest.raises(InputError, match="variety"):
        generate_garment(GarmentClass.SKIRT, np.random.default_rng(0), variety="wild")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="variety"):
        garment_shape(GarmentClass.SKIRT, np.random.default_rng(0), variety="wild")  # type: ignore[arg-type]
