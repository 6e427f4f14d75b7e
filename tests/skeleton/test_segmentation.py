"""Tests of garment segmentation: hand-made scenes, generated garments, the real photos."""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np
import pytest

from skeleton.errors import InputError, SegmentationError
from skeleton.garment_classes import GarmentClass
from skeleton.segmentation import (
    SegmentationOptions,
    assess_mask,
    clean_mask,
    segment_garment,
    segment_garment_coverage,
    segment_garment_lowres,
)
from skeleton.synthetic import BACKGROUNDS, PATTERNS, generate_garment

CLASSES = list(GarmentClass)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def _noisy_background(
    rng: np.random.Generator, h: int = 240, w: int = 320, rgb=(200, 200, 195)
) -> np.ndarray:
    img = np.empty((h, w, 3), np.float32)
    img[:] = rgb
    img += rng.normal(0, 6, size=(h, w, 1)).astype(np.float32)
    return img


def _to_u8(img: np.ndarray) -> np.ndarray:
    return np.clip(img, 0, 255).astype(np.uint8)


def _rect_mask(h: int = 240, w: int = 320) -> np.ndarray:
    m = np.zeros((h, w), bool)
    m[60:180, 90:230] = True
    return m


def _components(mask: np.ndarray) -> int:
    n, _ = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    return n - 1


# -- hand-made scenes ----------------------------------------------------------------------
def test_rectangle_on_noisy_background_is_segmented() -> None:
    rng = np.random.default_rng(0)
    img = _noisy_background(rng)
    truth = _rect_mask()
    img[truth] = (40, 60, 150)
    mask = segment_garment(_to_u8(img))
    assert mask.shape == truth.shape and mask.dtype == bool
    assert _iou(mask, truth) > 0.95
    assert _components(mask) == 1


