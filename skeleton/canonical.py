"""Canonical node indices: which skeleton node is which part of the garment.

Why: the paper's folding plans name pick and place nodes by index, so that a plan demonstrated
on one shirt replays on the next. That only works if "node 1" is the same part (the left
sleeve end, say) on every garment of the class, wherever and however the garment lies.

The canonical index of a part is its position in ``PARTS[cls]``
(:mod:`skeleton.garment_classes`); those nodes carry ``part=``. Left/right are the viewer's
left/right in the garment frame (``u < 0`` is left, :mod:`skeleton.garment_frame`). Each family
of classes has its own rule, in its own module, which finds the part's node or adds one:

* tops: :func:`skeleton.top_parts.assign_top_parts` (sleeve ends, chest, neck, hem);
* trousers, shorts: :func:`skeleton.leg_parts.assign_legged_parts` (leg ends, crotch, waist);
* skirt: :func:`skeleton.skirt_parts.assign_skirt_parts` (waist, hem).

All other nodes (spur ends, extra junctions, ``along`` nodes) follow in a deterministic
order (:func:`canonical_order`): by their garment-frame angle ``atan2(u, v)`` (clockwise from
up, as seen on screen), rounded to 5 deg, then by distance from the origin.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping

import networkx as nx
import numpy as np

from skeleton.errors import SkeletonError
from skeleton.garment_classes import PARTS, GarmentClass
from skeleton.garment_frame import Frame2D
from skeleton.graph import XY
from skeleton.leg_parts import GapProbe, assign_legged_parts
from skeleton.part_nodes import nodes_uv
from skeleton.pixel_graph import refresh_kinds
from skeleton.skirt_parts import assign_skirt_parts
from skeleton.top_parts import assign_top_parts

_TOPS = (GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP)
_LEGGED = (GarmentClass.TROUSERS, GarmentClass.SHORTS)


def assign_parts(
    g: nx.MultiGraph,
    mask: np.ndarray,
    frame: Frame2D,
    garment_class: GarmentClass,
    *,
    strict_mask: np.ndarray | None = None,
    coverage: np.ndarray | None = None,
    pts: np.ndarray | None = None,
    gap_probe: GapProbe | None = None,
    model_xy: Mapping[str, XY] | None = None,
) -> dict[str, Hashable]:
    """Find (or add) the node of every part of ``PARTS[garment_class]``; edits ``g``.

    ``strict_mask`` (pixels fully covered by the garment), ``coverage`` (uint8, 255 =
    covered, the image the masks were thresholded from) and ``gap_probe`` find the crotch of
    trousers and shorts (:func:`skeleton.leg_parts.assign_legged_parts`); ``gap_probe`` also
    a long sleeve's armpit notch (:func:`skeleton.top_parts.assign_top_parts`); the other
    classes ignore them. ``pts``: :func:`skeleton.garment_frame.mask_points` of ``mask``, when the
    caller has it. ``model_xy``: a top's outline-model reading of its parts, taken where
    the rule's cue is hidden (:func:`skeleton.top_parts.assign_top_parts`). Node kinds are
    refreshed from the degrees afterwards.

    Returns ``{part name: node id}`` covering every part of the class.
    """
    if garment_class in _TOPS:
        parts = assign_top_parts(
            g, mask, frame, garment_class, pts=pts, model_xy=model_xy, gap_probe=gap_probe
        )
    elif garment_class in _LEGGED:
        parts = assign_legged_parts(
            g,
            mask,
            frame,
            strict_mask=strict_mask,
            coverage=coverage,
            pts=pts,
            gap_probe=gap_probe,
        )
    elif garment_class is GarmentClass.SKIRT:
        parts = assign_skirt_parts(g, mask, frame)
    else:  # pragma: no cover - GarmentClass is closed
        raise SkeletonError(f"no part rule for class {garment_class!r}")
    refresh_kinds(g)
    missing = [p for p in PARTS[garment_class] if p not in parts]
    if missing:  # pragma: no cover - every family's rule fills all its parts
        raise SkeletonError(f"parts {missing} of {garment_class.value} were not found")
    return parts


def canonical_order(
    g: nx.MultiGraph, parts: dict[str, Hashable], frame: Frame2D, cls: GarmentClass
) -> list[Hashable]:
    """Node ids in canonical order: the parts of ``PARTS[cls]`` first, then the rest."""
    head = [parts[p] for p in PARTS[cls]]
    if len(set(head)) != len(head):
        raise SkeletonError(f"two parts of {cls.value} fell on the same skeleton node")
    rest = [v for v in g.nodes if v not in set(head)]
    uv = dict(zip(rest, nodes_uv(g, frame, rest).tolist(), strict=True))

    def key(v: Hashable) -> tuple[float, float]:
        u, vv = uv[v]
        ang = math.degrees(math.atan2(u, vv)) % 360.0
        return (round(ang / 5.0), float(np.hypot(u, vv)))

    return head + sorted(rest, key=key)
