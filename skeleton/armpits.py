"""A top's armpit line: where its chest point lies on the up axis.

Why: a fold of a top picks or places at the chest, the point on the axis between the two
armpits. Lee's skeleton puts its sleeve junction near the shoulders, well above that, so the
armpits are read from the mask instead: each side on its own (:func:`armpit_sides`), and the
chest is the mean of the two (:func:`armpit_level`).
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from skeleton.garment_frame import Frame2D
from skeleton.garment_measures import notch_rows, row_exits, sleeve_rows_end
from skeleton.polyline import line_zero_crossing

if TYPE_CHECKING:
    from skeleton.leg_parts import GapProbe

#: A row reaches into a sleeve when its half-width exceeds the body's by this [size units].
ARMPIT_STEP_FRAC = 0.04
#: An armpit lies at least this far [size units] below the neck's point on the axis ...
ARMPIT_MIN_BELOW_NECK_FRAC = 0.08
#: ... and at most this fraction of the axis run (neck to hem) below it.
ARMPIT_MAX_DEPTH_RATIO = 0.55
_ARMPIT_ROW_PX = 0.5
#: Both sides' gaps beside the body this long [size] say long sleeves lie along it
#: (:func:`sleeves_lie_along_body`). Tuning (extended roots 1000-3000, class given as a long
#: sleeve; the tuning photos), on the shorter side: long-sleeved tops the class check
#: rejected 0.24 and 0.32 (a generated top, a photo), 0-0.05 on the rest; other classes'
#: garments at most 0.09 (photos) and 0.17 (237 generated; two more at 0.21 and 0.29 that
#: the armpit rule already took for tops).
SLEEVE_ALONG_BODY_MIN_RUN = 0.2
#: The photo's probe reads a notch from this far [size] below where the mask's notch shows
#: (:func:`photo_notch_apex`; the probe starts tracing 0.03 above its low end, where the
#: notch is open, a few working pixels wide).
PHOTO_NOTCH_LOW_BELOW = 0.06
#: A short sleeve's trace in the photo (:func:`photo_wedge_apex`) must end this close [size]
#: to where it was asked (the body's edge, or the notch's middle): the wedge under a sleeve
#: runs along the body's side. Tuning (extended roots 1000-3000, 20000-20003, short
#: sleeves): traces that found the true armpit ended 0.00-0.05 from it; those that ran on
#: into the body or past the sleeve (chest 0.1-0.2 size high) 0.10-0.16.
WEDGE_MAX_OFF_EDGE = 0.08
#: ... and end at least this far [size] below where it was told to stop: a trace that runs
#: on to its limit (0.08 size under the neck) was stopped there, not at an apex: it followed
#: something that goes on up (a fold, a seam, the shoulder's outline). Tuning (as above):
#: such traces ended 0.004-0.017 under the limit, with the chest then 0.10-0.17 size high.
TRACE_STOPPED_MARGIN = 0.03


def armpit_level(
    mask: np.ndarray,
    frame: Frame2D,
    v_top: float,
    v_bottom: float,
    *,
    gap_probe: GapProbe | None = None,
    closed_wedges: bool = False,
) -> float | None:
    """``v`` of a top's armpit line (where its chest point lies on the axis), or ``None``.

    Each side is measured on its own (:func:`armpit_sides`) and the chest is the mean of the
    two armpits (the point between them on the axis). A rule on the whole width (both
    sleeves together standing out of the body by some margin) puts the chest above the
    armpits when the sleeves narrow gradually towards them (rows near the armpit reach only a
    little beyond the body: simulated cloth), and below them when one side's notch is closed.
    On a real garment the two sides often disagree (sleeves at different angles, one lying
    against the body); the mean halves the error of a side that is wrong. ``None`` when
    neither side shows a sleeve (sleeves lying along the body, not spread).

    ``gap_probe``: the photo's view of a gap (:func:`skeleton.leg_gap.make_gap_probe`), asked
    on each side whose notch shows (:func:`photo_notch_apex`: a long sleeve); with
    ``closed_wedges`` on every side (:func:`photo_wedge_apex`: a short sleeve).
    """
    readings = _armpit_readings(mask, frame, v_top, v_bottom)
    if gap_probe is None:
        read = [r.v_arm for r in readings]
    elif closed_wedges:
        read = [photo_wedge_apex(r, frame, v_top, gap_probe) for r in readings]
    else:
        read = [photo_notch_apex(r, frame, v_top, gap_probe) for r in readings]
    sides = [v for v in read if v is not None]
    if not sides:
        return None
    # np.mean of one or two values: a running sum from 0 (numpy's for fewer than 8), divided.
    total = 0.0
    for v in sides:
        total += v
    return total / len(sides)


def _side_profile(
    mask: np.ndarray, frame: Frame2D, vs: np.ndarray, side: float, reach_px: float
) -> tuple[np.ndarray, np.ndarray]:
    """Half-width and notch gap [size units] of each row ``v`` on one side of the axis.

    The half-width is how far the row runs from the axis before it first leaves the mask;
    the gap is how far it then runs outside before it re-enters the mask (``inf`` when it
    does not): below an armpit that is the notch between the body and the sleeve. ``vs``
    must be evenly spaced. The rows are sampled every :data:`_ARMPIT_ROW_PX` along ``u``
    with one nearest-neighbour affine warp of the mask (a few hundred rows of a few hundred
    samples: gathering them point by point in numpy cost 0.8 ms per top).
    """
    step = _ARMPIT_ROW_PX
    n_t = max(math.ceil(reach_px / step), 2)
    dv_px = (float(vs[1] - vs[0]) if len(vs) > 1 else 0.0) * frame.size
    p0 = frame.origin + float(vs[0]) * frame.size * frame.up
    r = side * step * frame.right
    # Output (row i, column j) samples the mask at p0 + i * dv_px * up + j * step * side * right.
    warp = np.array(
        [[r[0], dv_px * frame.up[0], p0[0]], [r[1], dv_px * frame.up[1], p0[1]]], dtype=np.float64
    )
    inside = cv2.warpAffine(
        mask.astype(np.uint8),
        warp,
        (n_t, len(vs)),
        flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )
    half, gap = row_exits(inside, step, frame.size)
    return half, gap


def armpit_sides(
    mask: np.ndarray, frame: Frame2D, v_top: float, v_bottom: float
) -> tuple[float | None, float | None]:
    """``v`` [size units] of the left and right armpit of a top (``None``: no sleeve seen).

    Rows across the axis (every half pixel from the neck ``v_top`` down to the hem
    ``v_bottom``) are followed outwards on each side. The body's half-width is their median
    over the lower body (55-90 % of the way down); scanning down from the neck, the sleeve's
    rows reach more than :data:`ARMPIT_STEP_FRAC` beyond it, and the armpit is where the
    first such stretch ends. A sleeve that hangs below its armpit leaves a notch between it
    and the body whose width grows linearly below the apex (two straight edges); the notch
    of a working-resolution mask shows only where it is about a pixel wide, below the true
    apex (more so for long sleeves, whose notch is a narrow V), so the apex is found by
    fitting a line to the notch's width over its top 0.12 size and extrapolating it to zero
    width, as for a crotch (:func:`crotch_apex`); at most 0.1 size above the visible notch.
    """
    left, right = _armpit_readings(mask, frame, v_top, v_bottom)
    return (left.v_arm, right.v_arm)


def sleeves_hang_apart(mask: np.ndarray, frame: Frame2D, v_top: float, v_bottom: float) -> bool:
    """Whether both sides show a sleeve with a notch under it (a row that leaves the mask
    beside the body and re-enters it in the sleeve), at a plausible armpit depth.

    Why: that shape belongs to tops (and dresses with sleeves) alone: a skirt's sides run
    down without re-entering the mask, and the gap of trousers and shorts lies on the axis.
    It lets the given class of a top stand where the coarse outline fit takes a top whose
    sleeves hang along the body for a skirt or shorts (the fit's grid, 0.13 size a cell,
    does not see the notch)."""
    left, right = _armpit_readings(mask, frame, v_top, v_bottom)
    return left.v_arm is not None and right.v_arm is not None and left.notch and right.notch


def sleeves_lie_along_body(mask: np.ndarray, frame: Frame2D, v_top: float, v_bottom: float) -> bool:
    """Whether both sides show a gap beside the body (rows that leave the mask beside the
    axis and re-enter it within 0.3 size) over at least :data:`SLEEVE_ALONG_BODY_MIN_RUN`
    along the axis: long sleeves lying along the body.

    Why: such a sleeve is no wider than the body there (the lower rows' width includes it),
    so :func:`sleeves_hang_apart` reads no armpit, and the outline is a skirt's or
    trousers' on the fit's grid; the long gap beside the body still shows, and only a long
    sleeve makes it."""
    return min(_notch_runs(mask, frame, v_top, v_bottom)) >= SLEEVE_ALONG_BODY_MIN_RUN


def _notch_runs(
    mask: np.ndarray, frame: Frame2D, v_top: float, v_bottom: float
) -> tuple[float, float]:
    """Per side (left, right): the longest stretch [size] of consecutive rows across the
    axis that leave the mask beside it and re-enter it within 0.3 size."""
    rows = _rows_across(mask, frame, v_top, v_bottom)
    if rows is None or len(rows[0]) < 2:
        return (0.0, 0.0)
    vs, reach_px = rows
    runs = []
    for side in (-1.0, 1.0):
        half, gap = _side_profile(mask, frame, vs, side, reach_px)
        notched = np.concatenate([[False], (half > 0) & (gap < 0.3), [False]])
        edges = np.flatnonzero(np.diff(notched.astype(np.int8)))
        longest = int((edges[1::2] - edges[::2]).max()) if len(edges) else 0
        runs.append(longest * _ARMPIT_ROW_PX / frame.size)
    return (runs[0], runs[1])


def _rows_across(
    mask: np.ndarray, frame: Frame2D, v_top: float, v_bottom: float
) -> tuple[np.ndarray, float] | None:
    """The rows ``v`` across the axis from the neck ``v_top`` down to ``v_bottom`` (every
    :data:`_ARMPIT_ROW_PX`) and how far [px] a row may run from the axis (to the image's
    farthest corner), or ``None`` when the span is empty."""
    if not v_top > v_bottom:
        return None
    h, w = mask.shape
    corners = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]) - frame.origin
    reach_px = float(np.abs(corners @ frame.right).max()) + 1.0
    return np.arange(v_top, v_bottom, -_ARMPIT_ROW_PX / frame.size), reach_px


@dataclass(frozen=True)
class SideReading:
    """One side's armpit as the mask shows it.

    ``v_arm``: the armpit's ``v`` of :func:`armpit_sides` (``None``: no sleeve seen);
    ``notch``: whether a notch under the sleeve showed; then ``notch_top_v`` is where the
    notch first shows [size] and ``notch_u`` its middle across the axis there [size];
    without a notch, ``edge_u`` is the body's edge [size, signed] on the row below the
    sleeve's rows."""

    v_arm: float | None
    notch: bool = False
    notch_top_v: float = math.nan
    notch_u: float = math.nan
    edge_u: float = math.nan


_NO_SIDE = SideReading(None)


def photo_notch_apex(
    reading: SideReading, frame: Frame2D, v_top: float, gap_probe: GapProbe
) -> float | None:
    """The side's armpit ``v``, raised to the apex of its notch as the photo shows it.

    Why: the notch under a long sleeve hanging against the body is a narrow V whose top the
    working-resolution mask closes, so the mask's armpit lies below the true one (generated
    long sleeves: 0.1-0.2 size). The photo at full resolution still shows the V, as it shows
    a leg gap: the probe traces it up from just below where the mask's notch shows, in a
    band centred on the notch (a frame moved sideways to it). Closing only ever hides the
    notch's top, so the photo's apex is taken only above the mask's reading, and at least
    :data:`ARMPIT_MIN_BELOW_NECK_FRAC` below the neck."""
    if reading.v_arm is None or not reading.notch:
        return reading.v_arm
    return _traced_apex(
        reading.v_arm,
        frame,
        reading.notch_u,
        gap_probe,
        v_low=reading.notch_top_v - PHOTO_NOTCH_LOW_BELOW,
        v_start=reading.notch_top_v,
        v_max=v_top - ARMPIT_MIN_BELOW_NECK_FRAC,
    )


def photo_wedge_apex(
    reading: SideReading, frame: Frame2D, v_top: float, gap_probe: GapProbe
) -> float | None:
    """A short sleeve's armpit ``v``, raised to the apex of the wedge under the sleeve as
    the photo shows it.

    Why: a short sleeve hanging steeply lies against the body: its inner edge runs up along
    the body's side to the armpit, a few millimetres from it (generated: 2-25 mm at the
    opening). The working mask closes that wedge, so either no notch shows and the sleeve's
    rows end at the opening's inner corner, or only the wedge's open end shows; either way
    the mask's armpit lies below the true one (the tuning roots' confident misses: the
    chest 0.10-0.17 size low). At full resolution the wedge still shows: the probe traces
    it up from just under the mask's reading, in a band centred on the body's edge (no
    notch) or the notch's middle. The apex is taken only above the mask's reading (closing
    only hides a wedge's top) and only when the trace ended like a wedge's apex: on the
    body's edge (within :data:`WEDGE_MAX_OFF_EDGE` of where it was asked; a trace that
    wanders off it followed a fold in the body or the floor past the sleeve) and short of
    where it was told to stop (:data:`TRACE_STOPPED_MARGIN` under the limit 0.08 size below
    the neck; a trace stopped there followed something that goes on up)."""
    centre = reading.notch_u if reading.notch else reading.edge_u
    if reading.v_arm is None or math.isnan(centre):
        return reading.v_arm
    # The probe starts tracing 0.03 above its low end: just above the mask's reading.
    return _traced_apex(
        reading.v_arm,
        frame,
        centre,
        gap_probe,
        v_low=reading.v_arm - 0.02,
        v_start=reading.v_arm,
        v_max=v_top - ARMPIT_MIN_BELOW_NECK_FRAC,
        max_off_u=WEDGE_MAX_OFF_EDGE,
        stopped_margin=TRACE_STOPPED_MARGIN,
    )


def _traced_apex(
    v_arm: float,
    frame: Frame2D,
    centre_u: float,
    gap_probe: GapProbe,
    *,
    v_low: float,
    v_start: float,
    v_max: float,
    max_off_u: float = math.inf,
    stopped_margin: float = 0.0,
) -> float:
    """The apex ``v`` the photo's probe traces in a band centred ``centre_u`` [size] off the
    axis, or the mask's ``v_arm`` where the trace is not an apex above it.

    Why one function: a long sleeve's notch and a short sleeve's closed wedge are the same
    reading (a V the working mask closed at its top, traced up at full resolution), and
    closing only ever hides a V's top, so the photo's apex counts only above the mask's
    reading and at most ``v_max - stopped_margin``; a trace ending more than ``max_off_u``
    across from where it was asked followed something else."""
    v_limit = v_max - stopped_margin
    if v_limit <= v_arm:
        return v_arm
    side_frame = Frame2D(frame.origin + centre_u * frame.size * frame.right, frame.up, frame.size)
    seen = gap_probe(side_frame, v_low, v_start, v_max)
    if seen is None or abs(seen[0]) > max_off_u or not v_arm < seen[1] <= v_limit:
        return v_arm
    return seen[1]


def _armpit_readings(
    mask: np.ndarray, frame: Frame2D, v_top: float, v_bottom: float
) -> tuple[SideReading, SideReading]:
    """Per side (left, right): what the mask shows of the armpit (:class:`SideReading`)."""
    none = _NO_SIDE
    rows = _rows_across(mask, frame, v_top, v_bottom)
    if rows is None or len(rows[0]) < 20:
        return (none, none)
    vs, reach_px = rows
    n = len(vs)
    lo, hi = int(0.55 * n), int(0.9 * n)
    out: list[SideReading] = []
    for side in (-1.0, 1.0):
        half, gap = _side_profile(mask, frame, vs, side, reach_px)
        body = float(statistics.median(half[lo:hi].tolist()))
        # The sleeve's widest row in the upper half; its rows end where the body's begin
        # (three rows in a row at the body's width: one ragged row does not end a sleeve).
        # Not the first wide row: a long sleeve hanging down is barely wider than the body
        # at the shoulder, where a row can be "wide" by a pixel.
        last = int(sleeve_rows_end(half, body + ARMPIT_STEP_FRAC, n // 2))
        if last < 0:
            out.append(none)
            continue
        v_arm = 0.5 * float(vs[last] + vs[last + 1])
        notch = _notch_apex(vs, half, gap, body, last)
        apex = None if notch is None else notch[0]
        if apex is not None:
            v_arm = max(v_arm, apex)
        # Implausible depths (a "sleeve" that is the collar, or that ends at the hem) say
        # that this side's sleeve is not spread out; the other side may still be.
        depth = v_top - v_arm
        if depth < ARMPIT_MIN_BELOW_NECK_FRAC or depth > ARMPIT_MAX_DEPTH_RATIO * (
            v_top - v_bottom
        ):
            out.append(none)
            continue
        if notch is None:
            edge = side * float(half[min(last + 1, n - 1)])
            out.append(SideReading(v_arm, edge_u=edge))
        else:
            out.append(SideReading(v_arm, True, notch[1], side * notch[2]))
    return (out[0], out[1])


def _notch_apex(
    vs: np.ndarray, half: np.ndarray, gap: np.ndarray, body: float, last: int
) -> tuple[float, float, float] | None:
    """The notch under a sleeve whose rows end at row ``last``: its apex ``v``, the ``v``
    where it first shows and its middle's distance from the axis there [size] (or
    ``None``)."""
    step_v = float(vs[0] - vs[1])
    # The notch starts within a few rows of the end of the sleeve's rows.
    a, end = notch_rows(half, gap, body, last, round(0.12 / step_v))
    if a < 0 or end - a < 4:
        return None
    x, y = vs[a:end], gap[a:end]
    zero = line_zero_crossing(x, y)
    top = float(vs[a]) + 0.5 * step_v
    # Its middle a few rows down, where it is open.
    k = min(a + 3, end - 1)
    middle = float(half[k] + 0.5 * gap[k])
    if zero is None:
        return top, float(vs[a]), middle
    return float(min(max(zero, top), top + 0.1)), float(vs[a]), middle
