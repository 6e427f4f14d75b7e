"""The garment class from its shape and skeleton, used when the caller does not give it.

Why: a folding plan is demonstrated for one class (its parts are ``PARTS[cls]``), so the
skeleton of an unlabelled photo needs its class before its nodes can be indexed.

The rule, in the garment frame (:mod:`skeleton.garment_frame`: u right, v up, unit = size):

* leg gap: on the strict mask (pixels fully covered, so that a narrow gap between the legs
  stays open) the ray from the centroid straight down leaves the mask at ``v_gap``; the
  mask continues below that on both sides of the axis. ``gap = (v_gap - v_low) / height``
  where ``v_low`` is the higher of the two legs' lowest points. ``gap >= 0.18`` -> legs;
  then ``leg_ratio = gap length / width at the top >= 0.9`` -> trousers, else shorts
  (generated trousers 1.07-1.55, shorts 0.3-0.7);
* ... unless the outline is at least ``TROUSERS_MIN_ASPECT`` (1.5) times as tall as wide
  (:func:`silhouette`): trousers whose legs lie together, gap or not; and a legged shape
  with a neckline (``neck_dip >= 0.05``, centroid inside) is a top whose sleeves hang
  below its hem;
* otherwise a skirt has neither sleeves nor a neckline nor shoulders: the mask is not
  much wider in its upper half than at its bottom (``width_ratio < 1.25``; sleeves make a
  top 1.5-3.5 times wider), the outline does not dip at the top of the axis
  (``neck_dip < 0.025`` of the height; necklines dip 0.04-0.13) AND it never widens again
  in its upper half (``Silhouette.shoulder_rise < 0.1``). Such a shape with a leg gap of
  at least ``SHORTS_MIN_GAP`` (0.1) is shorts lying with their legs together;
* a top is long-sleeved when the mean distance from the chest to its sleeve ends is at
  least 0.75 size (generated short sleeves 0.49-0.59, long 0.91-1.11) and the ends lie
  at least 0.1 size beyond the torso's sides (:func:`sleeve_protrusion_of_parts`; a far
  end beside the body is a hem corner picked for a short sleeve without a branch).

Measured: docs/skeleton.md, "Class inference"; ``benchmarks/class_inference.py``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Hashable
from dataclasses import dataclass

import networkx as nx
import numpy as np

from skeleton.canonical import assign_parts
from skeleton.errors import SegmentationError, SkeletonError
from skeleton.extension import cast_ray
from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D, boundary_points, row_widths
from skeleton.garment_measures import (
    band_widths,
    first_inside_on_ray,
    inside_point,
    lowest_beside_axis,
    top_near_axis,
)

#: Thresholds of the class inference rule (see the module docstring).
LEGGED_MIN_GAP = 0.18
TROUSERS_MIN_LEG_RATIO = 0.9
TOP_MIN_WIDTH_RATIO = 1.25
TOP_MIN_NECK_DIP = 0.025
LONG_SLEEVE_MIN_REACH = 0.75
#: A garment at least this many times as tall as wide (in its frame) is trousers, legs
#: apart or together (generated trousers 1.6-2.7; every other class at most 1.2).
TROUSERS_MIN_ASPECT = 1.5
#: A legged shape whose outline dips this far [fraction of height] at the top of the axis,
#: with the centroid inside the garment, has a neckline: a top whose sleeves hang below its hem
#: (legged garments dip at most 0.04 there, unless the centroid lies in the leg gap).
TOP_NECKLINE_DIP = 0.05
#: A skirt's outline never widens again above its widest band: rise above this much [fraction
#: of the widest band] in the upper half is shoulders or sleeves (tops 0.2-0.5, skirts 0-0.05).
SKIRT_MAX_SHOULDER_RISE = 0.1
#: A skirt-like shape with a leg gap of at least this fraction of its height is shorts whose
#: legs lie close together (a skirt has none: generated skirts' spurious gaps, from the strict
#: mask's holes at print patches, are at most 0.09).
SHORTS_MIN_GAP = 0.1
#: A leg gap whose ray lies this much inside the working mask is a hole in the strict mask
#: (see :func:`gap_cover`; generated skirts' spurious gaps 0.99-1, shorts and trousers at
#: most 0.85, legs together at the crotch closing part of it).
GAP_HOLE_MIN_COVER = 0.9
#: A notch at the top of the axis narrower at half depth than this share of its depth is the
#: gap between two legs (generated crotches 0.02-0.8, real trousers' 0-0.8 when the legs lie
#: apart), not a neckline (generated 0.76-9, photos 0.82-8).
CROTCH_MAX_NOTCH_ASPECT = 0.7
#: A long sleeve's end lies at least this far [size] beside the torso's side; an end nearer
#: to the body is a hem corner of a top whose short sleeves show no branch of their own.
LONG_SLEEVE_MIN_PROTRUSION = 0.1
#: Where the torso's width is read for the protrusion: these distances [size] below the chest.
_TORSO_BELOW_CHEST = (0.15, 0.25, 0.35)
#: Number of equal bands of height in which :class:`Silhouette` reads the outline's widths.
_SILHOUETTE_BANDS = 10


@dataclass(frozen=True)
class ShapeFeatures:
    """Garment-frame measurements behind the class rule (all in size units)."""

    gap: float  # leg gap as a fraction of the garment's height
    width_ratio: float  # width of the upper half / width at the bottom
    height: float
    leg_ratio: float  # length of the leg gap / width of the garment at its top
    neck_dip: float  # how far the outline dips at the top of the axis, fraction of height


def shape_features(
    mask: np.ndarray, frame: Frame2D, *, boundary: np.ndarray | None = None
) -> ShapeFeatures:
    """Measurements of the class rule, from the mask's outline (``boundary`` =
    :func:`boundary_points` of ``mask``, when the caller has it)."""
    return shape_features_from_uv(mask, frame, outline_uv(mask, frame, boundary))


def outline_uv(mask: np.ndarray, frame: Frame2D, boundary: np.ndarray | None) -> np.ndarray:
    """Garment coordinates of the outline points (:func:`boundary_points` unless given).

    In the flipped frame they are exactly the negated ones (the mapping's matrix is negated
    and rounding is symmetric), which :func:`orient_frame` uses instead of mapping twice."""
    pts = boundary_points(mask) if boundary is None else boundary
    if len(pts) == 0:
        raise SegmentationError("the mask is empty")
    return frame.uv(pts)


def shape_features_from_uv(mask: np.ndarray, frame: Frame2D, uv: np.ndarray) -> ShapeFeatures:
    """:func:`shape_features` from the outline's garment coordinates ``uv``."""
    v_top, v_bottom = float(uv[:, 1].max()), float(uv[:, 1].min())
    height = max(v_top - v_bottom, 1e-6)
    gap = _gap_fraction(mask, frame, uv, height)
    # Widths of three bands of v (fractions of the height from the bottom): the upper half,
    # the bottom and the top.
    lo = np.array([v_bottom + 0.5 * height, v_bottom + 0.0 * height, v_bottom + 0.85 * height])
    hi = np.array([v_bottom + 0.95 * height, v_bottom + 0.15 * height, v_bottom + 1.0 * height])
    w_upper, w_bottom, w_top = band_widths(uv, lo, hi).tolist()
    ratio = w_upper / max(w_bottom, 1e-6)
    neck_dip = _neck_dip(mask, frame, uv, v_top, height)
    leg_ratio = gap * height / max(w_top, 1e-6)
    return ShapeFeatures(
        gap=gap, width_ratio=ratio, height=height, leg_ratio=leg_ratio, neck_dip=neck_dip
    )


