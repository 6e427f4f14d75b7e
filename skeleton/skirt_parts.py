"""The parts of a skirt: waist and hem.

The rule: ``waist`` / ``hem`` = where the rays from the centroid along +v / -v (the garment
frame's up axis, :mod:`skeleton.garment_frame`) leave the mask; an end node within 6 % of the
size of that point is re-used, else a straight branch is added.
"""

from __future__ import annotations

from collections.abc import Hashable

import networkx as nx
import numpy as np

from skeleton.extension import ensure_end_node
from skeleton.garment_frame import Frame2D
from skeleton.part_nodes import end_tolerances


def assign_skirt_parts(g: nx.MultiGraph, mask: np.ndarray, frame: Frame2D) -> dict[str, Hashable]:
    """Find (or add) the waist and hem nodes of a skirt; edits ``g``.

    Returns ``{part name: node id}`` (node kinds are left to the caller to refresh)."""
    tol, snap = end_tolerances(frame)
    waist = ensure_end_node(g, mask, frame.origin, frame.up, tol_px=tol, snap_px=snap)
    hem = ensure_end_node(
        g, mask, frame.origin, -frame.up, tol_px=tol, snap_px=snap, exclude=frozenset({waist})
    )
    return {"waist": waist, "hem": hem}
