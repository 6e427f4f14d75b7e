"""Which end of a garment is its waist, read from the photo's waistband.

Why: a straight skirt is a rectangle either way up, so no outline cue tells its waist from
its hem (:mod:`skeleton.frame_orientation`); the cloth does. Skirts, trousers and shorts have a
waistband: a band of doubled cloth 2-7 cm deep along the waist, closed by a seam line, often
of another shade, with belt loops or a button. Seen from the garment, that is an edge in the
cloth that runs parallel to one end's outline, a few centimetres inside it, across the whole
width.

Strategy: at each end of the frame's axis, columns across the middle 70 % of that end's
width are followed from the outline (where the coverage crosses one half) inward, and the
photo is sampled along them (Lab colour, 0.004 size apart; large photos are first reduced to
about that spacing). In each column a step filter (the mean colour of three samples after
minus the three before) answers at each depth; the *coherent* step at a depth is the
median of the columns' steps there, kept only where most columns agree with it (a pocket's
top or a logo's edge crosses a few columns only). The end's score is the largest coherent
step between :data:`BAND_DEPTHS` below its outline.

The guard against patterned cloth: stripes, checks and rows of dots across the garment also
make coherent steps parallel to an end, but everywhere, not at one end only. The same
statistic is read on straight rows through the middle of the garment, and a band counts only
when its end's score is :data:`BAND_RATIO` times both the other end's and the middle's, and at
least :data:`BAND_MIN_STEP` (Lab units). Anything else is no reading: the caller keeps its
other cues.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from skeleton.garment_frame import Frame2D, mask_points

#: Depths [size units] below an end's outline between which a waistband's lower edge is
#: looked for (bands 2-7 cm on garments of size 0.4-0.6 m, beyond the outline's own blur).
BAND_DEPTHS = (0.03, 0.18)
#: Samples along a column [size units], and the step filter's half length [samples].
SAMPLE_STEP = 0.004
STEP_HALF = 3
#: Columns across an end's middle, and the share of its width they span.
COLUMNS = 48
WIDTH_SHARE = 0.7
#: Share of the columns whose step must agree with the coherent one (same direction).
AGREE_SHARE = 0.6
#: A band's coherent step must be at least this [Lab] ...
BAND_MIN_STEP = 2.0
#: ... and this many times the other end's and the middle's.
BAND_RATIO = 2.0
#: A plain band on patterned cloth: just inside one end (from BAND_DEPTHS[0] to PLAIN_DEPTH
#: [size]) the cloth spreads at most PLAIN_SHARE of the middle's spread, inside the other end
#: at least PATTERNED_SHARE, and the middle's is at least PATTERN_MIN_SPREAD [Lab].
PLAIN_DEPTH = 0.05
PLAIN_SHARE = 0.35
PATTERNED_SHARE = 0.7
PATTERN_MIN_SPREAD = 6.0
#: Rows through the middle (v from -MIDDLE_HALF to +MIDDLE_HALF [size]) read for the guard.
MIDDLE_HALF = 0.2


@dataclass(frozen=True)
class BandReading:
    """What :func:`waistband_end` compares: the coherent steps [Lab] at the top end, the
    bottom end and through the middle, and the cloth's spread across the columns [Lab] just
    inside each end and through the middle."""

    steps: tuple[float, float, float]
    spreads: tuple[float, float, float]

    def end(self) -> int:
        """+1 / -1 / 0 as :func:`waistband_end`."""
        top, bottom, middle = self.steps
        if top >= BAND_MIN_STEP and top >= BAND_RATIO * max(bottom, middle):
            return 1
        if bottom >= BAND_MIN_STEP and bottom >= BAND_RATIO * max(top, middle):
            return -1
        # A plain band on patterned cloth: the pattern stops just inside one end only.
        s_top, s_bottom, s_middle = self.spreads
        if s_middle >= PATTERN_MIN_SPREAD:
            if s_top <= PLAIN_SHARE * s_middle and s_bottom >= PATTERNED_SHARE * s_middle:
                return 1
            if s_bottom <= PLAIN_SHARE * s_middle and s_top >= PATTERNED_SHARE * s_middle:
                return -1
        return 0


def waistband_end(
    image_rgb: np.ndarray,
    coverage: np.ndarray,
    frame: Frame2D,
    *,
    scale: float,
    offset_xy: tuple[float, float],
) -> int:
    """+1 when the photo shows a waistband at the frame's top end (+v), -1 at its bottom end,
    0 when it shows none, both, or patterned cloth that could fake one.

    Parameters
    ----------
    image_rgb : (H, W, 3) uint8
        The full-resolution photo.
    coverage : (h, w) uint8
        The garment's coverage at the working resolution (255 = covered).
    frame : Frame2D
        The garment frame [working px].
    scale, offset_xy :
        Working / full resolution, and the working crop's top-left corner [full px]
        (:class:`skeleton.pipeline.WorkingMask`).
    """
    return read_waistband(image_rgb, coverage, frame, scale=scale, offset_xy=offset_xy).end()


def read_waistband(
    image_rgb: np.ndarray,
    coverage: np.ndarray,
    frame: Frame2D,
    *,
    scale: float,
    offset_xy: tuple[float, float],
) -> BandReading:
    """The measures :func:`waistband_end` decides by (parameters as there)."""
    pts = mask_points(coverage >= 128)
    if len(pts) < 30:
        return BandReading((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    uv = frame.uv(pts)
    sampler = _Sampler(image_rgb, coverage, frame, scale, offset_xy)
    ends = [_end_profile(sampler, uv, sign) for sign in (1.0, -1.0)]
    middle = _middle_profile(sampler, uv)
    top, bottom = (0.0 if p is None else _coherent_step(p) for p in ends)
    inner = round((PLAIN_DEPTH - BAND_DEPTHS[0]) / SAMPLE_STEP) + STEP_HALF
    s_top, s_bottom = (0.0 if p is None else _spread(p[STEP_HALF:inner]) for p in ends)
    if middle is None:
        return BandReading((top, bottom, 0.0), (s_top, s_bottom, 0.0))
    return BandReading((top, bottom, _coherent_step(middle)), (s_top, s_bottom, _spread(middle)))


class _Sampler:
    """Samples of the photo (Lab) and of the coverage at garment-frame points."""

    def __init__(
        self,
        image_rgb: np.ndarray,
        coverage: np.ndarray,
        frame: Frame2D,
        scale: float,
        offset_xy: tuple[float, float],
    ) -> None:
        self.frame = frame
        self.coverage = coverage.astype(np.float32)
        h, w = coverage.shape
        ox, oy = offset_xy
        # The garment's box at full resolution, reduced so that one sample step is about
        # a pixel (a large photo's seam line stays seen, not aliased).
        x0, y0 = max(0, int(ox) - 2), max(0, int(oy) - 2)
        x1 = min(image_rgb.shape[1], int(ox + w / scale) + 3)
        y1 = min(image_rgb.shape[0], int(oy + h / scale) + 3)
        crop = image_rgb[y0:y1, x0:x1]
        step_full = SAMPLE_STEP * frame.size / scale
        self.reduce = min(1.0, 1.2 / max(step_full, 1e-9))
        if self.reduce < 1.0 and crop.size:
            w_px = max(1, round(crop.shape[1] * self.reduce))
            h_px = max(1, round(crop.shape[0] * self.reduce))
            crop = cv2.resize(crop, (w_px, h_px), interpolation=cv2.INTER_AREA)
        lab = cv2.cvtColor(crop.astype(np.float32) * np.float32(1 / 255), cv2.COLOR_RGB2LAB)
        self.lab = np.ascontiguousarray(lab)
        self.scale, self.offset, self.corner = scale, np.asarray(offset_xy), np.array([x0, y0])

    def working_xy(self, uv: np.ndarray) -> np.ndarray:
        """(..., 2) garment coordinates [size] -> working px."""
        f = self.frame
        return f.origin + f.size * (uv[..., :1] * f.right + uv[..., 1:] * f.up)

    def cover(self, uv: np.ndarray) -> np.ndarray:
        xy = self.working_xy(uv).astype(np.float32)
        return cv2.remap(self.coverage, xy[..., 0], xy[..., 1], cv2.INTER_LINEAR, borderValue=0)

    def colour(self, uv: np.ndarray) -> np.ndarray:
        full = (self.working_xy(uv) + 0.5) / self.scale - 0.5 + self.offset - self.corner
        xy = ((full + 0.5) * self.reduce - 0.5).astype(np.float32)
        out: np.ndarray = cv2.remap(
            self.lab, xy[..., 0], xy[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
        return out


def _columns(uv: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Column positions u [size] across the middle :data:`WIDTH_SHARE` of the points
    ``near``."""
    lo, hi = float(uv[near, 0].min()), float(uv[near, 0].max())
    pad = 0.5 * (1.0 - WIDTH_SHARE) * (hi - lo)
    return np.linspace(lo + pad, hi - pad, COLUMNS)