def notch_aspect(mask: np.ndarray, frame: Frame2D, uv: np.ndarray) -> float:
    """Width at half depth over depth of the notch at the top of the axis (``inf``: none).

    Why: a neckline and a crotch are both notches at one end of the axis, and a garment
    lying upside down shows the one where the other belongs. Their shapes differ: a
    neckline is a wide scoop (generated ones 0.8-6 times as wide at half depth as deep), the
    gap between two legs a narrow slit (0.02-1). ``uv``: the outline's garment coordinates.
    """
    v_top = float(uv[:, 1].max())
    v_rim = top_near_axis(uv, 0.15, v_top)
    v_hit = float(frame.uv(cast_ray(mask, frame.origin, frame.up))[1])
    depth_px = (v_rim - v_hit) * frame.size
    if depth_px < 1.0:
        return math.inf
    mid = frame.origin + (v_hit * frame.size + 0.5 * depth_px) * frame.up
    u8 = mask.view(np.uint8) if mask.dtype == np.bool_ else mask
    reach = float(np.hypot(*mask.shape))
    n = max(math.ceil(reach / 0.5), 1)
    width = 0.0
    for side in (-1.0, 1.0):
        d = side * frame.right
        i = first_inside_on_ray(
            u8, float(mid[0]), float(mid[1]), float(d[0]), float(d[1]), 0.0, 0.5, n
        )
        if i < 0:
            return math.inf
        width += 0.5 * i
    return width / depth_px


