"""The garment frame: its axis follows the garment, and its mapping is consistent."""

from __future__ import annotations

import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D, estimate_frame
from skeleton.synthetic import generate_garment


@pytest.mark.parametrize("deg", [-30.0, -15.0, 0.0, 15.0, 30.0])
def test_frame_angle_follows_the_garment_rotation(deg: float) -> None:
    gm = generate_garment(GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(3), rotation_deg=deg)
    frame = estimate_frame(gm.mask)
    assert abs(np.degrees(frame.angle_rad) - deg) < 6.0


@pytest.mark.parametrize(("cls", "seed"), [(GarmentClass.SHORTS, 1028), (GarmentClass.SKIRT, 1024)])
def test_frame_of_a_nearly_isotropic_garment_follows_its_rotation(
    cls: GarmentClass, seed: int
) -> None:
    # With equal second moments the principal axis is arbitrary: a symmetry search around it
    # can miss the true axis by ~50 deg, so the search runs around image vertical.
    gm = generate_garment(cls, np.random.default_rng(seed))
    frame = estimate_frame(gm.mask)
    assert abs(np.degrees(frame.angle_rad) - gm.rotation_deg) < 6.0


def _random_frame(rng: np.random.Generator) -> Frame2D:
    """A frame at a random place, angle and size in a 112 px image."""
    a = rng.uniform(-np.pi, np.pi)
    return Frame2D(rng.uniform(0, 112, 2), np.array([np.sin(a), -np.cos(a)]), rng.uniform(20, 100))


def test_frame_maps_stacked_points_as_one_by_one_to_within_a_billionth_of_a_pixel() -> None:
    # The part assignment maps a node list in one Frame2D.uv call where it could map each node
    # alone. The two are not bit for bit equal: a stacked product may take other BLAS/SIMD
    # kernels (FMA, another summation order) than a single point's, differing in the last
    # bits (measured: at most 2.4e-14 px here). 1e-9 px is far below any distance the part
    # rules resolve (their thresholds are hundredths of the garment size, about a pixel).
    rng = np.random.default_rng(8)
    for _ in range(300):
        frame = _random_frame(rng)
        pts = rng.uniform(0, 112, (int(rng.integers(1, 60)), 2))
        stacked = frame.uv(pts)
        one_by_one = np.array([frame.uv(p) for p in pts])
        np.testing.assert_allclose(stacked, one_by_one, rtol=0.0, atol=1e-9 / frame.size)


def test_flipped_frame_maps_points_to_exactly_the_negated_coordinates() -> None:
    # orient_frame measures both orientations from one mapping of the outline. Exact by
    # construction: the flipped frame's matrix is the negated matrix, and rounding to nearest
    # is symmetric, so every product and sum is the negation of the unflipped one.
    rng = np.random.default_rng(9)
    for _ in range(300):
        frame = _random_frame(rng)
        pts = rng.integers(0, 112, (int(rng.integers(1, 500)), 2)).astype(float)
        assert np.array_equal(frame.flipped().uv(pts), -frame.uv(pts))


def _axis_error_deg(frame: Frame2D, rotation_deg: float) -> float:
    """Angle [deg] between the frame's up axis and the garment's, ignoring the sign."""
    d = (np.degrees(frame.angle_rad) - rotation_deg) % 180.0
    return float(min(d, 180.0 - d))


@pytest.mark.parametrize("cls", list(GarmentClass))
@pytest.mark.parametrize("deg", [75.0, -90.0, 120.0])
def test_frame_axis_of_a_garment_turned_far_from_upright_is_its_symmetry_axis(
    cls: GarmentClass, deg: float
) -> None:
    # Turned beyond 45 deg, the principal axis nearer to image vertical is the wrong one for
    # elongated garments (trousers, long sleeves): the axis of mirror symmetry is taken.
    gm = generate_garment(cls, np.random.default_rng(11), rotation_deg=deg, pattern="plain")
    assert _axis_error_deg(estimate_frame(gm.mask), deg) < 6.0


def test_frame_keeps_image_vertical_for_a_garment_equally_symmetric_both_ways() -> None:
    # A plain rectangle is as symmetric about both axes: the upright reading wins.
    mask = np.zeros((112, 112), bool)
    mask[20:92, 30:82] = True
    frame = estimate_frame(mask)
    assert abs(np.degrees(frame.angle_rad)) < 1.0
