"""Folding plans defined on labelled photos: one reference photo per class, as a user would.

Why here: the real-photo benchmark (``benchmarks/proposal_real_photos.py``) and the Table-I
experiment on photos (``foldtree experiment table1 --photos``) must define the same plan on
the same reference and judge by one rule. A user defining a plan clicks the node at each part
the fold means; here the node nearest to the part's label, within
:data:`TOLERANCE_FRAC_OF_DIAGONAL` of the garment box's diagonal, is that click. The reference
is the first photo of the tuning half (split order, :mod:`skeleton.photo_labels`) whose
skeleton has such a node for every part of the plan, named as that part (the plan's node
indices carry over to other garments by their part names).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from plans.plan import FoldAction, FoldingPlan
from skeleton.garment_classes import GarmentClass
from skeleton.graph import XY, SkeletonGraph
from skeleton.photo_labels import FOLDER_CLASS, LabelledPhoto, truth_parts

#: A pick or place is "at" a labelled part within this fraction of the box's diagonal.
TOLERANCE_FRAC_OF_DIAGONAL = 0.12

TOP_STEPS = (("left_sleeve_end", "chest"), ("right_sleeve_end", "chest"), ("hem", "neck"))
LEG_STEPS = (("left_leg_end", "right_leg_end"), ("right_leg_end", "waist"))
#: Photo folder -> the plan's steps as (pick part, place part). Dresses are no class of ours:
#: they are folded as a top, hem onto neck.
PHOTO_STEPS: dict[str, tuple[tuple[str, str], ...]] = {
    "tshirt": TOP_STEPS,
    "longsleeve": TOP_STEPS,
    "pants": LEG_STEPS,
    "shorts": LEG_STEPS,
    "skirt": (("hem", "waist"),),
    "dress": (("hem", "neck"),),
}
#: Photo folder -> (the class its skeleton is extracted as, the plan's steps).
CLASSES: dict[str, tuple[GarmentClass, tuple[tuple[str, str], ...]]] = {
    folder: (FOLDER_CLASS[folder], steps) for folder, steps in PHOTO_STEPS.items()
}


def tolerance_px(photo: LabelledPhoto) -> float:
    return TOLERANCE_FRAC_OF_DIAGONAL * photo.diagonal_px


def nearest_node(skeleton: SkeletonGraph, xy: XY) -> tuple[int, float]:
    """The id of the node nearest to ``xy`` [px] and its distance [px]."""
    best = min(skeleton.nodes, key=lambda nd: math.dist(nd.xy, xy))
    return best.id, math.dist(best.xy, xy)


def plan_on_reference(
    photo: LabelledPhoto, skeleton: SkeletonGraph, *, require_part_names: bool = False
) -> FoldingPlan | None:
    """The class's plan with the nodes a user would click (nearest to each labelled part), or
    None when some part the plan needs has no label or no node within the tolerance.

    ``require_part_names``: also None when such a node is not named as the part (a plan
    replicated by an oracle judging parts needs its reference nodes to mean them)."""
    cls, steps = CLASSES[photo.folder]
    truth = truth_parts(photo)
    actions = []
    for pick, place in steps:
        if pick not in truth or place not in truth:
            return None
        (i, di), (j, dj) = nearest_node(skeleton, truth[pick]), nearest_node(skeleton, truth[place])
        if max(di, dj) > tolerance_px(photo) or i == j:
            return None
        if require_part_names and (skeleton.node(i).part != pick or skeleton.node(j).part != place):
            return None
        actions.append(FoldAction(i, j))
    return FoldingPlan.create(cls, skeleton, actions, name=f"{photo.folder}_reference")


def reference_plan(
    photos: Sequence[LabelledPhoto],
    skeleton_of: Callable[[LabelledPhoto], SkeletonGraph | None],
    *,
    require_part_names: bool = False,
) -> tuple[LabelledPhoto, FoldingPlan] | None:
    """The first tuning photo (split order) whose skeleton can carry its class's plan, and the
    plan; None when none can. ``skeleton_of`` gives a photo's skeleton (None: extraction
    failed)."""
    for photo in photos:
        if photo.half != "tuning":
            continue
        skeleton = skeleton_of(photo)
        if skeleton is None:
            continue
        plan = plan_on_reference(photo, skeleton, require_part_names=require_part_names)
        if plan is not None:
            return photo, plan
    return None
