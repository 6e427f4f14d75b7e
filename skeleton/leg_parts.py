"""The parts of trousers and shorts: leg ends, crotch and waist.

The rule, in the garment frame (u right, v up; :mod:`skeleton.garment_frame`):
``left_leg_end`` / ``right_leg_end`` = the lowest end nodes on each side (score ``v +- 0.3 u``),
moved to the middle of that leg's opening, between its hem corners (:func:`leg_opening`);
``crotch`` = the junction on the path between them nearest to the axis, moved along the axis
to the crotch point of the outline, where a fold picks: the top of the leg gap on the strict
mask, raised to the apex of the V between the inner leg edges read from the photo (a
:data:`GapProbe`, :mod:`skeleton.leg_gap`) or from the sub-pixel coverage
(:func:`crotch_apex`); when the legs lie together and hide the gap, ``MIN_INSEAM_FRAC`` above
the legs' lowest points (a prior); ``waist`` = where the ray from the crotch up leaves the
mask.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable

import cv2
import networkx as nx
import numpy as np

from skeleton.errors import SkeletonError
from skeleton.extension import cast_ray, ensure_end_node, move_end_to
from skeleton.garment_frame import Frame2D, axis_point, axis_runs, mask_points
from skeleton.garment_measures import side_region
from skeleton.part_nodes import end_tolerances, junction_between, node_xy, nodes_uv, pick_end_pair
from skeleton.pixel_graph import set_node_xy
from skeleton.polyline import line_zero_crossing

#: A crotch hidden by legs lying together is put this far [size] above the legs' lowest points.
MIN_INSEAM_FRAC = 0.12

#: ``probe(frame, v_low, v_gap, v_max) -> (u, v)`` [size units]: the crotch of trousers or
#: shorts read from another source than the working mask (the photo at full resolution,
#: :func:`skeleton.leg_gap.make_gap_probe`), or ``None`` when that source shows no gap.
#: ``v_low`` = the higher of the legs' lowest points, ``v_gap`` = the top of the gap on the
#: strict mask, ``v_max`` = the highest level the crotch may have (below the waist).
GapProbe = Callable[[Frame2D, float, float, float], tuple[float, float] | None]


def _major_axis(d: np.ndarray) -> np.ndarray | None:
    """The unit principal axis of centred points ``d`` (n, 2) when the spread along it is
    more than 4 times the spread across (a clearly elongated region), else ``None``.

    The 2x2 covariance's eigen decomposition in closed form (``np.cov`` and ``eigh`` cost
    more in call overhead than the arithmetic)."""
    n = len(d)
    if n < 2:
        return None
    dx, dy = d[:, 0], d[:, 1]
    sxx, syy, sxy = float(dx @ dx) / (n - 1), float(dy @ dy) / (n - 1), float(dx @ dy) / (n - 1)
    half_tr = 0.5 * (sxx + syy)
    disc = math.sqrt(max(half_tr * half_tr - (sxx * syy - sxy * sxy), 0.0))
    lam1, lam0 = half_tr + disc, half_tr - disc
    if not lam1 > 4.0 * max(lam0, 1e-9):
        return None
    # (lam1 - syy, sxy) and (sxy, lam1 - sxx) are both eigenvectors; take the better scaled.
    v1 = np.array([lam1 - syy, sxy])
    v2 = np.array([sxy, lam1 - sxx])
    v = v1 if float(v1 @ v1) >= float(v2 @ v2) else v2
    norm = float(np.hypot(v[0], v[1]))
    if norm < 1e-12:
        return np.array([1.0, 0.0]) if sxx >= syy else np.array([0.0, 1.0])
    return np.asarray(v / norm, dtype=float)


def leg_opening(
    mask: np.ndarray,
    frame: Frame2D,
    v_crotch: float,
    side: float,
    *,
    pts: np.ndarray | None = None,
    uv: np.ndarray | None = None,
) -> np.ndarray | None:
    """Centre [px] of the leg opening on one side (``side`` -1 left, +1 right) of trousers.

    The leg is the part of the mask below the crotch (``v < v_crotch``) on that side of the
    axis. Its opening (the hem of the leg) is read from its two corners: for a clearly
    elongated leg (a trouser leg, which may be splayed) the slabs of leg pixels farthest
    down the leg's principal axis and 45 degrees to either side (0.04 size deep, averaged
    against ragged real masks), whose middle is the opening's whether the hem runs across
    the leg or, on a flared leg whose axis leans out, across the garment (the farthest slab
    along the axis alone is then the outer corner); for a short leg, whose hem may slant,
    the hem corners of :func:`short_leg_opening`. Either way the middle of the opening, not
    the corner that Lee's forking branch runs to. ``None`` when there is no leg region of
    reasonable size. ``pts`` = :func:`mask_points` of ``mask`` and ``uv`` = their garment
    coordinates, when the caller has them.
    """
    if pts is None:
        pts = mask_points(mask)
    if uv is None:
        uv = frame.uv(pts)
    p, c = side_region(pts, uv, float(side), 0.0, -math.inf, float(v_crotch - 0.02))
    min_px = max(20, 0.01 * len(pts))
    down = -frame.up
    major = _major_axis(p - c) if len(p) >= min_px else None
    if major is not None:
        major = major * (1.0 if major @ down >= 0 else -1.0)
    if major is None or major @ down <= math.cos(math.radians(40.0)):
        # Not a long leg (or only a sliver below the crotch: a slanted short hem).
        below, _ = side_region(pts, uv, float(side), 0.0, -math.inf, 0.0)
        return short_leg_opening(below, frame, side) if len(below) >= min_px else None
    along = (p - c) @ major
    across = (p - c) @ np.array([-major[1], major[0]])
    band = 0.04 * frame.size
    corners = [p[k >= k.max() - band].mean(axis=0) for k in (along + across, along - across)]
    return np.asarray(0.5 * (corners[0] + corners[1]), dtype=float)


#: How much a short leg's hem corners are sought towards the sides, per unit down: the outer
#: corner is the leg's extreme point down and out at 45 degrees, the inner one down and in at
#: about 27 degrees from straight down (steeper, so that the narrow top of the leg gap beside
#: the crotch never wins over the hem).
OUTER_CORNER_SLOPE = 1.0
INNER_CORNER_SLOPE = 0.5


def short_leg_opening(leg_px: np.ndarray, frame: Frame2D, side: float) -> np.ndarray:
    """Centre [px] of a short leg's opening: the middle of its two hem corners.

    Why corners: a short leg is about as wide as it is long and its hem often slants (running
    shorts: the inner seam is longer), so its lowest pixels gather at one corner, and no
    band of the lowest pixels finds the middle. The hem's two corners are extreme points of
    the leg, whatever the slant: the outer one farthest down-and-out, the inner one farthest
    down-and-in (:data:`OUTER_CORNER_SLOPE`, :data:`INNER_CORNER_SLOPE`); the opening's
    centre, where the labels and a fold put it, lies between them.

    ``leg_px`` (n, 2) = the mask pixels [px] of that side below the centroid (not only below
    the crotch: a slanted hem's outer corner may lie higher than the crotch), ``side`` -1 for
    the left leg, +1 right.
    """
    uv = frame.uv(leg_px)
    down = -uv[:, 1]
    outer = leg_px[int(np.argmax(down + OUTER_CORNER_SLOPE * side * uv[:, 0]))]
    inner = leg_px[int(np.argmax(down - INNER_CORNER_SLOPE * side * uv[:, 0]))]
    return np.asarray(0.5 * (outer + inner), dtype=float)


def crotch_apex(
    coverage: np.ndarray,
    frame: Frame2D,
    v_gap: float,
    *,
    search_frac: float = 0.3,
    max_raise_frac: float = 0.4,
    v_max: float | None = None,
) -> float:
    """``v`` of the crotch point: the apex of the V between the two inner leg edges.

    When the legs lie close together the gap between them narrows to less than a pixel well
    below the real crotch, and every thresholded mask shows the gap starting too low
    (``v_gap``, the top of the gap on the strict mask). The coverage image still holds the
    gap's width with sub-pixel accuracy: on each row across the axis (in the garment frame)
    the missing coverage between the two legs' fully covered inner edges adds up to the gap
    width ``w(v)`` [px]. Between two straight inner edges ``w`` is linear in ``v``, and so
    is the square root of the gap's area above ``v``; lines fitted to either where the gap
    opens, extrapolated to zero, estimate the apex, and the higher estimate is kept when they
    agree (the first is right when a segmentation's closing filled the narrow top of the
    gap, the second where a sub-pixel gap makes the per-row width noisy). The result stays
    within ``[v_gap, min(v_gap + max_raise_frac, v_max)]`` and falls back to ``v_gap`` when
    the rows do not show a narrowing gap (legs far apart: then ``v_gap`` is the apex).

    Parameters
    ----------
    coverage : (h, w) uint8 array
        Garment coverage per working-resolution pixel (255 = fully covered).
    frame : Frame2D
    v_gap : float
        Top of the leg gap on the strict mask [size units].
    """
    step = _CROTCH_ROW_PX
    vs = np.arange(v_gap + max_raise_frac, v_gap - search_frac, -step / frame.size)
    width, n_ok = _gap_widths(coverage, frame, vs)
    found = [v for v in _apex_estimates(vs, width, n_ok, frame.size) if v is not None]
    if not found:
        return v_gap
    apex = max(found) if max(found) - min(found) <= 0.08 else min(found)
    hi = v_gap + max_raise_frac if v_max is None else min(v_gap + max_raise_frac, v_max)
    return float(min(max(apex, v_gap), max(hi, v_gap)))


#: Rows and columns of :func:`crotch_apex`'s samples are this far apart [working px].
_CROTCH_ROW_PX = 0.5


def _gap_widths(coverage: np.ndarray, frame: Frame2D, vs: np.ndarray) -> tuple[np.ndarray, int]:
    """Width [px] of the leg gap on each row ``v`` of ``vs`` across the axis (within 0.3 size
    of it), and the number of leading rows on which both legs' fully covered inner edges are
    in reach (the widths beyond them mean nothing).

    The row is sampled every :data:`_CROTCH_ROW_PX` (bilinear); the gap is the stretch
    between the fully covered pixels either side of the least covered sample near the axis,
    and its width is the missing coverage summed over it."""
    step = _CROTCH_ROW_PX
    size = frame.size
    us = np.arange(-0.3 * size, 0.3 * size + 1e-9, step)
    centres = frame.origin[None, :] + (vs * size)[:, None] * frame.up[None, :]
    pts = centres[:, None, :] + us[None, :, None] * frame.right[None, None, :]
    cov = cv2.remap(
        coverage.astype(np.float32),
        pts[..., 0].astype(np.float32),
        pts[..., 1].astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0.0,
    ) * np.float32(1 / 255)
    full = cov >= 0.98
    mid = len(us) // 2
    near = max(round(3.0 / step), 1)
    c0 = mid - near + np.argmin(cov[:, mid - near : mid + near + 1], axis=1)
    idx = np.arange(len(us))[None, :]
    right_full = full & (idx >= c0[:, None])
    left_full = full & (idx <= c0[:, None])
    has_r, has_l = right_full.any(axis=1), left_full.any(axis=1)
    r_stop = np.argmax(right_full, axis=1)
    l_stop = len(us) - 1 - np.argmax(left_full[:, ::-1], axis=1)
    between = (idx > l_stop[:, None]) & (idx < r_stop[:, None])
    width = ((1.0 - cov) * between).sum(axis=1) * step  # [px]
    ok = has_r & has_l
    n_ok = int(np.argmin(ok)) if not ok.all() else len(ok)
    return width, n_ok


def _apex_estimates(
    vs: np.ndarray, width: np.ndarray, n_ok: int, size: float
) -> list[float | None]:
    """Two estimates of the gap's apex ``v`` from its widths on the first ``n_ok`` rows.

    Both can only see the gap start too low, so :func:`crotch_apex` keeps the higher one,
    unless they disagree by more than 0.08 size: then one of them extrapolated a noisy
    stretch far up, and the lower one is kept:

    1. a line fitted to the width over the gap's upper 0.25 size, extrapolated to zero; it
       stays right when a closing filled the gap's narrow top (below that the gap keeps its
       width);
    2. the square root of the gap's area above v, A(v) = k/2 (v0 - v)^2 for a V: linear in v
       and smooth where the per-row width of a sub-pixel gap is noise.
    """
    step = _CROTCH_ROW_PX
    estimates = []
    open_rows = np.flatnonzero(width[:n_ok] > 0.3)
    if open_rows.size >= 5:
        first = int(open_rows[0])
        rows = open_rows[open_rows <= first + int(0.25 * size / step)]
        rows = rows[width[rows] < 0.15 * size]
        if rows.size >= 5:
            estimates.append(line_zero_crossing(vs[rows], width[rows]))
    area = np.cumsum(width[:n_ok]) * step  # [px^2]
    started = np.flatnonzero(area > 1.0)
    if started.size >= 5:
        first = int(started[0])
        rows = np.arange(first, min(first + int(0.2 * size / step), n_ok))
        if rows.size >= 5:
            estimates.append(line_zero_crossing(vs[rows], np.sqrt(area[rows])))
    return estimates


def _add_leg_ends(
    g: nx.MultiGraph, mask: np.ndarray, frame: Frame2D, v_crotch: float, *, tol: float, snap: float
) -> tuple[Hashable, Hashable]:
    """Leg ends when the skeleton has none below the crotch (the legs fused at the working
    resolution): rays straight down the two leg columns, 0.12 size either side of the axis."""
    ends: list[Hashable] = []
    for side in (-1.0, 1.0):
        start = axis_point(frame, v_crotch + 0.02) + side * 0.12 * frame.size * frame.right
        ends.append(
            ensure_end_node(
                g, mask, start, -frame.up, tol_px=tol, snap_px=snap, exclude=frozenset(ends)
            )
        )
    if ends[0] == ends[1]:
        raise SkeletonError("could not place two leg ends")
    return ends[0], ends[1]


def assign_legged_parts(
    g: nx.MultiGraph,
    mask: np.ndarray,
    frame: Frame2D,
    *,
    strict_mask: np.ndarray | None = None,
    coverage: np.ndarray | None = None,
    pts: np.ndarray | None = None,
    gap_probe: GapProbe | None = None,
) -> dict[str, Hashable]:
    """Find (or add) the nodes of the parts of trousers or shorts (rule in the module
    docstring); edits ``g``.

    ``strict_mask`` (pixels fully covered by the garment) is used to find the crotch, whose
    narrow wedge the working mask tends to fill in; ``gap_probe`` reads it from the photo;
    else ``coverage`` (uint8, 255 = covered, the image the masks were thresholded from)
    refines it to the apex of the leg gap (:func:`crotch_apex`). ``pts``:
    :func:`skeleton.garment_frame.mask_points` of ``mask``, when the caller has it.
    Returns ``{part name: node id}`` (node kinds are left to the caller to refresh).
    """
    tol, snap = end_tolerances(frame)
    runs = axis_runs(mask if strict_mask is None else strict_mask, frame)
    if pts is None:
        pts = mask_points(mask)
    uv_all = frame.uv(pts)
    u_crotch, v_crotch, hidden = _crotch_level(frame, runs, uv_all, coverage, gap_probe)
    pair = pick_end_pair(g, frame, 0.3, -0.3, 1.0)
    if pair is None or any(v > v_crotch - 0.05 for _u, v in nodes_uv(g, frame, list(pair))):
        pair = _add_leg_ends(g, mask, frame, v_crotch, tol=tol, snap=snap)
    parts: dict[str, Hashable] = {"left_leg_end": pair[0], "right_leg_end": pair[1]}
    crotch = junction_between(g, frame, *pair, prefer_high=False)
    for side, name in ((-1.0, "left_leg_end"), (1.0, "right_leg_end")):
        end = leg_opening(mask, frame, v_crotch, side, pts=pts, uv=uv_all)
        if end is not None:
            move_end_to(g, parts[name], end)
    # The fold picks at the crotch point of the outline: the bottom of the axis's top run
    # (from the waist down to the top of the leg gap), measured on the strict mask.
    if runs or hidden:
        hit = axis_point(frame, v_crotch) + u_crotch * frame.size * frame.right
    else:
        hit = cast_ray(mask, node_xy(g, crotch), -frame.up)
    set_node_xy(g, crotch, (float(hit[0]), float(hit[1])))
    parts["crotch"] = crotch
    parts["waist"] = ensure_end_node(
        g, mask, node_xy(g, crotch), frame.up, tol_px=tol, snap_px=snap, exclude=frozenset(pair)
    )
    return parts


def photo_inseam(
    frame: Frame2D, strict_mask: np.ndarray, uv_all: np.ndarray, gap_probe: GapProbe
) -> float | None:
    """How far [size] the gap between the legs runs up from the hems as the photo shows it
    (``gap_probe``), with ``frame``'s up as the garment's up; ``None`` when the photo shows no
    gap at that end. ``uv_all``: the garment coordinates of the working mask's pixels.

    Why: a narrow gap (legs lying together, wide short shorts) is lost by every mask at the
    working resolution, but the photo at full resolution still shows it, at the legs' end
    only: which end is up, and whether the garment has legs at all."""
    runs = axis_runs(strict_mask, frame)
    left, right = uv_all[:, 0] < 0, uv_all[:, 0] > 0
    if not runs or not (left.any() and right.any()):
        return None
    v_low = max(float(uv_all[left, 1].min()), float(uv_all[right, 1].min()))
    seen = gap_probe(frame, v_low, runs[0][1], runs[0][0] - 0.15)
    return None if seen is None else seen[1] - v_low


def _crotch_level(
    frame: Frame2D,
    runs: list[tuple[float, float]],
    uv_all: np.ndarray,
    coverage: np.ndarray | None,
    gap_probe: GapProbe | None,
) -> tuple[float, float, bool]:
    """``(u, v)`` [size] of the crotch point and whether the legs hide the gap.

    ``runs``: :func:`skeleton.garment_frame.axis_runs` of the strict mask (the top of the
    leg gap is the bottom of the first run); ``uv_all``: the garment coordinates of the
    mask's pixels. The crotch stays at least 0.15 size below the top of the axis (the
    waist). The photo, when the caller can read it (``gap_probe``), sees the gap's narrow top
    that every mask loses; else the coverage's sub-pixel gap width is extrapolated."""
    v_crotch = runs[0][1] if runs else 0.0
    left, right = uv_all[:, 0] < 0, uv_all[:, 0] > 0
    both = bool(left.any() and right.any())
    v_low = max(float(uv_all[left, 1].min()), float(uv_all[right, 1].min())) if both else 0.0
    u_crotch = 0.0
    seen = None
    if gap_probe is not None and runs and both:
        seen = gap_probe(frame, v_low, v_crotch, runs[0][0] - 0.15)
    if seen is not None:
        u_crotch, v_crotch = seen
    elif runs and coverage is not None:
        v_crotch = crotch_apex(coverage, frame, v_crotch, v_max=runs[0][0] - 0.15)
    # Legs lying against each other hide the gap (the outline shows at most a notch at
    # the hem): the crotch is then put MIN_INSEAM_FRAC above the legs' lowest points, a
    # prior (an inseam is never shorter than that), not a measurement.
    if both and v_crotch < v_low + MIN_INSEAM_FRAC:
        return u_crotch, v_low + MIN_INSEAM_FRAC, True
    return u_crotch, v_crotch, False
