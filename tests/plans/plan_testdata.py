"""Hand-made skeletons for the plan and proposal tests (garment-frame coordinates in, pixel
skeletons out), so that tests state the garment's shape, not its pixels."""

from __future__ import annotations

import math
from collections.abc import Sequence

from skeleton.garment_classes import GarmentClass
from skeleton.graph import GarmentFrame, NodeKind, SkeletonEdge, SkeletonGraph, SkeletonNode

UVNode = tuple[tuple[float, float], NodeKind, str | None]

#: A short sleeve top in garment coordinates (u right, v up, garment sizes), canonical order.
SHIRT_NODES: list[UVNode] = [
    ((0.0, 0.32), "end", "neck"),
    ((-0.48, 0.12), "end", "left_sleeve_end"),
    ((0.48, 0.12), "end", "right_sleeve_end"),
    ((0.0, 0.10), "junction", "chest"),
    ((0.0, -0.38), "end", "hem"),
]
SHIRT_EDGES: list[tuple[int, int]] = [(0, 3), (1, 3), (2, 3), (3, 4)]

TROUSERS_NODES: list[UVNode] = [
    ((0.0, 0.42), "end", "waist"),
    ((-0.18, -0.45), "end", "left_leg_end"),
    ((0.18, -0.45), "end", "right_leg_end"),
    ((0.0, 0.05), "junction", "crotch"),
]
TROUSERS_EDGES: list[tuple[int, int]] = [(0, 3), (1, 3), (2, 3)]


def make_skeleton(
    nodes: Sequence[UVNode],
    edges: Sequence[tuple[int, int]],
    *,
    garment_class: GarmentClass | None = GarmentClass.SHORT_SLEEVE_TOP,
    origin_xy: tuple[float, float] = (320.0, 240.0),
    angle_deg: float = 0.0,
    size_px: float = 200.0,
    image_size: tuple[int, int] = (640, 480),
) -> SkeletonGraph:
    """A skeleton whose nodes sit at the given garment coordinates of the given frame."""
    frame = GarmentFrame(origin_xy=origin_xy, angle_rad=math.radians(angle_deg), size_px=size_px)
    sk_nodes = tuple(
        SkeletonNode(id=i, xy=frame.to_image(uv), kind=kind, part=part)
        for i, (uv, kind, part) in enumerate(nodes)
    )
    sk_edges = tuple(
        SkeletonEdge.from_path(u, v, [sk_nodes[u].xy, sk_nodes[v].xy]) for u, v in edges
    )
    return SkeletonGraph(
        image_size=image_size,
        nodes=sk_nodes,
        edges=sk_edges,
        mask_area_px=int(size_px**2),
        frame=frame,
        garment_class=garment_class,
    )


def shirt(**kwargs: object) -> SkeletonGraph:
    return make_skeleton(SHIRT_NODES, SHIRT_EDGES, **kwargs)  # type: ignore[arg-type]


def trousers(**kwargs: object) -> SkeletonGraph:
    kwargs.setdefault("garment_class", GarmentClass.TROUSERS)
    return make_skeleton(TROUSERS_NODES, TROUSERS_EDGES, **kwargs)  # type: ignore[arg-type]
