"""Flat garment outlines in metres, with ground-truth semantic parts.

Why a separate geometry layer: the image renderer (:mod:`skeleton.synthetic`), the cloth
simulation (a mesher needs an outline in metres), the plans and the oracle operator all need
the *same* garment shapes and the *same* definition of where each part is, independent of
pixels.

Frame: the garment's own frame, x to the right, y up ("up" points to the neck or the waist),
origin at the area centroid of the outline, units [m]. Left and right are the viewer's, as in
:mod:`skeleton.garment_classes`: ``left_*`` parts have negative x.

Part definitions (ground truth for every name in :data:`skeleton.garment_classes.PARTS`):

- ``neck``: centre of the neckline (its lowest point on the centre line);
- ``hem``: centre of the hem edge;
- ``left_sleeve_end`` / ``right_sleeve_end``: centre of the sleeve opening;
- ``left_leg_end`` / ``right_leg_end``: centre of the leg opening;
- ``waist``: centre of the waist edge;
- ``chest``: the point between the armpits on the body's centre line;
- ``crotch``: the crotch point (where the inner leg edges meet).

Strategy: each class is a handful of key vertices built from randomised, realistic
proportions (right half, mirrored to the left), corners are rounded with a small radius (cloth
has no knife-edge corners and a mesher dislikes them), and the closed outline is resampled to a
uniform vertex spacing of about 1.5 cm, counter-clockwise in the garment frame.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from skeleton.errors import InputError
from skeleton.garment_classes import PARTS, GarmentClass

Variety = Literal["standard", "extended"]
#: The shape families :func:`garment_shape` can draw from (see its docstring).
VARIETIES: tuple[str, ...] = get_args(Variety)

#: Target spacing of the outline's vertices [m].
VERTEX_SPACING_M = 0.015
#: Radius used to round the key corners of an outline [m].
CORNER_RADIUS_M = 0.012


@dataclass(frozen=True)
class GarmentShape:
    """A flat garment outline and its semantic parts, in the garment frame [m].

    Attributes
    ----------
    garment_class:
        The class of the garment.
    outline_m:
        ``(N, 2)`` float array, a simple closed polygon, counter-clockwise with y up, no
        repeated last vertex, vertex spacing about :data:`VERTEX_SPACING_M`.
    parts_m:
        Ground-truth position [m] of every part in ``PARTS[garment_class]``.
    """

    garment_class: GarmentClass
    outline_m: np.ndarray = field(repr=False)
    parts_m: dict[str, tuple[float, float]]

    def __post_init__(self) -> None:
        outline = np.asarray(self.outline_m, dtype=float)
        if outline.ndim != 2 or outline.shape[1] != 2 or len(outline) < 3:
            raise InputError(f"outline_m must be an (N>=3, 2) array, got shape {outline.shape}")
        if not np.all(np.isfinite(outline)):
            raise InputError("outline_m contains non-finite coordinates")
        if _signed_area(outline) <= 0:
            raise InputError("outline_m must be counter-clockwise (positive area, y up)")
        missing = set(PARTS[self.garment_class]) - set(self.parts_m)
        if missing:
            raise InputError(
                f"parts_m of a {self.garment_class.value} lacks {sorted(missing)}; "
                f"it needs {list(PARTS[self.garment_class])}"
            )
        outline.setflags(write=False)
        object.__setattr__(self, "outline_m", outline)

    @property
    def size_m(self) -> float:
        """Square root of the outline's area [m], the garment's scale."""
        return math.sqrt(_signed_area(self.outline_m))

    @property
    def extent_m(self) -> tuple[float, float]:
        """Width and height of the outline's bounding box [m]."""
        span = self.outline_m.max(axis=0) - self.outline_m.min(axis=0)
        return (float(span[0]), float(span[1]))


