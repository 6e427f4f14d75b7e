"""Small hand-made skeletons shared by the behaviour and bridge tests."""

from __future__ import annotations

from skeleton.graph import GarmentFrame, SkeletonEdge, SkeletonGraph, SkeletonNode


def small_skeleton() -> SkeletonGraph:
    """Neck (0), left sleeve end (1), chest junction (2) on a 200x150 image."""
    nodes = (
        SkeletonNode(0, (100.0, 50.0), "end", "neck"),
        SkeletonNode(1, (40.0, 90.0), "end", "left_sleeve_end"),
        SkeletonNode(2, (100.0, 90.0), "junction", "chest"),
    )
    edges = (
        SkeletonEdge.from_path(0, 2, [(100, 50), (100, 70), (100, 90)]),
        SkeletonEdge.from_path(1, 2, [(40, 90), (100, 90)]),
    )
    return SkeletonGraph(
        image_size=(200, 150),
        nodes=nodes,
        edges=edges,
        mask_area_px=5000,
        frame=GarmentFrame((100.0, 80.0), 0.1, 70.7),
    )
