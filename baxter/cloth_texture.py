"""Fabric textures for the simulated garment: plain, stripes, dots or a blotchy print.

Why textures: patterned garments are the hard case for the skeleton pipeline's segmentation
(the synthetic generator, :mod:`skeleton.synthetic`, paints the same four patterns; stripes and
dots come from its :func:`~skeleton.synthetic.geometric_pattern_mask`). In the
simulation the pattern is a texture in the garment's own frame, mapped onto the cloth mesh by
its rest coordinates, so stripes bend and fold with the cloth as real fabric does.

Texture coordinates: ``u`` runs along the garment's x (viewer's left to right), ``v`` along its
y (hem to neck) over the mesh's bounding box; texture row 0 is ``v = 0`` (PyBullet's
TinyRenderer samples rows bottom-up, measured in ``tests/test_cloth.py``).
"""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np

from skeleton.errors import InputError
from skeleton.synthetic import geometric_pattern_mask

Pattern = Literal["plain", "stripes", "dots", "print"]
PATTERNS: tuple[str, ...] = get_args(Pattern)

#: Texture resolution [px per m of garment].
PX_PER_M = 400.0


def parse_pattern(value: str) -> Pattern:
    if value not in PATTERNS:
        raise InputError(f"unknown pattern {value!r}; valid: {', '.join(PATTERNS)}")
    return value  # type: ignore[return-value]


def second_colour(rgb: np.ndarray) -> np.ndarray:
    """A pattern colour that contrasts with the base colour ``rgb`` (float, 0..1)."""
    lum = float(np.dot(rgb, [0.299, 0.587, 0.114]))
    return np.array([0.95, 0.93, 0.88]) if lum < 0.55 else np.array([0.12, 0.12, 0.16])


def fabric_texture(
    pattern: Pattern,
    *,
    size_m: tuple[float, float],
    rgb: tuple[float, float, float],
    rng: np.random.Generator,
) -> np.ndarray:
    """An (H, W, 3) uint8 texture of ``pattern`` covering ``size_m`` = (width, height) [m].

    Row ``r`` holds garment height ``v = (r + 0.5) / H`` of the box (row 0 at the hem end);
    column ``c`` garment width ``u = (c + 0.5) / W``. Pattern sizes are in metres (stripes
    1.5-7 cm, dots 2.5-7 cm apart), like the synthetic generator's.
    """
    parse_pattern(pattern)
    w_px = max(8, round(size_m[0] * PX_PER_M))
    h_px = max(8, round(size_m[1] * PX_PER_M))
    base = np.clip(np.asarray(rgb, dtype=float), 0.0, 1.0)
    x_m = (np.arange(w_px) + 0.5) / PX_PER_M
    y_m = (np.arange(h_px) + 0.5) / PX_PER_M
    xx, yy = np.meshgrid(x_m, y_m)
    if pattern == "plain":
        sel = np.zeros_like(xx, dtype=bool)
    elif pattern in ("stripes", "dots"):
        sel = geometric_pattern_mask(pattern, xx, yy, rng)
    else:  # print: smooth random blobs
        from scipy.ndimage import gaussian_filter

        noise = gaussian_filter(rng.standard_normal((h_px, w_px)), sigma=0.02 * PX_PER_M)
        noise /= max(float(noise.std()), 1e-12)
        sel = noise > float(rng.uniform(0.3, 0.9))
    img = np.where(sel[..., None], second_colour(base), base)
    # Faint weave/wrinkle shading so flat cloth is not one uniform colour.
    from scipy.ndimage import gaussian_filter

    shade = gaussian_filter(rng.standard_normal((h_px, w_px)), sigma=0.03 * PX_PER_M)
    shade = 1.0 - 0.04 * np.abs(shade) / max(float(shade.std()), 1e-12)
    return np.asarray(np.clip(img * shade[..., None], 0.0, 1.0) * 255.0 + 0.5, dtype=np.uint8)