def garment_shape(
    garment_class: GarmentClass,
    rng: np.random.Generator,
    *,
    size_scale: float = 1.0,
    variety: Variety = "standard",
) -> GarmentShape:
    """Draw a random flat garment of one class.

    Parameters
    ----------
    garment_class:
        Which garment to draw.
    rng:
        Source of randomness (the shape is a pure function of its state).
    size_scale:
        Multiplies every length, e.g. 0.6 for children's clothes; must be in (0, 10].
    variety:
        ``"standard"``: the proportions the pipeline was first built on (and the cloth
        simulation meshes). ``"extended"``: far more shapes, to measure the pipeline on
        garments it was not shaped around: wide short shorts whose legs nearly touch (a
        crotch gap of a few millimetres, inseams of 3-15 cm, slanted hems with side slits),
        trousers with legs together or flared, flared skirts up to a half circle, pleated
        skirts (a zigzag hem), pencil skirts, skirts whose waist edge dips, tops whose sleeves
        point anywhere from near horizontal to lying along the body with a gap of a few
        millimetres, and sleeves longer than the body.

    Returns
    -------
    GarmentShape
        Outline and parts in metres, centred on the outline's area centroid.
    """
    if not (isinstance(size_scale, int | float) and 0.0 < size_scale <= 10.0):
        raise InputError(f"size_scale must be a number in (0, 10], got {size_scale!r}")
    if variety not in VARIETIES:
        raise InputError(f"unknown variety {variety!r}; valid: {', '.join(VARIETIES)}")
    builders = _BUILDERS if variety == "standard" else _EXTENDED_BUILDERS
    try:
        builder = builders[GarmentClass(garment_class)]
    except ValueError:
        valid = ", ".join(c.value for c in GarmentClass)
        raise InputError(f"unknown garment class {garment_class!r}; valid: {valid}") from None
    key_pts, round_mask, parts = builder(rng)
    rounded, keep = _round_corners(key_pts, round_mask, CORNER_RADIUS_M)
    outline = _resample_closed(rounded, keep)
    if _signed_area(outline) < 0:
        outline = outline[::-1].copy()
    centroid = _centroid(outline)
    outline = (outline - centroid) * size_scale
    parts_m = {
        name: (float((x - centroid[0]) * size_scale), float((y - centroid[1]) * size_scale))
        for name, (x, y) in parts.items()
    }
    return GarmentShape(GarmentClass(garment_class), outline, parts_m)


# -- class builders ------------------------------------------------------------------------
# Each returns (key vertices (K, 2) in any orientation, which vertices to round (K,) bool,
# parts in the same coordinates).
_Built = tuple[np.ndarray, np.ndarray, dict[str, tuple[float, float]]]


