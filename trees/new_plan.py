"""Turn the plan an operator defined after a representation error into a :class:`FoldingPlan`.

Why: the paper's user "defines a new folding plan" when the representation is wrong; that plan
is worth keeping (it is a demonstration on a garment the robot could not handle), so the main
job saves it next to the garment's results, in the same versioned format as every plan. Points
the operator placed off the skeleton become the nearest node plus an offset in the garment's own
frame, which is how plans store off-node points.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from behaviours.workflow_state import ShownAction
from plans.plan import FoldAction, FoldingPlan
from skeleton.errors import InputError
from skeleton.garment_classes import GarmentClass
from skeleton.graph import XY, SkeletonGraph


def _anchor(skeleton: SkeletonGraph, node: int | None, xy: XY) -> tuple[int, tuple[float, float]]:
    if node is None or not 0 <= node < len(skeleton.nodes):
        node = min(
            range(len(skeleton.nodes)),
            key=lambda i: math.hypot(
                skeleton.nodes[i].xy[0] - xy[0], skeleton.nodes[i].xy[1] - xy[1]
            ),
        )
    u0, v0 = skeleton.frame.to_garment(skeleton.node(node).xy)
    u1, v1 = skeleton.frame.to_garment(xy)
    du, dv = u1 - u0, v1 - v0
    return node, (0.0 if abs(du) < 1e-9 else du, 0.0 if abs(dv) < 1e-9 else dv)


def plan_from_actions(
    garment_class: GarmentClass,
    skeleton: SkeletonGraph,
    actions: Sequence[ShownAction],
    *,
    name: str,
) -> FoldingPlan:
    """The operator's actions as a plan on ``skeleton`` (its reference)."""
    if not skeleton.nodes:
        raise InputError("cannot anchor a plan on a skeleton without nodes")
    folds = []
    for a in actions:
        pick, pick_uv = _anchor(skeleton, a.pick_node, a.pick_xy)
        place, place_uv = _anchor(skeleton, a.place_node, a.place_xy)
        folds.append(
            FoldAction(
                pick_node=pick,
                place_node=place,
                lift_height_m=a.lift_height_m,
                pick_offset_uv=pick_uv,
                place_offset_uv=place_uv,
            )
        )
    return FoldingPlan.create(garment_class, skeleton, folds, name=name)
