"""From skeleton pixels to a graph, and the graph edits the pipeline needs.

The graph is a :class:`networkx.MultiGraph` (two junctions can be joined by two different
paths, and a ring is a self-loop). Conventions, used by every function here:

* node attributes: ``xy`` (``(x, y)`` floats [px], x right, y down) and ``kind``
  (``"end"``, ``"junction"`` or ``"along"``);
* edge attributes: ``path`` ((N, 2) float array of ``(x, y)`` [px]) running from node
  ``start`` to the other end; the path's first and last points are the two nodes' ``xy``.
  Use :func:`oriented_path` to read it from a given end, :func:`path_length` for its length.

Nodes sit at skeleton endpoints (one neighbour) and at junctions; a connected cluster of
junction pixels (3+ neighbours) is ONE node at the cluster's centroid, which is how the thin
"staircase" corners of an 8-connected skeleton collapse into a single branching point.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Hashable
from typing import Any

import cv2
import networkx as nx
import numba
import numpy as np

from skeleton.polyline import polyline_length

# The 8 neighbours as (dy, dx).
_OFFSETS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
_MIN_SELF_LOOP_PX = 4.0


def neighbour_count(skeleton: np.ndarray) -> np.ndarray:
    """Number of 8-neighbours of every pixel that are skeleton pixels ((H, W) uint8)."""
    sk = (skeleton > 0).astype(np.uint8)
    kernel = np.ones((3, 3), dtype=np.float32)
    kernel[1, 1] = 0
    counts = cv2.filter2D(sk, cv2.CV_16S, kernel, borderType=cv2.BORDER_CONSTANT)
    return (counts * sk).astype(np.uint8)


def path_length(path: np.ndarray) -> float:
    """Polyline length [px] of an (N, 2) path."""
    return polyline_length(path)


def node_degree(g: nx.MultiGraph, v: Hashable) -> int:
    """``g.degree(v)`` (a self-loop counts twice) through the degree view's item access:
    calling the view builds a new one per call, indexing it does not (the view is cached on
    the graph), and the pipeline asks for degrees a few hundred times per garment."""
    return int(g.degree[v])


def end_edge(g: nx.MultiGraph, v: Hashable) -> tuple[Hashable, Any, dict[str, Any]]:
    """``(neighbour, key, data)`` of the first edge at ``v`` in ``g.edges(v)`` order (the only
    one of an end node), from the adjacency view (an edge view costs more to build)."""
    for u, keyed in g.adj[v].items():
        for k, d in keyed.items():
            return u, k, d
    raise KeyError(f"node {v!r} has no edge")


def edge_list(g: nx.MultiGraph) -> list[tuple[Hashable, Hashable, Any, dict[str, Any]]]:
    """``list(g.edges(keys=True, data=True))``, in the same order, read from
    ``g.adjacency()`` (each edge once, from the first of its nodes in node order): its plain
    neighbour dicts cost a fifth of the edge view's (or the adjacency view's) iteration on
    the pipeline's graphs of a few dozen edges, which it walks a few hundred times."""
    out = []
    seen = set()
    for n, nbrs in g.adjacency():
        for nbr, keyed in nbrs.items():
            if nbr not in seen:
                for k, d in keyed.items():
                    out.append((n, nbr, k, d))
        seen.add(n)
    return out


