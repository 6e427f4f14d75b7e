"""Branch ends reach the outline; end nodes are added where a ray leaves the garment."""

from __future__ import annotations

import numpy as np

from skeleton.extension import cast_ray, ensure_end_node, extend_ends_to_outline
from skeleton.pixel_graph import skeleton_to_graph
from skeleton.thinning import thin_lee


def _bar() -> np.ndarray:
    mask = np.zeros((40, 100), bool)
    mask[10:30, 10:90] = True
    return mask


def test_cast_ray_stops_at_the_last_pixel_inside() -> None:
    hit = cast_ray(_bar(), (50.0, 20.0), (1.0, 0.0))
    assert 89.0 <= hit[0] <= 89.5 and hit[1] == 20.0
    up = cast_ray(_bar(), (50.0, 20.0), (0.0, -1.0))
    assert 9.5 <= up[1] <= 10.0


def test_cast_ray_from_outside_returns_the_start() -> None:
    np.testing.assert_array_equal(cast_ray(_bar(), (5.0, 5.0), (1.0, 0.0)), [5.0, 5.0])


def test_lee_skeleton_of_a_bar_stops_inside_and_extension_reaches_both_ends() -> None:
    mask = _bar()
    g = skeleton_to_graph(thin_lee(mask))
    ends = [v for v in g if g.degree(v) == 1]
    assert len(ends) == 2
    xs = sorted(g.nodes[v]["xy"][0] for v in ends)
    assert xs[0] > 15 and xs[1] < 85  # plain Lee stops well inside
    extend_ends_to_outline(g, mask, direction_px=10)
    xs = sorted(g.nodes[v]["xy"][0] for v in ends)
    assert xs[0] <= 10.5 and xs[1] >= 88.5
    for _, _, d in g.edges(data=True):
        assert d["path"][0, 0] <= 10.5 or d["path"][-1, 0] <= 10.5


def test_ensure_end_node_reuses_an_end_near_the_ray_hit() -> None:
    mask = _bar()
    g = skeleton_to_graph(thin_lee(mask))
    extend_ends_to_outline(g, mask, direction_px=10)
    right = max(g, key=lambda v: g.nodes[v]["xy"][0])
    n_before = g.number_of_nodes()
    got = ensure_end_node(
        g, mask, np.array([50.0, 20.0]), np.array([1.0, 0.0]), tol_px=3, snap_px=2
    )
    assert got == right and g.number_of_nodes() == n_before


def test_ensure_end_node_adds_a_branch_to_the_outline() -> None:
    mask = _bar()
    g = skeleton_to_graph(thin_lee(mask))
    got = ensure_end_node(
        g, mask, np.array([50.0, 20.0]), np.array([0.0, -1.0]), tol_px=3, snap_px=2
    )
    x, y = g.nodes[got]["xy"]
    assert abs(x - 50.0) < 1e-9 and 9.5 <= y <= 10.0
    assert g.degree(got) == 1
    ((_, attach, _d),) = g.edges(got, data=True)
    assert g.degree(attach) == 3  # the horizontal line was split where the branch attaches


def test_cast_ray_equals_sampling_the_ray_with_numpy() -> None:
    rng = np.random.default_rng(16)
    for _ in range(300):
        mask = np.zeros((40, 50), bool)
        mask[5:35, 8:45] = rng.random((30, 37)) < 0.97
        start, d = rng.uniform(0, 50, 2), rng.normal(size=2) * rng.uniform(0.1, 10)
        unit = d / np.hypot(d[0], d[1])
        t = np.arange(0, np.hypot(40, 50) + 0.5, 0.5)
        pts = start[None, :] + t[:, None] * unit[None, :]
        xi, yi = np.rint(pts[:, 0]).astype(int), np.rint(pts[:, 1]).astype(int)
        ok = (xi >= 0) & (xi < 50) & (yi >= 0) & (yi < 40)
        inside = np.zeros(len(t), bool)
        inside[ok] = mask[yi[ok], xi[ok]]
        last = (
            0 if not inside[0] else (int(np.argmin(inside)) - 1 if not inside.all() else len(t) - 1)
        )
        expected = start + t[last] * unit
        np.testing.assert_array_equal(cast_ray(mask, start, d), expected)
