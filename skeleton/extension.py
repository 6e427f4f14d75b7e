"""Making the skeleton reach the places where folds pick: the garment's outline.

A plain Lee skeleton stops well inside the garment: thinning peels the shape from all sides, so
a branch ends about half a sleeve-width before the sleeve opening, and the trunk of a t-shirt
reaches neither the hem nor the neckline. Two operations fix that:

* :func:`extend_ends_to_outline` continues every end node along the local direction of its
  branch (the chord over the last ``direction_px`` of the path) until the ray leaves the mask;
* :func:`ensure_end_node` makes sure there is an end node where a ray from a given point (the
  chest junction along the garment's up axis, say) meets the outline: it re-uses an end node
  already within ``tol_px`` of that point, or attaches a new straight branch to the skeleton
  point nearest to the ray (splitting an edge when needed).

Both work in the pixel coordinates of the mask they are given (the pipeline's working
resolution). The semantic decisions (which rays to cast for which class) live in the part
rules (:mod:`skeleton.canonical`).
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Hashable

import networkx as nx
import numba
import numpy as np

from skeleton.pixel_graph import (
    edge_list,
    end_edge,
    node_degree,
    oriented_path,
    path_length,
    refresh_kinds,
    set_node_xy,
)
from skeleton.polyline import linspace2, linspace_points

_RAY_STEP_PX = 0.5


def cast_ray(
    mask: np.ndarray,
    start_xy: tuple[float, float] | np.ndarray,
    direction: tuple[float, float] | np.ndarray,
    *,
    max_len_px: float | None = None,
) -> np.ndarray:
    """Last point inside ``mask`` on the ray from ``start_xy`` along ``direction``.

    The ray is sampled every 0.5 px; it stops at the first sample outside the mask or the
    image. If the start itself is outside, the start is returned.

    Returns
    -------
    (2,) float array, ``(x, y)`` [px].
    """
    h, w = mask.shape
    if max_len_px is None:
        # Python's hypot, not numba's (C's): the two may differ in the last bit, and the
        # length bounds the ray's samples.
        max_len_px = math.hypot(h, w)
    u8 = mask.view(np.uint8) if mask.dtype == np.bool_ else mask
    return _cast(
        u8,
        float(start_xy[0]),
        float(start_xy[1]),
        float(direction[0]),
        float(direction[1]),
        float(max_len_px),
    )


@numba.njit(cache=True, nogil=True)
def _cast(
    mask: np.ndarray, sx: float, sy: float, dx: float, dy: float, max_len_px: float
) -> np.ndarray:  # pragma: no cover - compiled
    """:func:`cast_ray` after its argument checks, in one compiled call: the direction
    normalised with ``np.hypot`` (C's hypot, as numpy's), the samples of ``np.arange(0,
    max_len_px + step, step)``, :func:`_last_inside`."""
    out = np.empty(2, np.float64)
    norm = np.hypot(dx, dy)
    if norm < 1e-12:
        out[0], out[1] = sx, sy
        return out
    dx, dy = dx / norm, dy / norm
    n = max(0, math.ceil((max_len_px + _RAY_STEP_PX) / _RAY_STEP_PX))
    t = _last_inside(mask, sx, sy, dx, dy, n) * _RAY_STEP_PX
    out[0], out[1] = sx + t * dx, sy + t * dy
    return out


@numba.njit(cache=True, nogil=True)
def _first_near_vertex(ray: np.ndarray, pts: np.ndarray, snap_px: float) -> int:
    """Index of the path vertex nearest to the first ray sample that has one within
    ``snap_px`` (of the nearest to the last sample when none has). Compiled brute force with an
    early exit: a few hundred vertices, and the walk back from the outline usually meets the
    skeleton within a few samples; ties go to the lower index."""
    snap2 = snap_px * snap_px
    j_best = 0
    for r in range(ray.shape[0]):
        best = np.inf
        j_best = 0
        for j in range(pts.shape[0]):
            dx = pts[j, 0] - ray[r, 0]
            dy = pts[j, 1] - ray[r, 1]
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                j_best = j
        if best <= snap2:
            return j_best
    return j_best


@numba.njit(cache=True, nogil=True)
def _last_inside(mask: np.ndarray, sx: float, sy: float, dx: float, dy: float, n: int) -> int:
    """Index of the last of the ``n`` samples ``start + i * 0.5 * d`` inside ``mask`` (0 when
    the start is outside). Compiled: the ray leaves the garment after a few dozen samples and
    the pipeline casts dozens of rays per garment. The arithmetic is the float64
    ``start + t * d`` with round-half-even (``np.rint``), the samples' definition."""
    h, w = mask.shape
    prev = 0
    for i in range(n):
        t = i * 0.5
        xi = int(np.rint(sx + t * dx))
        yi = int(np.rint(sy + t * dy))
        if not (0 <= xi < w and 0 <= yi < h and mask[yi, xi] > 0):
            return prev
        prev = i
    return n - 1