def shortest_node_path(
    g: nx.MultiGraph,
    source: Hashable,
    target: Hashable,
    weight: Callable[[Hashable, Hashable, dict[Any, Any]], float],
) -> list[Hashable]:
    """``nx.shortest_path(g, source, target, weight=weight)``: the same path, ties included.

    A port of networkx's ``bidirectional_dijkstra`` (what ``shortest_path`` runs for a
    source and a target: the two searches expand alternately, each from a heap of
    ``(distance, push count, node)``, neighbours in adjacency order; a node's predecessor is
    replaced only by a strictly shorter path, and the meeting node only by a strictly shorter
    total). networkx's call passes through dispatch layers that cost more than the search on
    a skeleton of a dozen nodes.

    Raises
    ------
    networkx.NodeNotFound
        ``source`` or ``target`` is not in ``g``.
    networkx.NetworkXNoPath
        ``target`` cannot be reached.
    """
    if source not in g:
        raise nx.NodeNotFound(f"Source {source} is not in G")
    if target not in g:
        raise nx.NodeNotFound(f"Target {target} is not in G")
    if source == target:
        return [source]
    adj = dict(g.adjacency())  # plain dicts: the search reads them hundreds of times
    dists: tuple[dict[Hashable, float], dict[Hashable, float]] = ({}, {})
    preds: tuple[dict[Hashable, Hashable | None], ...] = ({source: None}, {target: None})
    seen: tuple[dict[Hashable, float], dict[Hashable, float]] = ({source: 0}, {target: 0})
    counter = itertools.count()
    fringe: tuple[list[tuple[float, int, Hashable]], ...] = (
        [(0, next(counter), source)],
        [(0, next(counter), target)],
    )
    finaldist: float | None = None
    meetnode: Hashable = None
    direction = 1
    while fringe[0] and fringe[1]:
        direction = 1 - direction
        dist, _, v = heapq.heappop(fringe[direction])
        if v in dists[direction]:
            continue
        dists[direction][v] = dist
        if v in dists[1 - direction]:
            forward: list[Hashable] = []
            node: Hashable | None = meetnode
            while node is not None:
                forward.append(node)
                node = preds[0][node]
            forward.reverse()
            node = preds[1][meetnode]
            while node is not None:
                forward.append(node)
                node = preds[1][node]
            return forward
        for w, d in adj[v].items():
            vw_length = dist + (weight(v, w, d) if direction == 0 else weight(w, v, d))
            if w in dists[direction]:
                continue
            if w not in seen[direction] or vw_length < seen[direction][w]:
                seen[direction][w] = vw_length
                heapq.heappush(fringe[direction], (vw_length, next(counter), w))
                preds[direction][w] = v
                if w in seen[1 - direction]:
                    finaldist_w = vw_length + seen[1 - direction][w]
                    if finaldist is None or finaldist > finaldist_w:
                        finaldist, meetnode = finaldist_w, w
    raise nx.NetworkXNoPath(f"No path between {source} and {target}.")


def oriented_path(data: dict[str, Any], from_node: Hashable) -> np.ndarray:
    """The edge's path read starting at ``from_node``."""
    path: np.ndarray = data["path"]
    return path if data["start"] == from_node else path[::-1]


def skeleton_to_graph(skeleton: np.ndarray) -> nx.MultiGraph:
    """Build the graph of a one-pixel-wide skeleton.

    Parameters
    ----------
    skeleton : (H, W) array
        Non-zero = skeleton pixel (8-connected, e.g. from :func:`skeleton.thinning.thin_lee`).

    Returns
    -------
    networkx.MultiGraph
        Nodes ``0..n-1`` at endpoints and junction clusters (an isolated pixel is a node
        without edges; a ring without branches gets one node with a self-loop), edges with
        their pixel paths. See the module docstring for the attribute conventions.
    """
    # Strategy: give every skeleton pixel an index and gather the indices of its 8 neighbours
    # (one compiled raster pass: :func:`_pixel_neighbours`), classify pixels by neighbour
    # count, label junction clusters with one connected-components call, and only then walk
    # the chains of 2-neighbour pixels (compiled: :func:`_trace_chains`).
    sk = np.ascontiguousarray(skeleton > 0)
    h, w = sk.shape
    g = nx.MultiGraph()
    ys, xs, nbrs, count = _pixel_neighbours(sk.view(np.uint8))
    n = len(ys)
    if n == 0:
        return g

    node_of = np.full(n, -1, dtype=np.int64)
    node_xy: list[tuple[float, float]] = []
    node_kind: list[str] = []
    junction_img = np.zeros((h, w), dtype=np.uint8)
    is_j = count >= 3
    junction_img[ys[is_j], xs[is_j]] = 1
    if is_j.any():
        n_lab, labels = cv2.connectedComponents(junction_img, connectivity=8)
        lab = labels[ys[is_j], xs[is_j]] - 1
        jidx = np.flatnonzero(is_j)
        sums_x = np.bincount(lab, weights=xs[is_j], minlength=n_lab - 1)
        sums_y = np.bincount(lab, weights=ys[is_j], minlength=n_lab - 1)
        cnt = np.bincount(lab, minlength=n_lab - 1)
        for k in range(n_lab - 1):
            node_xy.append((float(sums_x[k] / cnt[k]), float(sums_y[k] / cnt[k])))
            node_kind.append("junction")
        node_of[jidx] = lab
    for e in np.flatnonzero(count <= 1).tolist():
        node_of[e] = len(node_xy)
        node_xy.append((float(xs[e]), float(ys[e])))
        node_kind.append("end")
    # One networkx call per batch (same insertion order, hence the same graph).
    g.add_nodes_from(
        (i, {"xy": xy, "kind": kind})
        for i, (xy, kind) in enumerate(zip(node_xy, node_kind, strict=True))
    )

    n_nodes = len(node_xy)
    edges, chains, ring_px = _trace_chains(nbrs, node_of, n_nodes)
    for p in ring_px.tolist():
        xy = (float(xs[p]), float(ys[p]))
        g.add_node(len(node_xy), xy=xy, kind="along")
        node_xy.append(xy)
    chain_xy = np.stack([xs[chains], ys[chains]], axis=1).astype(float)
    new_edges = []
    for a, b, start, length in edges.tolist():
        path = np.empty((length + 2, 2), dtype=float)
        path[0] = node_xy[a]
        path[1:-1] = chain_xy[start : start + length]
        path[-1] = node_xy[b]
        if a == b and path_length(path) < _MIN_SELF_LOOP_PX:
            continue
        new_edges.append((a, b, {"path": path, "start": a}))
    g.add_edges_from(new_edges)
    # A 4-connected corner makes a "junction" of two pixels with three neighbours each but only
    # two real branches: merge such degree-2 junctions into their edge.
    merge_degree2_nodes(g)
    return g


