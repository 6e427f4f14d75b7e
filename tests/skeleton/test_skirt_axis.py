"""A skirt lying across the class-agnostic frame's axis is turned a quarter (skirt_axis)."""

from __future__ import annotations

import numpy as np

from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D
from skeleton.outline_model import fit_outline
from skeleton.pipeline import extract_skeleton
from skeleton.skirt_parts import skirt_axis
from skeleton.synthetic import generate_garment

SKIRT = GarmentClass.SKIRT


def _skirt(root: int, index: int) -> tuple[np.ndarray, dict[str, tuple[float, float]]]:
    rng = np.random.default_rng([root, list(GarmentClass).index(SKIRT), index])
    g = generate_garment(SKIRT, rng, variety="extended")
    return g.image_rgb, {k: (float(v[0]), float(v[1])) for k, v in g.parts_xy.items()}


def test_a_pleated_skirt_across_the_symmetry_axis_is_read_along_its_own() -> None:
    # Extended generator, tuning root 1000, skirt #6: a pleated near-rectangle lying
    # sideways, as mirror-symmetric about its width as about its length.
    image, parts = _skirt(1000, 6)
    skeleton = extract_skeleton(image, garment_class=SKIRT)
    axis = np.subtract(parts["waist"], parts["hem"])
    up = np.array(skeleton.frame.offset_to_image((0.0, 1.0)))
    cos = abs(float(axis @ up)) / (np.linalg.norm(axis) * np.linalg.norm(up))
    assert cos > np.cos(np.radians(30))


def test_a_skirt_the_frame_already_reads_along_its_axis_keeps_it() -> None:
    mask = np.zeros((120, 120), dtype=bool)
    # An A-line skirt, upright: a trapezoid narrow at the top.
    for row in range(20, 100):
        half = 15 + (row - 20) * 0.3
        mask[row, int(60 - half) : int(60 + half)] = True
    frame = Frame2D(origin=np.array([60.0, 65.0]), up=np.array([0.0, -1.0]), size=70.0)
    coverage = mask.astype(np.uint8) * np.uint8(255)
    fit = fit_outline(coverage, frame)
    kept, kept_fit = skirt_axis(coverage, frame, fit)
    assert kept is frame and kept_fit is fit