def test_striped_garment_with_background_coloured_stripes_is_one_component() -> None:
    rng = np.random.default_rng(1)
    bg = (200, 200, 195)
    img = _noisy_background(rng, rgb=bg)
    truth = _rect_mask()
    yy = np.arange(img.shape[0])[:, None] * np.ones((1, img.shape[1]))
    red_stripe = truth & ((yy // 6) % 2 == 0)
    white_stripe = truth & ~red_stripe
    img[red_stripe] = (190, 30, 30)
    img[white_stripe] = bg  # every other stripe is the table's colour
    mask = segment_garment(_to_u8(img))
    assert _components(mask) == 1
    assert _iou(mask, truth) > 0.9


def test_dotted_garment_is_one_component_without_holes() -> None:
    rng = np.random.default_rng(2)
    img = _noisy_background(rng)
    truth = _rect_mask()
    img[truth] = (30, 120, 60)
    for y in range(70, 180, 14):
        for x in range(100, 230, 14):
            cv2.circle(img, (x, y), 4, (200, 200, 195), -1)  # background-coloured dots
    mask = segment_garment(_to_u8(img))
    assert _components(mask) == 1
    holes = truth & ~mask
    assert holes.sum() < 0.03 * truth.sum()


def test_garment_on_tiles_with_grout_is_segmented() -> None:
    rng = np.random.default_rng(3)
    img = _noisy_background(rng, rgb=(225, 222, 215))
    img[::40, :] = (120, 120, 120)
    img[:, ::40] = (120, 120, 120)
    img[1::40, :] = (120, 120, 120)
    img[:, 1::40] = (120, 120, 120)
    truth = _rect_mask()
    img[truth] = (150, 40, 90)
    mask = segment_garment(_to_u8(img))
    assert _iou(mask, truth) > 0.93


def test_garment_touching_the_image_border_is_still_found() -> None:
    rng = np.random.default_rng(4)
    img = _noisy_background(rng)
    truth = np.zeros(img.shape[:2], bool)
    truth[0:200, 100:220] = True  # reaches the top edge, like a dress' straps
    img[truth] = (230, 230, 240)
    img[~truth] = (150, 30, 30)
    img += rng.normal(0, 5, size=img.shape).astype(np.float32)
    mask = segment_garment(_to_u8(img))
    assert _iou(mask, truth) > 0.93


def test_two_tone_garment_with_one_half_near_the_surface_colour_is_kept_whole() -> None:
    # A black-and-white shirt on a beige table: the black half raises the (Otsu-derived)
    # threshold above the white half's contrast, and the white half must be kept all the
    # same (it is connected to the strongly different black half: hysteresis).
    rng = np.random.default_rng(10)
    img = _noisy_background(rng, rgb=(205, 190, 170))
    truth = _rect_mask()
    left = truth.copy()
    left[:, 160:] = False
    img[left] = (20, 20, 25)
    img[truth & ~left] = (236, 230, 220)  # ~12 (L-weighted) Lab units off
    mask = segment_garment(_to_u8(img))
    assert _iou(mask, truth) > 0.9


def test_bright_spot_of_light_next_to_the_garment_stays_background() -> None:
    # A lamp's bright spot on a bed sheet, brighter than anything at the border and touching
    # the garment, must not pass for part of the garment (lightness gets a wider floor of
    # spread than colour in the background model).
    rng = np.random.default_rng(12)
    h, w = 240, 320
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    spot = np.exp(-((xx - 130) ** 2 + (yy - 90) ** 2) / (2 * 40.0**2))
    img = np.empty((h, w, 3), np.float32)
    img[:] = (200, 170, 180)
    img *= (1.0 + 0.3 * spot)[..., None]  # +30% at the centre (+40% still fails)
    img += rng.normal(0, 3, size=(h, w, 1)).astype(np.float32)
    truth = np.zeros((h, w), bool)
    truth[80:200, 170:250] = True
    img[truth] = (40, 35, 80)
    mask = segment_garment(_to_u8(img))
    assert _iou(mask, truth) > 0.9


def test_uniform_image_raises_segmentation_error_with_a_message() -> None:
    img = np.full((240, 320, 3), 128, np.uint8)
    with pytest.raises(SegmentationError, match="no garment found"):
        segment_garment(img)


def test_noise_only_image_raises_segmentation_error() -> None:
    rng = np.random.default_rng(5)
    img = _to_u8(_noisy_background(rng))
    with pytest.raises(SegmentationError, match="no garment found"):
        segment_garment(img)


def test_tiny_blob_raises_segmentation_error() -> None:
    rng = np.random.default_rng(6)
    img = _noisy_background(rng)
    img[100:106, 100:106] = (10, 10, 200)
    with pytest.raises(SegmentationError, match="covers"):
        segment_garment(_to_u8(img))


def test_foreground_everywhere_raises_segmentation_error() -> None:
    img = np.full((240, 320, 3), 200, np.uint8)
    img[3:-3, 3:-3] = (20, 40, 160)  # only a 3 px frame of "background"
    with pytest.raises(SegmentationError, match="no garment found"):
        segment_garment(img)


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((240, 320), np.uint8), "RGB"),
        (np.zeros((240, 320, 4), np.uint8), "RGB"),
        (np.zeros((240, 320, 3), np.float32), "uint8"),
        (np.zeros((8, 8, 3), np.uint8), "too small"),
    ],
)
def test_bad_images_raise_input_error(image: np.ndarray, message: str) -> None:
    with pytest.raises(InputError, match=message):
        segment_garment(image)


def test_bad_options_raise_input_error() -> None:
    img = np.zeros((64, 64, 3), np.uint8)
    with pytest.raises(InputError, match="max_side_px"):
        segment_garment(img, max_side_px=4)
    with pytest.raises(InputError, match="min_area_frac"):
        segment_garment(img, min_area_frac=0.5, max_area_frac=0.2)
    with pytest.raises(InputError, match="n_clusters"):
        SegmentationOptions(n_clusters=0)
    with pytest.raises(InputError, match="spread_factor"):
        SegmentationOptions(spread_factor=-1.0)


def test_lowres_mask_uses_the_downscale_convention() -> None:
    rng = np.random.default_rng(7)
    img = _noisy_background(rng, h=480, w=640)
    truth = np.zeros((480, 640), bool)
    truth[120:360, 180:460] = True
    img[truth] = (40, 60, 150)
    low, scale = segment_garment_lowres(_to_u8(img), max_side_px=128)
    assert low.shape == (96, 128) and low.dtype == bool
    assert scale == pytest.approx(0.2)
    ys, xs = np.nonzero(low)
    # Low-res pixel (x, y) maps to ((x + 0.5) / scale - 0.5) at full resolution.
    assert (xs.min() + 0.5) / scale - 0.5 == pytest.approx(180, abs=4)
    assert (ys.max() + 0.5) / scale - 0.5 == pytest.approx(359, abs=4)