def neck_dip_from_uv(mask: np.ndarray, frame: Frame2D, uv: np.ndarray) -> float:
    """:attr:`ShapeFeatures.neck_dip` alone, from the outline's garment coordinates ``uv``."""
    v_top, v_bottom = float(uv[:, 1].max()), float(uv[:, 1].min())
    return _neck_dip(mask, frame, uv, v_top, max(v_top - v_bottom, 1e-6))


def _neck_dip(
    mask: np.ndarray, frame: Frame2D, uv: np.ndarray, v_top: float, height: float
) -> float:
    """How far the outline dips at the top of the axis [fraction of the height]: from the
    highest outline point near the axis (|u| < 0.15) down to where the axis leaves the mask
    upwards."""
    top_hit = cast_ray(mask, frame.origin, frame.up)
    v_top_axis = top_near_axis(uv, 0.15, v_top)
    return max(v_top_axis - float(frame.uv(top_hit)[1]), 0.0) / height


def _gap_fraction(mask: np.ndarray, frame: Frame2D, uv: np.ndarray, height: float) -> float:
    """The leg gap of :class:`ShapeFeatures` from the outline's garment coordinates ``uv``.

    The ray down the axis starts at the centroid; the centroid of long-legged trousers lies
    in the gap between the legs, and then the ray starts at the top of the gap, found by
    going up the axis into the garment (when going up never enters it, "up" points to the
    hems: no gap this way up)."""
    start = _gap_ray_start(mask, frame)
    if start is None:
        return 0.0
    hit = cast_ray(mask, start, -frame.up)
    v_gap = float(frame.uv(hit)[1])
    both, low_left, low_right = lowest_beside_axis(uv, v_gap - 0.02, 0.02)
    if both:
        v_low = max(low_left, low_right)
        return max(v_gap - v_low, 0.0) / height
    return 0.0


@dataclass(frozen=True)
class Silhouette:
    """Garment-frame proportions of the outline (see :func:`silhouette`)."""

    aspect: float  # height / width
    shoulder_rise: float  # widening in the upper half, fraction of the widest band


def silhouette(
    mask: np.ndarray, frame: Frame2D, *, boundary: np.ndarray | None = None
) -> Silhouette:
    """Proportions of the outline that tell trousers, skirts and tops apart.

    Why: trousers are tall whatever their legs do; a skirt tapers from its hem to its waist
    and never widens again, while a top widens at its shoulders or sleeves above a narrower
    body. The outline is cut into :data:`_SILHOUETTE_BANDS` bands of equal height; the
    shoulder rise is the most any band from the upper half exceeds the narrowest band
    between 30 % of the height and it, as a fraction of the widest band.
    """
    uv = outline_uv(mask, frame, boundary)
    v_top, v_bottom = float(uv[:, 1].max()), float(uv[:, 1].min())
    height = max(v_top - v_bottom, 1e-6)
    width = max(float(uv[:, 0].max()) - float(uv[:, 0].min()), 1e-6)
    k = np.arange(_SILHOUETTE_BANDS, dtype=np.float64) / _SILHOUETTE_BANDS
    widths = band_widths(
        uv, v_bottom + k * height, v_bottom + (k + 1.0 / _SILHOUETTE_BANDS) * height
    )
    widths = widths / max(float(widths.max()), 1e-6)
    lo = int(0.3 * _SILHOUETTE_BANDS)
    low_so_far = np.minimum.accumulate(widths[lo:])
    half = _SILHOUETTE_BANDS // 2 - lo
    rise = float(np.max(widths[lo + half :] - low_so_far[half - 1 : -1]))
    return Silhouette(aspect=height / width, shoulder_rise=max(rise, 0.0))


def _gap_ray_start(mask: np.ndarray, frame: Frame2D) -> np.ndarray | None:
    """Where the ray down the axis of :func:`_gap_fraction` starts (``None``: no gap)."""
    start = frame.origin
    if not inside_point(mask, start[0], start[1]):
        # The samples of np.arange(0.5, reach, 0.5) up the axis.
        reach = float(np.hypot(*mask.shape))
        n = max(math.ceil((reach - 0.5) / 0.5), 0)
        sx, sy = float(start[0]), float(start[1])
        ux, uy = float(frame.up[0]), float(frame.up[1])
        u8 = mask.view(np.uint8) if mask.dtype == np.bool_ else mask
        i = first_inside_on_ray(u8, sx, sy, ux, uy, 0.5, 0.5, n)
        if i < 0:
            return None
        t = 0.5 + i * 0.5
        start = np.array([sx + t * ux, sy + t * uy])
    return start


