"""The segmentation's second look (GrabCut) where the first mask fits no garment model."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from plans.proposal_eval import heldout_garment_rng
from skeleton.errors import SegmentationError
from skeleton.garment_classes import GarmentClass
from skeleton.graph import SkeletonGraph
from skeleton.photo_labels import read_labelled_photos
from skeleton.pipeline import SkeletonOptions, extract_skeleton, load_image
from skeleton.second_look import grabcut_coverage, texture_image
from skeleton.synthetic import SyntheticGarment, generate_garment

LONG = GarmentClass.LONG_SLEEVE_TOP
SHORT = GarmentClass.SHORT_SLEEVE_TOP
WITHOUT = SkeletonOptions(second_look=False)


def _garment(cls: GarmentClass, k: int) -> SyntheticGarment:
    """A garment of the extended generator's tuning root 1000 (patterned on a textured
    surface: the scenes the first segmentation loses)."""
    return generate_garment(cls, heldout_garment_rng(cls, k, seed=1000), variety="extended")


def _outline_mask(sk: SkeletonGraph, shape: tuple[int, int]) -> np.ndarray:
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round(np.asarray(sk.outline_xy)).astype(np.int32)], 1)
    return mask > 0


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.count_nonzero(a & b) / max(np.count_nonzero(a | b), 1))


def test_a_garment_printed_with_the_surfaces_colours_is_found_whole() -> None:
    # Dots on a wood table of the garment's colour: the first mask holds a third of it.
    gm = _garment(LONG, 16)
    first = extract_skeleton(gm.image_rgb, garment_class=LONG, options=WITHOUT)
    second = extract_skeleton(gm.image_rgb, garment_class=LONG)
    assert _iou(_outline_mask(first, gm.mask.shape), gm.mask) < 0.5
    assert _iou(_outline_mask(second, gm.mask.shape), gm.mask) > 0.85
    assert abs(second.mask_area_px - np.count_nonzero(gm.mask)) < 0.15 * np.count_nonzero(gm.mask)


def test_a_garment_the_first_segmentation_misses_entirely_is_found() -> None:
    gm = _garment(LONG, 10)  # dark stripes on a dark floor
    with pytest.raises(SegmentationError):
        extract_skeleton(gm.image_rgb, garment_class=LONG, options=WITHOUT)
    sk = extract_skeleton(gm.image_rgb, garment_class=LONG)
    assert _iou(_outline_mask(sk, gm.mask.shape), gm.mask) > 0.85


@pytest.mark.parametrize(("cls", "k"), [(SHORT, 39), (LONG, 39)])
def test_a_garment_told_from_the_surface_only_by_its_fine_weave_is_found(
    cls: GarmentClass, k: int
) -> None:
    # A small gingham in the surface's own colours (a blanket's large checks, a bed sheet):
    # no colour differs enough at the segmentation's grid, and colour GrabCut's mask fits
    # no garment; the weave's texture, read at full resolution, does.
    gm = _garment(cls, k)
    with pytest.raises(SegmentationError):
        extract_skeleton(gm.image_rgb, garment_class=cls, options=WITHOUT)
    sk = extract_skeleton(gm.image_rgb, garment_class=cls)
    assert _iou(_outline_mask(sk, gm.mask.shape), gm.mask) > 0.85


def test_texture_image_shows_a_fine_weave_that_averaging_hides() -> None:
    y, x = np.mgrid[0:120, 0:160]
    checks = ((x // 2 + y // 2) % 2).astype(np.float32)  # 2 px squares
    grey = np.where(x < 80, 100.0 + 60.0 * checks, 130.0)  # both halves average 130
    rgb = np.stack([grey, grey, grey], axis=-1).astype(np.uint8)
    tex = texture_image(rgb).astype(float)
    inner = (slice(10, 110), slice(10, 70)), (slice(10, 110), slice(90, 150))
    woven, plain = tex[inner[0]], tex[inner[1]]
    assert woven[..., 1].mean() > plain[..., 1].mean() + 100  # fine lightness texture


def test_a_mask_that_fits_is_kept_as_it_is() -> None:
    gm = generate_garment(GarmentClass.TROUSERS, np.random.default_rng(3))
    a = extract_skeleton(gm.image_rgb, garment_class=GarmentClass.TROUSERS)
    b = extract_skeleton(gm.image_rgb, garment_class=GarmentClass.TROUSERS, options=WITHOUT)
    assert a.mask_area_px == b.mask_area_px
    assert [n.xy for n in a.nodes] == [n.xy for n in b.nodes]


@pytest.mark.parametrize("surface", ["checkerboard", "planks"])
def test_a_surface_without_a_garment_stays_no_garment(surface: str) -> None:
    y, x = np.mgrid[0:480, 0:640].astype(np.float32)
    if surface == "checkerboard":
        grey = np.where((x // 80 + y // 80) % 2 == 0, 200.0, 70.0)
    else:
        grey = 140 + 25 * np.sin(x / 9.0 + 3 * np.sin(y / 60.0)) - 60 * (x % 128 < 2)
    rgb = np.stack([grey, 0.8 * grey, 0.6 * grey], axis=-1).clip(0, 255).astype(np.uint8)
    with pytest.raises(SegmentationError, match="no garment"):
        extract_skeleton(rgb)


def test_grabcut_finds_nothing_on_a_bare_surface_and_repeats_itself() -> None:
    bare = np.full((240, 320, 3), 128, np.uint8)
    assert grabcut_coverage(bare, None, max_side_px=224) is None
    gm = _garment(LONG, 16)
    one = grabcut_coverage(gm.image_rgb, None, max_side_px=224)
    two = grabcut_coverage(gm.image_rgb, None, max_side_px=224)
    assert one is not None and two is not None
    assert one[1] == two[1]
    np.testing.assert_array_equal(one[0], two[0])


@pytest.mark.photos
def test_on_photos_a_doubtful_right_mask_stays_and_a_wrong_one_is_replaced(
    real_photos_dir: Path,
) -> None:
    photos = {p.file: p for p in read_labelled_photos(real_photos_dir)}

    def box_iou(sk: SkeletonGraph, box: tuple[float, float, float, float]) -> float:
        xy = np.asarray(sk.outline_xy)
        (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
        ix = max(0.0, min(x1, box[2]) - max(x0, box[0]))
        iy = max(0.0, min(y1, box[3]) - max(y0, box[1]))
        union = (x1 - x0) * (y1 - y0) + (box[2] - box[0]) * (box[3] - box[1]) - ix * iy
        return float(ix * iy / union)

    # Real trousers fit the generated models less well than generated ones do: the mask is
    # doubtful, GrabCut's fits only a little better, and the first mask stays.
    pants = photos["pants/cds_4a462955-116b-4011-a81c-281658dfcc32.jpg"]
    img = load_image(real_photos_dir / pants.file)
    a = extract_skeleton(img, garment_class=GarmentClass.TROUSERS)
    b = extract_skeleton(img, garment_class=GarmentClass.TROUSERS, options=WITHOUT)
    assert [n.xy for n in a.nodes] == [n.xy for n in b.nodes]
    # A t-shirt whose first mask lost a sleeve and a shoulder to the floor.
    shirt = photos["tshirt/cds_248bed38-bb76-4d26-a510-26afa75dc811.jpg"]
    img = load_image(real_photos_dir / shirt.file)
    short = GarmentClass.SHORT_SLEEVE_TOP
    first = extract_skeleton(img, garment_class=short, options=WITHOUT)
    second = extract_skeleton(img, garment_class=short)
    assert box_iou(first, shirt.box_px) < 0.7
    assert box_iou(second, shirt.box_px) > 0.9


@pytest.mark.parametrize(
    ("true_class", "index"),
    [(GarmentClass.TROUSERS, 26), (GarmentClass.SKIRT, 11)],
)
def test_a_second_look_under_the_shorts_plan_does_not_make_another_garment_shorts(
    true_class: GarmentClass, index: int
) -> None:
    # Extended tuning root 1000: the first mask fits its own class's model clearly (trousers
    # 0.011, skirt 0.007), the shorts model badly; GrabCut's second look then fills the leg
    # gap (or cuts the skirt) into a mask that fits shorts. The class check reads the first.
    # The scene as it was found, before generated garments wore a waistband.
    image = generate_garment(
        true_class,
        heldout_garment_rng(true_class, index, seed=1000),
        variety="extended",
        trims=False,
    ).image_rgb
    assert extract_skeleton(image, garment_class=GarmentClass.SHORTS).shape_class is true_class
    assert extract_skeleton(image, garment_class=true_class).shape_class is true_class
