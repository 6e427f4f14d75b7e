"""The parts of a top (short- or long-sleeved): sleeve ends, chest, neck and hem.

The rule, in the garment frame (u right, v up; :mod:`skeleton.garment_frame`):
``left_sleeve_end`` / ``right_sleeve_end`` = the end nodes most to the left / right (score
``u -+ 0.25 v``, so a higher end wins a tie), moved to the centre of the sleeve opening
(:func:`sleeve_opening`); an end less than ``MIN_SLEEVE_END_U`` beside the axis is no sleeve
(a sleeve along the body has no branch) and that side's end is where the ray from the chest
sideways leaves the mask; ``chest`` = the junction on the skeleton path between the two sleeve
ends nearest to the up axis, moved onto the axis at the armpit line
(:func:`skeleton.armpits.armpit_level`); ``neck`` / ``hem`` = the point where the ray from the
chest along +v / -v leaves the mask (an end node within 6 % of the size is re-used and moved
there, else a straight branch is added).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Hashable, Mapping

import networkx as nx
import numpy as np

from skeleton.armpits import armpit_level, sleeves_hang_apart, sleeves_lie_along_body
from skeleton.errors import SkeletonError
from skeleton.extension import cast_ray, ensure_end_node, move_end_to
from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D, axis_point, axis_runs, mask_points, row_widths
from skeleton.garment_measures import side_region
from skeleton.graph import XY
from skeleton.leg_parts import GapProbe
from skeleton.part_nodes import end_tolerances, junction_between, node_xy, nodes_uv, pick_end_pair
from skeleton.pixel_graph import set_node_xy
from skeleton.polyline import linspace_values

#: A short sleeve's end lies at most this far [size] below the armpit line (real t-shirts hang
#: their sleeves a little; generated ones end at most 0.04 below it).
SHORT_SLEEVE_MAX_DROP = 0.25
#: Where the chest of a top with no visible armpit goes: this fraction of the way from the
#: top of the axis to the bottom.
CHEST_DEPTH_PRIOR = 0.24
#: A top's sleeve end lies at least this far [size] beside the up axis; an end nearer to it
#: is the neck or the hem of a top whose sleeve shows no branch of its own.
MIN_SLEEVE_END_U = 0.15
#: Where no sleeve shows beside the body, a sleeve end farther than this [size] from the
#: outline model's reading is another end (a sleeve is 0.45-0.7 long: a gross
#: disagreement), and the model's reading is taken.
HIDDEN_SLEEVE_MODEL_BEYOND_SIZE = 0.3
#: Node attribute: the rule's own reading [px] of a part that was put on the outline
#: model's reading where the rule's cue is hidden (a second reading for the confidence).
RULE_XY = "rule_xy"
#: A long sleeve's measured armpit line this far [size] or more below the neck may lie
#: under a notch closed above it (tuning roots: 0.3-0.35 gave the same; 0.45 little) ...
DEEP_ARMPIT_BELOW_NECK = 0.35
#: ... and the outline model's chest level is taken when it lies more than this [size]
#: higher (the plans' reseating distance).
CLOSED_NOTCH_MODEL_ABOVE = 0.08


def sleeve_opening(
    mask: np.ndarray,
    frame: Frame2D,
    chest_xy: np.ndarray,
    side: float,
    body_half_w: float,
    *,
    pts: np.ndarray | None = None,
    v_min: float | None = None,
    uv: np.ndarray | None = None,
    short: bool = False,
) -> np.ndarray | None:
    """Centre [px] of a top's sleeve opening on one side (``side`` -1 left, +1 right).

    The sleeve is the part of the mask outside the body's column (``side * u > body_half_w``),
    and at ``v >= v_min`` when that is given (a short sleeve's: not a flared hem's corner).
    The opening is the slab of sleeve pixels farthest along the sleeve's direction; the
    slab's mean is returned. A long sleeve's direction is ``side * right - 0.6 * up`` (out
    and down: whatever the angle, its far end is the cuff). A ``short`` sleeve, wider than
    long, has its opening as its longest straight edge across its axis, sought over the
    directions from out to steeply down (:func:`_short_sleeve_slab`).
    ``None`` when there is no sleeve region of reasonable size. ``pts`` = :func:`mask_points`
    of ``mask`` and ``uv`` = their garment coordinates, when the caller has them.
    """
    if pts is None:
        pts = mask_points(mask)
    if uv is None:
        uv = frame.uv(pts)
    v_lo = -math.inf if v_min is None else float(v_min)
    p, c = side_region(pts, uv, float(side), float(body_half_w + 0.03), v_lo, math.inf)
    if len(p) < max(20, 0.01 * len(pts)):
        return None
    if short:
        return _short_sleeve_slab(p, c, frame, side)
    # The sleeve's direction, lateral and somewhat down: a short sleeve is wider than long
    # (its principal axis runs along the opening) and its centroid lies up at the shoulder,
    # so neither gives the direction; sleeves of flat garments point out and down.
    a = side * frame.right - 0.6 * frame.up
    a /= float(np.hypot(a[0], a[1]))
    proj = (p - c) @ a
    slab = p[proj >= proj.max() - 0.04 * frame.size]
    return np.asarray(slab.mean(axis=0), dtype=float)


def _short_sleeve_slab(p: np.ndarray, c: np.ndarray, frame: Frame2D, side: float) -> np.ndarray:
    """Centre [px] of a short sleeve's opening, from its pixels ``p`` beside the body (mean
    ``c``).

    A short sleeve is wider than long (its principal axis runs along the opening) and its
    centroid lies up at the shoulder, so neither gives its direction. Its opening is a
    straight edge across its axis, the longest edge of the sleeve: of the directions from out
    to steeply down, the one whose farthest slab (0.04 size) holds the most pixels lies along
    the axis (a direction off it reaches only a corner of the opening); ties go to the usual
    one of flat garments, 31 deg down. (A long sleeve's side edges are longer than its cuff,
    so this is for short sleeves only.)"""
    d = p - c
    best: np.ndarray | None = None
    best_key = (-1, 0.0)
    for deg in _SLEEVE_DIRECTIONS_DEG:
        t = math.radians(deg)
        a = side * math.cos(t) * frame.right - math.sin(t) * frame.up
        proj = d @ a
        in_slab = proj >= proj.max() - 0.04 * frame.size
        key = (int(np.count_nonzero(in_slab)), -abs(deg - _SLEEVE_DEFAULT_DEG))
        if key > best_key:
            best_key, best = key, p[in_slab]
    assert best is not None
    return np.asarray(best.mean(axis=0), dtype=float)


#: The directions [deg below the garment's horizontal] a sleeve's opening is looked for in,
#: and the usual one of flat garments (atan 0.6).
_SLEEVE_DIRECTIONS_DEG = (0.0, 10.0, 20.0, 31.0, 40.0, 50.0, 60.0, 70.0, 80.0)
_SLEEVE_DEFAULT_DEG = 31.0


def _sleeve_ends_on_axis(
    g: nx.MultiGraph, frame: Frame2D, parts: dict[str, Hashable], *, v_min: float | None
) -> list[tuple[float, str]]:
    """``(side, part)`` of the sleeve ends that are no sleeve's: less than
    :data:`MIN_SLEEVE_END_U` beside the axis on their side (the neck or the hem taken for a
    sleeve that has no branch), or below ``v_min`` (a short sleeve's lowest level: a flared
    hem's corner when the skeleton has no other end on that side)."""
    out = []
    names = ("left_sleeve_end", "right_sleeve_end")
    uv = nodes_uv(g, frame, [parts[name] for name in names]).tolist()
    for side, name, (u, v) in zip((-1.0, 1.0), names, uv, strict=True):
        if side * u < MIN_SLEEVE_END_U or (v_min is not None and v < v_min):
            out.append((side, name))
    return out


def _side_ends_for_branchless_sleeves(
    g: nx.MultiGraph,
    mask: np.ndarray,
    frame: Frame2D,
    chest: Hashable,
    parts: dict[str, Hashable],
    on_axis: list[tuple[float, str]],
    *,
    tol: float,
    snap: float,
) -> None:
    """Replace the "sleeve ends" ``on_axis`` (:func:`_sleeve_ends_on_axis`) by ends on their
    sides (edits ``parts``).

    Why: a sleeve lying along the body (folded in, or a short sleeve barely past the shoulder)
    gives the skeleton no branch, and the two ends most to the left and right are then the
    neck and the hem. That side's sleeve end goes where the ray from the chest (on the
    armpit line) sideways leaves the garment; the caller then moves it to the sleeve's
    opening when the sleeve shows past the body (:func:`sleeve_opening`).
    """
    for side, name in on_axis:
        others = frozenset(v for n, v in parts.items() if n != name) | {chest}
        parts[name] = ensure_end_node(
            g, mask, node_xy(g, chest), side * frame.right, tol_px=tol, snap_px=snap, exclude=others
        )


def top_chest_xy(g: nx.MultiGraph, frame: Frame2D) -> np.ndarray | None:
    """Where the chest of a top would be, without editing ``g``."""
    pair = pick_end_pair(g, frame, 1.0, -1.0, -0.25)
    if pair is None:
        return None
    chest = junction_between(g, frame, *pair, prefer_high=True, split=False)
    if isinstance(chest, tuple):
        return np.asarray(chest, dtype=float)
    return node_xy(g, chest)


def _top_end_on_axis(
    g: nx.MultiGraph,
    mask: np.ndarray,
    origin_xy: np.ndarray,
    direction: np.ndarray,
    *,
    tol_px: float,
    snap_px: float,
    exclude: frozenset[Hashable],
) -> Hashable:
    """A top's neck or hem node: exactly where the ray from the chest leaves the mask.

    The neck and the hem are the centres of the neckline and of the hem edge, i.e. on the
    axis. :func:`ensure_end_node` re-uses a skeleton end within ``tol_px`` of that point as it
    is, and Lee's stem often ends a few pixels to one side of the axis (up to 0.06 size on
    simulated cloth, a tenth of the oracle's tolerance and more); the re-used end is moved onto
    the axis point.
    """
    node = ensure_end_node(
        g, mask, origin_xy, direction, tol_px=tol_px, snap_px=snap_px, exclude=exclude
    )
    hit = cast_ray(mask, origin_xy, direction)
    if float(np.hypot(*(node_xy(g, node) - hit))) > 0.25:
        move_end_to(g, node, hit)
    return node


def assign_top_parts(
    g: nx.MultiGraph,
    mask: np.ndarray,
    frame: Frame2D,
    garment_class: GarmentClass,
    *,
    pts: np.ndarray | None = None,
    model_xy: Mapping[str, XY] | None = None,
    gap_probe: GapProbe | None = None,
) -> dict[str, Hashable]:
    """Find (or add) the nodes of a top's parts (rule in the module docstring); edits ``g``.

    ``garment_class`` is ``SHORT_SLEEVE_TOP`` or ``LONG_SLEEVE_TOP``; ``pts``:
    :func:`skeleton.garment_frame.mask_points` of ``mask``, when the caller has it.
    ``model_xy``: the outline model's reading of the parts [px of ``mask``]
    (:meth:`skeleton.outline_model.OutlineFit.model_parts_xy`), taken only where the rule's
    own cue is hidden: the chest's level when neither armpit shows, a sleeve end when no
    sleeve shows beside the body and the rule's end lies far from the model's
    (:func:`_hidden_chest_level`, :func:`_closed_notch_chest_level`,
    :func:`_hidden_sleeves_from_model`). The pipeline keeps the model's reading as the
    parts' second reading (an independent one, the rule's, cost actions: docs/skeleton.md).
    ``gap_probe``: the photo's view of a gap (:func:`skeleton.leg_gap.make_gap_probe`), asked
    for a long sleeve's armpit notches (:func:`skeleton.armpits.photo_notch_apex`) when the
    mask's armpit line lies :data:`DEEP_ARMPIT_BELOW_NECK` or more below the neck, where the
    segmentation may have closed the notch's narrow top; higher, the mask's reading was
    right on the tuning roots and the photo's trace could run on up a fold or a seam. A
    short sleeve's notch is short and shows on the mask; its sides without a notch are
    asked for a closed wedge (:func:`skeleton.armpits.photo_wedge_apex`).
    Returns ``{part name: node id}`` (node kinds are left to the caller to refresh).
    """
    tol, snap = end_tolerances(frame)
    runs = axis_runs(mask, frame)
    run = max(runs, key=lambda r: r[0] - r[1]) if runs else None
    v_arm = None if run is None else armpit_level(mask, frame, run[0], run[1])
    if (
        run is not None
        and v_arm is not None
        and gap_probe is not None
        and garment_class is GarmentClass.LONG_SLEEVE_TOP
        and run[0] - v_arm >= DEEP_ARMPIT_BELOW_NECK
    ):
        # The notch may be closed above the measured line: the photo shows it higher up.
        v_arm = armpit_level(mask, frame, run[0], run[1], gap_probe=gap_probe)
    elif (
        run is not None
        and v_arm is not None
        and gap_probe is not None
        and garment_class is GarmentClass.SHORT_SLEEVE_TOP
    ):
        # A sleeve lying against the body closes the wedge under it: the photo shows it.
        v_arm = armpit_level(mask, frame, run[0], run[1], gap_probe=gap_probe, closed_wedges=True)
    v_min = _short_sleeve_min_v(garment_class, run, v_arm)
    pair = pick_end_pair(g, frame, 1.0, -1.0, -0.25, v_min=v_min)
    if pair is None:
        raise SkeletonError("the skeleton has fewer than two ends: no sleeves found")
    parts: dict[str, Hashable] = {"left_sleeve_end": pair[0], "right_sleeve_end": pair[1]}
    chest = junction_between(g, frame, *pair, prefer_high=True)
    on_axis = _sleeve_ends_on_axis(g, frame, parts, v_min=v_min)
    if run is not None:
        # The rule's own reading of the chest, kept where the model's replaces it.
        rule_xy = node_xy(g, chest) if v_arm is None else axis_point(frame, v_arm)
        if v_arm is None:
            if on_axis:
                rule_xy = axis_point(frame, _chest_depth_prior(run))
            v_arm = _hidden_chest_level(frame, run, model_xy, on_axis)
        elif garment_class is GarmentClass.LONG_SLEEVE_TOP:
            v_arm = _closed_notch_chest_level(v_arm, frame, run, model_xy)
        if v_arm is not None:
            p = axis_point(frame, v_arm)
            set_node_xy(g, chest, (float(p[0]), float(p[1])))
            if float(np.hypot(*(p - rule_xy))) > 1e-9:
                g.nodes[chest][RULE_XY] = (float(rule_xy[0]), float(rule_xy[1]))
        _side_ends_for_branchless_sleeves(g, mask, frame, chest, parts, on_axis, tol=tol, snap=snap)
        hidden = _sleeve_ends_to_openings(
            g,
            mask,
            frame,
            chest,
            parts,
            run,
            v_min=v_min,
            pts=pts,
            short=garment_class is GarmentClass.SHORT_SLEEVE_TOP,
        )
        if model_xy:
            _hidden_sleeves_from_model(g, mask, frame, chest, parts, hidden, model_xy)
    parts["chest"] = chest
    taken = frozenset((parts["left_sleeve_end"], parts["right_sleeve_end"]))
    chest_xy = node_xy(g, chest)
    parts["neck"] = _top_end_on_axis(
        g, mask, chest_xy, frame.up, tol_px=tol, snap_px=snap, exclude=taken
    )
    parts["hem"] = _top_end_on_axis(
        g,
        mask,
        node_xy(g, chest),
        -frame.up,
        tol_px=tol,
        snap_px=snap,
        exclude=taken | {parts["neck"]},
    )
    return parts


def _hidden_chest_level(
    frame: Frame2D,
    run: tuple[float, float],
    model_xy: Mapping[str, XY] | None,
    on_axis: list[tuple[float, str]],
) -> float | None:
    """``v`` of the chest of a top whose armpits do not show (``None``: leave the junction).

    Why: the armpit line is the rule's cue for the chest; a sleeve lying along the body
    hides it, and Lee's junction between the sleeves then lies at the shoulders or far down
    the body (generated long sleeves: 0.1-0.5 size off, the model's level within 0.1 on 15
    of 19 tuning tops). The outline model's level comes from the whole outline. Without a
    model: where the chest lies on generated tops when no sleeve spreads from the body
    (0.14-0.34 of the way from neck to hem, median 0.24), else the junction."""
    model_chest = None if model_xy is None else model_xy.get("chest")
    if model_chest is None:
        return _chest_depth_prior(run) if on_axis else None
    return float(frame.uv(np.asarray(model_chest, dtype=float))[1])


def _closed_notch_chest_level(
    v_arm: float,
    frame: Frame2D,
    run: tuple[float, float],
    model_xy: Mapping[str, XY] | None,
) -> float:
    """The chest's ``v`` of a long-sleeved top whose measured armpit line ``v_arm`` lies
    deep: the outline model's level when that lies clearly higher, else ``v_arm``.

    Why: a long sleeve hanging against the body closes the top of the notch between them
    (the segmentation fills the narrow V), and the rule measures the armpit where the notch
    first shows, below the true one. Closing only ever hides the notch's top, so the true
    armpit lies at or above the measured one: the model's level is taken only when the
    measured line lies at least :data:`DEEP_ARMPIT_BELOW_NECK` below the neck (the notch
    may be closed above it) and the model's level lies more than
    :data:`CLOSED_NOTCH_MODEL_ABOVE` higher (and at least 0.08 size below the neck)."""
    model_chest = None if model_xy is None else model_xy.get("chest")
    if model_chest is None or run[0] - v_arm < DEEP_ARMPIT_BELOW_NECK:
        return v_arm
    v_model = float(frame.uv(np.asarray(model_chest, dtype=float))[1])
    if v_model - v_arm <= CLOSED_NOTCH_MODEL_ABOVE or v_model > run[0] - 0.08:
        return v_arm
    return v_model


def _hidden_sleeves_from_model(
    g: nx.MultiGraph,
    mask: np.ndarray,
    frame: Frame2D,
    chest: Hashable,
    parts: dict[str, Hashable],
    hidden: list[str],
    model_xy: Mapping[str, XY],
) -> None:
    """Re-read the sleeve ends ``hidden`` (no sleeve shows beside the body on their side)
    that lie farther than :data:`HIDDEN_SLEEVE_MODEL_BEYOND_SIZE` from the model's reading:
    the end where the ray from the chest towards that reading leaves the mask (edits
    ``parts``).

    Why: a sleeve lying along the body gives the skeleton no branch into its cuff and the
    mask no sleeve beside the body; the end the rule took is then another one (a
    shoulder, the hem's corner, the other sleeve's)."""
    tol, snap = end_tolerances(frame)
    chest_xy = node_xy(g, chest)
    for name in hidden:
        reading = model_xy.get(name)
        if reading is None:
            continue
        end_xy = node_xy(g, parts[name])
        target = np.asarray(reading, dtype=float)
        if float(np.hypot(*(end_xy - target))) <= HIDDEN_SLEEVE_MODEL_BEYOND_SIZE * frame.size:
            continue
        direction = target - chest_xy
        if float(np.hypot(*direction)) < 1e-6:
            continue
        taken = frozenset(v for k, v in parts.items() if k != name) | {chest}
        parts[name] = ensure_end_node(
            g, mask, chest_xy, direction, tol_px=tol, snap_px=snap, exclude=taken
        )
        g.nodes[parts[name]][RULE_XY] = (float(end_xy[0]), float(end_xy[1]))


def shows_hanging_sleeves(mask: np.ndarray, frame: Frame2D) -> bool:
    """Whether the mask, ``frame``'s up as the top's up, shows a sleeve hanging apart from
    the body on both sides, along the longest run of the up axis
    (:func:`skeleton.armpits.sleeves_hang_apart`)."""
    runs = axis_runs(mask, frame)
    if not runs:
        return False
    v_top, v_bottom = max(runs, key=lambda r: r[0] - r[1])
    return sleeves_hang_apart(mask, frame, v_top, v_bottom)


def shows_sleeves_along_body(mask: np.ndarray, frame: Frame2D) -> bool:
    """Whether the mask, ``frame``'s up as the top's up, shows long sleeves lying along the
    body on both sides (:func:`skeleton.armpits.sleeves_lie_along_body`)."""
    runs = axis_runs(mask, frame)
    if not runs:
        return False
    v_top, v_bottom = max(runs, key=lambda r: r[0] - r[1])
    return sleeves_lie_along_body(mask, frame, v_top, v_bottom)


def _chest_depth_prior(run: tuple[float, float]) -> float:
    """``v`` of the chest of a top whose armpits do not show: :data:`CHEST_DEPTH_PRIOR` of
    the way down the axis run ``(v_top, v_bottom)``."""
    v_top, v_bottom = run
    return v_top - CHEST_DEPTH_PRIOR * (v_top - v_bottom)


def _short_sleeve_min_v(
    garment_class: GarmentClass, run: tuple[float, float] | None, v_arm: float | None
) -> float | None:
    """The lowest ``v`` a short sleeve's end may have (``None``: no limit).

    Why: a short sleeve ends near the armpit line (generated tops: at most 0.04 size below
    it); ends lower on the sides are the corners of a flared hem, which Lee's skeleton
    reaches while it misses a short sleeve. Without a measured armpit the line is where the
    chest lies on generated tops."""
    if garment_class is not GarmentClass.SHORT_SLEEVE_TOP or run is None:
        return None
    v_ref = v_arm if v_arm is not None else _chest_depth_prior(run)
    return v_ref - SHORT_SLEEVE_MAX_DROP


def _sleeve_ends_to_openings(
    g: nx.MultiGraph,
    mask: np.ndarray,
    frame: Frame2D,
    chest: Hashable,
    parts: dict[str, Hashable],
    run: tuple[float, float],
    *,
    v_min: float | None,
    pts: np.ndarray | None,
    short: bool,
) -> list[str]:
    """Move each sleeve end to the centre of its sleeve's opening (:func:`sleeve_opening`)
    when the sleeve shows beside the body; the body's half-width is the median of the
    widths across the axis 58-89 % of the way down the axis run. Returns the sleeve ends
    whose sleeve does not show beside the body (left where they were)."""
    v_top, v_bottom = run
    vs = np.array(linspace_values(v_top, v_bottom, 20)[11:18])
    body_half_w = 0.5 * float(statistics.median(row_widths(mask, frame, vs).tolist()))
    if pts is None:
        pts = mask_points(mask)
    uv_pts = frame.uv(pts)
    hidden = []
    for side, name in ((-1.0, "left_sleeve_end"), (1.0, "right_sleeve_end")):
        end = sleeve_opening(
            mask,
            frame,
            node_xy(g, chest),
            side,
            body_half_w,
            pts=pts,
            v_min=v_min,
            uv=uv_pts,
            short=short,
        )
        if end is None:
            hidden.append(name)
        else:
            move_end_to(g, parts[name], end)
    return hidden
