"""A second segmentation, by GrabCut, for images whose first mask does not look like a garment.

Why: the first segmentation (:mod:`skeleton.segmentation`) separates the garment by its
distance from a model of the surface seen at the image's border. A garment printed with the
surface's colours (dots, florals, stripes on a wood table, a tiled floor, a blanket) falls
apart into pieces there: on the generated scenes of the extended variety 13 % of the masks
came out below 0.9 IoU (a sleeve, half the body, or nothing), and those garments lost almost
every proposal (1 of 66 actions right, against 56 with the true mask). GrabCut (Rother et al.
2004, OpenCV's ``grabCut``) models the garment's colours as well as the surface's, as
mixtures, and asks for a short boundary, so a patterned garment stays one piece.

It is a second look, not the default: it costs ~9 ms per image (the first segmentation
costs ~3 ms) and where the first mask is right it is the better one (GrabCut bleeds into a
surface of the garment's colours). The caller decides when to take it (a mask that fits no
garment model, :data:`skeleton.pipeline.DOUBTFUL_OUTLINE_RESIDUAL`) and which mask to keep
(the one whose outline fits the garment models better).
"""

from __future__ import annotations

import cv2
import numpy as np

from skeleton.mask_ops import fill_holes, largest_component
from skeleton.segmentation import downscale_image

#: Longest side of the image GrabCut works on [px]. Its cost grows with the pixels (per
#: image here: 8.7 ms at 80 px, 11.3 at 96, 16.2 at 112), and on the generated tuning
#: garments (extended roots 1000 and 2000) the proposals came out alike from 64 to 160 px
#: (975-983 of 1120 actions right): the second look has to find the garment, and the
#: outline's detail beyond the models' resolution does not change which mask fits better.
GRABCUT_SIDE_PX = 80
#: GrabCut's rounds of re-estimating the colour models and cutting again.
GRABCUT_ITERATIONS = 3
#: Width of the image's frame taken as surface for sure, as a share of its shorter side.
BORDER_FRAC = 0.03
#: The largest share of the image a garment covers (the segmentation's own limit).
MAX_GARMENT_FRAC = 0.95
#: A region found by its texture is a fabric when its median texture exceeds this quantile
#: of the surface's texture around it.
WEAVE_OVER_SURFACE_QUANTILE = 0.75
#: A first mask smaller than this share of the image does not seed GrabCut: the garment is
#: then sought anywhere inside the frame.
MIN_SEED_FRAC = 0.01


def grabcut_coverage(
    image_rgb: np.ndarray,
    first_coverage: np.ndarray | None,
    *,
    max_side_px: int,
    texture: bool = False,
) -> tuple[np.ndarray, float] | None:
    """The garment's coverage (uint8, 0 or 255) on the grid of
    :func:`skeleton.segmentation.segment_garment_coverage` at ``max_side_px``, from GrabCut
    seeded by the first segmentation's ``first_coverage`` (on that grid; ``None`` when it
    found nothing), and that grid's scale; ``None`` when GrabCut finds no garment either.

    The image's frame is surface for sure; the first mask's pixels are probably garment,
    the rest probably surface (or, without a usable first mask, everything inside the frame
    is probably garment). The largest piece is kept, holes filled, when it covers 1-95 % of
    the image.
    """
    seg_img, seg_scale = downscale_image(image_rgb, max_side_px)
    source = texture_image(image_rgb) if texture else seg_img
    small, _ = downscale_image(source, min(GRABCUT_SIDE_PX, max(seg_img.shape[:2])))
    h, w = small.shape[:2]
    labels = _seed_labels(first_coverage, (w, h))
    bgd_model = np.zeros((1, 65), np.float64)
    fgd_model = np.zeros((1, 65), np.float64)
    # GrabCut seeds its colour mixtures with k-means from OpenCV's global generator: fixed
    # here so that an image always gives the same mask.
    cv2.setRNGSeed(0)
    cv2.grabCut(
        np.ascontiguousarray(small if texture else small[..., ::-1]),
        labels,
        (0, 0, 0, 0),  # no rectangle: the labels seed it
        bgd_model,
        fgd_model,
        GRABCUT_ITERATIONS,
        cv2.GC_INIT_WITH_MASK,
    )
    garment = ((labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)).astype(np.float32)
    sh, sw = seg_img.shape[:2]
    up = cv2.resize(garment, (sw, sh), interpolation=cv2.INTER_LINEAR) >= 0.5
    piece = largest_component(up.view(np.uint8))
    share = np.count_nonzero(piece) / piece.size
    if not MIN_SEED_FRAC <= share <= MAX_GARMENT_FRAC:
        return None  # nothing, or the surface with it: no garment lying inside the image
    filled = fill_holes(piece).view(np.bool_)
    if texture and not _textured_throughout(small, filled):
        return None  # the surface's own grain (a checkerboard's edges), not a weave
    return np.where(filled, 255, 0).astype(np.uint8), seg_scale


