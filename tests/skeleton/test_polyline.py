"""The compiled polyline kernels return the same bits as the numpy expressions they replace."""

from __future__ import annotations

import numpy as np
import pytest

from skeleton.polyline import (
    cumulative_length,
    linspace_points,
    mean_centred,
    pairwise_sum,
    polyline_length,
    polyline_lengths,
)


def _numpy_length(path: np.ndarray) -> float:
    if len(path) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _paths(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    out = []
    for _ in range(n):
        m = int(rng.integers(0, 400))
        # Skeleton-like paths (unit and diagonal steps) and arbitrary float ones.
        if rng.random() < 0.5:
            steps = rng.integers(-1, 2, size=(m, 2)).astype(float)
            out.append(np.cumsum(steps, axis=0) + rng.random(2) * 100)
        else:
            out.append(rng.random((m, 2)) * rng.choice([0.01, 1.0, 500.0]))
    return out


def test_pairwise_sum_equals_numpy_sum_for_every_length() -> None:
    rng = np.random.default_rng(0)
    for n in [*range(300), 511, 1024, 1500, 4097]:
        a = rng.random(n + 3) * rng.choice([1e-3, 1.0, 1e4])
        assert pairwise_sum(a, 3, n) == a[3:].sum()


def test_polyline_length_equals_norm_of_diff_sum() -> None:
    for path in _paths(np.random.default_rng(1), 400):
        assert polyline_length(path) == _numpy_length(path)


def test_stacked_lengths_equal_each_paths_length() -> None:
    paths = _paths(np.random.default_rng(2), 60)
    bounds = np.concatenate([[0], np.cumsum([len(p) for p in paths])])
    lengths = polyline_lengths(np.vstack(paths), bounds)
    assert lengths.tolist() == [_numpy_length(p) for p in paths]


def test_cumulative_length_equals_cumsum_of_segment_norms() -> None:
    for path in _paths(np.random.default_rng(3), 200):
        if len(path) == 0:
            continue
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        expected = np.concatenate([[0.0], np.cumsum(seg)])
        assert np.array_equal(cumulative_length(path), expected)


@pytest.mark.parametrize("num", [0, 1, 2, 3, 7, 40])
def test_linspace_points_equal_numpy_linspace(num: int) -> None:
    rng = np.random.default_rng(num)
    for _ in range(300):
        a, b = rng.random(2) * 100, rng.random(2) * 100
        if rng.random() < 0.3:  # a coordinate that does not change: numpy's other branch
            b[int(rng.integers(0, 2))] = a[0] if rng.random() < 0.5 else b[0]
            b[0] = a[0] if rng.random() < 0.5 else b[0]
        assert np.array_equal(linspace_points(a, b, num), np.linspace(a, b, num))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_mean_centred_equals_numpy_mean_and_centring(dtype: type) -> None:
    rng = np.random.default_rng(7)
    for n in [*range(1, 40), 128, 129, 300]:
        x = (rng.random(n) * rng.choice([1e-3, 1.0, 300.0])).astype(dtype)
        y = (rng.normal(size=n) * 5).astype(dtype)
        xm, ym, dx, dy = mean_centred(x, y)
        assert (xm, ym) == (float(x.mean()), float(y.mean()))
        assert np.array_equal(dx, x - float(x.mean())) and dx.dtype == (x - float(x.mean())).dtype
        assert np.array_equal(dy, y - float(y.mean()))


def test_linspace_values_equal_numpy_linspace() -> None:
    from skeleton.polyline import linspace_values

    rng = np.random.default_rng(18)
    for _ in range(2000):
        a, b = (float(x) for x in rng.normal(size=2) * rng.choice([1e-3, 1.0, 100.0]))
        if rng.random() < 0.1:
            b = a
        num = int(rng.integers(0, 30))
        assert linspace_values(a, b, num) == np.linspace(a, b, num).tolist()
