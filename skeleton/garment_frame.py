"""The garment frame: where a garment lies in the image and which way is up.

Why: the part rules (:mod:`skeleton.canonical`) and the class rule
(:mod:`skeleton.class_inference`) speak of "left", "up" and "the axis" of the garment, whatever
its position, size and rotation in the image. The frame makes those words coordinates.

:func:`estimate_frame`
    Origin = mask centroid; size = sqrt(mask area). The up axis is the principal axis of the
    mask (second moments) that is nearer to image vertical: every garment we handle is
    mirror-symmetric, and the symmetry axis of a symmetric shape is always one of its principal
    axes, whatever the elongation. Of the two principal axes it is the one the outline is more
    nearly mirror-symmetric about (a garment turned 90 deg lies with its up axis horizontal),
    with a prior for image vertical (:data:`_TURN_PRIOR_FRAC`). When the two second moments
    are nearly equal (shorts and skirts can be as wide as tall) the principal axes are
    arbitrary, so the axis is the
    one of best mirror symmetry of the outline among all directions (5 deg steps, then
    1 deg; with the same prior). The sign is the one pointing to
    image -y; :func:`skeleton.frame_orientation.orient_frame` then settles it from a class
    cue (which end is the neck or the waist), so any rotation is read.

Garment coordinates: ``u`` right, ``v`` up, unit = size (:meth:`Frame2D.uv`). Left/right are the
viewer's left/right in the garment frame (``u < 0`` is left). The axis helpers
(:func:`axis_point`, :func:`axis_runs`, :func:`row_widths`) read the mask along and across the
up axis.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from skeleton.errors import SegmentationError
from skeleton.garment_measures import (
    crossing_widths,
    mask_moments,
    mirrored_mean_distance,
    pixel_coords,
    runs_along,
)

_ANISOTROPY_FOR_SYMMETRY = 0.15
#: Half the range of axes searched around image vertical when the moments say nothing: all.
_SYMMETRY_SEARCH_DEG = 90.0
#: Laundry is mostly laid out upright: an axis turned 90 deg from image vertical must be
#: (1 + this) times more mirror-symmetric than it to be taken (less for smaller turns).
#: Measured: on the 71 (mostly upright) photos the other principal axis is at most 1.44 times
#: more symmetric than the vertical one (ragged masks of lost segmentations), on generated
#: garments turned by more than 50 deg their own axis 2-15 times (a few lost masks 1-1.4).
_TURN_PRIOR_FRAC = 1.0


@dataclass(frozen=True)
class Frame2D:
    """The garment frame in working-resolution pixels (see :class:`skeleton.graph.GarmentFrame`)."""

    origin: np.ndarray  # (2,) [px]
    up: np.ndarray  # (2,) unit image direction of garment +v
    size: float  # [px]

    @property
    def right(self) -> np.ndarray:
        return np.array([-self.up[1], self.up[0]])

    @property
    def angle_rad(self) -> float:
        return math.atan2(-float(self.up[0]), -float(self.up[1]))

    @functools.cached_property
    def _to_uv(self) -> np.ndarray:
        """The (2, 2) matrix of :meth:`uv` (columns: right, up, per size), built once: the
        pipeline maps points into one frame dozens of times."""
        ux, uy = float(self.up[0]), float(self.up[1])
        rot: np.ndarray = np.array([[-uy, ux], [ux, uy]]) / self.size
        return rot

    def uv(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) image points [px] -> garment coordinates (u right, v up) [size units]."""
        result: np.ndarray = (np.asarray(xy, dtype=float) - self.origin) @ self._to_uv
        return result

    def flipped(self) -> Frame2D:
        return Frame2D(self.origin, -self.up, self.size)


def mask_points(mask: np.ndarray) -> np.ndarray:
    """(N, 2) float ``(x, y)`` [px] of the mask's pixels (computed once per mask by callers
    that ask several questions of the same mask: pass it as ``pts=``)."""
    m = np.ascontiguousarray(mask)
    return np.asarray(pixel_coords(m.view(np.uint8) if m.dtype == np.bool_ else m))


