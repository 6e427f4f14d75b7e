"""Is a proposed action on the right garment part? The ground-truth check of proposals.

Used by the proposal benchmark, the tests, and the oracle operator (which accepts a proposal
exactly when this check passes), so that "right" means one thing everywhere.

Definition. Each pick/place node of the plan corresponds to a semantic part of the reference
garment (:func:`reference_part_of_node`: its own ``part``, or for a non-canonical node the
nearest part in the reference garment's frame). A proposed pick (place) point is right when,
after removing the displacement the plan asked for (the action's offset, and for a
non-canonical node its garment-frame displacement from that part), it lies nearest to that
same part among all the new garment's ground-truth parts, and within ``tolerance_frac`` (10 %)
of the garment size (``sqrt(mask area)`` [px]) of it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from plans.plan import FoldingPlan
from plans.proposal import ProposedAction
from skeleton.graph import XY, GarmentFrame, SkeletonGraph

DEFAULT_TOLERANCE_FRAC = 0.10


def _part_and_displacement(plan: FoldingPlan, node_id: int) -> tuple[str, tuple[float, float]]:
    ref = plan.reference
    node = ref.node(node_id)
    if node.part is not None:
        return node.part, (0.0, 0.0)
    labelled = [nd for nd in ref.nodes if nd.part is not None]
    if not labelled:
        raise ValueError(
            f"reference node {node_id} has no part and the reference skeleton labels no parts"
        )
    uv = np.array(ref.frame.to_garment(node.xy))
    uvs = np.array([ref.frame.to_garment(nd.xy) for nd in labelled])
    k = int(np.argmin(np.linalg.norm(uvs - uv, axis=1)))
    d = uv - uvs[k]
    return str(labelled[k].part), (float(d[0]), float(d[1]))


def reference_part_of_node(plan: FoldingPlan, node_id: int) -> str:
    """The semantic part a reference node stands for (its own, or the nearest labelled one)."""
    return _part_and_displacement(plan, node_id)[0]


def point_is_on_part(
    xy: Sequence[float],
    part: str,
    parts_xy: Mapping[str, Sequence[float]],
    size_px: float,
    *,
    tolerance_frac: float = DEFAULT_TOLERANCE_FRAC,
) -> bool:
    """True when ``xy`` [px] is nearest to ``part`` among ``parts_xy`` and within
    ``tolerance_frac * size_px`` of it."""
    if part not in parts_xy:
        raise ValueError(f"part {part!r} is not among the ground-truth parts {sorted(parts_xy)}")
    p = np.asarray(xy, dtype=float)
    best = min(parts_xy, key=lambda name: float(np.linalg.norm(np.asarray(parts_xy[name]) - p)))
    dist = float(np.linalg.norm(np.asarray(parts_xy[part], dtype=float) - p))
    return best == part and dist <= tolerance_frac * size_px


def _corrected(
    xy: XY, offset_px: XY, displacement_uv: tuple[float, float], frame: GarmentFrame | None
) -> tuple[float, float]:
    x, y = xy[0] - offset_px[0], xy[1] - offset_px[1]
    if frame is not None and displacement_uv != (0.0, 0.0):
        dx, dy = frame.offset_to_image(displacement_uv)
        x, y = x - dx, y - dy
    return (x, y)


def action_is_correct(
    plan: FoldingPlan,
    proposed_action: ProposedAction,
    parts_xy: Mapping[str, Sequence[float]],
    size_px: float,
    *,
    frame: GarmentFrame | None = None,
    tolerance_frac: float = DEFAULT_TOLERANCE_FRAC,
) -> bool:
    """True when the proposal picks and places on the parts the plan's action means.

    Parameters
    ----------
    plan
        The plan the action was proposed from (``proposed_action.step`` indexes its actions).
    parts_xy
        Ground-truth part positions of the new garment [px], e.g.
        ``SyntheticGarment.parts_xy``.
    size_px
        Garment size, ``sqrt(mask area)`` [px].
    frame
        The new garment's frame, needed only when the plan uses non-canonical nodes (to carry
        their displacement from their part over); without it such nodes are checked against
        the nearest-part rule only.
    """
    if not 0 <= proposed_action.step < len(plan.actions):
        raise ValueError(
            f"proposed step {proposed_action.step} is not in the plan (0..{len(plan.actions) - 1})"
        )
    if not (math.isfinite(size_px) and size_px > 0):
        raise ValueError(f"size_px = {size_px!r} must be a positive number")
    action = plan.actions[proposed_action.step]
    checks = (
        (action.pick_node, proposed_action.pick_xy, proposed_action.pick_offset_px),
        (action.place_node, proposed_action.place_xy, proposed_action.place_offset_px),
    )
    for node_id, xy, offset_px in checks:
        part, disp = _part_and_displacement(plan, node_id)
        point = _corrected(xy, offset_px, disp, frame)
        if disp != (0.0, 0.0) and frame is None:
            p = np.asarray(point)
            best = min(parts_xy, key=lambda n: float(np.linalg.norm(np.asarray(parts_xy[n]) - p)))
            if best != part:
                return False
        elif not point_is_on_part(point, part, parts_xy, size_px, tolerance_frac=tolerance_frac):
            return False
    return True


def skeleton_can_serve_action(
    plan: FoldingPlan,
    step: int,
    skeleton: SkeletonGraph,
    parts_xy: Mapping[str, Sequence[float]],
    size_px: float,
    *,
    tolerance_frac: float = DEFAULT_TOLERANCE_FRAC,
) -> bool:
    """True when some node of ``skeleton`` lies on each part the plan's step picks and places
    at (same rule as :func:`action_is_correct`, before offsets).

    Why: separates the two sources of proposal errors. When no node sits on the needed part,
    no node-based proposal can be right (the skeleton is the problem, as in the paper's
    representation errors); when one does, picking another is the matcher's fault.
    """
    action = plan.actions[step]
    for node_id in (action.pick_node, action.place_node):
        part, disp = _part_and_displacement(plan, node_id)
        if not any(
            point_is_on_part(
                _corrected(nd.xy, (0.0, 0.0), disp, skeleton.frame),
                part,
                parts_xy,
                size_px,
                tolerance_frac=tolerance_frac,
            )
            for nd in skeleton.nodes
        ):
            return False
    return True