def refresh_kinds(g: nx.MultiGraph) -> None:
    """Set ``kind`` from the degree (``along`` nodes keep their kind while degree is 2)."""
    # The node view's items are the attribute dicts themselves.
    for v, attrs in g.nodes.items():
        d = node_degree(g, v)
        if d == 1:
            attrs["kind"] = "end"
        elif d >= 3:
            attrs["kind"] = "junction"
        elif attrs.get("kind") != "along":
            attrs["kind"] = "junction" if d == 0 else "along"


def keep_largest_component(g: nx.MultiGraph) -> None:
    """Drop every connected component but the one with the longest total path length."""
    if _is_connected(g):
        return
    comps = list(nx.connected_components(g))

    def total(c: set[Hashable]) -> float:
        return sum(path_length(d["path"]) for _, _, d in g.subgraph(c).edges(data=True)) + len(c)

    best = max(comps, key=total)
    g.remove_nodes_from([v for c in comps if c is not best for v in c])


def _is_connected(g: nx.MultiGraph) -> bool:
    """Whether ``g`` has at most one connected component (one search over the adjacency
    dict; the usual case, where networkx's component listing costs more)."""
    adj = dict(g.adjacency())
    if len(adj) <= 1:
        return True
    start = next(iter(adj))
    seen = {start}
    stack = [start]
    while stack:
        for u in adj[stack.pop()]:
            if u not in seen:
                seen.add(u)
                stack.append(u)
    return len(seen) == len(adj)


