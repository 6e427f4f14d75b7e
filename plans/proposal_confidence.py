"""How likely a proposed action is to be right: a small model of what the skeleton measured.

Why: a proposal is wrong for a few reasons, each of which leaves a trace in what the
extraction measured. The rules named a node that the outline model puts elsewhere (the two
readings of a part disagree); the garment lies the other way up from the one its parts were
named in, and its outline says so only weakly (a straight skirt fits both ways: both readings
then agree on the wrong end); the garment fits another class's model nearly as well; the
outline fits no model well at all (a ragged mask); the skeleton has many more nodes than the
reference (a fragmented mask); a sleeve's or a leg's end is not where its mirror image on the
other side says; or the node matcher found no clear partner. No single one of these separates
right from wrong actions well (AUROC 0.66-0.80 each on the tuning roots), the readings'
agreement alone 0.76-0.85. A logistic regression on them per garment family (tops, legged
garments, skirts: they fail in different ways, a skirt by its way up, a top by a sleeve end
or its chest), trained on the generator's ground truth
(``benchmarks/train_proposal_confidence.py``), weighs them together; its output is the
probability that the action is right.

Features (:data:`FEATURES`, all in garment sizes or ratios, so scale-free):

* ``max_disagreement``, ``pick_disagreement``: the distance between the action's node and
  the outline model's reading of its part (the larger of pick's and place's, and pick's);
* ``fold_disagreement``: how far the fold's vector (pick node to place node, in the garment
  frame) is from the model's reading of the same two parts;
* ``way_up_margin``: how much worse the class's model fits with the frame turned over,
  relative to the worse way (``1`` = sure of the way up, ``0`` = both alike, ``< 0`` = the
  other way fits better);
* ``class_margin``: the best other class's residual minus this class's;
* ``log_residual``: the class model's ``log(1 - Dice)``;
* ``node_match``: the smaller of pick's and place's node-match confidence;
* ``extra_nodes``: ``log(nodes / reference nodes)``;
* ``pair_asymmetry``: for a pick or place on a left or right part, how far its node is from
  the mirror image (about the garment's axis) of the node of the other side's part (the
  larger of the two; 0 without such a part);
* ``hidden_cue``: 1 when the rules put the pick's or the place's node on the outline model's
  reading because their own cue was hidden (:attr:`skeleton.graph.SkeletonGraph.rule_parts_xy`).

A skeleton without these measurements (read from JSON) gets no model confidence: the caller
keeps the readings' agreement (:func:`plans.proposal.part_agreement`).

Measured: docs/skeleton.md, "perc9: a confidence that separates right from wrong".
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from plans.plan import FoldingPlan
from plans.proposal_confidence_weights import FEATURE_MEAN, FEATURE_SCALE, WEIGHTS
from skeleton.graph import SkeletonGraph

#: The model's inputs, in order (see the module docstring).
FEATURES = (
    "max_disagreement",
    "pick_disagreement",
    "way_up_margin",
    "class_margin",
    "log_residual",
    "node_match",
    "extra_nodes",
    "fold_disagreement",
    "pair_asymmetry",
    "hidden_cue",
)

#: A part the outline model gives no reading of counts as this far off [garment sizes]: about
#: where the readings' agreement says an action is doubtful.
_NO_READING_SIZE = 0.15


def action_features(
    plan: FoldingPlan,
    skeleton: SkeletonGraph,
    step: int,
    pick: int,
    place: int,
    node_confidence: Mapping[int, float],
) -> np.ndarray | None:
    """The :data:`FEATURES` of step ``step`` of ``plan`` proposed on ``skeleton`` with pick
    node ``pick`` and place node ``place`` (ids in ``skeleton``); ``node_confidence``: the node
    match's confidence per reference node. ``None`` when the skeleton carries no outline
    measurements."""
    if (
        skeleton.outline_residual is None
        or skeleton.outline_way_residuals is None
        or skeleton.outline_residual_other_class is None
        or not skeleton.outline_parts_xy
    ):
        return None
    action = plan.actions[step]
    ref = plan.reference
    pick_part, place_part = ref.node(action.pick_node).part, ref.node(action.place_node).part
    frame = skeleton.frame
    size = frame.size_px
    pick_xy, place_xy = skeleton.node(pick).xy, skeleton.node(place).xy
    readings = skeleton.outline_parts_xy

    def off(xy: tuple[float, float], part: str | None) -> float:
        reading = readings.get(part) if part is not None else None
        return _NO_READING_SIZE if reading is None else math.dist(xy, reading) / size

    d_pick, d_place = off(pick_xy, pick_part), off(place_xy, place_part)
    fold = 2.0 * _NO_READING_SIZE
    m_pick = readings.get(pick_part) if pick_part is not None else None
    m_place = readings.get(place_part) if place_part is not None else None
    if m_pick is not None and m_place is not None:
        p, q = frame.to_garment(pick_xy), frame.to_garment(place_xy)
        mp, mq = frame.to_garment(m_pick), frame.to_garment(m_place)
        fold = math.dist((q[0] - p[0], q[1] - p[1]), (mq[0] - mp[0], mq[1] - mp[1]))
    this_way, turned = skeleton.outline_way_residuals
    way_up = (turned - this_way) / max(turned, this_way, 1e-6)
    match = min(
        node_confidence.get(action.pick_node, 0.0), node_confidence.get(action.place_node, 0.0)
    )
    asymmetry = max(_asymmetry(skeleton, pick, pick_part), _asymmetry(skeleton, place, place_part))
    hidden = pick_part in skeleton.rule_parts_xy or place_part in skeleton.rule_parts_xy
    return np.array(
        [
            max(d_pick, d_place),
            d_pick,
            way_up,
            skeleton.outline_residual_other_class - skeleton.outline_residual,
            math.log(max(skeleton.outline_residual, 1e-3)),
            match,
            math.log(len(skeleton.nodes) / max(len(ref.nodes), 1)),
            fold,
            asymmetry,
            float(hidden),
        ]
    )


def _asymmetry(skeleton: SkeletonGraph, node: int, part: str | None) -> float:
    """How far [garment sizes] node ``node`` (on ``part``) is from the mirror image about the
    garment's axis of the node of the other side's part; 0 when there is none."""
    for side, other in (("left_", "right_"), ("right_", "left_")):
        if part is not None and part.startswith(side):
            partner = skeleton.node_by_part(other + part[len(side) :])
            if partner is None:
                return 0.0
            u, v = skeleton.frame.to_garment(skeleton.node(node).xy)
            u_o, v_o = skeleton.frame.to_garment(partner.xy)
            return math.hypot(u + u_o, v - v_o)
    return 0.0


def probability_right(features: np.ndarray, family: str) -> float:
    """The model's probability that an action with these :data:`FEATURES` on a garment of
    ``family`` (:func:`skeleton.garment_classes.garment_family`) is right."""
    z = (np.asarray(features, dtype=float) - np.asarray(FEATURE_MEAN[family])) / np.asarray(
        FEATURE_SCALE[family]
    )
    w = np.asarray(WEIGHTS[family])  # (features + 1,): the last is the bias
    logit = float(z @ w[:-1] + w[-1])
    return 1.0 / (1.0 + math.exp(-logit)) if logit > -700 else 0.0