def gap_cover(strict_mask: np.ndarray, mask: np.ndarray, frame: Frame2D, span_px: float) -> float:
    """Fraction of the leg gap's ray, from where it leaves ``strict_mask`` on over
    ``span_px``, that lies inside the working ``mask``.

    Why: between legs the working mask is open too (except near the crotch, where a narrow gap
    closes); a hole in the strict mask (a print patch, a shadow) also stops the ray, but the
    working mask, which counts partly covered pixels and has its holes filled, covers it all,
    and a skirt with such a hole would pass for shorts."""
    start = _gap_ray_start(strict_mask, frame)
    if start is None or span_px <= 0.0:
        return 1.0
    hit = cast_ray(strict_mask, start, -frame.up)
    t = np.arange(0.5, span_px, 0.5)
    if len(t) == 0:
        return 1.0
    xy = np.rint(hit[None, :] - t[:, None] * frame.up[None, :]).astype(np.int64)
    h, w = mask.shape
    ok = (xy[:, 0] >= 0) & (xy[:, 0] < w) & (xy[:, 1] >= 0) & (xy[:, 1] < h)
    inside = np.zeros(len(t), dtype=bool)
    inside[ok] = mask[xy[ok, 1], xy[ok, 0]] != 0
    return float(inside.mean())


def leg_gap_fraction(
    mask: np.ndarray, frame: Frame2D, *, boundary: np.ndarray | None = None
) -> float:
    """``ShapeFeatures.gap`` alone (the orientation of legged garments needs only it)."""
    return leg_gap_from_uv(mask, frame, outline_uv(mask, frame, boundary))


def leg_gap_from_uv(mask: np.ndarray, frame: Frame2D, uv: np.ndarray) -> float:
    """:func:`leg_gap_fraction` from the outline's garment coordinates ``uv``."""
    height = max(float(uv[:, 1].max()) - float(uv[:, 1].min()), 1e-6)
    return _gap_fraction(mask, frame, uv, height)


def infer_garment_class(
    g: nx.MultiGraph, mask: np.ndarray, frame: Frame2D, *, strict_mask: np.ndarray | None = None
) -> GarmentClass:
    """Class from shape and skeleton (rule in the module docstring).

    ``strict_mask`` (pixels fully covered by the garment) keeps a narrow leg gap open; the
    gap is measured on it when given.
    """
    coarse = infer_coarse_class(mask, frame, strict_mask=strict_mask)
    if coarse is not None:
        return coarse
    # One assignment serves both measurements (each public helper would assign again).
    top = _top_parts_on_copy(g, mask, frame)
    if top is None:
        return top_class(0.0, protrusion=0.0)
    h, parts = top
    return top_class(
        sleeve_reach_of_parts(h, parts, frame),
        protrusion=sleeve_protrusion_of_parts(h, parts, mask, frame),
    )


def infer_coarse_class(
    mask: np.ndarray,
    frame: Frame2D,
    *,
    strict_mask: np.ndarray | None = None,
    boundary: np.ndarray | None = None,
    strict_boundary: np.ndarray | None = None,
) -> GarmentClass | None:
    """Trousers, shorts or skirt from the shape alone; ``None`` means a top.

    Whether a top is long- or short-sleeved needs its sleeve ends, i.e. the part assignment:
    the pipeline assigns the parts of a top once and calls :func:`top_class` on the result
    (:func:`infer_garment_class` does both, on a copy of the graph).
    """
    if strict_mask is None:
        strict_mask, strict_boundary = mask, boundary
    cls = _coarse_class_this_way_up(mask, frame, strict_mask, boundary, strict_boundary)
    if cls is not None:
        return cls
    # A top by its shape, with a narrow slit where the neckline would be: the gap between
    # two legs, the garment lying upside down (a neckline is a wide scoop).
    if notch_aspect(mask, frame, outline_uv(mask, frame, boundary)) < CROTCH_MAX_NOTCH_ASPECT:
        turned = _coarse_class_this_way_up(
            mask, frame.flipped(), strict_mask, boundary, strict_boundary
        )
        if turned in (GarmentClass.TROUSERS, GarmentClass.SHORTS):
            return turned
    return None


