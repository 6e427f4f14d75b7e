"""Synthetic photos of flat garments with ground truth, for tests and benchmarks.

Why: the skeleton stages need many images with *known* masks and part positions (sleeve ends,
leg ends, hem, neck, waist) over every pose, size, colour, pattern and background we care
about; real photos have no such labels. The shapes come from :mod:`skeleton.garment_shapes`
(metres, garment frame); this module places them in an image and paints a plausible scene.

Conventions: pixel coordinates are ``(x, y)`` [px], x to the right, y down. ``rotation_deg`` is
the angle of the garment's "up" axis (towards neck or waist) from image -y, counter-clockwise
as seen on screen, the same convention as :class:`skeleton.graph.GarmentFrame`'s ``angle_rad``.
Left and right follow :mod:`skeleton.garment_classes` (the viewer's left).

What makes the scenes hard on purpose: patterned garments (stripes, dots, prints) vary in colour
inside the garment, backgrounds are textured (wood grain, bed sheets with folds, blankets, tiles
with grout, patterned floors), the light is uneven (gradient, vignette), the garment casts a
soft shadow and has soft wrinkle shading, and there is sensor noise and sometimes blur. What is
avoided on purpose: a garment of the same colour as its background (the garment's main colour
is at least :data:`MIN_CONTRAST_LAB` in CIE Lab from 98% of the surface's colours, pattern colours
at least 20), which no colour-based method can separate; the extended variety comes closer
(:data:`LOW_CONTRAST_LAB`, 12-22) in some scenes, as beige shorts on a beige carpet do.

Everything is drawn from the ``rng`` passed in, so one seed gives one image; rendering a
640x480 scene takes a few milliseconds (low-resolution noise fields upscaled with OpenCV,
vectorised numpy everywhere else).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Literal, get_args

import cv2
import numpy as np

from skeleton.errors import InputError
from skeleton.garment_classes import GarmentClass
from skeleton.garment_shapes import VARIETIES, GarmentShape, Variety, garment_shape
from skeleton.garment_trims import WAISTED_CLASSES, Trims, draw_trims, paint_trims

XY = tuple[float, float]
Pattern = Literal["plain", "stripes", "dots", "print", "gingham", "floral"]
Background = Literal["table", "bed", "blanket", "tiles", "floor"]
#: The patterns the standard variety draws from.
PATTERNS: tuple[str, ...] = ("plain", "stripes", "dots", "print")
#: Every pattern; the extended variety draws from all of them.
ALL_PATTERNS: tuple[str, ...] = get_args(Pattern)
BACKGROUNDS: tuple[str, ...] = get_args(Background)

#: Minimum CIE Lab distance between the garment's and the background's mean colours.
MIN_CONTRAST_LAB = 30.0
#: The extended variety's low-contrast scenes: the garment's main colour is this far (CIE Lab)
#: from 98% of the surface's colours (beige on a beige carpet, white on a white sheet) ...
LOW_CONTRAST_LAB = (12.0, 22.0)
#: ... in this share of its scenes.
LOW_CONTRAST_SHARE = 0.3
#: Default range of the random rotation [deg] (the extended variety turns garments +-180).
ROTATION_RANGE_DEG = 30.0
#: Margin kept free around the garment, as a fraction of the image's smaller side.
MARGIN_FRAC = 0.04


@dataclass(frozen=True)
class SyntheticGarment:
    """A rendered garment scene and its ground truth.

    Attributes
    ----------
    image_rgb:
        ``(H, W, 3)`` uint8 RGB image.
    mask:
        ``(H, W)`` bool ground-truth garment mask.
    parts_xy:
        Ground-truth part positions [px] (x right, y down), one per name in
        ``PARTS[garment_class]``.
    outline_xy:
        ``(N, 2)`` float outline [px] of the garment.
    shape:
        The garment's shape in metres.
    garment_class, rotation_deg, scale_px_per_m, centre_xy, pattern, background:
        The pose and scene that were drawn; ``centre_xy`` is the image position of the
        shape's origin (its area centroid).
    trims:
        The waistband and hem line painted on (:mod:`skeleton.garment_trims`; the extended
        variety's skirts, trousers and shorts), else ``None``.
    """

    image_rgb: np.ndarray = field(repr=False)
    mask: np.ndarray = field(repr=False)
    parts_xy: dict[str, XY]
    outline_xy: np.ndarray = field(repr=False)
    shape: GarmentShape = field(repr=False)
    garment_class: GarmentClass
    rotation_deg: float
    scale_px_per_m: float
    centre_xy: XY
    pattern: str
    background: str
    trims: Trims | None = None

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` [px]."""
        return (int(self.image_rgb.shape[1]), int(self.image_rgb.shape[0]))


def place_shape_in_image(
    shape: GarmentShape, *, centre_xy: XY, rotation_deg: float, scale_px_per_m: float
) -> tuple[np.ndarray, dict[str, XY]]:
    """Map a shape from its garment frame [m] to image pixels.

    The garment's origin goes to ``centre_xy``, its "up" (+y) axis is turned ``rotation_deg``
    counter-clockwise on screen from image -y, and metres become ``scale_px_per_m`` pixels.

    Returns
    -------
    outline_xy:
        ``(N, 2)`` float outline [px].
    parts_xy:
        Part positions [px].
    """
    if not (math.isfinite(scale_px_per_m) and scale_px_per_m > 0):
        raise InputError(f"scale_px_per_m must be positive and finite, got {scale_px_per_m!r}")
    if not math.isfinite(rotation_deg):
        raise InputError(f"rotation_deg must be finite, got {rotation_deg!r}")
    a = math.radians(rotation_deg)
    c, s = math.cos(a), math.sin(a)
    # Image directions of the garment's +x (right) and +y (up) axes, as in GarmentFrame.
    m = scale_px_per_m * np.array([[c, -s], [-s, -c]])  # columns: right, up
    origin = np.asarray(centre_xy, dtype=float)
    outline_xy = shape.outline_m @ m.T + origin
    parts_xy = {}
    for name, p in shape.parts_m.items():
        q = m @ np.asarray(p) + origin
        parts_xy[name] = (float(q[0]), float(q[1]))
    return outline_xy, parts_xy


def generate_garment(
    garment_class: GarmentClass,
    rng: np.random.Generator,
    *,
    image_size: tuple[int, int] = (640, 480),
    rotation_deg: float | None = None,
    scale_px_per_m: float | None = None,
    centre_xy: XY | None = None,
    pattern: Pattern | None = None,
    background: Background | None = None,
    colour_rgb: tuple[int, int, int] | None = None,
    size_scale: float | None = None,
    shadow: bool | None = None,
    blur: bool | None = None,
    noise_sigma: float | None = None,
    variety: Variety = "standard",
    trims: bool | None = None,
) -> SyntheticGarment:
    """Render one random flat garment on a random surface.

    Every option left at ``None`` is drawn from ``rng``.

    Parameters
    ----------
    garment_class:
        Which garment.
    rng:
        Source of randomness; the scene is a pure function of its state.
    image_size:
        ``(width, height)`` [px], each in [32, 8192].
    rotation_deg:
        Garment rotation, counter-clockwise on screen (default uniform in +-30 deg).
    scale_px_per_m:
        Image scale (default: the garment spans 45-85% of what fits in the image).
    centre_xy:
        Image position [px] of the garment's centre (default: random, garment fully inside
        the image with a margin). An explicit centre may put the garment partly outside.
    pattern, background:
        Garment pattern and supporting surface.
    colour_rgb:
        Main garment colour (default: random, contrasting with the background). A given
        colour on a random background redraws the background when it would camouflage it.
    size_scale:
        Garment size factor passed to :func:`garment_shape` (default uniform 0.7-1.15).
    shadow, blur:
        Whether to draw a soft drop shadow (default 70%) and to blur slightly (default 30%).
    noise_sigma:
        Standard deviation of the sensor noise [grey levels] (default uniform 1-4).
    variety:
        ``"standard"`` (the default scenes) or ``"extended"``: the shapes of
        :func:`skeleton.garment_shapes.garment_shape`'s extended variety, rotations of
        +-180 deg, gingham and floral patterns besides the others, and in
        :data:`LOW_CONTRAST_SHARE` of the scenes a main colour only :data:`LOW_CONTRAST_LAB`
        from the surface's; its skirts, trousers and shorts wear a waistband (and often a
        stitched hem, :mod:`skeleton.garment_trims`). A draw of the standard variety is the
        same as before this option.
    trims:
        Whether a skirt, trousers or shorts wear a waistband and hem line (default: in the
        extended variety). ``False`` draws the scene as it was before garments wore them
        (every other draw is the same either way: the trims come from a child of ``rng``).
    """
    # Longer than the stages it calls only by its parameters' documentation.
    w, h = _check_image_size(image_size)
    if variety not in VARIETIES:
        raise InputError(f"unknown variety {variety!r}; valid: {', '.join(VARIETIES)}")
    extended = variety == "extended"
    pattern_name = _choose(
        rng, pattern, ALL_PATTERNS if extended else PATTERNS, "pattern", also=ALL_PATTERNS
    )
    background_name = _choose(rng, background, BACKGROUNDS, "background")
    if size_scale is None:
        size_scale = float(rng.uniform(0.7, 1.15))
    shape = garment_shape(garment_class, rng, size_scale=size_scale, variety=variety)
    if rotation_deg is None:
        turn = 180.0 if extended else ROTATION_RANGE_DEG
        rotation_deg = float(rng.uniform(-turn, turn))
    scale_px_per_m, centre_xy = _fit_in_image(
        rng, shape, (w, h), rotation_deg, scale_px_per_m=scale_px_per_m, centre_xy=centre_xy
    )
    outline_xy, parts_xy = place_shape_in_image(
        shape, centre_xy=centre_xy, rotation_deg=rotation_deg, scale_px_per_m=scale_px_per_m
    )
    mask, alpha_u8 = _rasterise(outline_xy, w, h)
    wear_trims = extended if trims is None else trims
    trim = _trims(rng, GarmentClass(garment_class)) if wear_trims else None
    low_contrast = extended and colour_rgb is None and bool(rng.random() < LOW_CONTRAST_SHARE)
    bg_low, bg_palette, colour, background_name = _surface_and_colour(
        rng,
        (w, h),
        background_name,
        colour_rgb,
        redraw_surface=background is None,
        low_contrast=low_contrast,
    )
    img = _lay_garment(
        rng,
        bg_low,
        bg_palette,
        (w, h),
        pattern_name,
        colour,
        alpha_u8,
        _GarmentPlacement(
            outline_xy, parts_xy, centre_xy, rotation_deg, scale_px_per_m, shape, trim
        ),
    )
    image_rgb = _photograph(rng, img, alpha_u8, shadow=shadow, blur=blur, noise_sigma=noise_sigma)
    return SyntheticGarment(
        image_rgb=image_rgb,
        mask=mask,
        parts_xy=parts_xy,
        outline_xy=outline_xy,
        shape=shape,
        garment_class=GarmentClass(garment_class),
        rotation_deg=float(rotation_deg),
        scale_px_per_m=float(scale_px_per_m),
        centre_xy=(float(centre_xy[0]), float(centre_xy[1])),
        pattern=pattern_name,
        background=background_name,
        trims=trim,
    )


# -- the stages of a scene
def _trims(rng: np.random.Generator, garment_class: GarmentClass) -> Trims | None:
    """A waisted garment's trims, drawn from a child of ``rng`` (:meth:`Generator.spawn`):
    the parent's own stream is left where it was, so every other draw of the scene (shape,
    colours, pattern, light, noise) is the one it was before garments wore trims, and a
    comparison with and without them is on the same garments."""
    if garment_class not in WAISTED_CLASSES:
        return None
    try:
        child = rng.spawn(1)[0]
    except TypeError:  # a bit generator without a seed sequence: draw from it directly
        child = rng
    return draw_trims(child, garment_class)


def _choose(
    rng: np.random.Generator,
    value: str | None,
    valid: tuple[str, ...],
    what: str,
    *,
    also: tuple[str, ...] = (),
) -> str:
    """``value`` when it is one of ``valid`` (or ``also``), a random one of ``valid`` when it
    is ``None``."""
    if value is None:
        return valid[int(rng.integers(len(valid)))]
    if value in valid or value in also:
        return str(value)
    names = dict.fromkeys((*valid, *also))
    raise InputError(f"unknown {what} {value!r}; valid: {', '.join(names)}")


def _fit_in_image(
    rng: np.random.Generator,
    shape: GarmentShape,
    size: tuple[int, int],
    rotation_deg: float,
    *,
    scale_px_per_m: float | None,
    centre_xy: XY | None,
) -> tuple[float, XY]:
    """The image scale [px/m] and the garment's centre [px], each drawn when ``None``: the
    garment spans 45-85 % of what fits in the image, fully inside it with a margin."""
    w, h = size
    margin = MARGIN_FRAC * min(w, h)
    # Extent of the rotated shape at 1 px/m, to fit it into the image.
    unit_outline, _ = place_shape_in_image(
        shape, centre_xy=(0.0, 0.0), rotation_deg=rotation_deg, scale_px_per_m=1.0
    )
    lo, hi = unit_outline.min(axis=0), unit_outline.max(axis=0)
    span = hi - lo
    fit = float(min((w - 2 * margin) / span[0], (h - 2 * margin) / span[1]))
    if scale_px_per_m is None:
        scale_px_per_m = fit * float(rng.uniform(0.45, 0.85))
    if centre_xy is None:
        lo_px, hi_px = lo * scale_px_per_m, hi * scale_px_per_m
        x_min, x_max = margin - lo_px[0], w - margin - hi_px[0]
        y_min, y_max = margin - lo_px[1], h - margin - hi_px[1]
        cx = (
            float(rng.uniform(x_min, x_max)) if x_max > x_min else w / 2 - (lo_px[0] + hi_px[0]) / 2
        )
        cy = (
            float(rng.uniform(y_min, y_max)) if y_max > y_min else h / 2 - (lo_px[1] + hi_px[1]) / 2
        )
        centre_xy = (cx, cy)
    return scale_px_per_m, centre_xy


def _rasterise(outline_xy: np.ndarray, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """The garment's exact mask (8-connected fill, sub-pixel vertices; bool) and its
    anti-aliased alpha (uint8)."""
    shift = 4
    pts = [np.round(outline_xy * (1 << shift)).astype(np.int32).reshape(-1, 1, 2)]
    mask_u8 = np.zeros((h, w), np.uint8)
    cv2.fillPoly(mask_u8, pts, 255, lineType=cv2.LINE_8, shift=shift)
    alpha_u8 = np.zeros((h, w), np.uint8)
    cv2.fillPoly(alpha_u8, pts, 255, lineType=cv2.LINE_AA, shift=shift)
    return mask_u8 > 0, alpha_u8


def _paint_factor(w: int, h: int) -> tuple[int, int, int]:
    """``(f, wl, hl)``: textures, the garment's look and the lighting are painted at
    ``1 / f`` of the resolution, ``wl`` x ``hl`` px (they are smooth at the pixel scale;
    large images take half resolution, then are upscaled)."""
    f = 2 if w * h > 120_000 else 1
    return f, -(-w // f), -(-h // f)


def _surface_and_colour(
    rng: np.random.Generator,
    size: tuple[int, int],
    background_name: str,
    colour_rgb: tuple[int, int, int] | None,
    *,
    redraw_surface: bool,
    low_contrast: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """The surface painted at the paint resolution, its palette (Lab), the garment's main
    colour (float32 RGB; drawn to contrast with the surface when ``colour_rgb`` is ``None``)
    and the surface's name.

    A given colour on a random surface (``redraw_surface``): like a person laying a white
    shirt on a dark table, the surface is redrawn (a few times) when it would camouflage the
    garment."""
    if colour_rgb is not None:
        colour = np.clip(np.asarray(colour_rgb, dtype=np.float32), 0, 255)
        if colour.shape != (3,):
            raise InputError(f"colour_rgb must be three numbers 0-255, got {colour_rgb!r}")
    _f, wl, hl = _paint_factor(*size)
    bg_low = _BACKGROUND_PAINTERS[background_name](rng, wl, hl)
    bg_palette = _palette_lab(bg_low)
    if colour_rgb is None:
        colour = (
            _low_contrast_colour(rng, bg_palette)
            if low_contrast
            else _contrasting_colour(rng, bg_palette)
        )
        return bg_low, bg_palette, colour, background_name
    if redraw_surface:
        for _ in range(8):
            if _contrast_lab(colour, bg_palette) >= MIN_CONTRAST_LAB:
                break
            background_name = BACKGROUNDS[int(rng.integers(len(BACKGROUNDS)))]
            bg_low = _BACKGROUND_PAINTERS[background_name](rng, wl, hl)
            bg_palette = _palette_lab(bg_low)
    return bg_low, bg_palette, colour, background_name


@dataclass(frozen=True)
class _GarmentPlacement:
    """Where the garment lies: outline and parts [px], centre [px], rotation [deg] and scale
    [px/m] (as drawn by :func:`generate_garment`)."""

    outline_xy: np.ndarray
    parts_xy: dict[str, XY]
    centre_xy: XY
    rotation_deg: float
    scale_px_per_m: float
    shape: GarmentShape | None = None
    trims: Trims | None = None


def _lay_garment(
    rng: np.random.Generator,
    bg_low: np.ndarray,
    bg_palette: np.ndarray,
    size: tuple[int, int],
    pattern_name: str,
    colour: np.ndarray,
    alpha_u8: np.ndarray,
    at: _GarmentPlacement,
) -> np.ndarray:
    """The full-resolution float32 RGB scene: the surface with the garment on it, blended by
    ``alpha_u8``.

    Strategy: the garment's appearance is painted at the paint resolution
    (:func:`_paint_factor`) only inside its bounding box and upscaled; only the alpha edge is
    full resolution."""
    w, h = size
    f, _wl, _hl = _paint_factor(w, h)
    img = cv2.resize(bg_low, (w, h), interpolation=cv2.INTER_LINEAR) if f > 1 else bg_low
    x0, y0 = np.floor(at.outline_xy.min(axis=0)).astype(int) - 1
    x1, y1 = np.ceil(at.outline_xy.max(axis=0)).astype(int) + 2
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
    if x1 > x0 and y1 > y0:
        lx0, ly0 = x0 // f, y0 // f
        lx1, ly1 = -(-x1 // f), -(-y1 // f)
        look_low = _paint_garment(
            rng,
            _View(lx0, ly0, lx1 - lx0, ly1 - ly0, f),
            pattern_name,
            colour,
            bg_palette,
            np.asarray(at.centre_xy, dtype=float),
            at.parts_xy,
            at.rotation_deg,
            at.scale_px_per_m,
            trims=None if at.trims is None or at.shape is None else (at.shape, at.trims),
        )
        if f > 1:
            look = cv2.resize(look_low, ((lx1 - lx0) * f, (ly1 - ly0) * f))
            look = look[y0 - ly0 * f : y1 - ly0 * f, x0 - lx0 * f : x1 - lx0 * f]
        else:
            look = look_low
        a = (alpha_u8[y0:y1, x0:x1].astype(np.float32) * np.float32(1 / 255))[..., None]
        crop = img[y0:y1, x0:x1]
        crop += (look - crop) * a
    return img


def _photograph(
    rng: np.random.Generator,
    img: np.ndarray,
    alpha_u8: np.ndarray,
    *,
    shadow: bool | None,
    blur: bool | None,
    noise_sigma: float | None,
) -> np.ndarray:
    """The scene ``img`` (float32 RGB, edited) as a camera sees it (uint8): uneven light, a
    soft drop shadow around the garment, sensor noise and a slight blur (each drawn when
    ``None``, see :func:`generate_garment`)."""
    h, w = img.shape[:2]
    f, wl, hl = _paint_factor(w, h)
    light_low = _lighting(rng, wl, hl)
    if shadow is None:
        shadow = bool(rng.random() < 0.7)
    if shadow:
        # A soft drop shadow around the garment (multiplies the light outside it only: the
        # garment itself lies on top of its shadow).
        alpha_low = cv2.resize(alpha_u8, (wl, hl), interpolation=cv2.INTER_AREA)
        alpha_low_f = alpha_low.astype(np.float32) * np.float32(1 / 255)
        off = rng.uniform(2, 8, size=2) * np.sign(rng.uniform(-1, 1, size=2)) / f
        m_shadow = np.array([[1, 0, off[0]], [0, 1, off[1]]], dtype=np.float32)
        sh = cv2.warpAffine(alpha_low_f, m_shadow, (wl, hl))
        sh = cv2.GaussianBlur(sh, (0, 0), float(rng.uniform(4, 10)) / f)
        strength = float(rng.uniform(0.1, 0.3))
        light_low = light_low * (1.0 - strength * sh * (1.0 - alpha_low_f))
    light = cv2.resize(light_low, (w, h), interpolation=cv2.INTER_LINEAR) if f > 1 else light_low
    img *= light[..., None]
    if noise_sigma is None:
        noise_sigma = float(rng.uniform(1.0, 4.0))
    if noise_sigma < 0 or not math.isfinite(noise_sigma):
        raise InputError(f"noise_sigma must be >= 0, got {noise_sigma!r}")
    if noise_sigma > 0:
        # Uniform luminance noise of the requested standard deviation (uint8 draws are 3x
        # cheaper than Gaussian floats, and a sensor's noise shape does not matter here).
        u8 = rng.integers(0, 256, size=(h, w), dtype=np.uint8).astype(np.float32)
        img += ((u8 - np.float32(127.5)) * np.float32(noise_sigma / 73.9))[..., None]
    if blur is None:
        blur = bool(rng.random() < 0.3)
    np.clip(img, 0, 255, out=img)
    image_rgb: np.ndarray = img.astype(np.uint8)
    if blur:
        image_rgb = cv2.GaussianBlur(image_rgb, (0, 0), float(rng.uniform(0.5, 1.0)))
    return image_rgb


# -- helpers -------------------------------------------------------------------------------
def _check_image_size(image_size: tuple[int, int]) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in image_size)
    except (TypeError, ValueError):
        raise InputError(f"image_size must be (width, height), got {image_size!r}") from None
    if not (32 <= w <= 8192 and 32 <= h <= 8192):
        raise InputError(f"image_size {image_size!r} out of range: each side must be 32-8192 px")
    return w, h


@functools.lru_cache(maxsize=8)
def _pixel_grid(w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates ``(xx, yy)`` as float32 ``(h, w)`` arrays (read-only: cached
    per image size, as every scene of a size draws on the same grid)."""
    xx, yy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    xx.setflags(write=False)
    yy.setflags(write=False)
    return xx, yy


def _smooth_noise(rng: np.random.Generator, w: int, h: int, cells: float) -> np.ndarray:
    """Zero-mean, unit-ish amplitude noise with about ``cells`` blobs along the longer side:
    a coarse random grid upscaled bicubically (far cheaper than filtering full-res noise)."""
    cw = max(2, round(cells * w / max(w, h)) + 1)
    ch = max(2, round(cells * h / max(w, h)) + 1)
    coarse = rng.standard_normal((ch, cw)).astype(np.float32)
    return cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)


def _rotated_coords(
    rng: np.random.Generator, w: int, h: int, angle_deg: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    xx, yy = _pixel_grid(w, h)
    a = math.radians(float(rng.uniform(0, 180)) if angle_deg is None else angle_deg)
    c, s = math.cos(a), math.sin(a)
    return xx * c + yy * s, -xx * s + yy * c


def _rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    px = np.asarray(rgb, dtype=np.float32).reshape(1, -1, 3) / 255.0
    return cv2.cvtColor(px, cv2.COLOR_RGB2LAB).reshape(-1, 3)


def _random_colour(rng: np.random.Generator) -> np.ndarray:
    """A garment-like colour: any hue, often muted, sometimes black/white/grey."""
    kind = rng.random()
    if kind < 0.15:  # achromatic
        v = float(rng.choice([rng.uniform(15, 60), rng.uniform(200, 245), rng.uniform(90, 170)]))
        return np.array([v, v, v], np.float32) + rng.uniform(-6, 6, 3).astype(np.float32)
    hsv = np.array(
        [[[rng.uniform(0, 180), rng.uniform(60, 255), rng.uniform(50, 240)]]], np.float32
    )
    hsv_u8 = np.clip(hsv, 0, 255).astype(np.uint8)
    return cv2.cvtColor(hsv_u8, cv2.COLOR_HSV2RGB).reshape(3).astype(np.float32)


def _palette_lab(bg: np.ndarray) -> np.ndarray:
    """The background's colours: a regular 16x16 grid of its pixels, in Lab ``(256, 3)``."""
    h, w = bg.shape[:2]
    ys = np.linspace(0, h - 1, 16).astype(int)
    xs = np.linspace(0, w - 1, 16).astype(int)
    return _rgb_to_lab(np.clip(bg[np.ix_(ys, xs)], 0, 255))


def _contrast_lab(colour_rgb: np.ndarray, palette_lab: np.ndarray) -> float:
    """Lab distance of a colour from nearly all (98%) of the background's colours."""
    d = np.linalg.norm(palette_lab - _rgb_to_lab(colour_rgb)[0], axis=1)
    return float(np.percentile(d, 2))


def _contrasting_colour(
    rng: np.random.Generator, palette_lab: np.ndarray, min_delta: float = MIN_CONTRAST_LAB
) -> np.ndarray:
    """A random colour at least ``min_delta`` (Lab) from nearly all (98%) background colours:
    a multi-coloured surface (tartan, checkerboard) must not contain the garment's colour."""
    best, best_d = _random_colour(rng), -1.0
    for _ in range(40):
        c = _random_colour(rng)
        d = _contrast_lab(c, palette_lab)
        if d >= min_delta:
            return c
        if d > best_d:
            best, best_d = c, d
    return best


def _low_contrast_colour(rng: np.random.Generator, palette_lab: np.ndarray) -> np.ndarray:
    """A colour close to one of the surface's: one of its palette colours moved by a random
    Lab step, until it lies :data:`LOW_CONTRAST_LAB` from 98% of the surface's colours (the
    nearest of 40 tries otherwise)."""
    lo, hi = LOW_CONTRAST_LAB
    target = float(rng.uniform(lo, hi))
    best, best_err = _random_colour(rng), math.inf
    for _ in range(40):
        base = palette_lab[int(rng.integers(len(palette_lab)))]
        step = rng.normal(size=3) * np.array([1.5, 1.0, 1.0])  # mostly lighter or darker
        lab = base + step / (np.linalg.norm(step) + 1e-9) * float(rng.uniform(lo, 2.5 * hi))
        lab[0] = float(np.clip(lab[0], 5.0, 98.0))
        px = lab.astype(np.float32).reshape(1, 1, 3)
        rgb = np.clip(cv2.cvtColor(px, cv2.COLOR_LAB2RGB).reshape(3) * 255.0, 0, 255)
        err = abs(_contrast_lab(rgb.astype(np.float32), palette_lab) - target)
        if err < best_err:
            best, best_err = rgb.astype(np.float32), err
        if err < 2.0:
            break
    return best


def _shade(base: np.ndarray, factor: np.ndarray) -> np.ndarray:
    return factor[..., None] * base.reshape(1, 1, 3)


# -- backgrounds ---------------------------------------------------------------------------
def _bg_table(rng: np.random.Generator, w: int, h: int) -> np.ndarray:
    if rng.random() < 0.4:  # laminate: white, grey or beige, faint mottling
        v = rng.uniform(150, 240)
        base = np.array([v, v * rng.uniform(0.95, 1.0), v * rng.uniform(0.88, 1.0)], np.float32)
        f = 1.0 + 0.03 * _smooth_noise(rng, w, h, 6) + 0.015 * _smooth_noise(rng, w, h, 40)
        return _shade(base, f)
    # Wood: planks along a random direction, grain as warped sinusoids along the plank.
    base = np.array([rng.uniform(120, 200), rng.uniform(70, 130), rng.uniform(30, 80)], np.float32)
    _along, across = _rotated_coords(rng, w, h, float(rng.uniform(-20, 20) + rng.choice([0, 90])))
    plank_px = float(rng.uniform(0.12, 0.3)) * max(w, h)
    warp = _smooth_noise(rng, w, h, 5) * float(rng.uniform(4, 12))
    period = float(rng.uniform(0.006, 0.016)) * max(w, h)
    grain = np.sin((across + warp) * (2 * math.pi / period))
    plank_idx = np.floor(across / plank_px)
    plank_tone = np.sin(plank_idx * 12.9898 + float(rng.uniform(0, 6))) * 0.08
    seam = np.abs((across / plank_px) - np.round(across / plank_px)) * plank_px < max(
        0.6, 0.002 * max(w, h)
    )
    f = 1.0 + 0.07 * grain + plank_tone - 0.3 * seam + 0.04 * _smooth_noise(rng, w, h, 8)
    return _shade(base, f.astype(np.float32))


def _bg_bed(rng: np.random.Generator, w: int, h: int) -> np.ndarray:
    base = np.array(
        [rng.uniform(170, 245), rng.uniform(170, 245), rng.uniform(170, 245)], np.float32
    )
    folds = _smooth_noise(rng, w, h, float(rng.uniform(3, 7)))
    creases = np.exp(-((folds / 0.06) ** 2))
    f = 1.0 + 0.06 * _smooth_noise(rng, w, h, 3) - 0.12 * creases + 0.05 * folds
    return _shade(base, f.astype(np.float32))


def _bg_blanket(rng: np.random.Generator, w: int, h: int) -> np.ndarray:
    c1 = _random_colour(rng)
    fuzz = 0.06 * _smooth_noise(rng, w, h, 90)
    if rng.random() < 0.5:  # plain fleece
        return _shade(c1, (1.0 + fuzz + 0.05 * _smooth_noise(rng, w, h, 5)).astype(np.float32))
    # Tartan: two sets of bands crossing at right angles.
    c2 = _random_colour(rng)
    u, v = _rotated_coords(rng, w, h, float(rng.uniform(-15, 15)))
    p = float(rng.uniform(0.06, 0.15)) * max(w, h)
    band_u = (np.mod(u, p) < 0.3 * p).astype(np.float32)
    band_v = (np.mod(v, p) < 0.3 * p).astype(np.float32)
    mix = (0.5 * (band_u + band_v))[..., None]
    img = c1.reshape(1, 1, 3) * (1 - mix) + c2.reshape(1, 1, 3) * mix
    return img * (1.0 + fuzz)[..., None]


def _bg_tiles(rng: np.random.Generator, w: int, h: int) -> np.ndarray:
    v = rng.uniform(120, 235)
    tint = rng.uniform(0.9, 1.0, 3)
    base = (v * tint).astype(np.float32)
    grout = np.clip(base * rng.choice([0.6, 1.2]), 0, 255).astype(np.float32)
    angle = float(rng.uniform(-10, 10) + rng.choice([0, 45]))
    u, vv = _rotated_coords(rng, w, h, angle)
    size = float(rng.uniform(0.08, 0.25)) * max(w, h)
    gw = float(rng.uniform(0.0025, 0.006)) * max(w, h)
    iu, iv = np.floor(u / size), np.floor(vv / size)
    tone = 1.0 + 0.04 * np.sin(iu * 7.13 + iv * 3.71 + float(rng.uniform(0, 6)))
    marble = 1.0 + 0.03 * _smooth_noise(rng, w, h, 25)
    img = _shade(base, (tone * marble).astype(np.float32))
    on_grout = (np.mod(u, size) < gw) | (np.mod(vv, size) < gw)
    img[on_grout] = grout
    return img


def _bg_floor(rng: np.random.Generator, w: int, h: int) -> np.ndarray:
    c1 = _random_colour(rng)
    c2 = np.clip(c1 * rng.uniform(0.55, 0.8) + rng.uniform(-20, 20, 3), 0, 255).astype(np.float32)
    u, v = _rotated_coords(rng, w, h, float(rng.uniform(-20, 20) + rng.choice([0, 45])))
    p = float(rng.uniform(0.05, 0.15)) * max(w, h)
    if rng.random() < 0.5:  # checkerboard
        sel = (np.floor(u / p) + np.floor(v / p)) % 2 == 0
    else:  # a geometric carpet motif
        sel = np.sin(u * (2 * math.pi / p)) * np.sin(v * (2 * math.pi / p)) > 0.3
    img = np.where(sel[..., None], c1.reshape(1, 1, 3), c2.reshape(1, 1, 3))
    f = 1.0 + 0.04 * _smooth_noise(rng, w, h, 30)
    return (img * f[..., None]).astype(np.float32)


_BACKGROUND_PAINTERS = {
    "table": _bg_table,
    "bed": _bg_bed,
    "blanket": _bg_blanket,
    "tiles": _bg_tiles,
    "floor": _bg_floor,
}


# -- garment -------------------------------------------------------------------------------
@dataclass(frozen=True)
class _View:
    """A low-resolution crop: pixel ``(j, i)`` of it is full-res pixel
    ``((x0 + j + 0.5) * f - 0.5, (y0 + i + 0.5) * f - 0.5)``."""

    x0: int
    y0: int
    w: int
    h: int
    f: int

    def to_view(self, xy: np.ndarray) -> np.ndarray:
        return (np.asarray(xy, dtype=float) + 0.5) / self.f - 0.5 - np.array([self.x0, self.y0])


def geometric_pattern_mask(
    pattern: Literal["stripes", "dots"],
    u_m: np.ndarray,
    v_m: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """Where a stripes or dots pattern shows its second colour, at garment coordinates [m].

    Why public: the simulated cloth (:func:`baxter.cloth_texture.fabric_texture`) paints the
    same patterns into its texture, so simulated and synthetic garments share one definition of
    what "stripes" and "dots" are. The pattern lives in the garment's own frame (``u_m`` across,
    ``v_m`` along it), so it moves and folds with the garment.

    Parameters
    ----------
    pattern:
        ``"stripes"`` (70% of them bands across the garment, along ``u``, else at a random
        angle; period 1.5-7 cm, 30-60% duty) or ``"dots"`` (staggered rows, 2.5-7 cm apart,
        radius 18-35% of the spacing).
    u_m, v_m:
        Garment coordinates [m] of the pixels, same shape; their dtype is kept (float32 in
        the generator, float64 in the texture).
    rng:
        The pattern's parameters are drawn from it, always in the same order (stripes: angle,
        period, duty; dots: spacing, radius), so one seed gives one pattern.

    Returns
    -------
    numpy.ndarray
        Boolean array of the shape of ``u_m``: True where the second colour goes.
    """
    if pattern == "stripes":
        ang = 0.0 if rng.random() < 0.7 else float(rng.uniform(0, math.pi))
        t = u_m * math.sin(ang) + v_m * math.cos(ang)
        period = float(rng.uniform(0.015, 0.07))
        duty = float(rng.uniform(0.3, 0.6))
        return np.asarray(np.mod(t, period) < duty * period)
    if pattern == "dots":
        spacing = float(rng.uniform(0.025, 0.07))
        radius = spacing * float(rng.uniform(0.18, 0.35))
        row = np.floor(v_m / spacing)
        uu = u_m + 0.5 * spacing * np.mod(row, 2)  # staggered rows
        du = np.mod(uu, spacing) - 0.5 * spacing
        dv = np.mod(v_m, spacing) - 0.5 * spacing
        return np.asarray(du * du + dv * dv < radius * radius)
    raise InputError(f"geometric_pattern_mask draws 'stripes' or 'dots', not {pattern!r}")


def _paint_garment(
    rng: np.random.Generator,
    view: _View,
    pattern: str,
    colour: np.ndarray,
    bg_palette: np.ndarray,
    centre_xy: np.ndarray,
    parts_xy: dict[str, XY],
    rotation_deg: float,
    scale_px_per_m: float,
    *,
    trims: tuple[GarmentShape, Trims] | None = None,
) -> np.ndarray:
    """The garment's appearance over ``view`` (composited through its alpha later).

    Patterns are defined in the garment's own frame [m], so they move with the garment, and
    so are the ``trims`` (a waistband, a hem line) of the shape, painted over the pattern and
    under the wrinkles' shading."""
    w, h = view.w, view.h
    xx, yy = _pixel_grid(w, h)
    cx, cy = view.to_view(centre_xy)
    a = math.radians(rotation_deg)
    c, s = math.cos(a), math.sin(a)
    dx, dy = xx - np.float32(cx), yy - np.float32(cy)
    inv = np.float32(view.f / scale_px_per_m)
    u_m = (c * dx - s * dy) * inv
    v_m = (-s * dx - c * dy) * inv
    img = np.broadcast_to(colour.reshape(1, 1, 3), (h, w, 3)).astype(np.float32)
    if pattern != "plain":
        second = _contrasting_colour(rng, bg_palette, 20.0)
        if np.linalg.norm(_rgb_to_lab(second)[0] - _rgb_to_lab(colour)[0]) < 15.0:
            second = np.clip(255.0 - second, 0, 255).astype(np.float32)
        if pattern in ("stripes", "dots"):
            sel = geometric_pattern_mask(pattern, u_m, v_m, rng)  # type: ignore[arg-type]
        elif pattern == "gingham":
            # Bands both ways in the garment frame: three tones (both, one, no band).
            period = float(rng.uniform(0.01, 0.04))
            band_u = (np.mod(u_m, period) < 0.5 * period).astype(np.float32)
            band_v = (np.mod(v_m, period) < 0.5 * period).astype(np.float32)
            mix = (0.5 * (band_u + band_v))[..., None]
            img = (img * (1 - mix) + second.reshape(1, 1, 3) * mix).astype(np.float32)
            sel = np.zeros((h, w), dtype=bool)
        elif pattern == "floral":
            # Small flowers of two colours, densely scattered, on the main colour.
            third = _contrasting_colour(rng, bg_palette, 20.0)
            cells = float(rng.uniform(30, 60)) * max(w, h) * view.f / max(scale_px_per_m, 1.0)
            petals = _smooth_noise(rng, w, h, cells)
            centres = _smooth_noise(rng, w, h, cells)
            cut = float(rng.uniform(0.4, 0.9))
            img = np.where((centres > cut + 0.6)[..., None], third.reshape(1, 1, 3), img)
            sel = (petals > cut) & ~(centres > cut + 0.6)
        else:  # print: organic blobs over the garment and a logo on the front
            blobs = _smooth_noise(rng, w, h, float(rng.uniform(6, 16)))
            sel = blobs > float(rng.uniform(0.3, 0.9))
        img = np.where(sel[..., None], second.reshape(1, 1, 3), img).astype(np.float32)
        if pattern == "print":
            img = np.ascontiguousarray(img)
            parts_view = {n: tuple(view.to_view(np.array(p))) for n, p in parts_xy.items()}
            _draw_logo(rng, img, parts_view, rotation_deg, scale_px_per_m / view.f, bg_palette)
    if trims is not None:
        shape, trim = trims
        img = paint_trims(
            img, u_m, v_m, trim, shape.outline_m, colour, px_per_m=scale_px_per_m / view.f
        )
    wrinkles = 1.0 + 0.06 * _smooth_noise(rng, w, h, float(rng.uniform(5, 12)))
    return img * wrinkles[..., None]


def _draw_logo(
    rng: np.random.Generator,
    img: np.ndarray,
    parts_xy: dict[str, XY],
    rotation_deg: float,
    scale_px_per_m: float,
    bg_palette: np.ndarray,
) -> None:
    """A printed logo: a few rotated boxes and discs between the garment's centre parts."""
    names = [n for n in ("chest", "crotch", "waist", "neck", "hem") if n in parts_xy]
    anchor = np.mean([parts_xy[n] for n in names], axis=0)
    a = math.radians(rotation_deg)
    right = np.array([math.cos(a), -math.sin(a)])
    up = np.array([-math.sin(a), -math.cos(a)])
    for _ in range(int(rng.integers(2, 5))):
        col = tuple(float(v) for v in _contrasting_colour(rng, bg_palette, 20.0))
        centre = anchor + scale_px_per_m * (
            rng.uniform(-0.06, 0.06) * right + rng.uniform(-0.08, 0.04) * up
        )
        half_w = scale_px_per_m * rng.uniform(0.02, 0.07)
        half_h = scale_px_per_m * rng.uniform(0.01, 0.04)
        if rng.random() < 0.5:
            corners = np.array(
                [
                    centre + sx * half_w * right + sy * half_h * up
                    for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
                ]
            )
            cv2.fillPoly(img, [np.round(corners).astype(np.int32)], col, lineType=cv2.LINE_AA)
        else:
            cv2.circle(
                img,
                (round(centre[0]), round(centre[1])),
                max(1, round(half_w)),
                col,
                -1,
                lineType=cv2.LINE_AA,
            )


def _lighting(rng: np.random.Generator, w: int, h: int) -> np.ndarray:
    """Multiplicative light field: brightness, a linear gradient and a vignette."""
    sw, sh = 64, max(2, round(64 * h / w))
    xs = np.linspace(-1.0, 1.0, sw, dtype=np.float32)
    ys = np.linspace(-1.0, 1.0, sh, dtype=np.float32) * (h / w)
    gx, gy = np.meshgrid(xs, ys)
    d = rng.normal(size=2)
    d /= np.linalg.norm(d) + 1e-9
    field_ = (
        float(rng.uniform(0.85, 1.1))
        * (1.0 + float(rng.uniform(0, 0.2)) * (gx * d[0] + gy * d[1]))
        * (1.0 - float(rng.uniform(0, 0.3)) * (gx * gx + gy * gy) / 2.0)
    )
    return cv2.resize(field_.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