def end_direction(path_from_end: np.ndarray, *, direction_px: float) -> np.ndarray:
    """Unit direction in which a branch points at its end.

    ``path_from_end`` starts at the end node. The chord from the path point ``direction_px``
    (arc length) inside to the end is used rather than the last pixel step, which on a
    digital skeleton is one of only eight directions.
    """
    p = np.ascontiguousarray(path_from_end, dtype=np.float64)
    dx, dy = _end_direction(p, 0, direction_px)
    return np.array([dx, dy])


@numba.njit(cache=True, nogil=True)
def _end_direction(
    path: np.ndarray, i0: int, direction_px: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """:func:`end_direction` of ``path[i0:]`` (compiled; the arithmetic of the numpy
    original: cumulative segment norms, ``searchsorted`` from the left, ``np.hypot``)."""
    n = path.shape[0] - i0
    # First vertex whose arc length from the end reaches direction_px (searchsorted, left).
    i = n
    cum = 0.0
    if direction_px <= 0.0:
        i = 0
    else:
        for k in range(1, n):
            dx = path[i0 + k, 0] - path[i0 + k - 1, 0]
            dy = path[i0 + k, 1] - path[i0 + k - 1, 1]
            cum += np.sqrt(dx * dx + dy * dy)
            if cum >= direction_px:
                i = k
                break
    i = min(max(i, 1), n - 1)
    dx = path[i0, 0] - path[i0 + i, 0]
    dy = path[i0, 1] - path[i0 + i, 1]
    norm = np.hypot(dx, dy)
    if norm > 1e-12:
        return dx / norm, dy / norm
    return 0.0, 0.0


@numba.njit(cache=True, nogil=True)
def _extended_path(
    path: np.ndarray,
    mask: np.ndarray,
    retract_px: float,
    direction_px: float,
    n_ray: int,
) -> np.ndarray:  # pragma: no cover - compiled
    """One end branch of :func:`extend_ends_to_outline`: ``path`` runs from the end node; the
    new path (from the new end on the outline), or an empty array when the end stays.

    Compiled as one step (in numpy: a dozen calls on a few dozen points per end, whose
    overhead is the whole cost); the arithmetic is numpy's for the same steps: the
    retraction's cut by ``searchsorted`` on the cumulative segment norms,
    :func:`_end_direction`, :func:`cast_ray`'s samples and the straight piece as
    ``np.linspace(hit, path[i0], n + 1)[:-1]``.
    """
    n = path.shape[0]
    empty = np.empty((0, 2), np.float64)
    i0 = 0
    if retract_px > 0:
        total = 0.0
        for k in range(1, n):
            dx = path[k, 0] - path[k - 1, 0]
            dy = path[k, 1] - path[k - 1, 1]
            total += np.sqrt(dx * dx + dy * dy)
        cut = min(retract_px, 0.5 * total)
        # searchsorted(cum, cut), side left, with cum[0] = 0.
        i = n
        if cut <= 0.0:
            i = 0
        else:
            cum = 0.0
            for k in range(1, n):
                dx = path[k, 0] - path[k - 1, 0]
                dy = path[k, 1] - path[k - 1, 1]
                cum += np.sqrt(dx * dx + dy * dy)
                if cum >= cut:
                    i = k
                    break
        i0 = min(i, n - 2)
    ux, uy = _end_direction(path, i0, direction_px)
    if ux == 0.0 and uy == 0.0:
        return empty
    sx, sy = path[i0, 0], path[i0, 1]
    # cast_ray: it normalises the direction once more.
    norm = np.hypot(ux, uy)
    if norm < 1e-12:
        return empty
    ux, uy = ux / norm, uy / norm
    t = _last_inside(mask, sx, sy, ux, uy, n_ray) * _RAY_STEP_PX
    hx, hy = sx + t * ux, sy + t * uy
    ext = np.hypot(hx - sx, hy - sy)
    if ext < 0.5:
        return empty
    n_pts = max(int(ext), 1)
    piece = linspace2(hx, hy, sx, sy, n_pts + 1)
    out = np.empty((n_pts + n - i0, 2), np.float64)
    out[:n_pts] = piece[:n_pts]
    out[n_pts:] = path[i0:]
    return out


def extend_ends_to_outline(
    g: nx.MultiGraph,
    mask: np.ndarray,
    *,
    direction_px: float,
    retract_px: float = 0.0,
    skip: frozenset[Hashable] = frozenset(),
) -> None:
    """Continue every end node (degree 1) along its branch direction up to the outline.

    The branch is first cut back by ``retract_px`` (never by more than half its length), then
    its direction is measured over ``direction_px`` and the end node moves to the last mask
    pixel on the ray. The straight continuation is appended to the edge path, so edge lengths
    include the extension.
    """
    h, w = mask.shape
    n_ray = max(0, math.ceil((math.hypot(h, w) + _RAY_STEP_PX) / _RAY_STEP_PX))
    u8 = mask.view(np.uint8) if mask.dtype == np.bool_ else mask
    for v in list(g.nodes):
        if v in skip or node_degree(g, v) != 1:
            continue
        u, _k, d = end_edge(g, v)
        if u == v:
            continue
        path = oriented_path(d, v)  # v -> u
        if len(path) < 2:
            continue
        new_path = _extended_path(
            np.ascontiguousarray(path, dtype=np.float64),
            u8,
            float(retract_px),
            float(direction_px),
            n_ray,
        )
        if len(new_path) == 0:
            continue
        d["path"] = new_path if d["start"] == v else new_path[::-1].copy()
        g.nodes[v]["xy"] = (float(new_path[0, 0]), float(new_path[0, 1]))


def nearest_path_point(
    g: nx.MultiGraph, xy: np.ndarray
) -> tuple[float, tuple[Hashable, Hashable, int] | None, int, np.ndarray]:
    """The skeleton point (a path vertex) nearest to ``xy``.

    Returns ``(distance, edge_key_or_None, vertex_index_in_stored_path, point)``; the edge key is
    ``None`` when the graph has no edges (then the nearest node is reported with index -1).
    """
    best: tuple[float, tuple[Hashable, Hashable, int] | None, int, np.ndarray] = (
        np.inf,
        None,
        -1,
        np.zeros(2),
    )
    for a, b, k, d in g.edges(keys=True, data=True):
        path = d["path"]
        dist = np.hypot(path[:, 0] - xy[0], path[:, 1] - xy[1])
        i = int(np.argmin(dist))
        if dist[i] < best[0]:
            best = (float(dist[i]), (a, b, k), i, path[i].copy())
    if best[1] is None:
        for _v, data in g.nodes(data=True):
            p = np.asarray(data["xy"], dtype=float)
            dd = float(np.hypot(*(p - xy)))
            if dd < best[0]:
                best = (dd, None, -1, p)
    return best


def split_edge_at(
    g: nx.MultiGraph, edge: tuple[Hashable, Hashable, int], index: int, new_node: Hashable
) -> Hashable:
    """Split an edge at vertex ``index`` of its stored path; returns the node there.

    When the vertex is (within 1.5 px of) an end of the edge, that end node is returned and
    nothing is split.
    """
    a, b, k = edge
    d = g.edges[a, b, k]
    path = d["path"]
    start = d["start"]
    other = b if start == a else a
    if path_length(path[: index + 1]) < 1.5:
        return start
    if path_length(path[index:]) < 1.5:
        return other
    pt = path[index]
    g.remove_edge(a, b, k)
    g.add_node(new_node, xy=(float(pt[0]), float(pt[1])), kind="junction")
    g.add_edge(start, new_node, path=path[: index + 1].copy(), start=start)
    g.add_edge(new_node, other, path=path[index:].copy(), start=new_node)
    return new_node


def ensure_end_node(
    g: nx.MultiGraph,
    mask: np.ndarray,
    origin_xy: np.ndarray,
    direction: np.ndarray,
    *,
    tol_px: float,
    snap_px: float,
    exclude: frozenset[Hashable] = frozenset(),
) -> Hashable:
    """An end node where the ray ``origin_xy + t * direction`` leaves the mask.

    1. ``P`` = the last mask point on the ray.
    2. If an end node (not in ``exclude``) lies within ``tol_px`` of ``P``, it is returned
       as it is.
    3. Otherwise the ray is walked back from ``P`` towards the origin and the first ray
       point within ``snap_px`` of the skeleton picks the attachment point ``Q`` (the skeleton
       point nearest to the origin when none is that close); the edge there is split if
       needed and a new straight branch ``Q -> P`` with a new end node at ``P`` is added.

    Returns the end node's id.
    """
    origin = np.asarray(origin_xy, dtype=float)
    hit = cast_ray(mask, origin, direction)
    best_v, best_d = None, np.inf
    hx, hy = float(hit[0]), float(hit[1])
    for v, data in g.nodes(data=True):
        if v in exclude or node_degree(g, v) != 1:
            continue
        xy = data["xy"]
        dd = float(np.hypot(xy[0] - hx, xy[1] - hy))
        if dd < best_d:
            best_v, best_d = v, dd
    if best_v is not None and best_d <= tol_px:
        return best_v

    next_id = max((int(v) for v in g.nodes), default=-1) + 1
    span = float(np.hypot(hx - origin[0], hy - origin[1]))
    attach = None
    edges = edge_list(g)
    if edges:
        # All path vertices at once, and the ray sampled every pixel from P back to the origin.
        paths = [d["path"] for *_e, d in edges]
        offsets = list(itertools.accumulate((len(p) for p in paths), initial=0))
        n_samples = max(int(span), 1) + 1
        ray = linspace_points(hit, origin, n_samples)
        j = int(_first_near_vertex(ray, np.concatenate(paths), snap_px))
        owner = bisect.bisect_right(offsets, j) - 1
        a, b, k, _d = edges[owner]
        attach = split_edge_at(g, (a, b, k), j - offsets[owner], next_id)
    else:
        attach = min(
            g.nodes, key=lambda v: float(np.hypot(*(np.asarray(g.nodes[v]["xy"]) - origin)))
        )
    q_xy = np.asarray(g.nodes[attach]["xy"], dtype=float)
    # The next free id: one more when the split added node next_id.
    end_id = next_id + 1 if attach == next_id else next_id
    n_pts = max(int(np.hypot(hx - q_xy[0], hy - q_xy[1])), 1)
    g.add_node(end_id, xy=(float(hit[0]), float(hit[1])), kind="end")
    g.add_edge(attach, end_id, path=linspace_points(q_xy, hit, n_pts + 1), start=attach)
    refresh_kinds(g)
    return end_id


def move_end_to(g: nx.MultiGraph, v: Hashable, xy: np.ndarray) -> None:
    """Move an end node to ``xy``, extending/shortening its edge path by a straight piece."""
    _u, _k, d = end_edge(g, v)
    path = oriented_path(d, v)
    x, y = float(xy[0]), float(xy[1])
    n_pts = max(int(np.hypot(x - path[0, 0], y - path[0, 1])), 1)
    seg = linspace_points((x, y), path[0], n_pts + 1)[:-1]
    new_path = np.concatenate((seg, path))
    d["path"] = new_path if d["start"] == v else new_path[::-1].copy()
    set_node_xy(g, v, (float(xy[0]), float(xy[1])))
