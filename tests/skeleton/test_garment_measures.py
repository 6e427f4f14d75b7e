"""The compiled outline measurements equal the numpy expressions they replace."""

from __future__ import annotations

import numpy as np

from skeleton.garment_measures import (
    band_widths,
    crossing_widths,
    first_inside_on_ray,
    inside_point,
    lowest_beside_axis,
    mask_moments,
    mirrored_mean_distance,
    notch_rows,
    pixel_coords,
    row_exits,
    runs_along,
    side_region,
    sleeve_rows_end,
    top_near_axis,
)


def _uv(rng: np.random.Generator) -> np.ndarray:
    return rng.normal(size=(int(rng.integers(1, 400)), 2)) * 0.5


def test_band_widths_are_the_u_extent_of_each_band_of_v() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        uv = _uv(rng)
        lo = np.sort(rng.normal(size=3))
        hi = lo + rng.random(3)
        got = band_widths(uv, lo, hi)
        for k in range(3):
            sel = (uv[:, 1] >= lo[k]) & (uv[:, 1] <= hi[k])
            expected = float(uv[sel, 0].max() - uv[sel, 0].min()) if sel.any() else 1e-6
            assert got[k] == expected


def test_top_near_axis_and_lowest_points_beside_it() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        uv = _uv(rng)
        near = np.abs(uv[:, 0]) < 0.15
        expected_top = float(uv[near, 1].max()) if near.any() else 99.0
        assert top_near_axis(uv, 0.15, 99.0) == expected_top
        v_gap = float(rng.normal())
        below = uv[:, 1] < v_gap - 0.02
        left, right = below & (uv[:, 0] < -0.02), below & (uv[:, 0] > 0.02)
        both, low_l, low_r = lowest_beside_axis(uv, v_gap - 0.02, 0.02)
        assert both == bool(left.any() and right.any())
        if both:
            assert (low_l, low_r) == (float(uv[left, 1].min()), float(uv[right, 1].min()))


def test_ray_and_point_samples_round_like_numpy() -> None:
    rng = np.random.default_rng(2)
    mask = rng.random((40, 50)) < 0.3
    for _ in range(300):
        x, y = rng.uniform(-3, 53), rng.uniform(-3, 43)
        if rng.random() < 0.3:
            x, y = round(x) + 0.5, round(y) - 0.5  # ties: half to even
        xi, yi = int(np.rint(x)), int(np.rint(y))
        expected = 0 <= xi < 50 and 0 <= yi < 40 and bool(mask[yi, xi])
        assert inside_point(mask, x, y) == expected
        d = rng.normal(size=2)
        t = np.arange(0.5, 30.0, 0.5)
        pts = np.array([x, y])[None, :] + t[:, None] * d[None, :]
        xs, ys = np.rint(pts[:, 0]).astype(int), np.rint(pts[:, 1]).astype(int)
        ok = (xs >= 0) & (xs < 50) & (ys >= 0) & (ys < 40)
        inside = np.zeros(len(t), bool)
        inside[ok] = mask[ys[ok], xs[ok]]
        first = int(np.argmax(inside)) if inside.any() else -1
        got = first_inside_on_ray(mask.view(np.uint8), x, y, d[0], d[1], 0.5, 0.5, len(t))
        assert got == first


def _inside(mask: np.ndarray, pts: np.ndarray) -> np.ndarray:
    h, w = mask.shape
    xi, yi = np.rint(pts[..., 0]).astype(np.int64), np.rint(pts[..., 1]).astype(np.int64)
    ok = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
    out = np.zeros(xi.shape, dtype=bool)
    out[ok] = mask[yi[ok], xi[ok]] > 0
    return out


def test_runs_along_a_line_are_the_runs_of_its_inside_samples() -> None:
    rng = np.random.default_rng(3)
    for _ in range(100):
        mask = rng.random((30, 40)) < rng.uniform(0.2, 0.9)
        o, d = rng.uniform(0, 40, 2), rng.normal(size=2)
        t = np.arange(30.0, -30.0, -0.5)
        inside = _inside(mask, o[None, :] + t[:, None] * d[None, :])
        diff = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
        starts, ends = runs_along(mask.view(np.uint8), o[0], o[1], d[0], d[1], t)
        assert starts.tolist() == np.flatnonzero(diff == 1).tolist()
        assert ends.tolist() == (np.flatnonzero(diff == -1) - 1).tolist()


def test_crossing_widths_add_the_runs_either_side_of_each_centre() -> None:
    rng = np.random.default_rng(4)
    for _ in range(50):
        mask = rng.random((30, 40)) < rng.uniform(0.5, 0.95)
        centres = rng.uniform(0, 40, (7, 2))
        r = rng.normal(size=2)
        t = np.arange(0.0, 50.0, 1.0)
        expected = np.zeros(len(centres))
        for sign in (1.0, -1.0):
            pts = centres[:, None, :] + sign * t[None, :, None] * r[None, None, :]
            inside = _inside(mask, pts)
            first_out = np.where(inside.all(axis=1), len(t), np.argmin(inside, axis=1))
            expected += t[np.maximum(first_out - 1, 0)] * (first_out > 0)
        got = crossing_widths(
            mask.view(np.uint8), centres[:, 0].copy(), centres[:, 1].copy(), r[0], r[1], t
        )
        assert np.array_equal(got, expected)


