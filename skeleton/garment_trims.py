"""The trims a generated garment with a waist wears: a waistband, and a stitched hem.

Why: a skirt, trousers or shorts laid flat shows its way up in the cloth where its outline
does not (a straight skirt is a rectangle either way up): a band of doubled cloth along the
waist, 2-7 cm deep, usually closed by a seam line, sometimes elastic (gathered), with belt
loops, a button or a drawstring, of the garment's own cloth and pattern or of a plain or
another shade. Hems are folded and stitched too, a fainter line a few centimetres above the
edge. The real photos' skirts, trousers and shorts all show one; some barely (a black skirt's
band is a faint seam). Without trims the generator's skirts had no way up at all.

Geometry in the garment frame [m] (x right, y up, origin at the outline's area centroid, as
:mod:`skeleton.garment_shapes`): the waistband covers the points of the garment's central
width less than ``width_m`` below the outline's top edge at their ``x`` (so it follows a waist
that dips), the hem line lies ``hem_line_m`` above the bottom edge where that edge is the hem.
Painting happens on the garment's appearance before it is composited through its alpha, so
whatever the masks paint outside the garment is never seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skeleton.garment_classes import GarmentClass

#: The classes with a waist, which the generator dresses in a waistband.
WAISTED_CLASSES = (GarmentClass.SKIRT, GarmentClass.TROUSERS, GarmentClass.SHORTS)
#: How a band looks: ``same`` cloth (pattern and all, a seam and a slight shade), a plain
#: ``shade`` of the main colour, a ``contrast`` colour (a navy band on striped shorts), or a
#: ``faint`` band that only a faint seam shows (a black skirt's).
BAND_KINDS = ("same", "shade", "contrast", "faint")
_BAND_KIND_P = (0.45, 0.3, 0.1, 0.15)


@dataclass(frozen=True)
class Trims:
    """A waistband and hem line as drawn (see :func:`draw_trims`); lengths [m], shades are
    multipliers of the cloth's colour (1 = unchanged)."""

    kind: str
    width_m: float
    band_shade: float
    band_colour: tuple[float, float, float] | None
    seam_shade: float
    seam_w_m: float
    top_stitch_shade: float
    gather_amp: float
    gather_period_m: float
    loops: int
    button: bool
    cords: bool
    hem_line_m: float | None
    hem_shade: float


def draw_trims(rng: np.random.Generator, garment_class: GarmentClass) -> Trims | None:
    """A random waistband and hem for a garment of ``garment_class`` (``None`` for a top).

    Proportions (per class where they differ): band 2.5-7 cm; a seam at its lower edge in
    90 % of bands (darker 0.65-0.9 of the cloth or, one in five, lighter 1.1-1.25; a faint
    band's 0.9-0.96); a top stitch 5 mm below the edge in 40 %; elastic gathers in 30 % of
    skirts and shorts, 10 % of trousers; belt loops on 50 % of trousers, 30 % of shorts, 20 %
    of skirts; a button on 50 % of trousers and 20 % of skirts; a drawstring on 30 % of
    shorts; a hem line 1.2-3.5 cm above the hem on 60 % (0.7-0.95 of the cloth, one in five
    lighter 1.1-1.25): the real photos' hems read as strong as their waistbands (a denim
    skirt's frayed hem, a pair of shorts' folded one), so a band cue must not take any edge
    near an end for a waistband."""
    if garment_class not in WAISTED_CLASSES:
        return None
    u = rng.uniform
    kind = str(rng.choice(BAND_KINDS, p=_BAND_KIND_P))
    width = float(u(0.025, 0.07))
    if kind == "same":
        band_shade = float(u(0.9, 1.1))
    elif kind == "shade":
        band_shade = float(u(0.78, 0.93) if rng.random() < 0.6 else u(1.07, 1.22))
    elif kind == "faint":
        band_shade = float(u(0.97, 1.03))
    else:
        band_shade = 1.0
    band_colour = None
    if kind == "contrast":
        r, g, b = (float(v) for v in u(20, 235, 3))
        band_colour = (r, g, b)
    if kind == "faint":
        seam = float(u(0.9, 0.96))
    elif rng.random() < 0.9:
        seam = float(u(0.65, 0.9) if rng.random() < 0.8 else u(1.1, 1.25))
    else:
        seam = 1.0
    top_stitch = float(u(0.8, 0.92)) if rng.random() < 0.4 else 1.0
    gather_p = 0.1 if garment_class is GarmentClass.TROUSERS else 0.3
    gathers = rng.random() < gather_p
    loops_p = {GarmentClass.TROUSERS: 0.5, GarmentClass.SHORTS: 0.3}.get(garment_class, 0.2)
    loops = int(rng.integers(4, 7)) if rng.random() < loops_p else 0
    button_p = {GarmentClass.TROUSERS: 0.5, GarmentClass.SKIRT: 0.2}.get(garment_class, 0.0)
    button = bool(rng.random() < button_p)
    cords = garment_class is GarmentClass.SHORTS and bool(rng.random() < 0.3)
    hem = float(u(0.012, 0.035)) if rng.random() < 0.6 else None
    return Trims(
        kind=kind,
        width_m=width,
        band_shade=band_shade,
        band_colour=band_colour,
        seam_shade=seam,
        seam_w_m=float(u(0.0015, 0.004)),
        top_stitch_shade=top_stitch,
        gather_amp=float(u(0.04, 0.12)) if gathers else 0.0,
        gather_period_m=float(u(0.01, 0.025)),
        loops=loops,
        button=button,
        cords=cords,
        hem_line_m=hem,
        hem_shade=float(u(0.7, 0.95) if rng.random() < 0.8 else u(1.1, 1.25)),
    )