def _textured_throughout(texture_small: np.ndarray, garment: np.ndarray) -> bool:
    """Whether the region ``garment`` (bool, any grid) is a weave or print: the median
    texture inside it above most of the surface's (:data:`WEAVE_OVER_SURFACE_QUANTILE`).

    Why: a surface's own pattern has texture too, on lines (a checkerboard's edges, tile
    grout) that GrabCut may gather into a region whose holes then fill; a fabric is
    textured all over, the surface only along its lines."""
    h, w = texture_small.shape[:2]
    inside = cv2.resize(garment.view(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST) > 0
    if inside.all() or not inside.any():
        return False
    energy = np.maximum(texture_small[..., 1], texture_small[..., 2])
    surface_level = np.quantile(energy[~inside], WEAVE_OVER_SURFACE_QUANTILE)
    return bool(np.median(energy[inside]) > surface_level)


def _seed_labels(first_coverage: np.ndarray | None, size: tuple[int, int]) -> np.ndarray:
    """GrabCut's initial labels on a ``size`` = (w, h) grid."""
    w, h = size
    labels = np.full((h, w), cv2.GC_PR_BGD, np.uint8)
    seed = None
    if first_coverage is not None:
        seed = cv2.resize(first_coverage, (w, h), interpolation=cv2.INTER_AREA) >= 128
        if np.count_nonzero(seed) < MIN_SEED_FRAC * h * w:
            seed = None
    b = max(2, round(BORDER_FRAC * min(h, w)))
    if seed is None:
        labels[b:-b, b:-b] = cv2.GC_PR_FGD
    else:
        labels[seed] = cv2.GC_PR_FGD
    labels[:b] = labels[-b:] = cv2.GC_BGD
    labels[:, :b] = labels[:, -b:] = cv2.GC_BGD
    return labels


def texture_image(image_rgb: np.ndarray) -> np.ndarray:
    """An 8-bit 3-channel image of smoothed lightness, fine lightness texture and fine
    chroma texture, read at full resolution.

    Why: a garment woven or printed finer than the segmentation's grid (a small gingham, a
    pin stripe of two colours of one lightness) in the surface's mean colour is invisible
    once the image is averaged down; its texture is not. Averaging the texture's energy
    down keeps it, so GrabCut's mixtures can tell the garment from the surface by it."""
    lab = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2LAB).astype(np.float32)
    fine = np.abs(lab - cv2.GaussianBlur(lab, (0, 0), 1.0))
    energy_l = cv2.GaussianBlur(fine[..., 0], (0, 0), 2.0)
    energy_ab = cv2.GaussianBlur(fine[..., 1] + fine[..., 2], (0, 0), 2.0)
    light = cv2.GaussianBlur(lab[..., 0], (0, 0), 2.0)
    return np.dstack([_stretch(light), _stretch(energy_l), _stretch(energy_ab)])


def _stretch(x: np.ndarray) -> np.ndarray:
    """``x`` mapped to 0-255 between its 1st and 99th percentiles (uint8)."""
    lo, hi = np.percentile(x[::4, ::4], (1.0, 99.0))
    scaled = (x - lo) * (255.0 / max(float(hi - lo), 1e-6))
    return np.clip(scaled, 0.0, 255.0).astype(np.uint8)
