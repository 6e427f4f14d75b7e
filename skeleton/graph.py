"""The :class:`SkeletonGraph` value: an indexed skeleton of one garment image.

Why a frozen value rather than a bare networkx graph: the graph crosses threads (worker ->
behaviour tree), processes (CLI JSON) and the network (VR bridge), so it must be immutable and
serializable without surprises. :meth:`SkeletonGraph.to_networkx` gives the graph view for
algorithms.

Pixel coordinates are ``(x, y)`` [px], x to the right, y down.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import networkx as nx
import numpy as np

from skeleton.errors import SchemaError
from skeleton.garment_classes import GarmentClass

SCHEMA = "foldtree.skeleton/1"

NodeKind = Literal["end", "junction", "along"]
_NODE_KINDS: tuple[str, ...] = ("end", "junction", "along")

XY = tuple[float, float]


@dataclass(frozen=True)
class SkeletonNode:
    """A candidate pick/place point.

    ``kind`` is ``"end"`` (degree 1), ``"junction"`` (degree >= 3) or ``"along"`` (an extra node
    spaced along a long edge so that a plan can pick along a sleeve). ``part`` names the semantic
    garment part of a canonical node (see :mod:`skeleton.garment_classes`), ``None`` otherwise.
    """

    id: int
    xy: XY
    kind: NodeKind
    part: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in _NODE_KINDS:
            raise SchemaError(f"node {self.id}: kind {self.kind!r} is not one of {_NODE_KINDS}")
        if not all(math.isfinite(c) for c in self.xy):
            raise SchemaError(f"node {self.id}: xy {self.xy!r} is not finite")


@dataclass(frozen=True)
class SkeletonEdge:
    """An edge between two nodes that keeps the skeleton's pixel path from ``u`` to ``v``."""

    u: int
    v: int
    path_xy: tuple[XY, ...]
    length_px: float

    @staticmethod
    def from_path(u: int, v: int, path_xy: Sequence[Sequence[float]]) -> SkeletonEdge:
        pts = np.asarray(path_xy, dtype=float).reshape(-1, 2)
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0
        return SkeletonEdge(u, v, tuple((float(x), float(y)) for x, y in pts), length)


@dataclass(frozen=True)
class GarmentFrame:
    """The garment's own 2-D frame in the image.

    Origin at the mask centroid ``origin_xy`` [px]; ``angle_rad`` is the image-plane angle of
    the garment's "up" axis (towards neck/waist) measured from image -y, counter-clockwise as
    seen on screen; ``size_px`` is the garment's scale (square root of the mask area) [px].
    Garment coordinates ``(u, v)`` are dimensionless: ``u`` to the garment's left-to-right,
    ``v`` up, both divided by ``size_px``. Plans store offsets in this frame so they survive
    rotation and rescaling.
    """

    origin_xy: XY
    angle_rad: float
    size_px: float

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        up = np.array([-s, -c])  # image direction of garment +v
        right = np.array([c, -s])  # image direction of garment +u
        return right, up

    def to_garment(self, xy: Sequence[float]) -> XY:
        right, up = self._axes()
        d = np.asarray(xy, dtype=float) - np.asarray(self.origin_xy)
        return (float(d @ right) / self.size_px, float(d @ up) / self.size_px)

    def to_image(self, uv: Sequence[float]) -> XY:
        right, up = self._axes()
        p = np.asarray(self.origin_xy) + self.size_px * (uv[0] * right + uv[1] * up)
        return (float(p[0]), float(p[1]))

    def offset_to_image(self, duv: Sequence[float]) -> XY:
        """Image displacement [px] of a garment-frame offset (no translation)."""
        right, up = self._axes()
        d = self.size_px * (duv[0] * right + duv[1] * up)
        return (float(d[0]), float(d[1]))


