"""A rectangle's axis from the seams across its ends, where its outline cannot choose
(garment_axis)."""

from __future__ import annotations

import numpy as np

from skeleton.garment_axis import cloth_axis
from skeleton.garment_frame import across_symmetry_ratio, estimate_frame

H, W = 220, 300
#: A garment lying across the image, tilted 8 degrees: 200 px along its own axis (near image
#: x), 110 across it (a rectangle drawn square to the pixels is symmetric to a fraction of a
#: pixel about both axes, which no segmented mask is).
TILT = np.radians(8.0)


def _garment_coords() -> tuple[np.ndarray, np.ndarray]:
    """Each pixel's position along the garment's axis (``a``) and across it (``c``) [px]."""
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    x, y = xx - 150.0, yy - 110.0
    return x * np.cos(TILT) + y * np.sin(TILT), -x * np.sin(TILT) + y * np.cos(TILT)


def _lying_skirt(*, seams: bool, stripes_along: bool = False) -> np.ndarray:
    """A plain rectangle of cloth lying across a grey table; ``seams``: a dark waistband
    seam 12 px inside one end and a fainter hem line 8 px inside the other (the ends of the
    garment's own axis); ``stripes_along``: stripes across that axis everywhere (cloth whose
    print steps at every depth)."""
    rng = np.random.default_rng(5)
    a, c = _garment_coords()
    inside = (np.abs(a) < 100) & (np.abs(c) < 55)
    img = np.full((H, W, 3), 120.0)
    img[inside] = (170.0, 60.0, 80.0)
    if stripes_along:
        img[inside & ((a // 7) % 2 == 0)] *= 0.6
    if seams:
        img[inside & (a > -88) & (a < -86)] *= 0.65
        img[inside & (a > 90) & (a < 92)] *= 0.8
    img += rng.normal(0.0, 2.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def _masks(half_width: float = 55.0) -> tuple[np.ndarray, np.ndarray]:
    a, c = _garment_coords()
    inside = (np.abs(a) < 100) & (np.abs(c) < half_width)
    return inside, np.where(inside, 255, 0).astype(np.uint8)


def test_a_rectangle_is_as_symmetric_about_both_axes() -> None:
    mask, _ = _masks()
    ratio = across_symmetry_ratio(mask, estimate_frame(mask))
    assert 0.5 < ratio < 2.0


def test_the_seams_across_its_ends_turn_the_frame_onto_the_garments_axis() -> None:
    mask, cov = _masks()
    frame = estimate_frame(mask)
    # The outline cannot choose and the prior for image vertical took the garment's width.
    assert abs(frame.up[1]) > 0.95
    axis = cloth_axis(_lying_skirt(seams=True), mask, cov, frame, scale=1.0, offset_xy=(0, 0))
    assert abs(axis.up @ np.array([np.cos(TILT), np.sin(TILT)])) > 0.99
    assert axis.up[1] <= 0.0
    assert axis.origin.tolist() == frame.origin.tolist() and axis.size == frame.size


def test_plain_or_striped_cloth_keeps_the_frame() -> None:
    mask, cov = _masks()
    frame = estimate_frame(mask)
    for img in (_lying_skirt(seams=False), _lying_skirt(seams=True, stripes_along=True)):
        assert cloth_axis(img, mask, cov, frame, scale=1.0, offset_xy=(0, 0)) is frame


def test_an_outline_symmetric_about_one_axis_only_keeps_its_frame() -> None:
    # A trapezoid (an A-line skirt lying across): mirror-symmetric about its own axis only.
    a, c = _garment_coords()
    inside = (np.abs(a) < 100) & (np.abs(c) < 50 + 0.25 * a)
    mask, cov = inside, np.where(inside, 255, 0).astype(np.uint8)
    frame = estimate_frame(mask)
    assert across_symmetry_ratio(mask, frame) > 1.5
    img = _lying_skirt(seams=True)
    assert cloth_axis(img, mask, cov, frame, scale=1.0, offset_xy=(0, 0)) is frame


def test_a_rectangle_lying_twice_as_long_as_wide_across_the_image_lies_across() -> None:
    # 200 x 90 px: no seam needed, no garment of ours lies upright so wide.
    mask, cov = _masks(half_width=45.0)
    frame = estimate_frame(mask)
    assert abs(frame.up[1]) > 0.95
    img = _lying_skirt(seams=False)
    axis = cloth_axis(img, mask, cov, frame, scale=1.0, offset_xy=(0, 0))
    assert abs(axis.up @ np.array([np.cos(TILT), np.sin(TILT)])) > 0.99