def test_segmentation_is_deterministic() -> None:
    g = generate_garment(GarmentClass.SHORTS, np.random.default_rng(8), background="tiles")
    assert np.array_equal(segment_garment(g.image_rgb), segment_garment(g.image_rgb))


# -- clean_mask ----------------------------------------------------------------------------
def test_clean_mask_fills_holes_and_keeps_the_garment() -> None:
    m = _rect_mask().astype(np.uint8)
    m[100:120, 140:160] = 0  # a hole
    m[5:9, 5:9] = 1  # a speck in the corner
    out = clean_mask(m)
    assert out.dtype == bool
    assert out[110, 150]
    assert not out[6, 6]
    assert _components(out) == 1


def test_clean_mask_smooths_a_ragged_outline() -> None:
    truth = _rect_mask()
    rng = np.random.default_rng(9)
    ragged = truth ^ (rng.random(truth.shape) < 0.15) & (
        cv2.morphologyEx(truth.astype(np.uint8), cv2.MORPH_GRADIENT, np.ones((5, 5))) > 0
    )
    out = clean_mask(ragged, close_px=1, smooth_px=2.0)
    perimeter = cv2.arcLength(
        max(
            cv2.findContours(out.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0],
            key=cv2.contourArea,
        ),
        True,
    )
    assert perimeter < 1.15 * 2 * (120 + 140)
    assert _iou(out, truth) > 0.95