@numba.njit(cache=True, nogil=True)
def _pixel_neighbours(
    sk: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Skeleton pixels in raster order (``ys``, ``xs``, as ``np.nonzero``), the indices of
    each one's 8 neighbours in :data:`_OFFSETS` order (-1 = none) and their count, in one
    compiled raster pass (in numpy: eight gathers over a padded index image)."""
    h, w = sk.shape
    index = np.full((h + 2, w + 2), -1, dtype=np.int64)
    n = 0
    for y in range(h):
        for x in range(w):
            if sk[y, x]:
                index[y + 1, x + 1] = n
                n += 1
    ys = np.empty(n, np.int64)
    xs = np.empty(n, np.int64)
    nbrs = np.empty((n, 8), np.int64)
    count = np.zeros(n, np.int64)
    k = 0
    for y in range(h):
        for x in range(w):
            if not sk[y, x]:
                continue
            ys[k], xs[k] = y, x
            j = 0
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    if dy == 0 and dx == 0:
                        continue
                    q = index[y + 1 + dy, x + 1 + dx]
                    nbrs[k, j] = q
                    if q >= 0:
                        count[k] += 1
                    j += 1
            k += 1
    return ys, xs, nbrs, count


@numba.njit(cache=True, nogil=True)
def _trace_chains(
    nbrs: np.ndarray, owner: np.ndarray, n_nodes: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Walk the chains of 2-neighbour pixels between node pixels.

    ``nbrs``: ``(n, 8)`` neighbour pixel indices (-1 = none) in :data:`_OFFSETS` order;
    ``owner``: node id of each pixel or -1 (a chain pixel, with exactly two neighbours).
    Node pixels are visited in ascending order, their neighbours in offset order; two
    neighbouring pixels of different nodes give a direct edge once (from the lower pixel).
    Chains that meet no node are rings: each gets a new node (ids from ``n_nodes`` on) at its
    lowest pixel and a self-loop.

    Returns ``edges`` ``(m, 4)``: node a, node b, start and length of the edge's chain in
    ``chains`` (pixel indices from a to b); and ``ring_px``: the pixel of each ring's node.
    """
    n = nbrs.shape[0]
    visited = np.zeros(n, dtype=np.uint8)
    edges = np.empty((n + 8 * n + 1, 4), dtype=np.int64)
    chains = np.empty(n, dtype=np.int64)
    ring_px = np.empty(n, dtype=np.int64)
    m = 0
    used = 0
    n_rings = 0
    for p in range(n):
        a = owner[p]
        if a < 0:
            continue
        for k in range(8):
            q = nbrs[p, k]
            if q < 0:
                continue
            b = owner[q]
            if b >= 0:
                if b != a and p < q:
                    edges[m, 0], edges[m, 1], edges[m, 2], edges[m, 3] = a, b, used, 0
                    m += 1
                continue
            if visited[q]:
                continue
            visited[q] = 1
            start = used
            chains[used] = q
            used += 1
            prev, cur = p, q
            end = -1
            while True:
                nxt = _other_neighbour(nbrs, cur, prev)
                if owner[nxt] >= 0:
                    end = owner[nxt]
                    break
                if visited[nxt]:
                    break
                visited[nxt] = 1
                chains[used] = nxt
                used += 1
                prev, cur = cur, nxt
            if end >= 0:
                edges[m, 0], edges[m, 1], edges[m, 2], edges[m, 3] = a, end, start, used - start
                m += 1
    for p in range(n):
        if visited[p] or owner[p] >= 0:
            continue
        node = n_nodes + n_rings
        ring_px[n_rings] = p
        n_rings += 1
        visited[p] = 1
        start = used
        prev = p
        cur = _other_neighbour(nbrs, p, -1)
        while cur != p and not visited[cur]:
            visited[cur] = 1
            chains[used] = cur
            used += 1
            nxt = _other_neighbour(nbrs, cur, prev)
            prev, cur = cur, nxt
        edges[m, 0], edges[m, 1], edges[m, 2], edges[m, 3] = node, node, start, used - start
        m += 1
    return edges[:m], chains[:used], ring_px[:n_rings]


@numba.njit(cache=True, nogil=True)
def _other_neighbour(nbrs: np.ndarray, cur: int, prev: int) -> int:
    """The neighbour of a 2-neighbour pixel ``cur`` that is not ``prev`` (with ``prev`` = -1:
    its first neighbour)."""
    first = -1
    second = -1
    for k in range(8):
        q = nbrs[cur, k]
        if q >= 0:
            if first < 0:
                first = q
            else:
                second = q
                break
    return first if prev < 0 or second == prev else (second if first == prev else first)


def merge_degree2_nodes(g: nx.MultiGraph, *, keep: frozenset[Hashable] = frozenset()) -> None:
    """Remove nodes with exactly two (non-loop) edges, joining their paths into one edge."""
    nodes = g.nodes
    for v in list(nodes):
        if v in keep or node_degree(g, v) != 2 or nodes[v].get("kind") == "along":
            continue
        # The two edges at v (g.edges(v) order), from the adjacency view.
        inc = [(u, d) for u, keyed in g.adj[v].items() for d in keyed.values()]
        if len(inc) != 2 or any(u == v for u, _ in inc):
            continue
        (a, da), (b, db) = inc
        p1 = oriented_path(da, a)  # a -> v
        p2 = oriented_path(db, v)  # v -> b
        g.remove_node(v)
        g.add_edge(a, b, path=np.vstack([p1, p2[1:]]), start=a)


def prune_spurs(g: nx.MultiGraph, *, min_branch_px: float) -> None:
    """Remove branches shorter than ``min_branch_px`` that hang off a junction.

    A spur is an edge from an end node to a junction (degree >= 3). The shortest spurs go
    first and every removal re-checks the junction's degree, so of two short branches at a
    fork the longer survives (a bare segment is never pruned away). Afterwards nodes left with
    two edges are merged, and the procedure repeats until nothing changes, because merging can
    create new short spurs.
    """
    while True:
        spurs = []
        for v in g.nodes:
            if node_degree(g, v) != 1:
                continue
            u, k, d = end_edge(g, v)
            length = path_length(d["path"])
            if u != v and length < min_branch_px:
                spurs.append((length, v, u, k))
        removed = False
        for _, v, u, _k in sorted(spurs, key=lambda s: s[0]):
            if (
                g.has_node(v)
                and g.has_node(u)
                and node_degree(g, u) >= 3
                and node_degree(g, v) == 1
            ):
                g.remove_node(v)
                removed = True
        if not removed:
            break
        merge_degree2_nodes(g)
    refresh_kinds(g)


def set_node_xy(g: nx.MultiGraph, v: Hashable, xy: tuple[float, float]) -> None:
    """Move a node and the matching end point of every incident edge path."""
    g.nodes[v]["xy"] = (float(xy[0]), float(xy[1]))
    for b, keyed in g.adj[v].items():
        for d in keyed.values():
            path = d["path"].copy()
            if d["start"] == v or v == b:
                path[0] = xy
            if d["start"] != v or v == b:
                path[-1] = xy
            d["path"] = path


def contract_short_edges(g: nx.MultiGraph, *, max_edge_px: float) -> None:
    """Contract junction-to-junction edges shorter than ``max_edge_px`` into one junction.

    Two sleeves that leave the trunk a few pixels apart form two junctions joined by a tiny
    edge; for indexing they are one branching point (at the midpoint).
    """
    while True:
        best = None
        for a, b, k, d in edge_list(g):
            if a == b or node_degree(g, a) < 3 or node_degree(g, b) < 3:
                continue
            length = path_length(d["path"])
            if length < max_edge_px and (best is None or length < best[0]):
                best = (length, a, b, k)
        if best is None:
            break
        _, a, b, k = best
        mid = tuple(0.5 * (np.asarray(g.nodes[a]["xy"]) + np.asarray(g.nodes[b]["xy"])))
        g.remove_edge(a, b, k)
        for _, other, _k2, d in list(g.edges(b, keys=True, data=True)):
            path = oriented_path(d, b) if other != b else d["path"]
            start_other = other if other != b else a
            new_path = path[::-1].copy() if other != b else path.copy()
            # new_path now runs other -> b; reattach its b end to a.
            g.add_edge(start_other, a, path=new_path, start=start_other)
        g.remove_node(b)
        set_node_xy(g, a, (float(mid[0]), float(mid[1])))
    merge_degree2_nodes(g)
    refresh_kinds(g)


def add_along_nodes(g: nx.MultiGraph, *, spacing_px: float) -> None:
    """Split every edge longer than ``2 * spacing_px`` with evenly spaced ``along`` nodes.

    An edge of length L gets ``floor(L / spacing_px) - 1`` interior nodes at equal arc-length
    steps, so that a plan can pick part-way along a sleeve or a leg.
    """
    if spacing_px <= 0:
        raise ValueError(f"spacing_px must be > 0, got {spacing_px}")
    next_id = max((int(v) for v in g.nodes), default=-1) + 1
    for a, b, k, d in list(g.edges(keys=True, data=True)):
        path = oriented_path(d, a)
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        length = float(cum[-1])
        n_new = int(length // spacing_px) - 1
        if n_new < 1:
            continue
        g.remove_edge(a, b, k)
        targets = np.linspace(0.0, length, n_new + 2)[1:-1]
        prev_node, prev_i, prev_pt = a, 0, path[0]
        for t in targets:
            i = int(np.searchsorted(cum, t, side="right"))  # path[i-1] <= t < path[i]
            frac = (t - cum[i - 1]) / max(seg[i - 1], 1e-12)
            pt = path[i - 1] + frac * (path[i] - path[i - 1])
            v = next_id
            next_id += 1
            g.add_node(v, xy=(float(pt[0]), float(pt[1])), kind="along")
            piece = np.vstack([prev_pt, path[prev_i + 1 : i], pt])
            g.add_edge(prev_node, v, path=piece, start=prev_node)
            prev_node, prev_i, prev_pt = v, i - 1, pt
        g.add_edge(prev_node, b, path=np.vstack([prev_pt, path[prev_i + 1 :]]), start=prev_node)