def _end_profile(sampler: _Sampler, uv: np.ndarray, sign: float) -> np.ndarray | None:
    """The photo (Lab, ``(rows, cols, 3)``) along columns from :data:`BAND_DEPTHS` below the
    outline of the end ``sign`` (+1: +v), widened by the step filter's half length; ``None``
    when too few columns cross the end."""
    v_end = float((sign * uv[:, 1]).max())
    cols = _columns(uv, sign * uv[:, 1] > v_end - 0.06)
    # Each column's outline: where the coverage first reaches one half, coming in from
    # beyond the end.
    t = np.arange(v_end + 0.03, v_end - 0.3, -SAMPLE_STEP)
    grid = np.stack(np.broadcast_arrays(cols[None, :], sign * t[:, None]), axis=-1)
    cov = sampler.cover(grid)
    inside = cov >= 127.5
    first = np.argmax(inside, axis=0)
    ok = inside.any(axis=0)
    if ok.sum() < COLUMNS // 2:
        return None
    edge_t = t[first]
    # A column entering far below the others runs into a gap (the legs'), not the waist.
    median_edge = float(np.median(edge_t[ok]))
    ok &= edge_t > median_edge - 0.06
    lo, hi = BAND_DEPTHS
    depth = np.arange(lo - STEP_HALF * SAMPLE_STEP, hi + (STEP_HALF + 1) * SAMPLE_STEP, SAMPLE_STEP)
    along = edge_t[ok][None, :] - depth[:, None]
    grid = np.stack(np.broadcast_arrays(cols[ok][None, :], sign * along), axis=-1)
    return sampler.colour(grid)