@pytest.mark.parametrize(
    ("mask", "error", "message"),
    [
        (np.zeros((10, 10, 3), bool), InputError, "2-D"),
        (np.zeros((10, 10), np.float64), InputError, "dtype"),
        (np.zeros((10, 10), bool), SegmentationError, "empty"),
    ],
)
def test_clean_mask_validates_its_input(
    mask: np.ndarray, error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        clean_mask(mask)


def test_clean_mask_rejects_a_too_small_garment() -> None:
    m = np.zeros((100, 100), bool)
    m[10:13, 10:13] = True
    with pytest.raises(SegmentationError, match="covers"):
        clean_mask(m, min_area_frac=0.05)


def test_assess_mask_flags_border_strips_and_fragments() -> None:
    good = assess_mask(_rect_mask())
    assert good.plausible and good.components == 1 and good.solidity > 0.99
    strip = np.zeros((240, 320), bool)
    strip[:, :] = True
    strip[60:180, 90:230] = False
    assert not assess_mask(strip).plausible
    two = _rect_mask()
    two[:, 160:165] = False
    assert assess_mask(two).components == 2 and not assess_mask(two).plausible


# -- generated garments --------------------------------------------------------------------
@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("background", BACKGROUNDS)
def test_generated_garments_match_ground_truth(background: str, pattern: str) -> None:
    rng = np.random.default_rng(100 * BACKGROUNDS.index(background) + PATTERNS.index(pattern))
    ious = []
    for garment_class in CLASSES:
        g = generate_garment(
            garment_class,
            rng,
            background=background,  # type: ignore[arg-type]
            pattern=pattern,  # type: ignore[arg-type]
        )
        mask = segment_garment(g.image_rgb)
        assert _components(mask) == 1
        ious.append(_iou(mask, g.mask))
    # Per combination: most garments match; a garment sharing colours with a multi-coloured
    # surface (tartan) may lose a sleeve, hence the lower floor for the worst one.
    assert np.median(ious) >= 0.9, ious
    assert min(ious) >= 0.6, ious


def test_generated_garments_iou_over_many_seeds() -> None:
    rng = np.random.default_rng(2024)
    ious = []
    for i in range(60):
        g = generate_garment(CLASSES[i % len(CLASSES)], rng)
        ious.append(_iou(segment_garment(g.image_rgb), g.mask))
    ious_arr = np.array(ious)
    assert ious_arr.mean() >= 0.93
    assert (ious_arr >= 0.9).mean() >= 0.9, np.sort(ious_arr)[:8]


# -- real photos ---------------------------------------------------------------------------
@pytest.mark.photos
@pytest.mark.parametrize("max_side_px", [128, 160])
def test_black_skirt_reaching_the_top_border_comes_out_whole(
    real_photos_dir: Path, max_side_px: int
) -> None:
    # The skirt's colour and its blends with the white sheet form border clusters where the
    # waistband touches the top edge; dropping only the skirt's own cluster would leave the
    # blends to swallow most of the skirt (at 128 px: 9% of the image, not 60%).
    path = real_photos_dir / "skirt" / "cds_ea6195ca-94fd-4ffa-b133-81f56df1d446.jpg"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    img = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    quality = assess_mask(segment_garment(img, max_side_px=max_side_px))
    assert quality.plausible
    assert quality.area_frac > 0.5 and quality.solidity > 0.9


@pytest.mark.photos
def test_real_photos_give_one_plausible_garment_mask(real_photos_dir: Path) -> None:
    with open(real_photos_dir / "manifest.csv", newline="") as f:
        files = [row["file"] for row in csv.DictReader(f)]
    assert len(files) >= 50
    failures = []
    for name in files:
        bgr = cv2.imread(str(real_photos_dir / name))
        assert bgr is not None, name
        img = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        try:
            quality = assess_mask(segment_garment(img))
        except SegmentationError as e:
            failures.append(f"{name}: {e}")
            continue
        if not quality.plausible:
            failures.append(f"{name}: {quality}")
    rate = 1.0 - len(failures) / len(files)
    assert rate >= 0.95, failures


def _deep_leg_gap(mask: np.ndarray) -> np.ndarray:
    """Surface pixels between the legs of a ground-truth mask, at least 2 px from the garment:
    what a closing with a disc of 0.15 garment sizes adds, minus the garment's own edge."""
    gt = mask.astype(np.uint8)
    r = max(3, int(0.15 * np.sqrt(gt.sum())))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    p = r + 2
    padded = cv2.copyMakeBorder(gt, p, p, p, p, cv2.BORDER_CONSTANT, value=0)
    closed = cv2.morphologyEx(padded, cv2.MORPH_CLOSE, disc)[p:-p, p:-p]
    far = cv2.distanceTransform(1 - gt, cv2.DIST_L2, 3) >= 2
    return (closed > 0) & (gt == 0) & far


def test_a_narrow_gap_between_striped_legs_stays_surface() -> None:
    # A striped garment with two legs 5 px apart: the texture window straddles the gap, and a
    # closing bridges its mouth; neither may turn the gap into garment.
    rng = np.random.default_rng(3)
    img = _noisy_background(rng, h=168, w=224)
    gt = np.zeros((168, 224), bool)
    gt[30:140, 70:106] = True  # left leg and hip
    gt[30:140, 111:147] = True  # right leg and hip
    gt[30:70, 70:147] = True  # seat
    stripes = (np.arange(168) // 3) % 2 == 0
    img[gt & stripes[:, None]] = (30, 30, 160)
    img[gt & ~stripes[:, None]] = (200, 60, 60)
    mask = segment_garment(_to_u8(cv2.GaussianBlur(img, (0, 0), 0.8)), max_side_px=224)
    gap = np.zeros_like(gt)
    gap[75:138, 107:110] = True
    assert _iou(mask, gt) > 0.9
    assert mask[gap].mean() < 0.2


@pytest.mark.parametrize("cls", [GarmentClass.TROUSERS, GarmentClass.SHORTS])
def test_generated_leg_gaps_stay_mostly_surface(cls: GarmentClass) -> None:
    # Measured on seeds 5000-5049 at 224 px: median filled share 0.06 (trousers) and 0.09
    # (shorts); a texture cue that fills narrow strips or a hole filling that fills open gaps
    # gives 0.36 and 0.38.
    fills = []
    for seed in range(5000, 5008):
        gm = generate_garment(cls, np.random.default_rng(seed))
        gap = _deep_leg_gap(gm.mask)
        if gap.sum() > 20:
            fills.append(segment_garment(gm.image_rgb, max_side_px=224)[gap].mean())
    assert len(fills) >= 5
    assert float(np.median(fills)) < 0.2


def test_coverage_thresholded_at_half_is_the_low_resolution_mask() -> None:
    gm = generate_garment(GarmentClass.TROUSERS, np.random.default_rng(5001))
    cov, scale = segment_garment_coverage(gm.image_rgb, max_side_px=224)
    mask, scale_mask = segment_garment_lowres(gm.image_rgb, max_side_px=224)
    assert cov.dtype == np.uint8 and cov.shape == mask.shape and scale == scale_mask
    assert np.array_equal(cov >= 128, mask)
    # The outline and the top of the leg gap are blends, not all 0 or 255.
    partial = (cov > 0) & (cov < 255)
    assert 0.01 * mask.sum() < partial.sum() < 0.5 * mask.sum()