def boundary_points(mask: np.ndarray) -> np.ndarray:
    """(N, 2) float ``(x, y)`` [px] of the pixels on the outer outline of every blob.

    The extremes of a region within any band (its width, its lowest point) lie on its
    outline, so the shape measurements of :func:`shape_features` need only these ~4 sqrt(A)
    points instead of all A pixels.
    """
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.zeros((0, 2))
    if len(contours) == 1:
        return np.asarray(contours[0][:, 0, :], dtype=float)
    return np.vstack([c[:, 0, :] for c in contours]).astype(float)


def _outline_points(mask: np.ndarray) -> np.ndarray:
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise SegmentationError("the mask is empty")
    c = max(contours, key=cv2.contourArea)
    return c[:, 0, :].astype(float)


def _symmetry_costs(
    pts: np.ndarray, dist: np.ndarray, origin: np.ndarray, axes: np.ndarray
) -> np.ndarray:
    """Mean distance [px] of the outline mirrored about each line (origin, axes[k]) to the
    outline: (K,) for (K, 2) unit axes and the float32 distance image ``dist``
    (``cv2.distanceTransform``), all candidates in one compiled pass."""
    d = pts - origin  # (N, 2)
    along = d @ axes.T  # (N, K), numpy's product (the kernel takes it as it is)
    return np.asarray(
        mirrored_mean_distance(
            np.ascontiguousarray(d),
            np.ascontiguousarray(along),
            np.ascontiguousarray(origin, dtype=np.float64),
            np.ascontiguousarray(axes, dtype=np.float64),
            dist,
        )
    )


def estimate_frame(mask: np.ndarray) -> Frame2D:
    """Class-agnostic garment frame of a (working-resolution) mask, up = towards image -y."""
    m = mask.astype(np.uint8)
    area, m10, m01, mu20, mu11, mu02 = mask_moments(m)
    if area < 1:
        raise SegmentationError("the mask is empty")
    origin = np.array([m10 / area, m01 / area])
    theta = 0.5 * math.atan2(2.0 * mu11, mu20 - mu02)
    e1 = np.array([math.cos(theta), math.sin(theta)])
    e2 = np.array([-math.sin(theta), math.cos(theta)])
    lam = np.sqrt((mu20 - mu02) ** 2 + 4 * mu11**2)
    anisotropy = lam / max(mu20 + mu02, 1e-9)
    pts, dist = _symmetry_field(m)
    if anisotropy < _ANISOTROPY_FOR_SYMMETRY:
        # Nearly equal second moments: the principal axes say nothing (a square-ish pair of
        # shorts, a skirt), so search every axis, coarse then fine, from image vertical.
        axis = _most_symmetric_axis(pts, dist, origin)
    else:
        # The symmetry axis is one of the two principal axes: the one the outline is more
        # nearly mirror-symmetric about (a garment turned 90 deg has its up axis horizontal).
        axes = np.stack([e1, e2])
        turn = np.degrees(np.arccos(np.clip(np.abs(axes[:, 1]), 0.0, 1.0))) / 90.0
        costs = _symmetry_costs(pts, dist, origin, axes) * (1.0 + _TURN_PRIOR_FRAC * turn)
        axis = axes[int(np.argmin(costs))]
    if axis[1] > 0:
        axis = -axis
    return Frame2D(origin=origin, up=axis / np.linalg.norm(axis), size=math.sqrt(area))


