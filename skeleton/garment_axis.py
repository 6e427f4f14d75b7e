"""Which of a rectangle's two axes is the garment's: read from the seams across its ends.

Why: the class-agnostic frame (:func:`skeleton.garment_frame.estimate_frame`) takes the axis
the outline is more nearly mirror-symmetric about, with a prior for image vertical. A pencil
skirt, trousers with their legs together or a skirt folded square are rectangles, as
symmetric about one axis as about the other, so the prior chooses, and for a garment lying
across the image it chooses the garment's width: every class cue and part rule then reads
the sides as the waist and the hem (tuning roots 1000-3000 and 20000-20002, no class given:
26 of the 88 garments read as the wrong class lay with the frame's axis 45-135 degrees off,
most of them skirts lying across read as a wide pair of shorts).

The cloth is not symmetric so: a skirt, trousers or shorts has a waistband at one end and a
stitched hem at the other, edges in the cloth that run across the garment's axis, parallel to
those ends, a few centimetres inside them (:mod:`skeleton.waistband`, which reads them). The
sides have no such seam. Either one marks the axis, so here it does not matter whether the
step read at an end is the waistband or the hem (the photos' band reader named hems as often
as waists, which is why it cannot settle a way up on its own).

Rule: a garment lying at least :data:`ACROSS_ASPECT` times as wide as tall in a frame whose
axis its outline does not prefer lies across (no garment of ours lies upright so wide when
its outline is as symmetric both ways). Else, only where the outline has not chosen (the
across axis at most :data:`AXIS_TIE_RATIO` times less symmetric than the frame's: the prior
decided), the frame turns a quarter when, read in the turned frame, an end shows a coherent
step of at least :data:`END_SEAM_MIN_STEP` and :data:`END_SEAM_RATIO` times both the frame's
own ends' and the turned frame's middle rows' (stripes and checks step everywhere). Which way
up the turned frame points is left to the class cues, as for any frame.
"""

from __future__ import annotations

import numpy as np

from skeleton.garment_frame import Frame2D, across_symmetry_ratio, boundary_points
from skeleton.waistband import read_waistband

#: The outline has not chosen between the two axes when the across one is at most this many
#: times less mirror-symmetric (the prior for image vertical asks 2 of a turned axis).
#: Tuning roots (1199 garments, 36 with the frame's axis off): 67 garments pass 1.5.
AXIS_TIE_RATIO = 1.5
#: A garment lying at least this many times as wide as tall in a frame whose axis the
#: outline does not prefer (the across axis at least as symmetric: the prior alone chose)
#: lies across. Upright, the tuning sets' garments in that case lie at most 1.56 times as wide
#: as tall (generated), 1.49 (photos; the widest photo, a skirt, 1.75 but its outline
#: prefers its axis 3.5 times); lying across, 1.68-2.44 (the 11 rectangles of the 36 axes
#: off). 2 turned 6 of them, none of the 1163 right, none of the photos.
ACROSS_ASPECT = 2.0
#: A seam across an end [Lab] (waistbands and hem lines of the generator step 3-60) ...
END_SEAM_MIN_STEP = 3.0
#: ... this many times the frame's own ends' steps and the turned middle's. Tuning (with
#: AXIS_TIE_RATIO 1.5): 3 turned 10 of the 36 axes off and none of the 1163 right; 2 turned
#: 12 and 1 right one.
END_SEAM_RATIO = 3.0


def cloth_axis(
    image_rgb: np.ndarray,
    mask: np.ndarray,
    coverage: np.ndarray,
    frame: Frame2D,
    *,
    scale: float,
    offset_xy: tuple[float, float],
) -> Frame2D:
    """``frame``, or the frame turned a quarter when the outline cannot choose between the
    two axes and the photo's seams across the ends say the turned one (rule in the module
    docstring).

    Parameters
    ----------
    image_rgb : (H, W, 3) uint8
        The full-resolution photo.
    mask, coverage : (h, w)
        The working mask and its coverage (255 = covered).
    frame : Frame2D
        The class-agnostic frame [working px].
    scale, offset_xy :
        Working / full resolution and the working crop's corner [full px], as
        :func:`skeleton.waistband.read_waistband`.
    """
    ratio = across_symmetry_ratio(mask, frame)
    if ratio > AXIS_TIE_RATIO:
        return frame
    turned = Frame2D(origin=frame.origin, up=frame.right, size=frame.size)
    if ratio <= 1.0 and _width_over_height(mask, frame) >= ACROSS_ASPECT:
        return _towards_image_up(turned)
    there = read_waistband(image_rgb, coverage, turned, scale=scale, offset_xy=offset_xy)
    seam = max(there.steps[0], there.steps[1])
    if seam < END_SEAM_MIN_STEP or seam < END_SEAM_RATIO * there.steps[2]:
        return frame
    here = read_waistband(image_rgb, coverage, frame, scale=scale, offset_xy=offset_xy)
    if seam < END_SEAM_RATIO * max(here.steps[0], here.steps[1]):
        return frame
    return _towards_image_up(turned)


def _towards_image_up(frame: Frame2D) -> Frame2D:
    """``frame`` pointing to image -y, as every class-agnostic frame (the class cues settle
    the sign)."""
    return frame.flipped() if frame.up[1] > 0 else frame


def _width_over_height(mask: np.ndarray, frame: Frame2D) -> float:
    """The outline's extent across ``frame``'s axis over its extent along it."""
    uv = frame.uv(boundary_points(mask))
    extent = uv.max(axis=0) - uv.min(axis=0)
    return float(extent[0]) / max(float(extent[1]), 1e-9)
