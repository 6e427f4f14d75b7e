"""The leg gap read from the photo at full resolution (skeleton.leg_gap)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D, axis_runs, estimate_frame
from skeleton.leg_gap import (
    HIDDEN_WIDTH_PX,
    MIN_WIDTH_PX,
    Q_FLOOR,
    BlendModel,
    _end_rows,
    _follow_kernel,
    _gap_start,
    _gap_trace,
    crotch_from_image,
    find_gap_start,
    follow_gap,
    gap_apex,
    make_gap_probe,
    surface_share,
    trace_gap,
)
from skeleton.pipeline import extract_skeleton
from skeleton.synthetic import generate_garment

SURFACE = np.array([60.0, 150.0, 70.0])
RED = np.array([200.0, 40.0, 40.0])
DARK = np.array([30.0, 30.0, 40.0])


def test_surface_share_is_the_surface_fraction_of_a_surface_garment_blend() -> None:
    px = np.array(
        [
            SURFACE,
            RED,
            0.3 * SURFACE + 0.7 * RED,
            0.6 * SURFACE + 0.4 * DARK,
            0.5 * RED + 0.5 * DARK,  # the edge of a stripe: no gap
        ]
    )
    q = surface_share(px, SURFACE[None, :], np.stack([RED, DARK]))
    assert q == pytest.approx([1.0, 0.0, 0.3, 0.6, 0.0], abs=0.02)


def _wedge(v0: float, slope_px: float, v: np.ndarray) -> np.ndarray:
    """Gap width [px] of a wedge with its apex at v0, as a renderer that hides
    HIDDEN_WIDTH_PX of it shows it."""
    return np.maximum(slope_px * (v0 - v) - HIDDEN_WIDTH_PX, 0.0)


def test_apex_of_a_straight_wedge_is_where_its_width_line_ends() -> None:
    v = np.arange(-0.8, 0.5, 0.02)
    w = _wedge(0.3, 14.0, v)
    apex = gap_apex(v, w)
    assert apex is not None and abs(apex - 0.3) < 0.02


def test_apex_ignores_a_fold_and_a_seam_that_continue_the_gap_up_the_body() -> None:
    v = np.arange(-0.8, 0.46, 0.02)
    # A gap narrowing to 3.5 px at v = 0.05, a fold's shadow beside it (8 px) and then a
    # seam of about 1 px all the way up (as on a real pair of trousers).
    w = np.where(v < 0.05, 3.5 + 40.0 * (0.05 - v), np.where(v < 0.15, 8.0, 1.0))
    apex = gap_apex(v, w)
    assert apex is not None and apex < 0.25
    # Without the fold and the seam: about where the gap's line ends.
    alone = gap_apex(v, np.where(v < 0.05, w, 0.0))
    assert alone is not None and abs(alone - apex) < 0.1


def test_apex_is_none_without_any_visible_gap() -> None:
    v = np.arange(-0.5, 0.5, 0.02)
    assert gap_apex(v, np.full(len(v), 0.5 * MIN_WIDTH_PX)) is None


def test_trace_follows_a_gap_off_the_axis_to_its_apex() -> None:
    rows, cols = 80, 61
    v = np.linspace(-0.8, 0.4, rows)
    u = np.linspace(-0.15, 0.15, cols)  # 0.005 size per column
    q = np.zeros((rows, cols), np.float32)
    centre_col = 38  # u = +0.04
    for i, vi in enumerate(v):
        # columns: a wedge reaching zero at v = 0.1, HIDDEN_WIDTH_PX narrower as rendered
        half = 6.0 * (0.1 - vi) - 0.5 * HIDDEN_WIDTH_PX
        if half > 0:
            lo, hi = centre_col - half, centre_col + half
            for j in range(cols):
                q[i, j] = np.clip(min(j + 0.5, hi) - max(j - 0.5, lo), 0.0, 1.0)
    trace = trace_gap(q, v, u, start_row=2, step_px=(1.0, 3.0), size_px=200.0)
    assert trace.apex_v is not None
    assert abs(trace.apex_v - 0.1) < 0.08
    seen = trace.width_px >= MIN_WIDTH_PX
    assert np.allclose(trace.centre_u[seen], u[centre_col], atol=0.006)


def _striped_trousers_scene(
    *, gap_hem_px: float = 14.0, garment_like_surface: bool = False
) -> tuple[np.ndarray, np.ndarray, float]:
    """A 360x360 photo of a striped block with a narrow wedge between two legs (apex at
    y = 100), rendered like the generator (anti-aliased polygon fill); the working
    coverage has the gap filled, as a segmentation of striped legs does. Returns the image,
    the coverage at a third of the resolution and the apex's y [px]."""
    h = w = 360
    hem_y, apex_y, cx = 320.0, 100.0, 180.0
    outline = np.array(
        [
            [110, 40],
            [250, 40],
            [250, hem_y],
            [cx + gap_hem_px / 2, hem_y],
            [cx, apex_y],
            [cx - gap_hem_px / 2, hem_y],
            [110, hem_y],
        ]
    )
    alpha = np.zeros((h, w), np.uint8)
    cv2.fillPoly(alpha, [np.round(outline * 16).astype(np.int32)], 255, cv2.LINE_AA, shift=4)
    yy = np.arange(h)[:, None, None]
    second = SURFACE if garment_like_surface else DARK
    look = np.where((yy // 9) % 2 == 0, RED, second) * np.ones((1, w, 1))
    a = alpha[..., None].astype(float) / 255.0
    img = np.clip(SURFACE * (1.0 - a) + look * a, 0, 255).astype(np.uint8)
    filled = np.zeros((h, w), np.uint8)
    block = np.array([[110, 40], [250, 40], [250, hem_y], [110, hem_y]])
    cv2.fillPoly(filled, [block.astype(np.int32)], 255)
    # The outer outline is that of the block; the gap is filled, except its widest bottom.
    cv2.fillPoly(
        filled,
        [np.array([[cx - 5, hem_y], [cx, 290], [cx + 5, hem_y]], dtype=np.int32)],
        0,
    )
    cov = cv2.resize(filled, (w // 3, h // 3), interpolation=cv2.INTER_AREA)
    return img, cov, apex_y


def _probe_scene(img: np.ndarray, cov: np.ndarray) -> tuple[tuple[float, float] | None, Frame2D]:
    """The crotch ``(u, v)`` that :func:`make_gap_probe` reads from the scene, and the frame."""
    mask_low = cov >= 128
    frame = estimate_frame(mask_low)
    runs = axis_runs(mask_low, frame)
    uv = frame.uv(np.stack(np.nonzero(mask_low)[::-1], axis=1).astype(float))
    probe = make_gap_probe(img, cov, scale=1 / 3, offset_xy=(0.0, 0.0))
    return probe(frame, float(uv[:, 1].min()), runs[0][1], runs[0][0] - 0.15), frame


def test_photo_shows_the_crotch_of_striped_legs_whose_gap_the_mask_filled() -> None:
    img, cov, apex_y = _striped_trousers_scene()
    seen, frame = _probe_scene(img, cov)
    assert seen is not None
    u, v = seen
    xy = frame.origin + frame.size * (u * frame.right + v * frame.up)
    x_full, y_full = (xy + 0.5) * 3 - 0.5
    size_full = frame.size * 3
    # The mask's own gap ends 0.2 size lower (y = 290).
    assert abs(y_full - apex_y) < 0.05 * size_full
    assert abs(x_full - 180.0) < 0.02 * size_full


def test_photo_is_not_read_when_the_garment_wears_the_surface_colour() -> None:
    img, cov, _ = _striped_trousers_scene(garment_like_surface=True)
    seen, _ = _probe_scene(img, cov)
    assert seen is None


def test_crotch_from_image_gives_no_trace_for_an_empty_band() -> None:
    img, cov, _ = _striped_trousers_scene()
    frame = estimate_frame(cov >= 128)
    trace = crotch_from_image(
        img, cov, frame, scale=1 / 3, offset_xy=(0.0, 0.0), v_start=0.2, v_max=0.1
    )
    assert trace.apex_v is None and len(trace.v) == 0


def test_segmented_striped_trousers_get_their_crotch_from_the_photo() -> None:
    # Seed 5006: striped legs on a floor; the segmentation fills the leg gap's top half.
    gm = generate_garment(GarmentClass.TROUSERS, np.random.default_rng(5006))
    sk = extract_skeleton(gm.image_rgb, garment_class=GarmentClass.TROUSERS)
    crotch = sk.node_by_part("crotch")
    assert crotch is not None
    size = float(np.sqrt(gm.mask.sum()))
    assert np.hypot(*(np.asarray(crotch.xy) - gm.parts_xy["crotch"])) < 0.1 * size


def test_trace_with_shares_computed_on_demand_equals_the_trace_of_all_shares() -> None:
    # A wedge of surface colour between two legs of two garment colours, blurred: the fused
    # kernel of crotch_from_image must give follow_gap's result on the precomputed shares.
    rng = np.random.default_rng(11)
    rows, cols = 60, 50
    surface_c = np.array([[200.0, 190.0, 180.0], [150.0, 160.0, 170.0]], np.float32)
    garment_c = np.array([[30.0, 40.0, 120.0], [200.0, 40.0, 40.0], [20.0, 20.0, 20.0]], np.float32)
    rgb = np.empty((rows, cols, 3), np.float32)
    for i in range(rows):
        half = max(0.0, 8.0 - 0.2 * i)
        for j in range(cols):
            cover = np.clip(min(j + 0.5, 27 + half) - max(j - 0.5, 27 - half), 0.0, 1.0)
            g = garment_c[(i // 7 + j // 5) % 3]
            rgb[i, j] = cover * surface_c[(i + j) % 2] + (1 - cover) * g
    rgb += rng.normal(0, 3, rgb.shape).astype(np.float32)
    model = BlendModel.fit(surface_c, garment_c)
    j0, j1 = 9, 46
    q = model.surface_share(rgb[:, j0:j1].reshape(-1, 3)).reshape(rows, j1 - j0)
    v = np.linspace(-0.5, 0.3, rows)
    u = np.linspace(-0.16, 0.16, cols)
    expected = follow_gap(
        q, v, u[j0:j1], 27 - 8 - j0, 27 + 8 - j0, step_px=(1.0, 4.0), size_px=170.0
    )
    n, widths, centres = _follow_kernel(
        np.zeros((0, 0), np.float32),
        rgb,
        model.start,
        model.step,
        model.is_surface,
        j0,
        j1 - j0,
        27 - 8 - j0,
        27 + 8 - j0,
        1.0,
        float(Q_FLOOR),
        float(MIN_WIDTH_PX),
        _end_rows(170.0, (1.0, 4.0)),
    )
    got = _gap_trace(n, widths, centres, v, u[j0:j1])
    q_all = model.surface_share(rgb.reshape(-1, 3)).reshape(rows, cols)
    for first_rows in (3, 8, 20):
        expected_start = find_gap_start(q_all[:first_rows], u, size_px=170.0, step_px=(1.0, 4.0))
        got_start = _gap_start(
            np.zeros((0, 0), np.float32),
            rgb[:first_rows],
            model.start,
            model.step,
            model.is_surface,
            u,
            170.0,
            (1.0, 4.0),
        )
        assert expected_start is not None
        assert got_start == expected_start
    assert len(expected.v) > 10
    assert np.array_equal(got.width_px, expected.width_px)
    assert np.array_equal(got.centre_u, expected.centre_u)
    assert got.apex_v == expected.apex_v


def test_blend_model_pairs_each_garment_colour_with_every_surface_colour_then_each_other() -> None:
    surface = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], np.float32)
    garment = np.array([[10.0, 20.0, 30.0], [40.0, 50.0, 60.0], [70.0, 80.0, 90.0]], np.float32)
    model = BlendModel.fit(surface, garment)
    ends = model.start + model.step
    pairs = [(tuple(a), tuple(b)) for a, b in zip(model.start.tolist(), ends.tolist(), strict=True)]
    g, s = [tuple(x) for x in garment.tolist()], [tuple(x) for x in surface.tolist()]
    assert pairs == [(gi, sj) for gi in g for sj in s] + [(g[0], g[1]), (g[0], g[2]), (g[1], g[2])]
    assert model.is_surface.tolist() == [1.0] * 6 + [0.0] * 3
    assert model.start.dtype == model.step.dtype == model.is_surface.dtype == np.float32


def _gap_apex_numpy(v: np.ndarray, width_px: np.ndarray) -> float | None:
    """gap_apex in numpy (the reference of the compiled row selection)."""
    from skeleton.leg_gap import (
        FIT_DEPTH_FRAC,
        FIT_MIN_WIDTH_PX,
        LINE_TOL_FRAC,
        MAX_EXTRAPOLATION_FRAC,
        REWIDEN_FACTOR,
        WIDE_DEPTH_FRAC,
        WIDE_PX,
        _line_zero,
    )

    seen = np.flatnonzero(width_px >= MIN_WIDTH_PX)
    if seen.size == 0:
        return None
    top = int(seen[-1])
    v_seen = float(v[top])
    idx = np.arange(len(v))
    sel = (v >= v_seen - FIT_DEPTH_FRAC) & (idx <= top) & (width_px >= FIT_MIN_WIDTH_PX)
    zero = _line_zero(v[sel], width_px[sel])
    apex = v_seen if zero is None else min(max(zero, v_seen), v_seen + MAX_EXTRAPOLATION_FRAC)
    wide_rows = width_px >= WIDE_PX
    if wide_rows.any():
        first = int(np.argmax(wide_rows))
        narrow = np.flatnonzero(~wide_rows[first:])
        end = first + (int(narrow[0]) if narrow.size else len(v) - first) - 1
        start = max(first, int(np.searchsorted(v, v[end] - WIDE_DEPTH_FRAC)))
        w_run = width_px[start : end + 1]
        widened = np.flatnonzero(w_run > REWIDEN_FACTOR * np.minimum.accumulate(w_run) + 1.0)
        if widened.size:
            end = start + int(np.argmin(w_run[: int(widened[0])]))
        v_wide = float(v[end])
        sel = (v >= v_wide - WIDE_DEPTH_FRAC) & (idx >= first) & (idx <= end)
        zero = _line_zero(v[sel], width_px[sel])
        if zero is not None:
            apex = min(apex, max(zero, v_wide) + LINE_TOL_FRAC)
    return float(apex)


def test_gap_apex_equals_its_numpy_definition_on_random_traces() -> None:
    rng = np.random.default_rng(13)
    for _ in range(400):
        n = int(rng.integers(1, 80))
        v = np.sort(rng.uniform(-0.8, 0.4, n)) if rng.random() < 0.5 else np.linspace(-0.8, 0.4, n)
        width = np.maximum(
            rng.uniform(0, 12) * (0.1 - v) + rng.normal(0, rng.uniform(0, 3), n), 0.0
        )
        if rng.random() < 0.3:  # a seam's shadow widening the gap again up the body
            width[int(rng.integers(0, n)) :] += rng.uniform(0, 6)
        assert gap_apex(v, width) == _gap_apex_numpy(v, width)


def test_subsampled_selection_is_every_kth_selected_pixel() -> None:
    from skeleton.leg_gap import _subsample

    rng = np.random.default_rng(17)
    for _ in range(50):
        rgb = (rng.random((int(rng.integers(1, 40)), int(rng.integers(1, 40)), 3)) * 255).astype(
            np.float32
        )
        sel = rng.random(rgb.shape[:2]) < rng.random()
        n = int(np.count_nonzero(sel))
        for n_max in (1, 7, 200, 500):
            expected = rgb[sel][:: max(1, n // n_max)]
            assert np.array_equal(_subsample(rgb, sel, n, n_max), expected)