def _coarse_class_this_way_up(
    mask: np.ndarray,
    frame: Frame2D,
    strict_mask: np.ndarray,
    boundary: np.ndarray | None,
    strict_boundary: np.ndarray | None,
) -> GarmentClass | None:
    """:func:`infer_coarse_class` with the garment's up as ``frame`` says."""
    f = shape_features(strict_mask, frame, boundary=strict_boundary)
    if f.gap >= LEGGED_MIN_GAP:
        span_px = f.gap * f.height * frame.size
        if gap_cover(strict_mask, mask, frame, span_px) >= GAP_HOLE_MIN_COVER:
            f = dataclasses.replace(f, gap=0.0)
    loose = shape_features(mask, frame, boundary=boundary)
    shape = silhouette(mask, frame, boundary=boundary)
    if f.gap >= LEGGED_MIN_GAP:
        if f.leg_ratio >= TROUSERS_MIN_LEG_RATIO or shape.aspect >= TROUSERS_MIN_ASPECT:
            return GarmentClass.TROUSERS
        origin = frame.origin
        if loose.neck_dip >= TOP_NECKLINE_DIP and inside_point(mask, origin[0], origin[1]):
            return None
        return GarmentClass.SHORTS
    if shape.aspect >= TROUSERS_MIN_ASPECT:
        return GarmentClass.TROUSERS
    if (
        loose.width_ratio < TOP_MIN_WIDTH_RATIO
        and loose.neck_dip < TOP_MIN_NECK_DIP
        and shape.shoulder_rise < SKIRT_MAX_SHOULDER_RISE
    ):
        return GarmentClass.SHORTS if f.gap >= SHORTS_MIN_GAP else GarmentClass.SKIRT
    return None


def top_class(reach: float, *, protrusion: float = math.inf) -> GarmentClass:
    """Long- or short-sleeved top from :func:`sleeve_reach_of_parts` [size units] and
    :func:`sleeve_protrusion_of_parts` [size units]: a long sleeve reaches far from the chest
    AND sticks out beside the torso (an end far from the chest but beside the body is a hem
    corner, picked as the sleeve end of a top whose short sleeves have no branch)."""
    if reach >= LONG_SLEEVE_MIN_REACH and protrusion >= LONG_SLEEVE_MIN_PROTRUSION:
        return GarmentClass.LONG_SLEEVE_TOP
    return GarmentClass.SHORT_SLEEVE_TOP


def sleeve_protrusion_of_parts(
    g: nx.MultiGraph, parts: dict[str, Hashable], mask: np.ndarray, frame: Frame2D
) -> float:
    """Mean distance [size units] of the two sleeve ends beyond the torso's sides.

    The torso's width is the median width of the mask's run across the axis at
    :data:`_TORSO_BELOW_CHEST` below the chest."""
    chest_v = float(frame.uv(np.asarray(g.nodes[parts["chest"]]["xy"], dtype=np.float64))[1])
    vs = chest_v - np.asarray(_TORSO_BELOW_CHEST, dtype=np.float64)
    half_torso = float(np.median(row_widths(mask, frame, vs))) / 2
    ends = np.array(
        [g.nodes[parts["left_sleeve_end"]]["xy"], g.nodes[parts["right_sleeve_end"]]["xy"]],
        dtype=np.float64,
    )
    return float(np.mean(np.abs(frame.uv(ends)[:, 0]) - half_torso))


def sleeve_reach_of_parts(g: nx.MultiGraph, parts: dict[str, Hashable], frame: Frame2D) -> float:
    """Mean distance from the chest to the two sleeve ends [size units] of assigned parts."""
    cx, cy = g.nodes[parts["chest"]]["xy"]
    (lx, ly), (rx, ry) = (
        g.nodes[parts["left_sleeve_end"]]["xy"],
        g.nodes[parts["right_sleeve_end"]]["xy"],
    )
    # np.mean of the two distances: their sum (numpy sums from 0) halved.
    left, right = np.hypot(lx - cx, ly - cy), np.hypot(rx - cx, ry - cy)
    return float((left + right) / 2 / frame.size)


def _top_parts_on_copy(
    g: nx.MultiGraph, mask: np.ndarray, frame: Frame2D
) -> tuple[nx.MultiGraph, dict[str, Hashable]] | None:
    """A top's parts assigned on a copy of ``g`` (``None``: the skeleton is no top)."""
    h = g.copy()
    try:
        return h, assign_parts(h, mask, frame, GarmentClass.LONG_SLEEVE_TOP)
    except SkeletonError:
        return None
