"""Hand-made top masks for the tests of the armpits and the parts of a top."""

from __future__ import annotations

import cv2
import numpy as np

from skeleton.garment_frame import Frame2D, axis_runs, estimate_frame

SUPERSAMPLE = 4
CX, TOP = 160.0, 40.0  # body centre x and shoulder line y [px] of the hand-made tops


def top_mask(
    right_sleeve: list[tuple[float, float]],
    left_sleeve: list[tuple[float, float]] | None = None,
    *,
    fill: list[tuple[float, float]] | None = None,
) -> np.ndarray:
    """A 320x240 top: a 100x150 px body with a neckline, and sleeves given as polygons in
    ``(out, down)`` px from the body's top corner on their side (the left one mirrored;
    ``None`` = the right one mirrored). ``fill``: an extra polygon in image px. Drawn at 4x
    and reduced by area, then thresholded, as a segmentation's coverage is."""
    k = SUPERSAMPLE
    big = np.zeros((240 * k, 320 * k), np.uint8)
    body = [
        (CX - 50, TOP),
        (CX - 12, TOP),
        (CX, TOP + 10),
        (CX + 12, TOP),
        (CX + 50, TOP),
        (CX + 50, TOP + 150),
        (CX - 50, TOP + 150),
    ]
    polys = [body]
    for sign, sleeve in ((1.0, right_sleeve), (-1.0, left_sleeve or right_sleeve)):
        polys.append([(CX + sign * (50 + dx), TOP + dy) for dx, dy in sleeve])
    if fill is not None:
        polys.append(fill)
    for p in polys:
        cv2.fillPoly(big, [np.rint(np.array(p) * k).astype(np.int32)], 255)
    coverage = cv2.resize(big, (320, 240), interpolation=cv2.INTER_AREA)
    return np.asarray(coverage >= 128)


def frame_and_run(mask: np.ndarray, *, upright: bool = False) -> tuple[Frame2D, float, float]:
    """The mask's frame and its longest run ``(v_top, v_bottom)`` along the up axis."""
    frame = estimate_frame(mask)
    if upright:  # the garment's true frame (an asymmetric mask tilts the estimated one)
        frame = Frame2D(frame.origin, np.array([0.0, -1.0]), frame.size)
    v_top, v_bottom = max(axis_runs(mask, frame), key=lambda r: r[0] - r[1])
    return frame, v_top, v_bottom


def v_of(frame: Frame2D, xy: tuple[float, float]) -> float:
    """The garment coordinate ``v`` [size] of an image point ``xy`` [px]."""
    return float(frame.uv(np.array(xy, dtype=float))[1])


#: A short sleeve whose opening slants down and in to just outside the body, as simulated
#: cloth lies: rows near the armpit reach only a little beyond the body.
NARROWING_SLEEVE = [(-2.0, 0.0), (45.0, 8.0), (8.0, 42.0), (0.0, 45.0)]


#: A long sleeve hanging down, with a narrow V between it and the body below the armpit.
HANGING_SLEEVE = [(-2.0, 0.0), (100.0, 120.0), (85.0, 132.0), (0.0, 40.0)]