def edge_heights(outline_m: np.ndarray, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The outline's top and bottom edge [m] over each ``x`` of ``xs`` (``(K,)``): the
    highest and lowest crossing of the vertical line there (NaN where none crosses)."""
    p = np.asarray(outline_m, dtype=float)
    q = np.roll(p, -1, axis=0)
    x0, y0, x1, y1 = p[:, 0], p[:, 1], q[:, 0], q[:, 1]
    lo, hi = np.minimum(x0, x1), np.maximum(x0, x1)
    x = np.asarray(xs, dtype=float)[:, None]
    span = (x >= lo) & (x < hi)
    dx = np.where(x1 != x0, x1 - x0, 1.0)
    y = y0 + (x - x0) / dx * (y1 - y0)
    top = np.where(span, y, -np.inf).max(axis=1)
    bottom = np.where(span, y, np.inf).min(axis=1)
    top[~np.isfinite(top)] = np.nan
    bottom[~np.isfinite(bottom)] = np.nan
    return top, bottom


def paint_trims(
    img: np.ndarray,
    u_m: np.ndarray,
    v_m: np.ndarray,
    trims: Trims,
    outline_m: np.ndarray,
    colour: np.ndarray,
    *,
    px_per_m: float,
) -> np.ndarray:
    """``img`` (``(H, W, 3)`` float32 RGB, the cloth's appearance) with the trims painted on.

    ``u_m``, ``v_m``: garment coordinates [m] of the pixels (``(H, W)``); ``colour``: the
    cloth's main colour (a band that does not keep the pattern is of it); ``px_per_m``: the
    pixels' scale, so that lines stay at least a pixel wide."""
    out = np.array(img, dtype=np.float32)
    pts = np.asarray(outline_m, dtype=float)
    top_y = float(pts[:, 1].max())
    xs = np.linspace(float(pts[:, 0].min()), float(pts[:, 0].max()), 256)
    top, bottom = edge_heights(pts, xs)
    centre_top = float(np.interp(0.0, xs, top))
    # The waist's half width: the outline's reach at the height of the waist's lowest point.
    waist = pts[pts[:, 1] >= min(centre_top, top_y) - 0.002]
    half_w = float(np.abs(waist[:, 0]).max()) + 0.03
    top_filled = np.where(np.isnan(top), top_y, top)
    depth = np.interp(u_m, xs, top_filled).astype(np.float32) - v_m  # below the top edge [m]
    inside_w = np.abs(u_m) <= half_w
    band = inside_w & (depth < trims.width_m)
    line_w = max(trims.seam_w_m, 1.2 / px_per_m)
    if trims.band_colour is not None:
        out[band] = np.asarray(trims.band_colour, np.float32)
    elif trims.kind == "shade":
        out[band] = colour.astype(np.float32) * np.float32(trims.band_shade)
    else:
        out[band] *= np.float32(trims.band_shade)
    factor = np.ones(u_m.shape, np.float32)
    if trims.gather_amp > 0:
        ripple = 1.0 + trims.gather_amp * np.sin(u_m * (2 * math.pi / trims.gather_period_m))
        factor = np.where(band, ripple.astype(np.float32), factor)
    seam = inside_w & (np.abs(depth - trims.width_m) < 0.5 * line_w)
    factor = np.where(seam, np.float32(trims.seam_shade), factor)
    stitch = inside_w & (np.abs(depth - 0.005) < 0.5 * max(0.0012, 1.0 / px_per_m))
    factor = np.where(stitch, np.float32(trims.top_stitch_shade), factor)
    if trims.loops:
        loop_xs = np.linspace(-0.8, 0.8, trims.loops) * (half_w - 0.03)
        near = np.min(np.abs(u_m[..., None] - loop_xs), axis=-1)
        loop = (near < 0.006) & (depth > -0.001) & (depth < trims.width_m + 0.006)
        edge = loop & (near > 0.006 - max(0.0015, 1.0 / px_per_m))
        factor = np.where(loop, np.float32(1.06), factor)
        factor = np.where(edge, np.float32(0.75), factor)
    if trims.button:
        r2 = (u_m - 0.02) ** 2 + (depth - 0.5 * trims.width_m) ** 2
        radius = min(0.3 * trims.width_m, 0.009)
        factor = np.where(r2 < radius**2, np.float32(0.6), factor)
    if trims.cords:
        cord = (np.minimum(np.abs(u_m - 0.015), np.abs(u_m + 0.015)) < 0.003) & (
            (depth > 0.5 * trims.width_m) & (depth < trims.width_m + 0.08)
        )
        out[cord] = np.float32(230.0)
    if trims.hem_line_m is not None:
        bottom_filled = np.where(np.isnan(bottom), top_y, bottom)
        low = float(np.nanmin(bottom))
        # Only where the bottom edge is the hem (not a leg gap's crotch above it).
        hem_xs = np.where(bottom_filled < low + 0.08, bottom_filled, np.nan)
        b = np.interp(u_m, xs, np.where(np.isnan(hem_xs), np.inf, hem_xs)).astype(np.float32)
        height = v_m - b
        hem = np.abs(height - trims.hem_line_m) < 0.5 * max(0.0015, 1.2 / px_per_m)
        factor = np.where(hem, np.float32(trims.hem_shade), factor)
    out *= factor[..., None]
    return out