def _middle_profile(sampler: _Sampler, uv: np.ndarray) -> np.ndarray | None:
    """The photo (Lab) on straight rows through the garment's middle (``None``: too few
    columns lie inside it)."""
    cols = _columns(uv, np.abs(uv[:, 1]) < 0.05)
    v = np.arange(MIDDLE_HALF, -MIDDLE_HALF, -SAMPLE_STEP)
    grid = np.stack(np.broadcast_arrays(cols[None, :], v[:, None]), axis=-1)
    inside = sampler.cover(grid) >= 127.5
    keep = inside.mean(axis=0) > 0.9
    if keep.sum() < COLUMNS // 4:
        return None
    return sampler.colour(grid[:, keep])


def _spread(profile: np.ndarray) -> float:
    """The cloth's spread across the columns [Lab]: per row, the median distance of the
    columns' colours from the row's median colour; the median over the rows."""
    if profile.size == 0:
        return 0.0
    med = np.median(profile, axis=1, keepdims=True)
    return float(np.median(np.median(np.linalg.norm(profile - med, axis=2), axis=1)))


def _coherent_step(profile: np.ndarray) -> float:
    """The largest coherent step [Lab] along the rows of ``profile`` ``(rows, cols, 3)``:
    at each row, the median over the columns of their step (mean of the :data:`STEP_HALF`
    samples after minus the ones before), where :data:`AGREE_SHARE` of the columns step the
    same way."""
    k = STEP_HALF
    if profile.shape[0] < 2 * k + 1 or profile.shape[1] == 0:
        return 0.0
    c = np.cumsum(np.concatenate([np.zeros_like(profile[:1]), profile], axis=0), axis=0)
    after = (c[2 * k :] - c[k:-k]) / k
    before = (c[k:-k] - c[: -2 * k]) / k
    step = after - before  # (rows - 2k + 1, cols, 3)
    med = np.median(step, axis=1)  # (rows', 3)
    norm = np.linalg.norm(med, axis=1)
    agree = (np.einsum("rkc,rc->rk", step, med) > 0.25 * (norm**2)[:, None]).mean(axis=1)
    strong = np.where(agree >= AGREE_SHARE, norm, 0.0)
    return float(strong.max()) if strong.size else 0.0
