"""Thinning a garment mask to a one-pixel-wide skeleton with Lee's algorithm.

The paper thins the binarized image with Lee, Kashyap and Chu's algorithm (1994).
scikit-image's implementation (``skeletonize(method="lee")``) is the reference
(:func:`thin_lee_reference`); :func:`thin_lee` runs a compiled 2-D port of it
(:mod:`skeleton.lee`, identical output, tests compare them) and mostly makes it fast by giving
it less work:

* the mask is first reduced to a small working resolution (:func:`downscale_mask`, longest side
  ``max_side_px``, 112 px by default). A garment's skeleton is a coarse structure (sleeves,
  legs, trunk); thinning a 640x480 mask spends >100 ms peeling hundreds of layers of pixels that
  carry no structural information. At 112 px the same skeleton comes out in ~1.5-2 ms and its
  pixels map back to full resolution with an error of ``0.5 / scale`` px;
* Lee runs only on the tight bounding box of the mask (:func:`thin_lee`); the result is
  identical to thinning the whole array because Lee only ever looks at 3x3 neighbourhoods and
  both implementations pad their input with one pixel of background themselves, so no margin
  of our own is needed (tests compare both against the plain call).

Spur pruning, which depends on the garment's size, happens on the graph
(:func:`skeleton.pixel_graph.prune_spurs`), where branch lengths are known.
"""

from __future__ import annotations

import cv2
import numpy as np

from skeleton.errors import InputError
from skeleton.lee import thin_lee_compiled

# No margin: Lee pads with background itself (see the module docstring).
_CROP_MARGIN_PX = 0


def thin_lee_reference(mask: np.ndarray) -> np.ndarray:
    """scikit-image's Lee thinning of the whole mask: the reference :func:`thin_lee` equals."""
    # Imported here: scikit-image (with scipy.ndimage) costs ~0.3 s of start-up, and only the
    # tests and benchmarks compare against the reference.
    from skimage.morphology import skeletonize

    if mask.ndim != 2:
        raise InputError(f"thin_lee_reference needs a 2-D mask, got shape {mask.shape}")
    return np.asarray(skeletonize(mask > 0, method="lee") > 0)


def thin_lee(mask: np.ndarray) -> np.ndarray:
    """Lee's thinning of a binary mask, computed on the mask's bounding box only.

    Parameters
    ----------
    mask : (H, W) array
        Non-zero = garment.

    Returns
    -------
    (H, W) bool array
        The skeleton, equal to ``skimage.morphology.skeletonize(mask > 0, method="lee")``.
    """
    if mask.ndim != 2:
        raise InputError(f"thin_lee needs a 2-D mask, got shape {mask.shape}")
    binary = mask > 0
    out = np.zeros(binary.shape, dtype=bool)
    rows = np.flatnonzero(binary.any(axis=1))
    if rows.size == 0:
        return out
    cols = np.flatnonzero(binary.any(axis=0))
    h, w = binary.shape
    r0, r1 = max(rows[0] - _CROP_MARGIN_PX, 0), min(rows[-1] + _CROP_MARGIN_PX + 1, h)
    c0, c1 = max(cols[0] - _CROP_MARGIN_PX, 0), min(cols[-1] + _CROP_MARGIN_PX + 1, w)
    out[r0:r1, c0:c1] = thin_lee_compiled(binary[r0:r1, c0:c1])
    return out


def downscale_mask(mask: np.ndarray, *, max_side_px: int) -> tuple[np.ndarray, float]:
    """Reduce a mask so that its longest image side is at most ``max_side_px``.

    Area averaging followed by a 0.5 threshold keeps thin parts (a sleeve 6 px wide at full
    resolution stays connected) better than nearest-neighbour sampling.

    Returns
    -------
    mask_lowres : (h, w) bool array
    scale : float
        ``lowres / fullres`` (<= 1). A low-resolution pixel centre ``x_low`` maps to
        ``(x_low + 0.5) / scale - 0.5`` at full resolution (:func:`lowres_to_fullres`).
    """
    coverage, scale = downscale_coverage(mask, max_side_px=max_side_px)
    return coverage >= 128, scale


