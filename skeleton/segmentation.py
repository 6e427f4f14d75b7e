"""Garment segmentation: one mask of the flat garment lying on a table, bed, blanket, tiles or
a patterned floor.

Why this design: the whole image -> skeleton pipeline has a budget of a few milliseconds per
640x480 image, so segmentation gets about one or two. GrabCut or a full-resolution clustering
takes tens of milliseconds. A garment's outline is a coarse structure, so the work happens on a
small copy of the image (longest side ``max_side_px``, 128-200 px) and only the final,
smoothed mask is scaled back up (or used at that size: :func:`segment_garment_lowres`).

Strategy
--------
1. Downscale (exact 2x2 averaging steps) to the working resolution, convert to CIE Lab with
   lightness down-weighted (shadows and uneven light change mostly lightness), and blur
   slightly: weave, wood grain, sensor noise and tiny dots average out.
2. Model the background from the image border, which a photo of a garment lying on a surface
   shows (the garment is the subject, roughly centred). Border pixels are clustered with a
   small deterministic k-means, so multi-coloured surfaces (tiles and grout, tartan blankets,
   checkerboard floors) become several clusters, each with its own covariance (a tartan's
   blends of two colours make elongated clusters). A quadratic lightness field fitted to the
   border residuals removes gradients and vignetting.
3. Reject border clusters that are not background: a colour that fills the image's centre
   far more than the border is the garment reaching into the border (a dress' straps, trouser
   legs); a colour on a sliver of the border is a blend or clutter.
4. Foreground: pixels far from every background cluster, in the cluster's own standard
   deviations (Mahalanobis) and in Lab units (a floor, raised by Otsu's threshold when garment
   and surface are far apart), or whose local lightness texture exceeds the border's
   (a printed garment on a surface of similar mean colour). Texture-only pixels are opened
   with a disc wider than the texture window: every window over a narrow strip of surface
   between two textured parts (the gap between trouser legs) straddles both, so the strip
   reads as textured, while a printed garment the cue is for is a broad region.
5. Keep the one component that best looks like the garment (large, central, not hugging the
   image border), close one-pixel gaps, fill its holes; then reopen what the closing or the
   hole filling added that is surface reaching the outside (:func:`_reopen_gaps`: a closing
   that bridges the mouth of a leg gap makes the whole gap a hole). From here on the work is
   on the kept piece's box.
6. Re-decide a narrow band along the outline by a local two-class rule (is the pixel's
   distance nearer to that of the garment or of the surface around it): the global rule puts
   the outline where a blend *starts* to differ from the surface, one working pixel too far
   out, and fills narrow gaps between trouser legs and under arms.
7. Smooth the outline (small Gaussian; gaps it bridges are reopened too) and scale up.
8. :func:`segment_garment_coverage` adds a coarse alpha matte: a pixel's coverage is how far
   its distance from the background model lies between the surface's and the garment's
   (locally). The top of a leg gap, less than a working pixel wide, keeps its missing area
   there, which the crotch search reads (the skeleton pipeline uses this function).

No garment found (uniform image, everything foreground, tiny blob) raises
:class:`~skeleton.errors.SegmentationError` saying which check failed. :func:`clean_mask`
applies the clean-up of steps 5 and 7 to a mask from any source; :func:`assess_mask` tells a
plausible garment mask from a failure.

Speed note: numpy's matrix products here are small; a multi-threaded BLAS on a loaded machine
makes them slower, not faster. Processes that run the pipeline in a loop should set
``OMP_NUM_THREADS=1`` (the benchmarks do).

Pixel coordinates are ``(x, y)`` [px], x to the right, y down; masks are ``(H, W)`` bool.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass

import cv2
import numba
import numpy as np

from skeleton.colour_distance import (
    cluster_inverse_covariances,
    far_from_every_cluster,
    grid_nearest_counts,
    lightness_field_design,
    nearest_centre_distances,
    normalised_coords,
)
from skeleton.errors import InputError, SegmentationError
from skeleton.hysteresis import open_and_seed, otsu_doubled
from skeleton.kmeans import lloyd_compact, median_farthest_seeds, nearest_seed_labels
from skeleton.local_stats import lightness_std, nearest_rank
from skeleton.mask_ops import drop_open_gaps, fill_holes, largest_component, pick_component

_log = logging.getLogger(__name__)

#: Border clusters covering less than this fraction of the border are not background.
MIN_BORDER_SHARE = 0.03
#: Default working resolution (longest side) [px].
DEFAULT_MAX_SIDE_PX = 160


@dataclass(frozen=True)
class SegmentationOptions:
    """Tuning of :func:`segment_garment`; the defaults work on the photos in ``../shared``.

    Attributes
    ----------
    border_frac:
        Width of the border strip sampled as background, as a fraction of the smaller side.
    n_clusters:
        Number of background colour clusters.
    lightness_weight:
        Weight of CIE L relative to a and b (shadows and light gradients change mostly L).
    min_delta_lab:
        Absolute floor of the colour distance from the background [Lab units]; regions above
        it are kept when they contain pixels above a higher, Otsu-derived threshold.
    spread_factor:
        A pixel is foreground beyond this Mahalanobis distance (standard deviations along the
        cluster's own axes) from every background cluster.
    refine_px:
        Half-width [px, working resolution] of the band along the outline that is re-decided
        by the local distances of garment and surface (0 = no refinement).
    texture_factor, texture_floor:
        A pixel is also foreground where its local standard deviation of CIE L exceeds
        ``texture_factor`` times the border's 95th percentile and ``texture_floor`` [L
        units, 0-100]; ``texture_factor = 0`` disables the texture cue.
    close_frac, smooth_frac:
        Morphological closing radius and outline smoothing sigma, as fractions of the
        working resolution's longest side.
    """

    border_frac: float = 0.05
    n_clusters: int = 6
    lightness_weight: float = 0.7
    min_delta_lab: float = 9.0
    spread_factor: float = 4.0
    close_frac: float = 0.006
    smooth_frac: float = 0.004
    refine_px: int = 2
    texture_factor: float = 1.5
    texture_floor: float = 3.0

    def __post_init__(self) -> None:
        checks = (
            ("border_frac", self.border_frac, 0.005, 0.3),
            ("lightness_weight", self.lightness_weight, 0.0, 2.0),
            ("min_delta_lab", self.min_delta_lab, 0.0, 100.0),
            ("spread_factor", self.spread_factor, 0.1, 20.0),
            ("close_frac", self.close_frac, 0.0, 0.2),
            ("smooth_frac", self.smooth_frac, 0.0, 0.1),
            ("texture_factor", self.texture_factor, 0.0, 10.0),
            ("texture_floor", self.texture_floor, 0.0, 100.0),
        )
        for name, value, lo, hi in checks:
            if not (isinstance(value, int | float) and lo <= value <= hi):
                raise InputError(f"{name} must be a number in [{lo}, {hi}], got {value!r}")
        if not (isinstance(self.refine_px, int) and 0 <= self.refine_px <= 8):
            raise InputError(f"refine_px must be an int in 0..8, got {self.refine_px!r}")
        if not (isinstance(self.n_clusters, int) and 1 <= self.n_clusters <= 16):
            raise InputError(f"n_clusters must be an int in 1..16, got {self.n_clusters!r}")


_DEFAULT_OPTIONS = SegmentationOptions()
_TEXTURE_RADIUS = 3
_MIN_IN_MASK = 128.0
#: Added regions of at least this many working pixels that reach the outside are reopened.
_REOPEN_MIN_PX = 6
#: Margin [working px] of the box around the garment in which the outline is finished.
_CROP_MARGIN_PX = 16
#: The box of the garment, and its distance and texture maps (see :func:`_segment_soft`).
_Aux = tuple[tuple[slice, slice], np.ndarray, np.ndarray | None]
_UNIFORM_K = 6.0
#: Floors of a background cluster's standard deviation in a, b and in weighted L [Lab units].
_MIN_SPREAD_LAB = 1.5
_MIN_SPREAD_L = 3.0
#: Closing radius (fraction of the longest side) used when the foreground is fragmented.
_WIDE_CLOSE_FRAC = 0.03
_COV_FLOOR = np.diag([_MIN_SPREAD_L**2, _MIN_SPREAD_LAB**2, _MIN_SPREAD_LAB**2])
_CROSS3 = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
_TEXTURE_OPEN = cv2.getStructuringElement(
    cv2.MORPH_ELLIPSE, (2 * _TEXTURE_RADIUS + 3, 2 * _TEXTURE_RADIUS + 3)
)


def segment_garment(
    image_rgb: np.ndarray,
    *,
    max_side_px: int = DEFAULT_MAX_SIDE_PX,
    min_area_frac: float = 0.01,
    max_area_frac: float = 0.95,
    options: SegmentationOptions | None = None,
) -> np.ndarray:
    """The garment's mask at the input's full resolution.

    Parameters
    ----------
    image_rgb:
        ``(H, W, 3)`` uint8 RGB photo of one garment lying flat.
    max_side_px:
        Longest side of the working resolution [px] (32..1024).
    min_area_frac, max_area_frac:
        The garment must cover this fraction of the image or more / or less.
    options:
        Tuning, see :class:`SegmentationOptions`.

    Returns
    -------
    np.ndarray
        ``(H, W)`` bool mask, one 8-connected component without holes.

    Raises
    ------
    InputError
        The image is not an ``(H, W, 3)`` uint8 array of at least 16x16 px.
    SegmentationError
        No garment could be separated from the background.
    """
    img = _check_image(image_rgb)
    soft, _, _ = _segment_soft(img, max_side_px, min_area_frac, max_area_frac, options)
    h, w = img.shape[:2]
    full = cv2.resize(soft, (w, h), interpolation=cv2.INTER_LINEAR)
    mask_u8 = (full >= 0.5).astype(np.uint8)
    # Interpolation can cut a diagonal one-pixel bridge of the low-res mask: keep one piece.
    return largest_component(mask_u8)


def segment_garment_lowres(
    image_rgb: np.ndarray,
    *,
    max_side_px: int = DEFAULT_MAX_SIDE_PX,
    min_area_frac: float = 0.01,
    max_area_frac: float = 0.95,
    options: SegmentationOptions | None = None,
) -> tuple[np.ndarray, float]:
    """The garment's mask at the working resolution, for callers that work there anyway.

    Returns
    -------
    mask_lowres:
        ``(h, w)`` bool mask with ``max(h, w) == min(max_side_px, max(H, W))``; sizes are
        ``round(W * s), round(H * s)`` for ``s = max_side_px / max(H, W)``.
    scale:
        Working / full resolution (the mean of the two axes' exact ratios); a low-res pixel
        ``(x, y)`` maps to ``((x + 0.5) / scale - 0.5, (y + 0.5) / scale - 0.5)`` at full res.

    See :func:`segment_garment` for the parameters and errors.
    """
    img = _check_image(image_rgb)
    soft, scale, _ = _segment_soft(img, max_side_px, min_area_frac, max_area_frac, options)
    return soft >= 0.5, scale


def segment_garment_coverage(
    image_rgb: np.ndarray,
    *,
    max_side_px: int = DEFAULT_MAX_SIDE_PX,
    min_area_frac: float = 0.01,
    max_area_frac: float = 0.95,
    options: SegmentationOptions | None = None,
) -> tuple[np.ndarray, float]:
    """The garment's coverage per pixel at the working resolution (a coarse alpha matte).

    Why: a narrow gap between two trouser legs is a pixel or less wide at the working
    resolution; the mask fills its top, but the pixels there are blends of garment and
    surface. Their coverage, read from how far their distance from the background model lies
    between the surface's and the garment's (locally), keeps the gap's missing area, which the
    crotch search (:func:`skeleton.leg_parts.crotch_apex`) reads with sub-pixel accuracy.

    Returns
    -------
    coverage:
        ``(h, w)`` uint8, 255 = fully garment. Thresholded at 128 it is exactly the mask of
        :func:`segment_garment_lowres` (pixels of the mask stay >= 128, others < 128); pixels
        on printed or textured parts keep the mask's 0/255.
    scale:
        As in :func:`segment_garment_lowres`.
    """
    img = _check_image(image_rgb)
    soft, scale, aux = _segment_soft(img, max_side_px, min_area_frac, max_area_frac, options)
    box, d_box, tex_box = aux
    cov = np.zeros(soft.shape, np.uint8)
    cov[box] = _coverage((soft[box] >= 0.5).view(np.uint8), d_box, tex_box)
    return cov, scale


def clean_mask(
    mask: np.ndarray,
    *,
    min_area_frac: float = 0.0,
    fill_holes: bool = True,
    close_px: int = 0,
    smooth_px: float = 0.0,
) -> np.ndarray:
    """Clean a garment mask from any source: keep one component, fill holes, smooth.

    Parameters
    ----------
    mask:
        ``(H, W)`` array, bool or integer (non-zero = garment).
    min_area_frac:
        Raise when the kept component covers less than this fraction of the image.
    fill_holes:
        Fill regions not connected to the image border.
    close_px:
        Radius [px] of a morphological closing applied first (0 = none).
    smooth_px:
        Sigma [px] of a Gaussian smoothing of the outline (0 = none).

    Returns
    -------
    np.ndarray
        ``(H, W)`` bool mask: the best garment-like component (large, central).

    Raises
    ------
    InputError
        ``mask`` is not a 2-D bool or integer array.
    SegmentationError
        The mask is empty or its kept component is below ``min_area_frac``.
    """
    m = np.asarray(mask)
    if m.ndim != 2 or m.shape[0] < 2 or m.shape[1] < 2:
        raise InputError(f"mask must be a 2-D (H, W) array, got shape {m.shape}")
    if m.dtype != bool and not np.issubdtype(m.dtype, np.integer):
        raise InputError(f"mask must be bool or integer (non-zero = garment), got dtype {m.dtype}")
    if not (isinstance(close_px, int) and close_px >= 0):
        raise InputError(f"close_px must be an int >= 0, got {close_px!r}")
    if not (isinstance(smooth_px, int | float) and 0 <= smooth_px <= 100):
        raise InputError(f"smooth_px must be a number in [0, 100], got {smooth_px!r}")
    if not (isinstance(min_area_frac, int | float) and 0 <= min_area_frac < 1):
        raise InputError(f"min_area_frac must be in [0, 1), got {min_area_frac!r}")
    u8 = (m != 0).astype(np.uint8)
    if not u8.any():
        raise SegmentationError("the mask is empty: no garment pixels")
    soft = _clean_u8(u8, close_px=close_px, smooth_sigma=float(smooth_px), fill=fill_holes)
    out = soft >= 0.5
    if not out.any():
        raise SegmentationError("the mask has no component left after cleaning")
    out = largest_component(out)
    frac = float(out.mean())
    if frac < min_area_frac:
        raise SegmentationError(
            f"the garment mask covers {100 * frac:.2f}% of the image, less than the "
            f"minimum {100 * min_area_frac:.2f}%"
        )
    return out


@dataclass(frozen=True)
class MaskQuality:
    """Simple shape statistics of a garment mask, to tell a plausible mask from a failure.

    Attributes
    ----------
    components: number of 8-connected components.
    area_frac: mask area / image area.
    sides_touched: image sides along which the mask covers more than 20% of the side.
    solidity: area of the largest component / area of its convex hull.
    """

    components: int
    area_frac: float
    sides_touched: int
    solidity: float

    #: Thresholds of :attr:`plausible` (a long-sleeve top with its arms down has a solidity
    #: of about 0.5-0.6; a blob of texture or a strip along the border fails one of them).
    MIN_AREA_FRAC = 0.03
    MAX_AREA_FRAC = 0.90
    MAX_SIDES = 2
    MIN_SOLIDITY = 0.45

    @property
    def plausible(self) -> bool:
        """One component, 3-90% of the image, heavily touching at most two sides, solid."""
        return (
            self.components == 1
            and self.MIN_AREA_FRAC <= self.area_frac <= self.MAX_AREA_FRAC
            and self.sides_touched <= self.MAX_SIDES
            and self.solidity >= self.MIN_SOLIDITY
        )


def assess_mask(mask: np.ndarray) -> MaskQuality:
    """Shape statistics of a garment mask (see :class:`MaskQuality`)."""
    m = np.asarray(mask)
    if m.ndim != 2 or m.size == 0:
        raise InputError(f"mask must be a non-empty 2-D array, got shape {m.shape}")
    u8 = (m != 0).astype(np.uint8)
    n, _ = cv2.connectedComponents(u8, connectivity=8)
    sides = sum(float(line.mean()) > 0.2 for line in (u8[0], u8[-1], u8[:, 0], u8[:, -1]))
    solidity = 0.0
    if u8.any():
        contours, _ = cv2.findContours(u8, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        c = max(contours, key=cv2.contourArea)
        hull = float(cv2.contourArea(cv2.convexHull(c)))
        solidity = float(cv2.contourArea(c)) / hull if hull > 0 else 0.0
    return MaskQuality(
        components=int(n - 1),
        area_frac=float(u8.mean()),
        sides_touched=int(sides),
        solidity=solidity,
    )


#: The smallest image side the skeleton pipeline takes [px]: below it the border statistics
#: the segmentation starts from have too few pixels to mean anything.
MIN_IMAGE_SIDE_PX = 16


def downscale_image(img: np.ndarray, max_side_px: int) -> tuple[np.ndarray, float]:
    """``img`` reduced so that its longest side is ``max_side_px`` (never enlarged), and
    the scale (reduced / original, the mean of the two axes' exact ratios): the grid the
    segmentation works on, for a second look at the same pixels."""
    if not (isinstance(max_side_px, int) and 32 <= max_side_px <= 1024):
        raise InputError(f"max_side_px must be an int in 32..1024, got {max_side_px!r}")
    h, w = img.shape[:2]
    s = max_side_px / max(h, w)
    if s >= 1.0:
        return img, 1.0
    size = (max(1, round(w * s)), max(1, round(h * s)))
    # Halving with bilinear interpolation averages exact 2x2 blocks and is several times
    # faster than INTER_AREA; the last step (a ratio below 2) is bilinear too.
    small = img
    while small.shape[1] >= 2 * size[0] and small.shape[0] >= 2 * size[1]:
        half = (small.shape[1] // 2, small.shape[0] // 2)
        small = cv2.resize(
            small[: 2 * half[1], : 2 * half[0]], half, interpolation=cv2.INTER_LINEAR
        )
    if (small.shape[1], small.shape[0]) != size:
        small = cv2.resize(small, size, interpolation=cv2.INTER_LINEAR)
    return small, 0.5 * (size[0] / w + size[1] / h)


# -- internals -----------------------------------------------------------------------------
def _check_image(image_rgb: np.ndarray) -> np.ndarray:
    img = np.asarray(image_rgb)
    if img.ndim != 3 or img.shape[2] != 3:
        raise InputError(f"expected an (H, W, 3) RGB image, got an array of shape {img.shape}")
    if img.dtype != np.uint8:
        raise InputError(f"expected a uint8 image (0-255), got dtype {img.dtype}")
    side = MIN_IMAGE_SIDE_PX
    if img.shape[0] < side or img.shape[1] < side:
        raise InputError(
            f"image of {img.shape[1]}x{img.shape[0]} px is too small (min {side}x{side})"
        )
    return img


def _kmeans(x: np.ndarray, k: int, iters: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic k-means: farthest-point initialisation from the median, then OpenCV's
    Lloyd iterations from those initial labels (no random restarts), both compiled
    (:mod:`skeleton.kmeans`).

    Returns centres ``(k', 3)`` (empty clusters dropped) and labels ``(n,)``."""
    seeds = median_farthest_seeds(x, k, min_sq_dist=4.0)
    labels = nearest_seed_labels(x, seeds)
    return lloyd_compact(x, labels, seeds, max_iter=iters, eps=0.1)


@functools.lru_cache(maxsize=32)
def _border_index(h: int, w: int, b: int) -> np.ndarray:
    """Flat indices of the ``b`` px wide frame of an ``(h, w)`` image (read-only: cached per
    image size, as every image of a size has the same frame)."""
    band = np.zeros((h, w), dtype=bool)
    band[:b] = band[-b:] = True
    band[:, :b] = band[:, -b:] = True
    idx = np.flatnonzero(band)
    idx.setflags(write=False)
    return idx


def _lab(small: np.ndarray, opts: SegmentationOptions) -> np.ndarray:
    """CIE Lab ``(h, w, 3)`` float32 with L scaled by ``lightness_weight``."""
    lab = np.asarray(
        cv2.cvtColor(np.multiply(small, np.float32(1 / 255), dtype=np.float32), cv2.COLOR_RGB2LAB),
        dtype=np.float32,
    )
    lab[..., 0] *= np.float32(opts.lightness_weight)
    return lab


def _features(lab: np.ndarray) -> np.ndarray:
    """Slightly blurred Lab: weave, grain and noise average out."""
    return np.asarray(cv2.GaussianBlur(lab, (0, 0), 1.0), dtype=np.float32)


def _refine_boundary(
    dist: np.ndarray, comp: np.ndarray, r: int, *, keep: np.ndarray | None = None
) -> np.ndarray:
    """Re-decide the pixels within ``r`` px of the mask's outline by the local distances.

    Why: the global decision (far enough from every background colour) puts the outline where
    a blend of garment and surface *starts* to differ from the surface, which dilates the mask
    by about a pixel of the working resolution and fills narrow gaps (between trouser legs,
    under the arms). Here each pixel near the outline goes to whichever its distance from the
    background model is nearer to: the mean distance of the sure garment pixels around it, or
    that of the sure background pixels around it (a local two-class decision, which puts the
    outline where the blend is half-half). Scalar distances instead of colours keep this to a
    few single-channel box filters.

    Parameters
    ----------
    dist: ``(h, w)`` float32 distance from the background model [Lab units].
    comp: ``(h, w)`` uint8 0/1 mask.
    r: band half-width [px].
    keep: optional ``(h, w)`` uint8 0/1 pixels that stay garment (textured ones: their
        local mean says nothing).
    """
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    inner = np.asarray(cv2.erode(comp, k, borderType=cv2.BORDER_REPLICATE), dtype=np.uint8)
    outer = np.asarray(cv2.erode(1 - comp, k, borderType=cv2.BORDER_REPLICATE), dtype=np.uint8)
    band = (inner | outer) == 0
    if not band.any():
        return comp
    n_in, n_out, s_in, q_in, s_out = _window_sums(inner, outer, dist, 4 * r + 3)
    out = comp.copy()
    no_keep = np.zeros((1, 1), np.uint8)
    _refine_tail(
        band, comp, dist, n_in, n_out, s_in, q_in, s_out,
        no_keep if keep is None else keep, keep is not None, out,
    )  # fmt: skip
    return out


def _window_sums(
    inner: np.ndarray, outer: np.ndarray, dist: np.ndarray, win_px: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per pixel, over a ``win_px`` square window: the counts of sure-garment (``inner``) and
    sure-surface (``outer``) pixels, the sum and the sum of squares of the garment pixels'
    distances, and the sum of the surface pixels' distances (float32 maps): the local
    two-class statistics of :func:`_refine_boundary` and :func:`_coverage`."""
    win = (win_px, win_px)
    # Counts straight from the uint8 masks (integer sums: the same values as float ones).
    n_in = cv2.boxFilter(inner, cv2.CV_32F, win, normalize=False)
    n_out = cv2.boxFilter(outer, cv2.CV_32F, win, normalize=False)
    s_in, q_in, s_out = (
        cv2.boxFilter(p, -1, win, normalize=False) for p in _window_products(inner, outer, dist)
    )
    return n_in, n_out, s_in, q_in, s_out


def _window_products(
    inner: np.ndarray, outer: np.ndarray, dist: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``dist * inner``, ``dist * inner * dist`` and ``dist * outer`` (float32, the products
    numpy forms with the masks as float32) in one compiled pass."""
    out = np.empty((3, *dist.shape), dtype=np.float32)
    _products(
        np.ascontiguousarray(inner, dtype=np.uint8),
        np.ascontiguousarray(outer, dtype=np.uint8),
        np.ascontiguousarray(dist, dtype=np.float32),
        out,
    )
    return out[0], out[1], out[2]


@numba.njit(cache=True, nogil=True)
def _products(inner: np.ndarray, outer: np.ndarray, dist: np.ndarray, out: np.ndarray) -> None:
    h, w = dist.shape
    for r in range(h):
        for c in range(w):
            d = dist[r, c]
            di = d * np.float32(inner[r, c])
            out[0, r, c] = di
            out[1, r, c] = di * d
            out[2, r, c] = d * np.float32(outer[r, c])


@numba.njit(cache=True, nogil=True)
def _refine_tail(
    band: np.ndarray,
    comp: np.ndarray,
    dist: np.ndarray,
    n_in: np.ndarray,
    n_out: np.ndarray,
    s_in: np.ndarray,
    q_in: np.ndarray,
    s_out: np.ndarray,
    keep: np.ndarray,
    has_keep: bool,
    out: np.ndarray,
) -> None:
    """The per-pixel decision of :func:`_refine_boundary` in one compiled pass (float32, the
    arithmetic numpy does on the dense maps): each band pixel with garment and surface around
    it goes to the nearer of their mean distances. Only where the garment is locally uniform
    compared to its contrast with the surface: on a striped or printed garment the local mean is no
    garment colour at all, and a stripe near the surface's colour would be cut out of the
    outline; ``keep`` pixels stay garment."""
    one = np.float32(1.0)
    k = np.float32(6.0)
    h, w = band.shape
    for r in range(h):
        for c in range(w):
            if not band[r, c] or not n_in[r, c] > 0 or not n_out[r, c] > 0:
                continue
            ni = n_in[r, c]
            g_mean = s_in[r, c] / ni
            g_var = q_in[r, c] / ni - g_mean * g_mean
            b_mean = s_out[r, c] / n_out[r, c]
            d = dist[r, c]
            to_garment = abs(d - g_mean) < abs(d - b_mean)
            contrast = g_mean - b_mean
            uniform = contrast * contrast > k * max(g_var, one)
            if not uniform and comp[r, c] > 0:
                to_garment = True
            if has_keep and keep[r, c] > 0:
                to_garment = True
            out[r, c] = 1 if to_garment else 0


@dataclass(frozen=True)
class _BackgroundModel:
    """The fitted background: lightness field, kept clusters' centres and inverse
    covariances (see :mod:`skeleton.colour_distance`)."""

    coef: np.ndarray
    limit: float
    centres: np.ndarray
    inv_cov: np.ndarray


def _background_distance(
    feat: np.ndarray, border_px: int, opts: SegmentationOptions
) -> tuple[_BackgroundModel, np.ndarray, np.ndarray]:
    """The background model, the Euclidean distance of every pixel to the nearest cluster
    centre [Lab units] and the field-corrected lightness, both ``(h, w)``.

    When a border cluster turns out to be the garment reaching into the border, the border
    samples on and next to it (blends, its shadow) are left out and the model is fitted again
    from the rest of the border. The distance maps are computed once, for the final model.
    ``border_px``: the width of the border frame the samples come from."""
    h, w = feat.shape[:2]
    border_idx = _border_index(h, w, border_px)
    # A regular subsample of the border is plenty for a handful of clusters.
    step = max(1, len(border_idx) // 320)
    sample = border_idx[::step]
    design = _border_design(h, w, border_px, step)
    model, garment = _distance_pass(feat, sample, design, opts)
    if garment.any():
        r = max(2, round(0.03 * max(h, w)))
        hit = np.zeros((h, w), np.uint8)
        hit.ravel()[sample[garment]] = 1
        near = cv2.dilate(hit, np.ones((2 * r + 1, 2 * r + 1), np.uint8)).ravel()
        free = near[sample] == 0
        rest = sample[free]
        if len(rest) >= 0.3 * len(sample):
            model, _ = _distance_pass(feat, rest, design[free], opts)
    d_abs, light = nearest_centre_distances(feat, model.coef, model.limit, model.centres)
    return model, d_abs, light


@functools.lru_cache(maxsize=32)
def _border_design(h: int, w: int, border_px: int, step: int) -> np.ndarray:
    """The lightness field's design rows of the border samples
    ``_border_index(h, w, border_px)[::step]`` (read-only: cached per image size, as the
    design is the same for every image of a size)."""
    border_idx = _border_index(h, w, border_px)
    design = lightness_field_design(*normalised_coords(border_idx[::step], h, w))
    design.setflags(write=False)
    return design


def _distance_pass(
    feat: np.ndarray, sample: np.ndarray, design: np.ndarray, opts: SegmentationOptions
) -> tuple[_BackgroundModel, np.ndarray]:
    """One fit of the background model to the border samples ``sample`` (flat indices;
    ``design``: their rows of the lightness field's design, :func:`lightness_field_design`).

    Returns the model (its kept clusters) and which samples belong to clusters rejected as
    the garment (``(m,)`` bool)."""
    x = feat.reshape(-1, 3)
    xb = x[sample]
    centres, labels = _kmeans(xb, opts.n_clusters)
    k = len(centres)
    # Lightness field: residual L of border pixels vs. their cluster, fitted by a quadratic in
    # normalised image coordinates, then removed from every pixel (light gradients, vignette).
    res_l = xb[:, 0] - centres[labels, 0]
    _ok, coef_col = cv2.solve(design, res_l.astype(np.float32).reshape(-1, 1), flags=cv2.DECOMP_SVD)
    coef = np.asarray(coef_col, dtype=np.float32).ravel()
    limit = 15.0 * opts.lightness_weight
    field = np.clip(design @ coef, -limit, limit)
    # Distances in units of each cluster's own spread, along its own axes (Mahalanobis): a
    # patterned surface blends its colours into elongated clusters (the mixes of a tartan's
    # two colours lie on a line in Lab), which a round spread would inflate to a ball that
    # swallows garment colours off that line. The spread has a floor of 1.5 Lab units in
    # colour and 3 in (weighted) lightness: a lamp's bright spot or a fold's shading changes
    # the surface's lightness more than a uniformly lit border shows.
    inv_cov = cluster_inverse_covariances(xb, labels, k, field, _COV_FLOOR)
    centre_counts, centre_n = _centre_counts(feat, coef, limit, centres, inv_cov, opts)
    keep, garment_like = _background_clusters(centre_counts, centre_n, labels, k)
    model = _BackgroundModel(coef, limit, centres[keep], inv_cov[keep])
    return model, garment_like[labels]


def _centre_counts(
    feat: np.ndarray,
    coef: np.ndarray,
    limit: float,
    centres: np.ndarray,
    inv_cov: np.ndarray,
    opts: SegmentationOptions,
) -> tuple[np.ndarray, int]:
    """Per cluster, how many pixels of every second row and column of the image's centre
    half have it as their nearest cluster within ``spread_factor`` (Mahalanobis), and the
    number of pixels of that grid: the statistics :func:`_background_clusters` needs."""
    h, w = feat.shape[:2]
    rows = range(h // 4, h - h // 4, 2)
    cols = range(w // 4, w - w // 4, 2)
    sq = opts.spread_factor**2
    counts = grid_nearest_counts(feat, coef, limit, centres, inv_cov, rows, cols, sq)
    return counts, len(rows) * len(cols)


def _background_clusters(
    centre_counts: np.ndarray, centre_n: int, labels: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """Which border clusters are background: not the garment reaching into the border.

    A background colour covers at least as much of the border as of the image's centre (the
    garment lies in the middle). A colour that fills the centre far more than the border is the
    garment touching the image edge; it is dropped (the cluster covering most of the border is
    always kept). So is a colour on less than :data:`MIN_BORDER_SHARE` of the border.

    ``centre_counts``, ``centre_n``: the image centre's pixels near each cluster and their
    number (:func:`_centre_counts`). Returns the clusters to keep and the garment-like ones,
    ``(k,)`` bool each."""
    if k == 1:
        return np.ones(1, dtype=bool), np.zeros(1, dtype=bool)
    keep, garment, border_share, centre_share = _cluster_roles(
        np.ascontiguousarray(labels, dtype=np.int64), centre_counts, centre_n, k
    )
    if _log.isEnabledFor(logging.DEBUG) and not keep.all():
        _log.debug(
            "dropped border clusters %s (border share %s, centre share %s)",
            np.flatnonzero(~keep).tolist(),
            np.round(border_share, 3).tolist(),
            np.round(centre_share, 3).tolist(),
        )
    return keep, garment


@numba.njit(cache=True, nogil=True)
def _cluster_roles(
    labels: np.ndarray, centre_counts: np.ndarray, centre_n: int, k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The shares and decisions of :func:`_background_clusters` (float64 shares), compiled:
    a dozen tiny array operations otherwise. Returns the clusters to keep, the garment-like
    ones not kept, and the border and centre shares."""
    border_share = np.zeros(k, dtype=np.float64)
    for i in range(labels.shape[0]):
        border_share[labels[i]] += 1.0
    centre_share = np.empty(k, dtype=np.float64)
    best = 0
    for q in range(k):
        border_share[q] = border_share[q] / labels.shape[0]
        centre_share[q] = centre_counts[q] / centre_n
        if border_share[q] > border_share[best]:
            best = q
    keep = np.empty(k, dtype=np.bool_)
    garment = np.empty(k, dtype=np.bool_)
    for q in range(k):
        # A colour filling the centre far more than the border is the garment; colours on a
        # sliver of the border are no reliable background either (blends at the garment's
        # edge where it meets the image border, clutter, knots in the wood).
        like = (
            centre_share[q] > 0.04
            and centre_share[q] > 2.0 * border_share[q]
            and border_share[q] < 0.35
        )
        keep[q] = q == best or (not like and border_share[q] >= MIN_BORDER_SHARE)
        garment[q] = like and not keep[q]
    return keep, garment, border_share, centre_share


def _texture_foreground(
    lab: np.ndarray, border_idx: np.ndarray, opts: SegmentationOptions
) -> np.ndarray:
    """Pixels whose local lightness texture exceeds the background's (uint8 0/1).

    Why: a printed or patterned garment on a surface of similar mean colour (a white shirt
    with a black print on a white table) differs from it by its texture, not its colour.
    The background's texture level is a high percentile over the border; the result is eroded
    by the window's radius, because the window straddling the garment's edge is textured on
    the background side too."""
    r = _TEXTURE_RADIUS
    std = lightness_std(lab, 1.0 / max(opts.lightness_weight, 1e-3), r)
    t = max(
        opts.texture_floor,
        opts.texture_factor * nearest_rank(std.ravel()[border_idx[::2]], 0.95),
    )
    tex = (std > t).astype(np.uint8)
    return cv2.erode(tex, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 3, 2 * r + 3)))


def _open_texture_only(tex: np.ndarray, fg: np.ndarray) -> np.ndarray:
    """The texture cue's pixels that are not thin strips outside the colour foreground.

    Why: a pixel's texture is measured over a window, so a narrow strip of plain surface
    between two textured garment parts (the gap between trouser legs, under an arm) reads as
    textured: every window over it straddles both sides. The erosion in
    :func:`_texture_foreground` cannot peel it, because the strip is inside the textured
    area. A printed garment on a surface of its own colour, the case the cue is for, is a
    broad region; so texture-only pixels (not foreground by colour) are opened with a disc a
    little wider than the texture window, which removes strips up to that width and keeps
    broad regions."""
    only = tex & (1 - fg)
    if not only.any():
        return tex
    opened = cv2.morphologyEx(only, cv2.MORPH_OPEN, _TEXTURE_OPEN)
    return (tex & fg) | opened


def _clean_u8(u8: np.ndarray, *, close_px: int, smooth_sigma: float, fill: bool) -> np.ndarray:
    """Close, pick one component, fill holes, smooth. Returns a float32 soft mask (0..1)."""
    soft = _clean_piece(u8, close_px=close_px, fill=fill).astype(np.float32)
    if smooth_sigma > 0:
        soft = np.asarray(cv2.GaussianBlur(soft, (0, 0), smooth_sigma), dtype=np.float32)
    return soft


def _clean_piece(u8: np.ndarray, *, close_px: int, fill: bool) -> np.ndarray:
    """:func:`_clean_u8` without the smoothing, as uint8 0/1 (its soft mask is this mask)."""
    if close_px > 0:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * close_px + 1, 2 * close_px + 1))
        # Pad so that closing does not glue the garment to the image border.
        p = close_px + 1
        padded = cv2.copyMakeBorder(u8, p, p, p, p, cv2.BORDER_CONSTANT, value=0)
        u8 = cv2.morphologyEx(padded, cv2.MORPH_CLOSE, k)[p:-p, p:-p]
    # The component most like a garment: large and central, not a strip along the border.
    comp, _ = pick_component(u8)
    return fill_holes(comp) if fill else comp


def _segment_soft(
    img: np.ndarray,
    max_side_px: int,
    min_area_frac: float,
    max_area_frac: float,
    options: SegmentationOptions | None,
) -> tuple[np.ndarray, float, _Aux]:
    opts = options or _DEFAULT_OPTIONS
    if not (0.0 <= min_area_frac < max_area_frac <= 1.0):
        raise InputError(
            "need 0 <= min_area_frac < max_area_frac <= 1, got "
            f"{min_area_frac!r} and {max_area_frac!r}"
        )
    small, scale = downscale_image(img, max_side_px)
    h, w = small.shape[:2]
    lab = _lab(small, opts)
    feat = _features(lab)
    border_px = max(2, round(opts.border_frac * min(h, w)))
    border_idx = _border_index(h, w, border_px)
    model, d_abs, light = _background_distance(feat, border_px, opts)
    fg = _threshold(feat, light, model, d_abs, opts)
    tex = None
    if opts.texture_factor > 0:
        tex = _open_texture_only(_texture_foreground(lab, border_idx, opts), fg)
        fg |= tex
    close_px = max(1, round(opts.close_frac * max(h, w)))
    smooth = opts.smooth_frac * max(h, w)
    comp = _clean_piece(fg, close_px=close_px, fill=True)
    fg_px = int(np.count_nonzero(fg))
    if fg_px and np.count_nonzero(comp & fg) < 0.5 * fg_px:
        # Fragmented: most foreground lies outside the kept piece, as on a garment printed
        # with dark motifs on a ground close to the surface's colour. Bridge at a larger
        # scale and pick again.
        wide = max(close_px + 1, round(_WIDE_CLOSE_FRAC * max(h, w)))
        comp = _clean_piece(fg, close_px=wide, fill=True)
        min_px = 4 * _REOPEN_MIN_PX
    else:
        min_px = _REOPEN_MIN_PX
    # The rest works on the kept piece's box (plus the refinement's and smoothing's reach):
    # the garment covers a fraction of the image, and every step below is local.
    x, y, bw, bh = cv2.boundingRect(comp)
    m = _CROP_MARGIN_PX
    box = (slice(max(0, y - m), min(h, y + bh + m)), slice(max(0, x - m), min(w, x + bw + m)))
    comp, fg_box = np.ascontiguousarray(comp[box]), np.ascontiguousarray(fg[box])
    d_box = np.ascontiguousarray(d_abs[box])
    tex_box = None if tex is None else np.ascontiguousarray(tex[box])
    comp = _reopen_gaps(comp, fg_box, min_px=min_px)
    if opts.refine_px > 0 and comp.any():
        comp = _refine_boundary(d_box, comp, opts.refine_px, keep=tex_box)
    soft_box = _clean_u8(comp, close_px=0, smooth_sigma=smooth, fill=True)
    if smooth > 0:
        sm = (soft_box >= 0.5).view(np.uint8)
        reopened = _reopen_gaps(sm, comp, min_px=_REOPEN_MIN_PX)
        soft_box[(reopened == 0) & (sm > 0)] = 0.0
    soft = np.zeros((h, w), np.float32)
    soft[box] = soft_box
    # Only the box can hold garment pixels (a count, the same value as the mean of the mask).
    frac = np.count_nonzero(soft_box >= 0.5) / soft.size
    if frac < min_area_frac:
        fg_frac = float(fg.mean())
        raise SegmentationError(
            f"no garment found: the largest region that differs from the background covers "
            f"{100 * frac:.2f}% of the image (minimum {100 * min_area_frac:.1f}%; "
            f"{100 * fg_frac:.2f}% of the pixels differ at all). Is the garment in view and "
            "does its colour differ from the surface?"
        )
    if frac > max_area_frac:
        raise SegmentationError(
            f"no garment found: the foreground covers {100 * frac:.1f}% of the image "
            f"(maximum {100 * max_area_frac:.0f}%); the garment must lie inside the image "
            "with some surface visible around it"
        )
    return soft, scale, (box, d_box, tex_box)


def _coverage(mask: np.ndarray, dist: np.ndarray, tex: np.ndarray | None) -> np.ndarray:
    """Coverage (uint8) of each pixel near the outline of ``mask`` from its distance ``dist``.

    A blend of garment and surface lies, in distance from the background model, about
    ``alpha`` of the way from the surface's distance to the garment's (the blur and the
    downscaling are linear; the distance is close to linear along one mixing line). The
    garment's level is the mean over the eroded mask in a window around the pixel, the
    surface's the mean outside the dilated mask (or the image's background level). Only where
    the garment is locally uniform compared to its contrast (as in :func:`_refine_boundary`);
    textured pixels keep 255. Pixels of ``mask`` stay >= 128, others < 128."""
    r = 5
    inner, outer, cov = _cross_rings(np.ascontiguousarray(mask, dtype=np.uint8))
    n_in, n_out, s_in, q_in, s_out = _window_sums(inner, outer, dist, 2 * r + 1)
    bg_level = nearest_rank(dist, 0.5, outer)  # the median outside the mask
    if math.isnan(bg_level):  # no pixel outside
        bg_level = 0.0
    no_tex = np.zeros((1, 1), np.uint8)
    _coverage_tail(
        mask, outer, dist, n_in, n_out, s_in, q_in, s_out, np.float32(bg_level),
        no_tex if tex is None else tex, tex is not None, cov,
    )  # fmt: skip
    return cov


@numba.njit(cache=True, nogil=True)
def _cross_rings(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a uint8 0/1 mask: its erosion and the complement of its dilation by the 3x3 cross
    (OpenCV's ``BORDER_REPLICATE``: a missing neighbour is the edge pixel itself), and the mask
    times 255, in one pass."""
    h, w = mask.shape
    inner = np.empty((h, w), dtype=np.uint8)
    outer = np.empty((h, w), dtype=np.uint8)
    cov = np.empty((h, w), dtype=np.uint8)
    for r in range(h):
        up = max(r - 1, 0)
        down = min(r + 1, h - 1)
        for c in range(w):
            left = max(c - 1, 0)
            right = min(c + 1, w - 1)
            v = mask[r, c]
            a, b, d, e = mask[up, c], mask[down, c], mask[r, left], mask[r, right]
            inner[r, c] = v & a & b & d & e
            outer[r, c] = 1 - (v | a | b | d | e)
            cov[r, c] = 255 if v else 0
    return inner, outer, cov


@numba.njit(cache=True, nogil=True)
def _coverage_tail(
    mask: np.ndarray,
    outer: np.ndarray,
    dist: np.ndarray,
    n_in: np.ndarray,
    n_out: np.ndarray,
    s_in: np.ndarray,
    q_in: np.ndarray,
    s_out: np.ndarray,
    bg_level: np.float32,
    tex: np.ndarray,
    has_tex: bool,
    cov: np.ndarray,
) -> None:
    """The per-pixel part of :func:`_coverage` in one compiled pass, with the float32
    arithmetic numpy does on the dense maps (garment level ``g``, its variance, surface level
    ``b``, the uniformity test and the blend fraction), written into ``cov`` where it holds:
    on every garment pixel (the filled top of a gap lies deep inside the mask, its distance
    well below the garment's) and the ring just outside the outline."""
    one = np.float32(1.0)
    k = np.float32(_UNIFORM_K)
    lo_in, hi = np.float32(_MIN_IN_MASK), np.float32(255.0)
    hi_out = np.float32(127.0)
    eps = np.float32(1e-3)
    h, w = mask.shape
    for r in range(h):
        for c in range(w):
            inside = mask[r, c] > 0
            if not (inside or outer[r, c] == 0) or not n_in[r, c] > 0:
                continue
            if has_tex and tex[r, c] != 0:
                continue
            ni = max(n_in[r, c], one)
            g = s_in[r, c] / ni
            g_var = max(q_in[r, c] / ni - g * g, one)
            b = s_out[r, c] / max(n_out[r, c], one) if n_out[r, c] > 0 else bg_level
            contrast = g - b
            if not contrast * contrast > k * g_var:
                continue
            a255 = (dist[r, c] - b) * (hi / max(contrast, eps))
            lo = lo_in if inside else np.float32(0.0)
            cov[r, c] = np.uint8(min(max(a255, lo), hi if inside else hi_out))


def _reopen_gaps(comp: np.ndarray, raw: np.ndarray, *, min_px: int) -> np.ndarray:
    """Undo the filling of gaps that reach the outside: ``comp`` (uint8 0/1) minus the regions
    it added to ``raw`` (closing, hole filling, smoothing) that are surface connected to the
    image border in ``raw`` and at least ``min_px`` pixels large.

    Why: a closing (or the outline smoothing) bridges the mouth of a narrow gap, between two
    trouser legs whose hems nearly touch or under an arm, and the hole filling then fills the
    whole gap, though it is surface reaching the outside. Small added regions (a notch of a
    ragged outline, the one-pixel gaps the closing is for) stay filled; holes that ``raw``
    encloses (a print's gaps inside the garment) are not connected to the border and stay
    filled too."""
    out, dropped = drop_open_gaps(comp, raw, min_px)
    if not dropped:
        return comp
    # Removing a gap may cut a sliver off: keep the main piece.
    return largest_component(out).view(np.uint8)


def _threshold(
    feat: np.ndarray,
    light: np.ndarray,
    model: _BackgroundModel,
    d_abs: np.ndarray,
    opts: SegmentationOptions,
) -> np.ndarray:
    """Foreground by hysteresis: regions beyond the floor ``min_delta_lab`` (and beyond
    ``spread_factor`` in every cluster's own spread) that contain pixels beyond a higher,
    Otsu-derived threshold.

    Why: when garment and surface are far apart in colour, Otsu's threshold on the distance
    (half of it) keeps texture speckles out; a garment with one part close to the surface (the
    white half of a black-and-white shirt on a beige table) is still kept whole, because that
    part is connected to the strongly different one. The Mahalanobis distances are evaluated
    only beyond the floor (:func:`skeleton.colour_distance.far_from_every_cluster`)."""
    t_otsu = otsu_doubled(d_abs) / 2.0
    t_high = max(opts.min_delta_lab, min(t_otsu * 0.5, 3.0 * opts.min_delta_lab))
    t_low = max(opts.min_delta_lab, 0.6 * t_high)
    weak = far_from_every_cluster(
        feat, light, model.centres, model.inv_cov, d_abs, t_low, opts.spread_factor
    )
    # Speckles (isolated texture pixels) go (an opening) before closing can glue them to the
    # garment; compiled (:mod:`skeleton.hysteresis`).
    return open_and_seed(weak, d_abs, t_high if t_high > t_low else None)
