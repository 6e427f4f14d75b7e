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
from skeleton.garment_classes import GarmentClass
from skeleton.garment_frame import Frame2D
from skeleton.outline_model import CLASSES, OutlineFit, fit_outline
from skeleton.part_nodes import end_tolerances

#: A skirt's axis is turned a quarter when the skirt model fits the turned frame this many
#: times better. Why: the class-agnostic frame is the outline's axis of best mirror symmetry,
#: and a skirt about as wide as long (a pencil or a wide A-line, pleats along the hem) is
#: nearly symmetric about both of its axes; the whole outline still says which edges are the
#: waist and the hem (pleats, a flare) where the symmetry does not. Tuning roots 1000-3000
#: and 20000-20004 of the extended generator (314 skirts, 27 lying across the frame's axis):
#: 1.2 turned 18 right and 5 wrong, 1.3 17 and 2, 1.5 10 and 1.
SKIRT_AXIS_TURN_RATIO = 1.3


def assign_skirt_parts(g: nx.MultiGraph, mask: np.ndarray, frame: Frame2D) -> dict[str, Hashable]:
    """Find (or add) the waist and hem nodes of a skirt; edits ``g``.

    Returns ``{part name: node id}`` (node kinds are left to the caller to refresh)."""
    tol, snap = end_tolerances(frame)
    waist = ensure_end_node(g, mask, frame.origin, frame.up, tol_px=tol, snap_px=snap)
    hem = ensure_end_node(
        g, mask, frame.origin, -frame.up, tol_px=tol, snap_px=snap, exclude=frozenset({waist})
    )
    return {"waist": waist, "hem": hem}


def skirt_axis(coverage: np.ndarray, frame: Frame2D, fit: OutlineFit) -> tuple[Frame2D, OutlineFit]:
    """``frame`` and its ``fit``, or the frame turned a quarter (and its fit) when the skirt
    model fits that one :data:`SKIRT_AXIS_TURN_RATIO` times better (one more fit, for skirts
    only). ``coverage``: the working mask the fit was made on."""
    turned = Frame2D(origin=frame.origin, up=frame.right, size=frame.size)
    turned_fit = fit_outline(coverage, turned)
    k = CLASSES.index(GarmentClass.SKIRT)
    here, there = float(fit.residual[k].min()), float(turned_fit.residual[k].min())
    if there * SKIRT_AXIS_TURN_RATIO >= here:
        return frame, fit
    if turned_fit.upside_down(GarmentClass.SKIRT):
        # Lying across the image's up, the garment has no way up of the image's to keep:
        # start from the way the fit prefers (the same fit, its two ways swapped).
        parts = None if turned_fit.parts_xy is None else turned_fit.parts_xy[:, ::-1]
        return turned.flipped(), OutlineFit(
            residual=turned_fit.residual[:, ::-1],
            turn_deg=turned_fit.turn_deg[:, ::-1],
            parts_xy=parts,
        )
    return turned, turned_fit