@dataclass(frozen=True)
class SkeletonGraph:
    """An indexed skeleton: node ids are ``0..n-1`` and canonical nodes come first."""

    image_size: tuple[int, int]  # (width, height) [px]
    nodes: tuple[SkeletonNode, ...]
    edges: tuple[SkeletonEdge, ...]
    mask_area_px: int
    frame: GarmentFrame
    garment_class: GarmentClass | None = None
    outline_xy: tuple[XY, ...] = field(default=(), repr=False)
    #: The class the garment's shape suggests (:mod:`skeleton.class_inference`), measured
    #: also when the caller gave ``garment_class``, so that a plan can tell a garment of
    #: another class (:func:`plans.proposal.propose`); ``None`` = not measured (a skeleton
    #: read from JSON: the observation belongs to the photo, not to a stored reference).
    shape_class: GarmentClass | None = field(default=None, compare=False)
    #: How badly the outline model of ``garment_class`` fits the garment's outline
    #: (:mod:`skeleton.outline_model`: ``1 - Dice`` of the best model sample, 0 = a perfect
    #: fit); ``None`` = not measured (a skeleton read from JSON).
    outline_residual: float | None = field(default=None, compare=False)
    #: Where that best-fitting model sample puts each part of ``garment_class`` [px]: a
    #: reading of the parts from the whole outline, beside the nodes' (empty = not measured).
    outline_parts_xy: Mapping[str, XY] = field(default_factory=dict, compare=False, repr=False)
    #: The rules' own reading [px] of the parts whose node was put on that model reading
    #: because the rule's cue was hidden (a top's armpits, a sleeve lying along the body):
    #: for those parts the independent second reading (empty = none moved, or not measured).
    rule_parts_xy: Mapping[str, XY] = field(default_factory=dict, compare=False, repr=False)
    #: The residuals of ``garment_class``'s outline model with ``frame`` as it is and turned
    #: over (its way up reversed): how sure the outline is of the way up the skeleton's
    #: parts were named in (``None`` = not measured).
    outline_way_residuals: tuple[float, float] | None = field(default=None, compare=False)
    #: The best residual of the other classes' models (either way up): how sure the
    #: outline is of the class (``None`` = not measured).
    outline_residual_other_class: float | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        for i, node in enumerate(self.nodes):
            if node.id != i:
                raise SchemaError(
                    f"node ids must be 0..n-1 in order; position {i} has id {node.id}"
                )
        n = len(self.nodes)
        for e in self.edges:
            if not (0 <= e.u < n and 0 <= e.v < n):
                raise SchemaError(f"edge ({e.u}, {e.v}) names a node outside 0..{n - 1}")

    # -- queries -------------------------------------------------------------------------
    def node(self, node_id: int) -> SkeletonNode:
        if not 0 <= node_id < len(self.nodes):
            raise SchemaError(
                f"unknown node id {node_id}; this skeleton has nodes 0..{len(self.nodes) - 1}"
            )
        return self.nodes[node_id]

    def degree(self, node_id: int) -> int:
        return sum((e.u == node_id) + (e.v == node_id) for e in self.edges)

    def node_by_part(self, part: str) -> SkeletonNode | None:
        return next((nd for nd in self.nodes if nd.part == part), None)

    def adjacency(self) -> np.ndarray:
        """Symmetric 0/1 adjacency matrix in node-id order (the paper's replication test)."""
        a = np.zeros((len(self.nodes), len(self.nodes)), dtype=np.uint8)
        for e in self.edges:
            a[e.u, e.v] = a[e.v, e.u] = 1
        return a

    def to_networkx(self) -> nx.MultiGraph:
        g = nx.MultiGraph()
        for nd in self.nodes:
            g.add_node(nd.id, xy=nd.xy, kind=nd.kind, part=nd.part)
        for e in self.edges:
            g.add_edge(e.u, e.v, path_xy=e.path_xy, length_px=e.length_px)
        return g

    def with_node_moved(self, node_id: int, xy: XY) -> SkeletonGraph:
        """The operator's "move node": same topology, one node at a new pixel position."""
        old = self.node(node_id)
        nodes = list(self.nodes)
        nodes[node_id] = replace(old, xy=(float(xy[0]), float(xy[1])))
        edges = []
        for e in self.edges:
            path = list(e.path_xy)
            if e.u == node_id and path:
                path[0] = nodes[node_id].xy
            if e.v == node_id and path:
                path[-1] = nodes[node_id].xy
            edges.append(SkeletonEdge.from_path(e.u, e.v, path) if path else e)
        return replace(self, nodes=tuple(nodes), edges=tuple(edges))

    # -- serialization -------------------------------------------------------------------
    def to_json_dict(self, *, include_paths: bool = True) -> dict[str, Any]:
        w, h = self.image_size
        return {
            "schema": SCHEMA,
            "garment_class": self.garment_class.value if self.garment_class else None,
            "image": {"width": w, "height": h},
            "nodes": [
                {
                    "id": nd.id,
                    "xy": [nd.xy[0], nd.xy[1]],
                    "degree": self.degree(nd.id),
                    "kind": nd.kind,
                    "part": nd.part,
                }
                for nd in self.nodes
            ],
            "edges": [[e.u, e.v] for e in self.edges],
            "edge_paths": [[list(p) for p in e.path_xy] for e in self.edges]
            if include_paths
            else None,
            "mask_area_px": self.mask_area_px,
            "frame": {
                "origin_xy": list(self.frame.origin_xy),
                "angle_rad": self.frame.angle_rad,
                "size_px": self.frame.size_px,
            },
            "outline_xy": [list(p) for p in self.outline_xy],
        }

    @staticmethod
    def from_json_dict(doc: Mapping[str, Any]) -> SkeletonGraph:
        """Inverse of :meth:`to_json_dict`; raises :class:`SchemaError` naming the bad field."""
        try:
            if doc.get("schema", SCHEMA) != SCHEMA:
                raise SchemaError(f"schema {doc.get('schema')!r} is not {SCHEMA!r}")
            cls_name = doc.get("garment_class")
            garment_class = GarmentClass(cls_name) if cls_name else None
            image = doc["image"]
            nodes = tuple(
                SkeletonNode(
                    id=int(nd["id"]),
                    xy=(float(nd["xy"][0]), float(nd["xy"][1])),
                    kind=nd["kind"],
                    part=nd.get("part"),
                )
                for nd in doc["nodes"]
            )
            paths: Iterable[Any] = doc.get("edge_paths") or [None] * len(doc["edges"])
            edges = []
            for (u, v), path in zip(doc["edges"], paths, strict=True):
                if path is None:
                    path = [nodes[int(u)].xy, nodes[int(v)].xy]
                edges.append(SkeletonEdge.from_path(int(u), int(v), path))
            fr = doc["frame"]
            frame = GarmentFrame(
                origin_xy=(float(fr["origin_xy"][0]), float(fr["origin_xy"][1])),
                angle_rad=float(fr["angle_rad"]),
                size_px=float(fr["size_px"]),
            )
            return SkeletonGraph(
                image_size=(int(image["width"]), int(image["height"])),
                nodes=nodes,
                edges=tuple(edges),
                mask_area_px=int(doc["mask_area_px"]),
                frame=frame,
                garment_class=garment_class,
                outline_xy=tuple((float(p[0]), float(p[1])) for p in doc.get("outline_xy", [])),
            )
        except SchemaError:
            raise
        except KeyError as exc:
            raise SchemaError(f"skeleton document is missing the field {exc.args[0]!r}") from None
        except (TypeError, ValueError, IndexError) as exc:
            raise SchemaError(f"skeleton document has a malformed field: {exc}") from None
