"""SkeletonGraph and GarmentFrame: the value every package exchanges."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from skeleton.errors import InputError, SchemaError
from skeleton.garment_classes import GarmentClass, parse_garment_class
from skeleton.graph import GarmentFrame, SkeletonEdge, SkeletonGraph, SkeletonNode


def _y_skeleton() -> SkeletonGraph:
    nodes = (
        SkeletonNode(0, (50.0, 10.0), "end", "neck"),
        SkeletonNode(1, (10.0, 30.0), "end", "left_sleeve_end"),
        SkeletonNode(2, (90.0, 30.0), "end", "right_sleeve_end"),
        SkeletonNode(3, (50.0, 30.0), "junction", "chest"),
        SkeletonNode(4, (50.0, 90.0), "end", "hem"),
    )
    edges = (
        SkeletonEdge.from_path(0, 3, [(50, 10), (50, 20), (50, 30)]),
        SkeletonEdge.from_path(1, 3, [(10, 30), (30, 30), (50, 30)]),
        SkeletonEdge.from_path(2, 3, [(90, 30), (50, 30)]),
        SkeletonEdge.from_path(3, 4, [(50, 30), (50, 90)]),
    )
    return SkeletonGraph(
        image_size=(100, 100),
        nodes=nodes,
        edges=edges,
        mask_area_px=2500,
        frame=GarmentFrame((50.0, 45.0), 0.0, 50.0),
        garment_class=GarmentClass.SHORT_SLEEVE_TOP,
        outline_xy=((0.0, 0.0), (100.0, 0.0), (100.0, 100.0)),
    )


def test_skeleton_json_round_trip_is_lossless() -> None:
    g = _y_skeleton()
    doc = json.loads(json.dumps(g.to_json_dict()))
    assert SkeletonGraph.from_json_dict(doc) == g


def test_degree_and_adjacency_follow_edges() -> None:
    g = _y_skeleton()
    assert [g.degree(i) for i in range(5)] == [1, 1, 1, 4, 1]
    a = g.adjacency()
    assert a.sum() == 2 * len(g.edges)
    assert a[3].tolist() == [1, 1, 1, 0, 1]


def test_edge_length_is_path_length() -> None:
    e = SkeletonEdge.from_path(0, 1, [(0, 0), (3, 4), (3, 10)])
    assert e.length_px == pytest.approx(11.0)


def test_move_node_keeps_topology_and_updates_paths() -> None:
    g = _y_skeleton().with_node_moved(1, (5.0, 35.0))
    assert g.node(1).xy == (5.0, 35.0)
    assert g.edges[1].path_xy[0] == (5.0, 35.0)
    assert (g.adjacency() == _y_skeleton().adjacency()).all()


def test_unknown_node_id_names_the_valid_range() -> None:
    with pytest.raises(SchemaError, match=r"unknown node id 7.*0\.\.4"):
        _y_skeleton().node(7)


def test_from_json_reports_missing_field() -> None:
    doc = _y_skeleton().to_json_dict()
    del doc["frame"]
    with pytest.raises(SchemaError, match="'frame'"):
        SkeletonGraph.from_json_dict(doc)


def test_from_json_rejects_foreign_schema() -> None:
    doc = _y_skeleton().to_json_dict()
    doc["schema"] = "something/2"
    with pytest.raises(SchemaError, match="something/2"):
        SkeletonGraph.from_json_dict(doc)


def test_edges_must_name_existing_nodes() -> None:
    g = _y_skeleton()
    with pytest.raises(SchemaError, match=r"edge \(0, 9\)"):
        SkeletonGraph(g.image_size, g.nodes, (SkeletonEdge.from_path(0, 9, [(0, 0)]),), 1, g.frame)


@given(
    ox=st.floats(-500, 500),
    oy=st.floats(-500, 500),
    angle=st.floats(-math.pi, math.pi),
    size=st.floats(1, 1000),
    u=st.floats(-2, 2),
    v=st.floats(-2, 2),
)
def test_garment_frame_round_trip(
    ox: float, oy: float, angle: float, size: float, u: float, v: float
) -> None:
    frame = GarmentFrame((ox, oy), angle, size)
    xy = frame.to_image((u, v))
    assert np.allclose(frame.to_garment(xy), (u, v), atol=1e-6)
    d = frame.offset_to_image((u, v))
    assert np.allclose(np.add(frame.to_image((0, 0)), d), xy, atol=1e-6)


def test_garment_frame_up_is_image_minus_y_at_zero_angle() -> None:
    frame = GarmentFrame((100.0, 100.0), 0.0, 10.0)
    assert frame.to_image((0, 1)) == pytest.approx((100.0, 90.0))
    assert frame.to_image((1, 0)) == pytest.approx((110.0, 100.0))
    # rotated by +90 degrees (counter-clockwise on screen): up points to image -x
    rotated = GarmentFrame((100.0, 100.0), math.pi / 2, 10.0)
    assert rotated.to_image((0, 1)) == pytest.approx((90.0, 100.0))


def test_parse_garment_class_accepts_dashes_and_lists_valid_names() -> None:
    assert parse_garment_class("Short-Sleeve-Top") is GarmentClass.SHORT_SLEEVE_TOP
    with pytest.raises(InputError, match="trousers"):
        parse_garment_class("hat")
