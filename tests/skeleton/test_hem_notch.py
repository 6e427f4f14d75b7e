"""The notch where two legs' hems meet (skeleton.hem_notch): shorts with their legs together
against skirts' hems, straight, flared and wavy."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.garment_frame import Frame2D
from skeleton.hem_notch import end_notches, shows_two_hems
from skeleton.synthetic import generate_garment

#: The working mask's box side (skeleton.pipeline.SkeletonOptions.max_side_px).
SIDE = 112


def _mask(poly: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """A garment polygon [working px] drawn anti-aliased: (mask, coverage)."""
    cov = np.zeros((SIDE + 16, SIDE + 16), np.uint8)
    pts = (np.array(poly) * 16).astype(np.int32)
    cv2.fillPoly(cov, [pts], 255, lineType=cv2.LINE_AA, shift=4)
    return cov >= 128, cov


def _frame(mask: np.ndarray) -> Frame2D:
    ys, xs = np.nonzero(mask)
    return Frame2D(np.array([xs.mean(), ys.mean()]), np.array([0.0, -1.0]), float(np.ptp(ys)))


def _shorts(notch_px: float) -> list[tuple[float, float]]:
    # Waist on top, two legs lying together: their hems meet at the axis in a small V.
    return [(8, 20), (120, 20), (120, 90), (64 + 2, 90), (64, 90 - notch_px), (64 - 2, 90), (8, 90)]


def test_shorts_with_legs_together_show_two_hems() -> None:
    mask, cov = _mask(_shorts(4.0))
    (axis, others), _ = end_notches(cov, mask, _frame(mask))
    assert axis >= 1.5 and axis > 2 * others
    assert shows_two_hems(cov, mask, _frame(mask))


def test_either_end_may_be_the_hem() -> None:
    # The same shorts lying upside down: the notch is at the other end.
    mask, cov = _mask([(x, 110 - y) for x, y in _shorts(4.0)])
    assert shows_two_hems(cov, mask, _frame(mask))


@pytest.mark.parametrize(
    "poly",
    [
        [(8, 20), (120, 20), (120, 90), (8, 90)],  # a straight skirt
        [(30, 20), (98, 20), (122, 96), (6, 96)],  # a flared skirt
        # a flared skirt whose hem curves down at the middle
        [(30, 20), (98, 20), (122, 90)]
        + [(64 + 58 * np.cos(t), 90 + 8 * np.sin(t)) for t in np.linspace(0.1, np.pi - 0.1, 20)]
        + [(6, 90)],
    ],
)
def test_a_skirts_hem_runs_on_across_the_axis(poly: list[tuple[float, float]]) -> None:
    mask, cov = _mask(poly)
    assert not shows_two_hems(cov, mask, _frame(mask))


def test_a_wavy_hem_dipping_at_the_axis_is_no_crotch() -> None:
    # A scalloped hem dips at the axis as deeply as everywhere else along it.
    xs = np.linspace(8, 120, 113)
    hem = [(float(x), 90.0 - 2.5 * (1 + np.cos(2 * np.pi * (x - 64) / 16))) for x in xs[::-1]]
    mask, cov = _mask([(8, 20), (120, 20), *hem])
    (axis, others), _ = end_notches(cov, mask, _frame(mask))
    assert axis > 0.5  # the axis does dip ...
    assert 2 * others > axis  # ... but no deeper than the rest of the hem
    assert not shows_two_hems(cov, mask, _frame(mask))


def test_generated_shorts_and_skirts_through_the_pipeline() -> None:
    # End to end on the standard generator: the cue does not turn a skirt into shorts.
    from skeleton.garment_classes import GarmentClass
    from skeleton.pipeline import extract_skeleton

    rng = np.random.default_rng(3)
    sk = extract_skeleton(generate_garment(GarmentClass.SKIRT, rng).image_rgb)
    assert sk.garment_class is GarmentClass.SKIRT