def _symmetry_field(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The outline's points (at most ~240) and the distance image to them, the two inputs
    of :func:`_symmetry_costs`."""
    pts = _outline_points(m)
    if len(pts) > 240:
        pts = pts[:: len(pts) // 240 + 1]
    edge = np.full(m.shape, 255, dtype=np.uint8)
    edge[np.rint(pts[:, 1]).astype(int), np.rint(pts[:, 0]).astype(int)] = 0
    return pts, cv2.distanceTransform(edge, cv2.DIST_L2, 3)


def _most_symmetric_axis(pts: np.ndarray, dist: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """The axis of best mirror symmetry over all directions (5 deg steps, then 1 deg), the
    cost weighted by :data:`_TURN_PRIOR_FRAC` for the turn from image vertical (so among
    equally good axes, a square's four, the most vertical)."""
    centre, axis = -90.0, np.array([0.0, -1.0])
    for half, step in ((_SYMMETRY_SEARCH_DEG, 5.0), (4.0, 1.0)):
        degs = np.arange(centre - half, centre + half + 1e-9, step)
        rad = np.radians(degs)
        cands = np.stack([np.cos(rad), np.sin(rad)], axis=1)
        turn = np.abs(degs + 90.0) / 90.0
        costs = _symmetry_costs(pts, dist, origin, cands) * (1.0 + _TURN_PRIOR_FRAC * turn)
        k = int(np.argmin(costs))
        centre, axis = float(degs[k]), cands[k]
    return axis


def axis_point(frame: Frame2D, v: float) -> np.ndarray:
    return np.asarray(frame.origin + v * frame.size * frame.up, dtype=float)


def axis_runs(
    mask: np.ndarray, frame: Frame2D, *, step_px: float = 0.5
) -> list[tuple[float, float]]:
    """Runs of the garment along its up axis: ``[(v_top, v_bottom), ...]`` from the top down.

    The axis through the centroid crosses a top once (neck to hem) and trousers twice only if
    the legs cross it; normally trousers give one run from the waist down to the crotch.
    """
    half = float(np.hypot(*mask.shape))
    t = np.arange(half, -half, -step_px)
    u8 = mask.view(np.uint8) if mask.dtype == np.bool_ else mask
    ox, oy = float(frame.origin[0]), float(frame.origin[1])
    starts, ends = runs_along(u8, ox, oy, float(frame.up[0]), float(frame.up[1]), t)
    return [(t[a] / frame.size, t[b] / frame.size) for a, b in zip(starts, ends, strict=True)]


def row_widths(mask: np.ndarray, frame: Frame2D, vs: np.ndarray) -> np.ndarray:
    """Width [size units] of the mask run that crosses the axis at each ``v`` (0 if outside)."""
    reach = float(np.hypot(*mask.shape))
    t = np.arange(0.0, reach, 1.0)
    centres = frame.origin[None, :] + (vs * frame.size)[:, None] * frame.up[None, :]
    right = frame.right
    u8 = mask.view(np.uint8) if mask.dtype == np.bool_ else mask
    widths = crossing_widths(
        u8,
        np.ascontiguousarray(centres[:, 0]),
        np.ascontiguousarray(centres[:, 1]),
        float(right[0]),
        float(right[1]),
        t,
    )
    return np.asarray(widths / frame.size)


def across_symmetry_ratio(mask: np.ndarray, frame: Frame2D) -> float:
    """How mirror-symmetric the outline is about the axis across ``frame``'s (its ``right``)
    against about its own axis: the ratio of the two mean mirrored distances, without the
    prior for image vertical (< 1: the other axis is the more symmetric one).

    Why: :func:`estimate_frame` chooses between two axes the outline tells apart; a rectangle
    (a pencil skirt, trousers with their legs together, a square skirt) is as symmetric
    about both, and the prior for image vertical then chooses, wrong for a garment lying
    across the image. A ratio near 1 says the outline has not chosen; the cloth may
    (:mod:`skeleton.garment_axis`)."""
    m = mask.astype(np.uint8)
    pts, dist = _symmetry_field(m)
    own, across = _symmetry_costs(pts, dist, frame.origin, np.stack([frame.up, frame.right]))
    return float(across) / max(float(own), 1e-9)
