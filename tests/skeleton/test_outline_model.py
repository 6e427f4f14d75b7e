"""The per-class outline models (skeleton.outline_model): class and way up from the fit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from skeleton.errors import InputError, SegmentationError
from skeleton.garment_classes import TOP_CLASSES, GarmentClass
from skeleton.garment_frame import Frame2D, estimate_frame
from skeleton.outline_model import (
    CLASSES,
    GRID,
    RULE_TOLERANCE,
    TURNS_DEG,
    OutlineFit,
    fit_outline,
    load_or_build_models,
    mask_views,
)
from skeleton.pipeline import SkeletonOptions, extract_skeleton
from skeleton.synthetic import generate_garment
from skeleton.thinning import crop_and_downscale

SEEDS = range(6)


def _working(mask: np.ndarray) -> tuple[np.ndarray, Frame2D]:
    cov, _, _ = crop_and_downscale(mask, max_side_px=112)
    m = cov >= 128
    return m, estimate_frame(m)


def _fit(cls: GarmentClass, seed: int, rotation_deg: float) -> OutlineFit:
    gm = generate_garment(cls, np.random.default_rng(seed), rotation_deg=rotation_deg)
    return fit_outline(*_working(gm.mask))


def _family(cls: GarmentClass) -> str:
    if cls in TOP_CLASSES:
        return "top"
    return "legs" if cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS) else "skirt"


@pytest.mark.parametrize("cls", list(GarmentClass))
def test_a_generated_garment_fits_its_own_class_best_both_ways_up(cls: GarmentClass) -> None:
    best = 0
    for seed in SEEDS:
        for rotation in (0.0, 180.0):
            fit = _fit(cls, seed, rotation)
            best += fit.best_class() is cls
            # A leg gap narrower than a grid cell can make trousers look like a pencil
            # skirt; the garment's own class is then close behind, for the rule to settle.
            assert fit.best_class() is cls or fit.within(cls, RULE_TOLERANCE), (seed, rotation)
            assert fit.class_residual(cls) < 0.05
    assert best >= 0.8 * 2 * len(SEEDS)


@pytest.mark.parametrize("cls", list(GarmentClass))
def test_the_fit_says_which_way_up_the_garment_lies(cls: GarmentClass) -> None:
    for seed in SEEDS:
        assert not _fit(cls, seed, 10.0).upside_down(cls)
        assert _fit(cls, seed, 170.0).upside_down(cls)


@pytest.mark.parametrize("cls", list(GarmentClass))
def test_turning_the_image_over_turns_the_chosen_way_up(cls: GarmentClass) -> None:
    gm = generate_garment(cls, np.random.default_rng(3), rotation_deg=-20.0)
    upright = fit_outline(*_working(gm.mask))
    turned = fit_outline(*_working(np.ascontiguousarray(gm.mask[::-1, ::-1])))
    assert upright.upside_down(cls) != turned.upside_down(cls)
    assert turned.best_class() is upright.best_class()
    assert turned.class_residual(cls) == pytest.approx(upright.class_residual(cls), abs=0.01)


def test_the_views_are_the_grid_each_turn_and_its_half_turn() -> None:
    mask = np.zeros((60, 40), dtype=bool)
    mask[5:55, 8:32] = True
    mask[5:20, 2:38] = True  # wider at the top: not the same both ways up
    views = mask_views(mask, estimate_frame(mask))
    n = len(TURNS_DEG)
    assert views.shape == (2 * n, GRID * GRID)
    grids = views.reshape(2 * n, GRID, GRID)
    for k in range(n):
        np.testing.assert_array_equal(grids[n + k], grids[k][::-1, ::-1])
    assert views.min() >= 0.0 and views.max() <= 1.0


def test_an_empty_mask_has_no_outline_to_fit() -> None:
    frame = Frame2D(np.array([5.0, 5.0]), np.array([0.0, -1.0]), 4.0)
    with pytest.raises(SegmentationError, match="empty"):
        fit_outline(np.zeros((10, 10), dtype=bool), frame)


def test_a_class_check_accepts_the_rules_family_within_the_rule_tolerance() -> None:
    residual = np.full((len(CLASSES), 2), 0.2)
    residual[CLASSES.index(GarmentClass.SKIRT), 0] = 0.010
    residual[CLASSES.index(GarmentClass.TROUSERS), 0] = 0.014  # 40 % worse than the skirt
    fit = OutlineFit(residual=residual, turn_deg=np.zeros_like(residual))
    assert fit.best_class() is GarmentClass.SKIRT
    assert not fit.accepts(GarmentClass.TROUSERS, GarmentClass.SKIRT)
    assert fit.accepts(GarmentClass.TROUSERS, GarmentClass.TROUSERS)
    assert fit.settle_class(GarmentClass.TROUSERS) is GarmentClass.TROUSERS
    assert fit.settle_class(GarmentClass.SKIRT) is GarmentClass.SKIRT
    assert not fit.accepts(GarmentClass.SHORT_SLEEVE_TOP, None)


def test_the_fit_overrules_a_family_only_when_that_family_fits_twice_as_badly() -> None:
    residual = np.full((len(CLASSES), 2), 0.2)
    residual[CLASSES.index(GarmentClass.SKIRT), 0] = 0.010
    residual[CLASSES.index(GarmentClass.SHORT_SLEEVE_TOP), 0] = 0.019  # 1.9 times worse
    fit = OutlineFit(residual=residual, turn_deg=np.zeros_like(residual))
    assert fit.overruling_class(None) is None  # the rule's top stands
    assert fit.overruling_class(GarmentClass.SKIRT) is None  # the rule's family is the best
    assert fit.overruling_class(GarmentClass.TROUSERS) is GarmentClass.SKIRT
    residual[CLASSES.index(GarmentClass.SHORT_SLEEVE_TOP), 0] = 0.021
    fit = OutlineFit(residual=residual, turn_deg=np.zeros_like(residual))
    assert fit.overruling_class(None) is GarmentClass.SKIRT
    assert fit.prefers(GarmentClass.SKIRT, GarmentClass.SHORT_SLEEVE_TOP)


def test_a_cue_stands_unless_the_fit_is_clearly_the_other_way_up() -> None:
    residual = np.full((len(CLASSES), 2), 0.2)
    i = CLASSES.index(GarmentClass.SHORTS)
    residual[i] = (0.020, 0.015)  # the turned frame fits a little better
    fit = OutlineFit(residual=residual, turn_deg=np.zeros_like(residual))
    assert fit.upside_down(GarmentClass.SHORTS)
    assert not fit.settle_upside_down(GarmentClass.SHORTS, cue_upside_down=False)
    residual[i] = (0.020, 0.004)  # much better
    fit = OutlineFit(residual=residual, turn_deg=np.zeros_like(residual))
    assert fit.settle_upside_down(GarmentClass.SHORTS, cue_upside_down=False)


def test_a_legged_cue_gives_way_at_a_smaller_margin_than_a_tops() -> None:
    # Margin 0.4: between LEGGED_ORIENTATION_OVERRIDE_MARGIN and ORIENTATION_OVERRIDE_MARGIN.
    residual = np.full((len(CLASSES), 2), 0.2)
    residual[CLASSES.index(GarmentClass.TROUSERS)] = (0.020, 0.012)
    residual[CLASSES.index(GarmentClass.LONG_SLEEVE_TOP)] = (0.020, 0.012)
    fit = OutlineFit(residual=residual, turn_deg=np.zeros_like(residual))
    assert fit.settle_upside_down(GarmentClass.TROUSERS, cue_upside_down=False)
    assert not fit.settle_upside_down(GarmentClass.LONG_SLEEVE_TOP, cue_upside_down=False)


@pytest.mark.parametrize("outline_fit", [False, True])
def test_the_skeleton_carries_the_residual_of_its_class(outline_fit: bool) -> None:
    gm = generate_garment(GarmentClass.SHORTS, np.random.default_rng(5))
    options = SkeletonOptions(outline_fit=outline_fit)
    sk = extract_skeleton(gm.image_rgb, garment_class=GarmentClass.SHORTS, options=options)
    assert sk.outline_residual is not None and 0.0 <= sk.outline_residual < 0.05
    assert _family(sk.shape_class or GarmentClass.SKIRT) == "legs"


def test_with_the_outline_fit_the_way_up_of_a_shallow_neck_top_comes_from_the_fit() -> None:
    # A top lying upside down whose cue is weak: with the fit it reads the right way up at
    # least as often as without (measured: extended generator, flips 21 -> 12 of 200).
    right = {False: 0, True: 0}
    for seed in range(4):
        gm = generate_garment(
            GarmentClass.SHORT_SLEEVE_TOP,
            np.random.default_rng(seed),
            rotation_deg=180.0,
            variety="extended",
        )
        for on in (False, True):
            sk = extract_skeleton(
                gm.image_rgb,
                mask=gm.mask,
                garment_class=GarmentClass.SHORT_SLEEVE_TOP,
                options=SkeletonOptions(outline_fit=on),
            )
            right[on] += abs(abs(sk.frame.angle_rad) - np.pi) < np.pi / 2
    assert right[True] >= right[False] and right[True] >= 3


def test_outline_fit_must_be_a_bool() -> None:
    with pytest.raises(InputError, match="outline_fit"):
        SkeletonOptions(outline_fit="yes")  # type: ignore[arg-type]


def test_the_models_are_cached_and_a_broken_cache_is_rebuilt(tmp_path: Path) -> None:
    built = load_or_build_models(tmp_path)
    (cached,) = tmp_path.glob("outline_models-*.npz")
    loaded = load_or_build_models(tmp_path)
    for f in dataclasses.fields(built):
        np.testing.assert_array_equal(getattr(loaded, f.name), getattr(built, f.name))
    cached.write_bytes(b"not an npz")
    rebuilt = load_or_build_models(tmp_path)
    np.testing.assert_array_equal(rebuilt.coords, built.coords)
    assert list(tmp_path.glob("*.tmp")) == []