def _mirror(right: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Left half of a symmetric outline: the right half mirrored and reversed."""
    return [(-x, y) for x, y in reversed(right)]


def _top(rng: np.random.Generator, *, long_sleeves: bool) -> _Built:
    u = rng.uniform
    body_half_w = u(0.17, 0.23)
    hem_half_w = body_half_w * u(0.94, 1.06)
    length = u(0.60, 0.76) if not long_sleeves else u(0.62, 0.78)
    neck_half_w = u(0.065, 0.095)
    neck_depth = u(0.05, 0.10)
    shoulder_drop = u(0.02, 0.05)
    shoulder_half_w = body_half_w + u(-0.01, 0.02)
    armpit_depth = u(0.19, 0.25)
    if long_sleeves:
        sleeve_len = u(0.48, 0.62)
        sleeve_angle = math.radians(u(38.0, 60.0))  # below the horizontal
        opening_w = u(0.08, 0.12)
    else:
        sleeve_len = u(0.09, 0.15)
        sleeve_angle = math.radians(u(22.0, 42.0))
        opening_w = u(0.13, 0.18)
    shoulder = np.array([shoulder_half_w, -shoulder_drop])
    armpit = np.array([body_half_w, -armpit_depth])
    root_mid = 0.5 * (shoulder + armpit)
    axis = np.array([math.cos(sleeve_angle), -math.sin(sleeve_angle)])
    up_side = np.array([math.sin(sleeve_angle), math.cos(sleeve_angle)])
    opening_c = root_mid + sleeve_len * axis
    opening_top = opening_c + 0.5 * opening_w * up_side
    opening_bot = opening_c - 0.5 * opening_w * up_side
    # Right half from the hem's centre going counter-clockwise up to the neckline's centre.
    right: list[tuple[float, float]] = [
        (hem_half_w, -length),
        (float(armpit[0]), float(armpit[1])),
        (float(opening_bot[0]), float(opening_bot[1])),
        (float(opening_top[0]), float(opening_top[1])),
        (float(shoulder[0]), float(shoulder[1])),
    ]
    n_neck = 10
    neck_right = [
        (neck_half_w * math.cos(t), -neck_depth * math.sin(t))
        for t in np.linspace(0.0, math.pi / 2, n_neck)
    ]
    half = right + neck_right[:-1]  # ends just before the neckline's centre
    pts = [(0.0, -length), *half, (0.0, -neck_depth), *_mirror(half)]
    round_mask = np.ones(len(pts), dtype=bool)
    # The neckline is already a curve: don't round its samples; do round the collar corner.
    for i, p in enumerate(pts):
        if abs(p[1]) < neck_depth + 1e-9 and abs(p[0]) < neck_half_w - 1e-9:
            round_mask[i] = False
    round_mask[0] = False
    parts = {
        "neck": (0.0, -neck_depth),
        "hem": (0.0, -length),
        "chest": (0.0, -armpit_depth),
        "right_sleeve_end": (float(opening_c[0]), float(opening_c[1])),
        "left_sleeve_end": (float(-opening_c[0]), float(opening_c[1])),
    }
    return np.array(pts, dtype=float), round_mask, parts


def _short_sleeve_top(rng: np.random.Generator) -> _Built:
    return _top(rng, long_sleeves=False)


def _long_sleeve_top(rng: np.random.Generator) -> _Built:
    return _top(rng, long_sleeves=True)


def _legged(rng: np.random.Generator, *, long_legs: bool) -> _Built:
    u = rng.uniform
    waist_half_w = u(0.17, 0.23)
    hip_half_w = waist_half_w + u(0.005, 0.03)
    hip_depth = u(0.15, 0.22)
    if long_legs:
        length = u(0.90, 1.10)
        crotch_depth = u(0.25, 0.33)
        spread = u(0.0, 0.07)
        opening_w = u(0.15, 0.22)
    else:
        length = u(0.40, 0.55)
        crotch_depth = u(0.24, 0.31)
        spread = u(0.02, 0.08)
        opening_w = u(0.22, 0.30)
    outer_hem_x = hip_half_w + spread
    inner_hem_x = outer_hem_x - opening_w
    min_gap = 0.025
    if inner_hem_x < min_gap:
        inner_hem_x = min_gap
    right = [
        (0.0, 0.0),
        (waist_half_w, 0.0),
        (hip_half_w, -hip_depth),
        (outer_hem_x, -length),
        (inner_hem_x, -length),
        (0.0, -crotch_depth),
    ]
    # Waist centre, right side down, right leg, crotch, left leg, left side up.
    pts = right + [(-x, y) for x, y in reversed(right[1:-1])]
    round_mask = np.ones(len(pts), dtype=bool)
    round_mask[0] = False  # waist centre lies on a straight edge
    round_mask[5] = False  # the crotch point stays sharp: it is a ground-truth part
    leg_end_x = 0.5 * (outer_hem_x + inner_hem_x)
    parts = {
        "waist": (0.0, 0.0),
        "crotch": (0.0, -crotch_depth),
        "right_leg_end": (leg_end_x, -length),
        "left_leg_end": (-leg_end_x, -length),
    }
    return np.array(pts, dtype=float), round_mask, parts


def _trousers(rng: np.random.Generator) -> _Built:
    return _legged(rng, long_legs=True)


def _shorts(rng: np.random.Generator) -> _Built:
    return _legged(rng, long_legs=False)


def _skirt(rng: np.random.Generator) -> _Built:
    u = rng.uniform
    waist_half_w = u(0.16, 0.22)
    length = u(0.40, 0.80)
    hem_half_w = waist_half_w + length * u(0.15, 0.55)
    sag = u(0.0, 0.06)  # the hem edge bulges down in an arc (A-line skirts lie that way)
    n_hem = 15
    xs = np.linspace(hem_half_w, -hem_half_w, n_hem)
    hem = [(float(x), float(-length - sag * (1 - (x / hem_half_w) ** 2))) for x in xs]
    pts = [(0.0, 0.0), (-waist_half_w, 0.0), *hem[::-1], (waist_half_w, 0.0)]
    round_mask = np.zeros(len(pts), dtype=bool)
    round_mask[[1, 2, len(pts) - 2, len(pts) - 1]] = True
    parts = {"waist": (0.0, 0.0), "hem": (0.0, -length - sag)}
    return np.array(pts, dtype=float), round_mask, parts


_BUILDERS = {
    GarmentClass.SHORT_SLEEVE_TOP: _short_sleeve_top,
    GarmentClass.LONG_SLEEVE_TOP: _long_sleeve_top,
    GarmentClass.TROUSERS: _trousers,
    GarmentClass.SHORTS: _shorts,
    GarmentClass.SKIRT: _skirt,
}


# -- extended families (variety="extended") -------------------------------------------------
def _sleeve_quad(
    rng: np.random.Generator,
    shoulder: np.ndarray,
    armpit: np.ndarray,
    side_dir: np.ndarray,
    *,
    length: float,
    opening_w: float,
    angle_deg: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Opening bottom (inner), top (outer) and centre of a sleeve of ``length`` [m] hanging
    ``angle_deg`` below the horizontal from its root (shoulder to armpit).

    A sleeve steeper than the body's side would cross it: then its inner edge runs down
    beside the side (unit ``side_dir``, armpit to hem corner) to a gap of 2-25 mm at the
    opening, the wedge between a sleeve lying along the body and the body."""
    a = math.radians(angle_deg)
    root_mid = 0.5 * (shoulder + armpit)
    axis = np.array([math.cos(a), -math.sin(a)])
    up_side = np.array([math.sin(a), math.cos(a)])
    centre = root_mid + length * axis
    bottom = centre - 0.5 * opening_w * up_side
    inner = bottom - armpit
    side_normal = np.array([-side_dir[1], side_dir[0]])  # outward (+x) for a side going down
    if side_normal[0] < 0:
        side_normal = -side_normal
    gap = float(np.dot(inner, side_normal))
    min_gap = float(rng.uniform(0.002, 0.025))
    if gap < min_gap:
        # Place the inner edge's end beside the side line, at the sleeve's reach down it.
        reach = float(np.dot(inner, side_dir))
        bottom = armpit + reach * side_dir + min_gap * side_normal
        inner = bottom - armpit
        d = inner / float(np.linalg.norm(inner))
        out = np.array([-d[1], d[0]]) if -d[1] > 0 else np.array([d[1], -d[0]])
        top = bottom + opening_w * out
        return bottom, top, 0.5 * (bottom + top)
    return bottom, centre + 0.5 * opening_w * up_side, centre


def _top_extended(rng: np.random.Generator, *, long_sleeves: bool) -> _Built:
    u = rng.uniform
    body_half_w = u(0.15, 0.26)
    hem_half_w = body_half_w * u(0.9, 1.15)
    length = u(0.55, 0.80)
    neck_half_w = u(0.055, 0.10)
    neck_depth = u(0.03, 0.12)
    shoulder_drop = u(0.01, 0.06)
    shoulder_half_w = body_half_w + u(-0.015, 0.02)
    armpit_depth = u(0.17, 0.27)
    if long_sleeves:
        sleeve_len = u(0.45, 0.70)
        sleeve_angle = u(15.0, 90.0)  # from near horizontal to along the body
        opening_w = u(0.07, 0.12)
    else:
        sleeve_len = u(0.07, 0.20)
        sleeve_angle = u(10.0, 60.0)
        opening_w = u(0.11, 0.19)
    shoulder = np.array([shoulder_half_w, -shoulder_drop])
    armpit = np.array([body_half_w, -armpit_depth])
    hem_corner = np.array([hem_half_w, -length])
    side = hem_corner - armpit
    side_dir = side / float(np.linalg.norm(side))
    bottom, top, centre = _sleeve_quad(
        rng,
        shoulder,
        armpit,
        side_dir,
        length=sleeve_len,
        opening_w=opening_w,
        angle_deg=sleeve_angle,
    )
    right: list[tuple[float, float]] = [
        (hem_half_w, -length),
        (float(armpit[0]), float(armpit[1])),
        (float(bottom[0]), float(bottom[1])),
        (float(top[0]), float(top[1])),
        (float(shoulder[0]), float(shoulder[1])),
    ]
    n_neck = 10
    neck_right = [
        (neck_half_w * math.cos(t), -neck_depth * math.sin(t))
        for t in np.linspace(0.0, math.pi / 2, n_neck)
    ]
    half = right + neck_right[:-1]
    pts = [(0.0, -length), *half, (0.0, -neck_depth), *_mirror(half)]
    round_mask = np.ones(len(pts), dtype=bool)
    for i, p in enumerate(pts):
        if abs(p[1]) < neck_depth + 1e-9 and abs(p[0]) < neck_half_w - 1e-9:
            round_mask[i] = False
    round_mask[0] = False
    parts = {
        "neck": (0.0, -neck_depth),
        "hem": (0.0, -length),
        "chest": (0.0, -armpit_depth),
        "right_sleeve_end": (float(centre[0]), float(centre[1])),
        "left_sleeve_end": (float(-centre[0]), float(centre[1])),
    }
    return np.array(pts, dtype=float), round_mask, parts


def _legged_extended(rng: np.random.Generator, *, long_legs: bool) -> _Built:
    u = rng.uniform
    waist_half_w = u(0.16, 0.27)
    hip_half_w = waist_half_w + u(0.0, 0.05)
    if long_legs:
        crotch_depth = u(0.22, 0.34)
        length = crotch_depth + u(0.60, 0.85)
        spread = u(-0.02, 0.15)  # tapered to flared legs
        gap_x = u(0.003, 0.06)  # half the gap between the hems: legs together to apart
        slant = 0.0
    else:
        crotch_depth = u(0.20, 0.34)
        length = crotch_depth + u(0.03, 0.17)  # inseams of 3-17 cm: wide short shorts
        spread = u(0.0, 0.10)
        gap_x = u(0.002, 0.05)
        slant = u(0.0, 0.06) if rng.random() < 0.4 else 0.0  # side slits: outer corner higher
    hip_depth = min(u(0.12, 0.22), length - slant - 0.04)
    outer_hem_x = hip_half_w + spread
    inner_hem_x = gap_x
    right = [
        (0.0, 0.0),
        (waist_half_w, 0.0),
        (hip_half_w, -hip_depth),
        (outer_hem_x, -length + slant),
        (inner_hem_x, -length),
        (0.0, -crotch_depth),
    ]
    pts = right + [(-x, y) for x, y in reversed(right[1:-1])]
    round_mask = np.ones(len(pts), dtype=bool)
    round_mask[0] = False
    round_mask[5] = False
    leg_end = (0.5 * (outer_hem_x + inner_hem_x), -length + 0.5 * slant)
    parts = {
        "waist": (0.0, 0.0),
        "crotch": (0.0, -crotch_depth),
        "right_leg_end": (float(leg_end[0]), float(leg_end[1])),
        "left_leg_end": (float(-leg_end[0]), float(leg_end[1])),
    }
    return np.array(pts, dtype=float), round_mask, parts


def _skirt_extended(rng: np.random.Generator) -> _Built:
    u = rng.uniform
    waist_half_w = u(0.14, 0.24)
    length = u(0.35, 0.85)
    kind = rng.random()
    if kind < 0.25:  # pencil
        hem_half_w = waist_half_w * u(0.9, 1.15)
        sag = u(0.0, 0.02)
    else:  # A-line to a flat-laid half circle
        hem_half_w = waist_half_w + length * u(0.15, 1.0)
        sag = u(0.0, 0.25) * (hem_half_w - waist_half_w)
    dip = u(0.0, 0.03) if rng.random() < 0.4 else 0.0  # the waist edge curving down
    n_pleats = int(rng.integers(8, 21)) if rng.random() < 0.35 else 0
    pleat_amp = u(0.008, 0.025)
    n_hem = max(15, 4 * n_pleats + 1)
    xs = np.linspace(hem_half_w, -hem_half_w, n_hem)
    hem = []
    for i, x in enumerate(xs):
        y = -length - sag * (1 - (x / hem_half_w) ** 2)
        if n_pleats and 0 < i < n_hem - 1:
            y += pleat_amp * (0.5 - 0.5 * math.cos(2 * math.pi * n_pleats * i / (n_hem - 1)))
        hem.append((float(x), float(y)))
    n_waist = 7
    waist = [
        (float(x), float(-dip * (1 - (x / waist_half_w) ** 2)))
        for x in np.linspace(-waist_half_w, waist_half_w, n_waist)
    ]
    centre_hem = hem[n_hem // 2]
    # Waist centre first, then leftwards along the waist, down the hem, back to the right.
    pts = [waist[n_waist // 2], *waist[n_waist // 2 - 1 :: -1], *hem[::-1]]
    pts += waist[-1 : n_waist // 2 : -1]
    round_mask = np.zeros(len(pts), dtype=bool)
    left_corner = n_waist // 2
    right_corner = len(pts) - (n_waist // 2)
    round_mask[[left_corner, left_corner + 1, right_corner - 1, right_corner]] = True
    parts = {"waist": (0.0, -dip), "hem": (0.0, float(centre_hem[1]))}
    return np.array(pts, dtype=float), round_mask, parts


_EXTENDED_BUILDERS = {
    GarmentClass.SHORT_SLEEVE_TOP: lambda rng: _top_extended(rng, long_sleeves=False),
    GarmentClass.LONG_SLEEVE_TOP: lambda rng: _top_extended(rng, long_sleeves=True),
    GarmentClass.TROUSERS: lambda rng: _legged_extended(rng, long_legs=True),
    GarmentClass.SHORTS: lambda rng: _legged_extended(rng, long_legs=False),
    GarmentClass.SKIRT: _skirt_extended,
}


# -- polygon helpers -----------------------------------------------------------------------
def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _centroid(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2.0
    return np.array([((x + xn) * cross).sum() / (6 * a), ((y + yn) * cross).sum() / (6 * a)])


def _round_corners(
    pts: np.ndarray, round_mask: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Replace flagged corners by a quadratic Bezier arc that starts and ends ``radius`` away
    (at most 40% of the adjacent edges) from the corner.

    Returns the new vertices and a flag per vertex: True for the unrounded input vertices,
    which resampling keeps exactly (sharp corners such as the crotch, and part positions)."""
    out: list[np.ndarray] = []
    keep: list[bool] = []
    n = len(pts)
    for i in range(n):
        p = pts[i]
        prev, nxt = pts[i - 1], pts[(i + 1) % n]
        d0, d1 = prev - p, nxt - p
        l0, l1 = float(np.linalg.norm(d0)), float(np.linalg.norm(d1))
        if not round_mask[i] or l0 < 1e-9 or l1 < 1e-9:
            out.append(p)
            keep.append(True)
            continue
        r = min(radius, 0.4 * l0, 0.4 * l1)
        a, b = p + d0 / l0 * r, p + d1 / l1 * r
        for t in np.linspace(0.0, 1.0, 5):
            out.append((1 - t) ** 2 * a + 2 * (1 - t) * t * p + t**2 * b)
            keep.append(False)
    return np.array(out, dtype=float), np.array(keep, dtype=bool)


def _resample_closed(
    pts: np.ndarray, keep: np.ndarray, spacing: float = VERTEX_SPACING_M
) -> np.ndarray:
    """Resample a closed polyline at a near-uniform arc-length spacing.

    The vertices flagged in ``keep`` stay exactly; each stretch between two kept vertices is
    cut into equal pieces of about ``spacing``."""
    closed = np.vstack([pts, pts[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    perimeter = float(s[-1])
    kept_s = [float(v) for v in s[:-1][keep]] if keep.any() else [0.0]
    bounds = [*kept_s, kept_s[0] + perimeter]
    ts: list[np.ndarray] = []
    for a, b in itertools.pairwise(bounds):
        length = b - a
        if length < 1e-12:
            continue
        n = max(1, round(length / spacing), math.ceil(length / (1.3 * spacing)))
        ts.append(np.linspace(a, b, n, endpoint=False))
    t = np.mod(np.concatenate(ts), perimeter)
    x = np.interp(t, s, closed[:, 0])
    y = np.interp(t, s, closed[:, 1])
    return np.column_stack([x, y])
