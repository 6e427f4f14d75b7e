"""Choosing skeleton nodes for parts: the graph-side steps every garment family shares.

Why: each family's rule (:mod:`skeleton.top_parts`, :mod:`skeleton.leg_parts`,
:mod:`skeleton.skirt_parts`) picks two side ends (sleeve ends, leg ends), the junction between
them on the skeleton (chest, crotch), and end nodes where rays leave the outline. Those steps
are the same for every family; only the scores and rays differ.
"""

from __future__ import annotations

from collections.abc import Hashable

import networkx as nx
import numpy as np

from skeleton.errors import SkeletonError
from skeleton.extension import split_edge_at
from skeleton.garment_frame import Frame2D
from skeleton.pixel_graph import node_degree, shortest_node_path

#: End nodes within this fraction of the size of a ray's outline hit are re-used.
REUSE_END_TOL_FRAC = 0.06
#: A ray's new branch attaches where the ray passes within this fraction of the size (at
#: least 1.5 px) of the skeleton.
SNAP_FRAC = 0.03


def end_tolerances(frame: Frame2D) -> tuple[float, float]:
    """``(tol_px, snap_px)`` of :func:`skeleton.extension.ensure_end_node` for a garment of
    this frame's size."""
    return REUSE_END_TOL_FRAC * frame.size, max(SNAP_FRAC * frame.size, 1.5)


def end_nodes(g: nx.MultiGraph) -> list[Hashable]:
    """The nodes of degree 1, in node order."""
    return [v for v in g.nodes if node_degree(g, v) == 1]


def node_xy(g: nx.MultiGraph, v: Hashable) -> np.ndarray:
    """The node's ``(x, y)`` [px] as a float array."""
    return np.asarray(g.nodes[v]["xy"], dtype=float)


def nodes_uv(g: nx.MultiGraph, frame: Frame2D, nodes: list[Hashable]) -> np.ndarray:
    """(n, 2) garment coordinates of ``nodes``, mapped in one :meth:`Frame2D.uv` call (one
    call instead of one per node; its rows equal the one-by-one mappings up to the last bits,
    which BLAS kernels round differently for stacked points). Callers take ``.tolist()``:
    the scores they compute from them are the same in Python floats, which cost less per
    operation than numpy scalars."""
    if not nodes:
        return np.zeros((0, 2))
    return frame.uv(np.array([g.nodes[v]["xy"] for v in nodes], dtype=float))


def pick_end_pair(
    g: nx.MultiGraph,
    frame: Frame2D,
    left_score: float,
    right_score: float,
    w_v: float,
    *,
    v_min: float | None = None,
) -> tuple[Hashable, Hashable] | None:
    """Two distinct end nodes: the one minimising ``u*left_score + w_v*v`` and the mirror.

    With ``v_min``, only ends at ``v >= v_min`` compete, unless fewer than two are there."""
    ends = end_nodes(g)
    if len(ends) < 2:
        return None
    uv = dict(zip(ends, nodes_uv(g, frame, ends).tolist(), strict=True))
    if v_min is not None:
        high = [v for v in ends if uv[v][1] >= v_min]
        if len(high) >= 2:
            ends = high
    left = min(ends, key=lambda v: left_score * uv[v][0] + w_v * uv[v][1])
    rest = [v for v in ends if v != left]
    right = min(rest, key=lambda v: right_score * uv[v][0] + w_v * uv[v][1])
    if uv[left][0] > uv[right][0]:
        left, right = right, left
    return left, right


def junction_between(
    g: nx.MultiGraph,
    frame: Frame2D,
    a: Hashable,
    b: Hashable,
    *,
    prefer_high: bool,
    split: bool = True,
) -> Hashable:
    """The node on the path a..b nearest to the up axis (an edge is split when needed).

    With ``split=False`` the graph is left alone and, when an edge would be split, the
    ``(x, y)`` tuple of the split point is returned instead of a node id.
    """
    try:
        path = shortest_node_path(
            g, a, b, weight=lambda _u, _v, d: min(len(x["path"]) for x in d.values())
        )
    except nx.NetworkXNoPath as exc:
        raise SkeletonError("the skeleton is not connected between its two side ends") from exc
    inner = path[1:-1]
    if inner:
        uv = dict(zip(inner, nodes_uv(g, frame, inner).tolist(), strict=True))
        sign = -1.0 if prefer_high else 1.0
        return min(inner, key=lambda v: (round(abs(uv[v][0]) / 0.05), sign * uv[v][1]))
    # A single edge joins the two ends: split it where it crosses the axis.
    k = min(g[a][b], key=lambda kk: len(g[a][b][kk]["path"]))
    pts = g.edges[a, b, k]["path"]
    i = int(np.argmin(np.abs(frame.uv(pts)[:, 0])))
    i = min(max(i, 1), len(pts) - 2)
    if not split:
        return (float(pts[i][0]), float(pts[i][1]))
    new_id = max(int(v) for v in g.nodes) + 1
    return split_edge_at(g, (a, b, k), i, new_id)