def downscale_coverage(mask: np.ndarray, *, max_side_px: int) -> tuple[np.ndarray, float]:
    """Like :func:`downscale_mask` but returns the garment coverage of each pixel (uint8, 255 =
    fully covered). Thresholding at 128 gives the working mask; at 230 a *strict* mask in which
    narrow gaps (between two legs lying close) stay open."""
    if max_side_px < 8:
        raise InputError(f"max_side_px must be >= 8, got {max_side_px}")
    h, w = mask.shape[:2]
    scale = min(1.0, max_side_px / max(h, w))
    u8 = _as_u8(mask) * np.uint8(255)
    if scale >= 1.0:
        return u8, 1.0
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    small = cv2.resize(u8, size, interpolation=cv2.INTER_AREA)
    # The exact scale per axis differs by rounding; use the mean (error << 1 px at full res).
    scale = 0.5 * (size[0] / w + size[1] / h)
    return small, scale


def lowres_to_fullres(
    xy_lowres: np.ndarray, scale: float, offset_xy: tuple[float, float] = (0.0, 0.0)
) -> np.ndarray:
    """Map (..., 2) pixel coordinates (x, y) [px] from the working resolution to full resolution.

    ``offset_xy`` is the full-resolution position of the working crop's top-left pixel corner
    (see :func:`crop_and_downscale`).
    """
    return (np.asarray(xy_lowres, dtype=float) + 0.5) / scale - 0.5 + np.asarray(offset_xy)


def crop_and_downscale(
    mask: np.ndarray, *, max_side_px: int, margin_px: int = 2
) -> tuple[np.ndarray, float, tuple[int, int]]:
    """Crop a mask to the garment's bounding box, then reduce it to ``max_side_px``.

    The working resolution then follows the garment's size rather than the image's: a garment
    filling a third of the frame keeps three times more pixels across a sleeve for the same
    thinning cost.

    Returns
    -------
    coverage_lowres : (h, w) uint8 array
        Garment coverage per pixel (see :func:`downscale_coverage`).
    scale : float
        ``lowres / fullres``.
    offset_xy : (int, int)
        Full-resolution ``(x, y)`` of the crop's top-left corner.
    """
    binary = _as_u8(mask)
    box = _garment_box(binary, max_side_px=max_side_px, margin_px=margin_px)
    if box is None:
        return np.zeros((1, 1), dtype=np.uint8), 1.0, (0, 0)
    r0, r1, c0, c1 = box
    small, scale = downscale_coverage(binary[r0:r1, c0:c1], max_side_px=max_side_px)
    return small, scale, (int(c0), int(r0))


def crop_and_downscale_coverage(
    coverage: np.ndarray, *, max_side_px: int, margin_px: int = 2
) -> tuple[np.ndarray, float, tuple[int, int]]:
    """:func:`crop_and_downscale` of a coverage image (uint8, 255 = garment) instead of a mask:
    the box is that of the pixels >= 128 and partial coverage is averaged, not re-binarised."""
    cov = np.asarray(coverage, dtype=np.uint8)
    box = _garment_box((cov >= 128).view(np.uint8), max_side_px=max_side_px, margin_px=margin_px)
    if box is None:
        return np.zeros((1, 1), dtype=np.uint8), 1.0, (0, 0)
    r0, r1, c0, c1 = box
    crop = cov[r0:r1, c0:c1]
    ch, cw = crop.shape
    scale = min(1.0, max_side_px / max(ch, cw))
    if scale >= 1.0:
        return np.ascontiguousarray(crop), 1.0, (int(c0), int(r0))
    size = (max(1, round(cw * scale)), max(1, round(ch * scale)))
    small = cv2.resize(crop, size, interpolation=cv2.INTER_AREA)
    scale = 0.5 * (size[0] / cw + size[1] / ch)
    return small, scale, (int(c0), int(r0))


def _garment_box(
    u8: np.ndarray, *, max_side_px: int, margin_px: int
) -> tuple[int, int, int, int] | None:
    """Rows ``r0:r1`` and columns ``c0:c1`` of the box of the non-zero pixels of ``u8``, with a
    margin of ``margin_px`` working pixels (at full resolution, that many times the reduction),
    clipped to the image; ``None`` when there are none."""
    x, y, bw, bh = cv2.boundingRect(u8)
    if bw == 0 or bh == 0:
        return None
    h, w = u8.shape
    margin_full = int(np.ceil(margin_px * max(1.0, max(bw, bh) / max_side_px)))
    return (
        max(y - margin_full, 0),
        min(y + bh + margin_full, h),
        max(x - margin_full, 0),
        min(x + bw + margin_full, w),
    )


def _as_u8(mask: np.ndarray) -> np.ndarray:
    """A 0/1 uint8 view (bool input, no copy) or copy of a mask (non-zero = garment)."""
    if mask.dtype == np.bool_:
        return np.ascontiguousarray(mask).view(np.uint8)
    return (mask > 0).astype(np.uint8)