def test_row_exits_are_the_half_width_and_notch_gap_of_each_row() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        n_t = int(rng.integers(2, 60))
        inside = rng.random((int(rng.integers(1, 40)), n_t)) < rng.uniform(0.3, 0.95)
        step, size = 0.5, float(rng.uniform(20, 200))
        t = np.arange(n_t) * step
        exit_i = np.where(inside.all(axis=1), n_t, np.argmin(inside, axis=1))
        after = inside & (np.arange(n_t)[None, :] >= exit_i[:, None])
        half = t[np.maximum(exit_i - 1, 0)] * (exit_i > 0) / size
        gap = np.where(after.any(axis=1), (np.argmax(after, axis=1) - exit_i) * step / size, np.inf)
        got_half, got_gap = row_exits(inside.astype(np.uint8), step, size)
        assert np.array_equal(got_half, half)
        assert np.array_equal(got_gap, gap)


def test_mask_moments_equal_opencvs() -> None:
    import cv2

    rng = np.random.default_rng(6)
    for _ in range(200):
        h, w = (int(x) for x in rng.integers(1, 120, 2))
        m = (rng.random((h, w)) < rng.uniform(0.0, 1.0)).astype(np.uint8)
        c = cv2.moments(m, binaryImage=True)
        expected = (c["m00"], c["m10"], c["m01"], c["mu20"], c["mu11"], c["mu02"])
        assert mask_moments(m) == expected


def test_pixel_coords_are_the_nonzero_pixels_in_raster_order() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        m = rng.random((int(rng.integers(1, 60)), int(rng.integers(1, 60)))) < rng.random()
        ys, xs = np.nonzero(m)
        expected = np.stack([xs, ys], axis=1).astype(float)
        assert np.array_equal(pixel_coords(m.view(np.uint8)), expected)


def test_side_region_selects_like_numpy_and_takes_its_mean() -> None:
    rng = np.random.default_rng(9)
    for _ in range(100):
        pts = rng.integers(0, 112, (int(rng.integers(1, 800)), 2)).astype(float)
        uv = rng.normal(size=pts.shape) * 0.4
        side, u_above = float(rng.choice([-1.0, 1.0])), float(rng.normal() * 0.2)
        v_lo, v_hi = sorted(rng.normal(size=2).tolist())
        if rng.random() < 0.3:
            v_lo = -np.inf
        sel = (side * uv[:, 0] > u_above) & (uv[:, 1] >= v_lo) & (uv[:, 1] < v_hi)
        p, c = side_region(pts, uv, side, u_above, v_lo, v_hi)
        assert np.array_equal(p, pts[sel])
        if sel.any():
            assert np.array_equal(c, pts[sel].mean(axis=0))


def _sleeve_end_numpy(half: np.ndarray, wide_above: float, n_upper: int) -> int:
    wide = half > wide_above
    top = int(np.argmax(half[:n_upper]))
    if not wide[top]:
        return -1
    narrow = ~wide[top:]
    ends = np.flatnonzero(narrow[:-2] & narrow[1:-1] & narrow[2:])
    return -1 if ends.size == 0 else top + int(ends[0]) - 1


def _notch_numpy(
    half: np.ndarray, gap: np.ndarray, body: float, last: int, max_rows: int
) -> tuple[int, int]:
    n = len(half)
    notch = (half > 0) & (np.abs(half - body) < 0.06) & (gap < 0.3)
    a = last + 1
    near = np.flatnonzero(notch[max(a - 4, 0) : a + 5])
    if near.size == 0:
        return -1, -1
    a = max(a - 4, 0) + int(near[0])
    b = a
    while b + 1 < n and notch[b + 1]:
        b += 1
    return a, min(b + 1, a + max_rows)


def test_sleeve_rows_and_notch_rows_equal_their_numpy_definitions() -> None:
    rng = np.random.default_rng(10)
    for _ in range(500):
        n = int(rng.integers(20, 200))
        # A body of half-width ~0.3 with a wider sleeve stretch and ragged rows.
        half = 0.3 + rng.normal(0, 0.02, n)
        a, b = sorted(int(x) for x in rng.integers(0, n, 2))
        half[a:b] += rng.uniform(0, 0.5)
        half[rng.random(n) < 0.05] = 0.0
        gap = np.where(rng.random(n) < 0.7, rng.uniform(0, 0.5, n), np.inf)
        got = sleeve_rows_end(half, 0.34, n // 2)
        assert got == _sleeve_end_numpy(half, 0.34, n // 2)
        last = got if got >= 0 else int(rng.integers(0, n - 1))
        assert notch_rows(half, gap, 0.3, last, 7) == _notch_numpy(half, gap, 0.3, last, 7)


def test_mirrored_mean_distance_equals_the_vectorised_numpy_pass() -> None:
    rng = np.random.default_rng(14)
    for _ in range(100):
        h, w = (int(x) for x in rng.integers(20, 120, 2))
        dist = (rng.random((h, w)) * 30).astype(np.float32)
        pts = rng.integers(0, min(h, w), (int(rng.integers(1, 300)), 2)).astype(float)
        origin = rng.uniform(0, min(h, w), 2)
        deg = np.radians(np.arange(-140.0, -39.0, 5.0))
        axes = np.stack([np.cos(deg), np.sin(deg)], axis=1)
        d = pts - origin
        along = d @ axes.T
        mirrored = origin + 2.0 * along[..., None] * axes[None, :, :] - d[:, None, :]
        xi = np.clip(np.rint(mirrored[..., 0]).astype(np.int64), 0, w - 1)
        yi = np.clip(np.rint(mirrored[..., 1]).astype(np.int64), 0, h - 1)
        expected = dist[yi, xi].mean(axis=0)
        got = mirrored_mean_distance(d, np.ascontiguousarray(along), origin, axes, dist)
        assert got.dtype == expected.dtype
        assert np.array_equal(got, expected)
