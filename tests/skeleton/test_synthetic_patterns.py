"""skeleton.synthetic.geometric_pattern_mask: the stripes and dots shared by the synthetic
generator and the simulated cloth's texture."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skeleton.errors import InputError
from skeleton.synthetic import geometric_pattern_mask

#: 0.5 m x 0.5 m of garment at 1 mm per pixel.
_AXIS_M = (np.arange(500) + 0.5) / 1000.0
U_M, V_M = np.meshgrid(_AXIS_M, _AXIS_M)


def _seed_with_straight_stripes() -> int:
    # 70% of the stripes run across the garment (angle 0): find a seed that draws that
    return next(s for s in range(100) if np.random.default_rng(s).random() < 0.7)


def test_straight_stripes_run_across_the_garment_and_cover_their_duty_of_each_period() -> None:
    seed = _seed_with_straight_stripes()
    rng = np.random.default_rng(seed)
    _, period_m, duty = rng.random(), rng.uniform(0.015, 0.07), rng.uniform(0.3, 0.6)

    sel = geometric_pattern_mask("stripes", U_M, V_M, np.random.default_rng(seed))

    assert sel.shape == U_M.shape and sel.dtype == bool
    assert (sel == sel[:, :1]).all(), "straight stripes must not vary across a row"
    rows = sel[:, 0]
    n_whole = int(0.5 // period_m)
    whole = rows[: round(n_whole * period_m * 1000)]
    assert whole.mean() == pytest.approx(duty, abs=0.02)


def test_dots_cover_the_area_of_their_discs() -> None:
    rng = np.random.default_rng(3)
    spacing_m = rng.uniform(0.025, 0.07)
    radius_m = spacing_m * rng.uniform(0.18, 0.35)

    sel = geometric_pattern_mask("dots", U_M, V_M, np.random.default_rng(3))

    expected = math.pi * radius_m**2 / spacing_m**2
    assert sel.mean() == pytest.approx(expected, rel=0.1)


def test_float32_coordinates_give_a_mask_of_the_same_shape_and_draw_the_same_parameters() -> None:
    rng32, rng64 = np.random.default_rng(7), np.random.default_rng(7)
    sel32 = geometric_pattern_mask("dots", U_M.astype(np.float32), V_M.astype(np.float32), rng32)
    sel64 = geometric_pattern_mask("dots", U_M, V_M, rng64)
    assert sel32.shape == sel64.shape
    assert np.mean(sel32 != sel64) < 0.01  # rounding at the disc edges only
    assert rng32.random() == rng64.random(), "both drew the same number of parameters"


def test_other_patterns_are_refused_with_their_name() -> None:
    with pytest.raises(InputError, match="'print'"):
        geometric_pattern_mask("print", U_M, V_M, np.random.default_rng(0))  # type: ignore[arg-type]
