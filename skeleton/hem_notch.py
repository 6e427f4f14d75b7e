"""Two hems meeting at the axis: the notch that tells shorts from a skirt when the gap is closed.

Why: shorts lying with their legs together close the gap between the legs on the masks, and
short shorts then have a skirt's outline at the outline fit's scale (a wide rectangle), so
the rules and the fit read a skirt (perc17: "featureless rectangles"). The waistband, fly,
pockets and belt loops do not help: real denim skirts wear them too (tuning photos 667a7349,
672b0d76). What a skirt has not is two hems: where the legs' hems meet at the axis their
inner corners leave a notch in the outline a working pixel or more deep, even where no floor
shows between the legs, while a skirt's hem runs on across the axis, straight, flared or
wavy. A wavy or pinked hem dips as well, so the notch counts only when it stands out of the
hem's own dips away from the axis; a scoop (a waist's dip, a neckline) is too wide for the
short second difference that measures it.

Measured on the working mask's coverage (sub-pixel: each column's covered length near an end,
so a notch narrower than a pixel still counts), at both ends of the axis: which end is the hem
is what the class was meant to settle.
"""

from __future__ import annotations

import cv2
import numpy as np

from skeleton.garment_frame import Frame2D, mask_points

#: Sampling step of the end's profile [working px].
STEP_PX = 0.5
#: How far in from each end the profile reaches [fraction of the height along the axis].
BAND_FRAC = 0.3
#: The second difference's half-span [fraction of the garment's width]: a crotch notch is a
#: few per cent of the width wide, a waist's dip or a neckline a third of it.
SPAN_FRAC = 0.06
#: The notch is "at the axis" within this [fraction of the frame's size] of it.
AXIS_FRAC = 0.04
#: Other dips are looked for this far from the axis and 0.1 of the width in from the sides.
OTHER_FROM_AXIS_FRAC = 0.12
#: A crotch notch is at least this deep [working px; the working mask's box has a fixed
#: longest side, so a share of the garment's size] and this many times deeper than the
#: end's deepest dip elsewhere. Tuning (extended roots 1000-3000 and 20000-20002, 240 shorts
#: and 240 skirts; tuning photos 5 shorts, 7 skirts) at either end: 1.0 / 1.5 / 2.0 px with
#: 2 times: shorts 194 / 190 / 181 of 240, skirts 3 / 2 / 1; photos 3/5 shorts, no skirt;
#: 1.5 px with 1.5 / 3 times: skirts 5 / 1, shorts 199 / 173. Of the 11 shorts read as a
#: skirt with no class given, 8 show it.
MIN_DEPTH_PX = 1.5
MIN_OVER_OTHERS = 2.0


def end_notches(
    coverage: np.ndarray, mask: np.ndarray, frame: Frame2D
) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((axis, others), (axis, others))`` for the ends of the axis below and above the
    origin: the deepest notch [working px] at the axis and the deepest dip elsewhere along
    that end. A notch's depth is the second difference of the end's profile (each column's
    covered length within :data:`BAND_FRAC` of the end) over :data:`SPAN_FRAC` of the width:
    a slanted or curved hem cancels, a slit does not."""
    uv = frame.uv(mask_points(mask))
    if len(uv) < 4:
        return (0.0, 0.0), (0.0, 0.0)
    u0, u1 = (float(x) for x in np.percentile(uv[:, 0], [2, 98]))
    v0, v1 = float(uv[:, 1].min()), float(uv[:, 1].max())
    width, height = max(u1 - u0, 1e-6), max(v1 - v0, 1e-6)
    step = STEP_PX / frame.size
    us = np.arange(u0, u1 + step, step)
    n_v = int(np.ceil((BAND_FRAC * height + 0.05) / step)) + 1
    span = max(round(SPAN_FRAC * width / step), 2)
    cov = coverage.astype(np.float32) * np.float32(1.0 / 255.0)
    out = []
    for below in (True, False):
        start, inward = (v0 - 0.03, 1.0) if below else (v1 + 0.03, -1.0)
        vs = start + inward * step * np.arange(n_v)
        xy = (
            frame.origin
            + (us[None, :, None] * frame.right + vs[:, None, None] * frame.up) * frame.size
        )
        xy32 = xy.astype(np.float32)
        s = cv2.remap(cov, xy32[..., 0], xy32[..., 1], cv2.INTER_LINEAR, borderValue=0.0)
        ext = s.sum(axis=0) * STEP_PX
        if len(ext) <= 2 * span:
            out.append((0.0, 0.0))
            continue
        dip = 0.5 * (ext[: -2 * span] + ext[2 * span :]) - ext[span:-span]
        uc = us[span:-span]
        axis = np.abs(uc) < AXIS_FRAC
        other = (
            (np.abs(uc) > OTHER_FROM_AXIS_FRAC) & (uc > u0 + 0.1 * width) & (uc < u1 - 0.1 * width)
        )
        out.append(
            (
                float(dip[axis].max()) if axis.any() else 0.0,
                float(dip[other].max()) if other.any() else 0.0,
            )
        )
    return out[0], out[1]


def shows_two_hems(coverage: np.ndarray, mask: np.ndarray, frame: Frame2D) -> bool:
    """Whether either end of the axis shows the notch where two legs' hems meet
    (:func:`end_notches`: at least :data:`MIN_DEPTH_PX` deep and :data:`MIN_OVER_OTHERS`
    times deeper than the end's other dips)."""
    return any(
        axis >= MIN_DEPTH_PX and axis >= MIN_OVER_OTHERS * others
        for axis, others in end_notches(coverage, mask, frame)
    )
