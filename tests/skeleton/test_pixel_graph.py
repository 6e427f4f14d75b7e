"""Skeleton pixels -> graph: nodes at ends and junction clusters, edges with their paths."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from skeleton.pixel_graph import (
    add_along_nodes,
    contract_short_edges,
    neighbour_count,
    path_length,
    prune_spurs,
    skeleton_to_graph,
)
from skeleton.thinning import thin_lee


def _kinds(g) -> list[str]:  # type: ignore[no-untyped-def]
    return sorted(d["kind"] for _, d in g.nodes(data=True))


def test_plus_gives_one_junction_and_four_ends() -> None:
    sk = np.zeros((21, 21), bool)
    sk[10, 2:19] = True
    sk[2:19, 10] = True
    g = skeleton_to_graph(sk)
    assert _kinds(g) == ["end"] * 4 + ["junction"]
    junction = next(v for v, d in g.nodes(data=True) if d["kind"] == "junction")
    assert g.degree(junction) == 4
    assert g.nodes[junction]["xy"] == (10.0, 10.0)
    for _, _, d in g.edges(data=True):
        assert path_length(d["path"]) == 8.0


def test_plus_shaped_mask_thins_to_one_junction_and_four_ends() -> None:
    mask = np.zeros((41, 41), np.uint8)
    mask[17:24, 2:39] = 1
    mask[2:39, 17:24] = 1
    g = skeleton_to_graph(thin_lee(mask))
    prune_spurs(g, min_branch_px=4)
    assert _kinds(g) == ["end"] * 4 + ["junction"]


def test_l_shape_is_one_edge_between_two_ends() -> None:
    sk = np.zeros((20, 20), bool)
    sk[2:15, 3] = True
    sk[14, 3:16] = True
    g = skeleton_to_graph(sk)
    # The 4-connected corner gives two 3-neighbour pixels: a fake junction that is merged.
    assert _kinds(g) == ["end", "end"]
    ((_, _, d),) = g.edges(data=True)
    assert sorted(map(tuple, d["path"][[0, -1]].tolist())) == [(3.0, 2.0), (15.0, 14.0)]
    assert d["path"][0].tolist() == list(g.nodes[d["start"]]["xy"])
    assert 23.0 < path_length(d["path"]) <= 24.0


def test_ring_is_one_node_with_a_self_loop() -> None:
    mask = np.zeros((50, 50), np.uint8)
    cv2.circle(mask, (25, 25), 18, 1, 6)
    g = skeleton_to_graph(thin_lee(mask))
    assert g.number_of_nodes() == 1
    ((a, b, d),) = g.edges(data=True)
    assert a == b
    assert abs(path_length(d["path"]) - 2 * np.pi * 18) < 8.0


def test_cluster_of_junction_pixels_collapses_to_one_node() -> None:
    # A thick crossing: the 3x3 centre is a cluster of pixels with >= 3 neighbours.
    sk = np.zeros((21, 21), bool)
    sk[10, 1:20] = True
    sk[1:20, 10] = True
    sk[9:12, 9:12] = True
    assert (neighbour_count(sk)[9:12, 9:12] >= 3).all()
    g = skeleton_to_graph(sk)
    assert _kinds(g) == ["end"] * 4 + ["junction"]


def test_pruning_removes_a_short_spur_and_keeps_a_long_branch() -> None:
    sk = np.zeros((30, 60), bool)
    sk[15, 2:58] = True  # the main line
    sk[5:15, 20] = True  # long branch (10 px)
    sk[16:19, 40] = True  # short spur (3 px)
    g = skeleton_to_graph(sk)
    assert sum(1 for v in g if g.degree(v) == 1) == 4
    prune_spurs(g, min_branch_px=6)
    ends = sorted(g.nodes[v]["xy"] for v in g if g.degree(v) == 1)
    assert ends == [(2.0, 15.0), (20.0, 5.0), (57.0, 15.0)]
    # The junction of the removed spur is merged away: one junction left.
    assert _kinds(g) == ["end"] * 3 + ["junction"]


def test_pruning_never_removes_a_bare_segment() -> None:
    sk = np.zeros((5, 10), bool)
    sk[2, 2:6] = True
    g = skeleton_to_graph(sk)
    prune_spurs(g, min_branch_px=100)
    assert g.number_of_edges() == 1


def test_close_junctions_are_contracted_into_one() -> None:
    sk = np.zeros((30, 40), bool)
    sk[15, 2:38] = True
    sk[3:15, 16] = True
    sk[16:28, 24] = True
    g = skeleton_to_graph(sk)
    assert sum(1 for v in g if g.degree(v) >= 3) == 2
    contract_short_edges(g, max_edge_px=10)
    junctions = [v for v in g if g.degree(v) >= 3]
    assert len(junctions) == 1
    assert g.degree(junctions[0]) == 4


def test_along_nodes_split_long_edges_evenly() -> None:
    sk = np.zeros((5, 50), bool)
    sk[2, 0:41] = True
    g = skeleton_to_graph(sk)
    add_along_nodes(g, spacing_px=10)
    along = sorted(d["xy"][0] for _, d in g.nodes(data=True) if d["kind"] == "along")
    np.testing.assert_allclose(along, [10, 20, 30])
    total = sum(path_length(d["path"]) for _, _, d in g.edges(data=True))
    assert total == 40.0


def test_node_degree_and_end_edge_agree_with_networkx() -> None:
    import networkx as nx

    from skeleton.pixel_graph import edge_list, end_edge, node_degree

    g = nx.MultiGraph()
    g.add_edge(0, 1, key=0, tag="a")
    g.add_edge(0, 1, key=1, tag="b")
    g.add_edge(1, 2, tag="c")
    g.add_edge(2, 2, tag="loop")
    g.add_node(3)
    for v in g.nodes:
        assert node_degree(g, v) == g.degree(v)
    assert edge_list(g) == list(g.edges(keys=True, data=True))
    for v in (0, 1, 2):
        u, k, d = end_edge(g, v)
        assert (v, u, k, d) == next(iter(g.edges(v, keys=True, data=True)))


def test_shortest_node_path_is_networkx_shortest_path_ties_included() -> None:
    import networkx as nx

    from skeleton.pixel_graph import shortest_node_path

    rng = np.random.default_rng(12)

    def weight(_u: object, _v: object, d: dict) -> float:
        return min(x["w"] for x in d.values())

    for _ in range(300):
        g = nx.MultiGraph()
        n = int(rng.integers(2, 14))
        g.add_nodes_from(range(n))
        for _ in range(int(rng.integers(1, 3 * n))):
            a, b = (int(x) for x in rng.integers(0, n, 2))
            g.add_edge(a, b, w=int(rng.integers(1, 4)))  # small integers: many ties
        a, b = (int(x) for x in rng.integers(0, n, 2))
        try:
            expected = nx.shortest_path(g, a, b, weight=weight)
        except nx.NetworkXNoPath:
            with pytest.raises(nx.NetworkXNoPath):
                shortest_node_path(g, a, b, weight)
            continue
        assert shortest_node_path(g, a, b, weight) == expected


def test_connectivity_check_agrees_with_networkx() -> None:
    import networkx as nx

    from skeleton.pixel_graph import _is_connected

    rng = np.random.default_rng(15)
    for _ in range(200):
        g = nx.MultiGraph()
        n = int(rng.integers(1, 12))
        g.add_nodes_from(range(n))
        for _ in range(int(rng.integers(0, 2 * n))):
            a, b = (int(x) for x in rng.integers(0, n, 2))
            g.add_edge(a, b)
        assert _is_connected(g) == (nx.number_connected_components(g) <= 1)
