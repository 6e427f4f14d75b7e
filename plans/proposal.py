"""Proposing a folding plan's actions on the skeleton of a new garment.

The paper replicates a plan by node index, which only works when the new skeleton has the same
adjacency matrix as the reference one; otherwise the user has to redefine the whole plan (its
stated limitation). We keep that as the fast path and go beyond it: when the skeletons differ
(an extra spur, a missing or split junction, extra "along" nodes, a different node count) the
reference nodes are matched to the new nodes by position in the garment's own frame and by
graph structure, and each proposed action carries a confidence. A representation mismatch is
reported only when no credible match exists for a node the plan needs, or the class differs.

Matching, in words:

1. Both skeletons are expressed in their garment frames (:class:`skeleton.graph.GarmentFrame`:
   centred, rotated so the garment points up, divided by the garment size), which removes the
   rotation, position and scale of the garment in the image.
2. Where both skeletons label semantic parts (the canonical nodes), an affine map (or a
   similarity, Umeyama, with only two parts) fitted on the shared *end* parts (robust to one
   mislabelled part) absorbs what the frames leave: a slightly wrong frame angle, longer
   sleeves, a wider body. Ends anchor it because junctions move, split and merge.
3. A cost for every (reference node, new node) pair adds the aligned garment-frame distance,
   part/kind/degree disagreements (junction labels count less), and a structural term: how
   differently far (along the skeleton's edges) the two nodes are from the shared end parts.
4. A Hungarian assignment (:func:`scipy.optimize.linear_sum_assignment`) with a "no match"
   option at cost ``max_cost`` finds the globally consistent one-to-one match; a needed node
   left without a partner (e.g. a junction merged into another) may still share the best
   credible new node, at reduced confidence.

Confidence of a node match is ``(1 - cost / max_cost)`` times an ambiguity factor in
``[0.5, 1]`` that falls when another node is almost as good. An action's confidence is the
probability that it is right (:mod:`plans.proposal_confidence`: a small model, trained on
generated garments, of what the extraction measured: how far the action's nodes are from the
outline model's reading of their parts, how sure the outline is of the class and of the way
up, how well it fits at all, how many nodes the skeleton has, how clear the node match was).
A skeleton without those measurements (read from JSON) gets the smaller of its pick's and
place's agreement with the outline model's reading (:func:`part_agreement`), else the node
match's confidence. The confidence never changes which action is proposed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from plans.plan import Arm, FoldingPlan
from plans.proposal_confidence import action_features, probability_right
from skeleton.errors import FoldtreeError
from skeleton.garment_classes import TOP_CLASSES, GarmentClass, garment_family
from skeleton.graph import XY, SkeletonGraph

Representation = Literal["matched", "mismatch"]
#: How :func:`propose` checks the garment's class against the plan's: ``"class"`` = the
#: class the shape suggests must be the plan's, ``"family"`` = only tops, legged garments and
#: skirts are told apart, ``"off"`` = the class the skeleton was extracted as is trusted.
ClassCheck = Literal["class", "family", "off"]
Method = Literal["adjacency", "matching", "none"]


#: An action whose confidence is below this should be shown to the operator for a closer
#: look (:attr:`ProposedAction.needs_review`; ``foldtree propose --overlay`` draws it
#: orange): the confidence model (:mod:`plans.proposal_confidence`) gives it at least a
#: three-in-ten chance of being wrong. On the tuning roots 1000-3000 (the model trained on
#: 20000-20009 only) this flagged half of the wrong actions (36/68) and 1.3 % of the right
#: ones (20/1548); 0.8 flagged 39/68 and 51/1548, 0.5 18/68 and 10/1548. Measured:
#: docs/skeleton.md, "perc9: a confidence that separates right from wrong".
REVIEW_BELOW_CONFIDENCE = 0.7


#: The distance [garment sizes] between a node and the outline model's reading of its part
#: at which the part's confidence reaches 0 (:func:`part_agreement`, linear from 1 at 0).
PART_DISAGREEMENT_AT_ZERO_CONFIDENCE = 0.3


def part_agreement(skeleton: SkeletonGraph, node_id: int, part: str | None) -> float | None:
    """How well node ``node_id`` of ``skeleton`` and the outline model's reading of ``part``
    agree, in ``[0, 1]``; ``None`` when the skeleton carries no such reading.

    Why: the skeleton's nodes are named by rules that read a few cues (a branch's end, the
    armpits); the outline model places the part from the whole outline (the best of the
    class's model samples, :mod:`skeleton.outline_model`). Where the two disagree, one of
    them is wrong: on the extended generator's seed root 1000 and the photos' tuning half
    the disagreement alone separates right from wrong actions with an AUROC of 0.93 and 0.85,
    the node match's confidence 0.84 and 0.74 (docs/skeleton.md)."""
    if part is None or part not in skeleton.outline_parts_xy:
        return None
    # A node the rules put on the model's reading (their cue was hidden) agrees with it by
    # construction; their own reading is then the independent one.
    reading = skeleton.rule_parts_xy.get(part, skeleton.outline_parts_xy[part])
    d = math.dist(skeleton.node(node_id).xy, reading)
    d_size = d / skeleton.frame.size_px
    return float(min(1.0, max(0.0, 1.0 - d_size / PART_DISAGREEMENT_AT_ZERO_CONFIDENCE)))


class ProposalError(FoldtreeError):
    """No action can be proposed (representation mismatch, or no such step in the plan)."""


@dataclass(frozen=True)
class MatchOptions:
    """Weights and tolerances of the node matcher (costs are in garment sizes).

    ``max_distance_uv`` is the largest aligned garment-frame distance at which two nodes may
    still correspond; ``max_cost`` is the cost of leaving a reference node unmatched, so a
    pair costing more is never used.
    """

    w_position: float = 1.0
    w_part: float = 0.5
    w_kind: float = 0.15
    w_degree: float = 0.05
    w_structure: float = 0.5
    max_distance_uv: float = 0.30
    max_cost: float = 0.70
    margin_scale: float = 0.15
    shared_node_penalty: float = 0.7
    #: How much a part label counts when either node is a junction: skeletons split or merge
    #: junctions, so which of two nearby junctions carries "chest" is a coin toss, while an
    #: end's label (a sleeve end) is unambiguous.
    junction_label_weight: float = 0.25
    #: ``"affine"`` fits the reference-to-new alignment with independent stretch along and
    #: across the garment (a longer body, shorter sleeves) when three or more parts are
    #: shared; ``"similarity"`` allows one uniform scale only.
    alignment: Literal["affine", "similarity"] = "affine"
    #: The class check of :func:`propose` (:data:`ClassCheck`).
    class_check: ClassCheck = "class"
    #: A needed node farther than this [garment sizes] from the outline model's reading of
    #: its part moves to the node nearest that reading, when one lies within
    #: ``reseat_within_size`` of it (:func:`_reseated`); 0 = never. Just inside the 10 %
    #: tolerance of a right pick; measured on the extended generator's seed root 1000:
    #: 394 -> 402 of 560 actions right (0.1 and 0.05: 398), the tuning photos unchanged.
    reseat_beyond_size: float = 0.08
    reseat_within_size: float = 0.08

    def __post_init__(self) -> None:
        for name in (
            "w_position",
            "w_part",
            "w_kind",
            "w_degree",
            "w_structure",
            "max_distance_uv",
            "max_cost",
            "margin_scale",
            "reseat_beyond_size",
            "reseat_within_size",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"MatchOptions.{name} = {value!r} must be finite and >= 0")
        if self.max_cost <= 0 or self.margin_scale <= 0 or self.max_distance_uv <= 0:
            raise ValueError("MatchOptions.max_cost, margin_scale, max_distance_uv must be > 0")
        if self.alignment not in ("affine", "similarity"):
            raise ValueError(
                f"MatchOptions.alignment = {self.alignment!r} must be 'affine' or 'similarity'"
            )
        if not 0 <= self.junction_label_weight <= 1:
            raise ValueError(
                f"MatchOptions.junction_label_weight = {self.junction_label_weight!r} "
                "must be in [0, 1]"
            )
        if not 0 < self.shared_node_penalty <= 1:
            raise ValueError(
                f"MatchOptions.shared_node_penalty = {self.shared_node_penalty!r} must be in (0, 1]"
            )


@dataclass(frozen=True)
class ProposedAction:
    """One plan action placed on the new garment.

    ``pick_xy``/``place_xy`` are the points to grasp and release [px] (x right, y down): the
    matched node's position plus the plan's offset, whose image displacement is kept in
    ``pick_offset_px``/``place_offset_px``. ``confidence`` is in ``[0, 1]``.
    """

    step: int
    pick_node: int
    pick_xy: XY
    place_node: int
    place_xy: XY
    lift_height_m: float
    confidence: float
    pick_offset_px: XY = (0.0, 0.0)
    place_offset_px: XY = (0.0, 0.0)
    arm: Arm | None = None

    def __post_init__(self) -> None:
        if not (0.0 <= self.confidence <= 1.0):
            raise ValueError(f"confidence = {self.confidence!r} must be in [0, 1]")

    @property
    def needs_review(self) -> bool:
        """Whether the operator should look at this action before it runs: its confidence is
        below :data:`REVIEW_BELOW_CONFIDENCE`."""
        return self.confidence < REVIEW_BELOW_CONFIDENCE

    def to_json_dict(self) -> dict[str, Any]:
        """The action as printed by ``foldtree propose --json``."""
        return {
            "step": self.step,
            "pick": {"node": self.pick_node, "xy": [self.pick_xy[0], self.pick_xy[1]]},
            "place": {"node": self.place_node, "xy": [self.place_xy[0], self.place_xy[1]]},
            "lift_height_m": self.lift_height_m,
            "confidence": round(self.confidence, 4),
        }


@dataclass(frozen=True)
class Proposal:
    """The plan proposed on one new skeleton.

    ``node_map`` maps reference node ids to new node ids (only matched nodes);
    ``node_confidence`` gives the confidence of each mapped reference node. A ``"mismatch"``
    has no actions and ``reason`` says which needed node or what class failed.
    """

    representation: Representation
    actions: tuple[ProposedAction, ...]
    node_map: dict[int, int] = field(default_factory=dict)
    reason: str = ""
    method: Method = "matching"
    node_confidence: dict[int, float] = field(default_factory=dict)

    @property
    def confidence(self) -> float:
        """The lowest action confidence (0 for a mismatch)."""
        if self.representation == "mismatch" or not self.actions:
            return 0.0
        return min(a.confidence for a in self.actions)

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "representation": self.representation,
            "actions": [a.to_json_dict() for a in self.actions],
            "reason": self.reason,
        }


@dataclass(frozen=True)
class NodeMatch:
    """Result of :func:`match_nodes`: reference id -> (new id, confidence, cost)."""

    node_map: dict[int, int]
    confidence: dict[int, float]
    cost: dict[int, float]


# -- geometry helpers ---------------------------------------------------------------------------


def _uv(skeleton: SkeletonGraph) -> np.ndarray:
    if not skeleton.nodes:
        return np.zeros((0, 2))
    return np.array([skeleton.frame.to_garment(nd.xy) for nd in skeleton.nodes], dtype=float)


def _part_index(skeleton: SkeletonGraph) -> dict[str, int]:
    out: dict[str, int] = {}
    for nd in skeleton.nodes:
        if nd.part is not None and nd.part not in out:
            out[nd.part] = nd.id
    return out


def _similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity ``dst ~ s R src + t`` without reflection (Umeyama 1991)."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    var_s = float((a**2).sum()) / len(src)
    cov = b.T @ a / len(src)
    u, sv, vt = np.linalg.svd(cov)
    d = np.eye(2)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        d[1, 1] = -1.0
    rot = u @ d @ vt
    scale = float(np.trace(np.diag(sv) @ d)) / var_s if var_s > 1e-12 else 1.0
    t = mu_d - scale * rot @ mu_s
    return scale, rot, t


def _affine(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares affine map ``dst ~ A src + t``."""
    design = np.hstack([src, np.ones((len(src), 1))])
    sol, *_ = np.linalg.lstsq(design, dst, rcond=None)
    return sol[:2].T, sol[2]


def _plausible(lin: np.ndarray) -> bool:
    """A garment-to-garment map: no mirror, stretch 0.6-1.6 per axis, turn within 45°."""
    if np.linalg.det(lin) <= 0:
        return False
    u, sv, vt = np.linalg.svd(lin)
    rot = u @ vt
    angle = math.atan2(rot[1, 0], rot[0, 0])
    return bool(sv.min() >= 0.6 and sv.max() <= 1.6 and abs(angle) <= math.radians(45))


def _fit(src: np.ndarray, dst: np.ndarray, affine: bool) -> tuple[np.ndarray, np.ndarray]:
    if affine and len(src) >= 3:
        spread = np.linalg.svd(src - src.mean(axis=0), compute_uv=False)
        if spread.min() > 0.05:  # not (nearly) collinear
            return _affine(src, dst)
    scale, rot, t = _similarity(src, dst)
    return scale * rot, t


def _align(
    ref_uv: np.ndarray, new_uv: np.ndarray, pairs: list[tuple[int, int]], *, affine: bool
) -> np.ndarray:
    """Reference garment coordinates mapped onto the new garment's (see module docstring)."""
    if len(pairs) < 2:
        return ref_uv
    src = ref_uv[[p[0] for p in pairs]]
    dst = new_uv[[p[1] for p in pairs]]
    lin, t = _fit(src, dst, affine)
    if len(pairs) >= 4 or (len(pairs) == 3 and not affine):
        # Strategy: drop the worst-fitting part once if it is an outlier (a mislabelled part),
        # then refit on the rest, so one bad label cannot drag the whole alignment.
        resid = np.linalg.norm(src @ lin.T + t - dst, axis=1)
        worst = int(np.argmax(resid))
        if resid[worst] > 0.15:
            keep = [k for k in range(len(pairs)) if k != worst]
            lin, t = _fit(src[keep], dst[keep], affine)
    # A wildly different stretch or rotation means the labels, not the garment, are off:
    # fall back to the frames alone.
    if not _plausible(lin):
        return ref_uv
    aligned: np.ndarray = ref_uv @ lin.T + t
    return aligned


def _geodesic(skeleton: SkeletonGraph) -> np.ndarray:
    """All-pairs distances along the skeleton's edges, in garment sizes (inf if unconnected)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import shortest_path

    n = len(skeleton.nodes)
    w = np.full((n, n), np.inf)
    for e in skeleton.edges:
        if e.u == e.v:
            continue
        length = max(e.length_px, 1e-6)
        if length < w[e.u, e.v]:
            w[e.u, e.v] = w[e.v, e.u] = length
    rows, cols = np.nonzero(np.isfinite(w))
    graph = csr_matrix((w[rows, cols], (rows, cols)), shape=(n, n))
    dist: np.ndarray = shortest_path(graph, method="D", directed=False)
    return dist / max(skeleton.frame.size_px, 1e-9)


# -- matching -----------------------------------------------------------------------------------


def _cost_matrix(
    reference: SkeletonGraph, skeleton: SkeletonGraph, options: MatchOptions
) -> tuple[np.ndarray, np.ndarray]:
    """Pair costs (n_ref, n_new) and the aligned garment-frame distances (same shape)."""
    ref_uv, new_uv = _uv(reference), _uv(skeleton)
    ref_parts, new_parts = _part_index(reference), _part_index(skeleton)
    shared = [p for p in ref_parts if p in new_parts]
    pairs = [(ref_parts[p], new_parts[p]) for p in shared]
    # Ends anchor best: a skeleton's ends are where the garment's extremities are, while its
    # junctions move, split and merge from one garment to the next.
    end_pairs = [
        (i, j) for i, j in pairs if reference.nodes[i].kind == "end" == skeleton.nodes[j].kind
    ]
    anchors = end_pairs if len(end_pairs) >= 2 else pairs
    aligned = _align(ref_uv, new_uv, anchors, affine=options.alignment == "affine")
    dist = np.linalg.norm(aligned[:, None, :] - new_uv[None, :, :], axis=2)

    r_part = [nd.part for nd in reference.nodes]
    n_part = [nd.part for nd in skeleton.nodes]
    part = np.zeros_like(dist)
    for i, pr in enumerate(r_part):
        for j, pn in enumerate(n_part):
            if pr is not None and pn is not None:
                part[i, j] = 0.0 if pr == pn else 1.0
            elif (pr is None) != (pn is None):
                part[i, j] = 0.3
    r_kind = np.array([nd.kind for nd in reference.nodes])
    n_kind = np.array([nd.kind for nd in skeleton.nodes])
    kind = (r_kind[:, None] != n_kind[None, :]).astype(float)
    junction = (r_kind == "junction")[:, None] | (n_kind == "junction")[None, :]
    part_weight = np.where(junction, options.junction_label_weight, 1.0)
    r_deg = np.array([reference.degree(nd.id) for nd in reference.nodes], dtype=float)
    n_deg = np.array([skeleton.degree(nd.id) for nd in skeleton.nodes], dtype=float)
    degree = np.minimum(np.abs(r_deg[:, None] - n_deg[None, :]), 2.0) / 2.0

    structure = np.zeros_like(dist)
    if anchors:
        g_r = _geodesic(reference)[:, [p[0] for p in anchors]]  # (n_ref, k)
        g_n = _geodesic(skeleton)[:, [p[1] for p in anchors]]  # (n_new, k)
        diff = np.abs(g_r[:, None, :] - g_n[None, :, :])
        both_inf = np.isinf(g_r)[:, None, :] & np.isinf(g_n)[None, :, :]
        diff = np.where(both_inf, 0.0, diff)
        diff = np.minimum(np.nan_to_num(diff, nan=1.0, posinf=1.0), 1.0)
        structure = diff.mean(axis=2)

    cost = (
        options.w_position * dist
        + options.w_part * part_weight * part
        + options.w_kind * kind
        + options.w_degree * degree
        + options.w_structure * structure
    )
    # Gate: no correspondence beyond max_distance_uv, except between nodes carrying the same
    # part label (an operator may have moved a labelled node on purpose), which get twice that.
    r_has = np.array([p is not None for p in r_part])
    n_has = np.array([p is not None for p in n_part])
    same_label = r_has[:, None] & n_has[None, :] & (part == 0.0)
    gate = np.where(same_label, 2.0, 1.0) * options.max_distance_uv
    cost = np.where(dist > gate, np.inf, cost)
    return cost, dist


def _confidence(cost: float, alternative: float, options: MatchOptions) -> float:
    quality = max(0.0, 1.0 - cost / options.max_cost)
    margin = (alternative - cost) if math.isfinite(alternative) else options.margin_scale
    ambiguity = 0.5 + 0.5 * min(1.0, max(0.0, margin) / options.margin_scale)
    return float(min(1.0, max(0.0, quality * ambiguity)))


def match_nodes(
    reference: SkeletonGraph,
    skeleton: SkeletonGraph,
    *,
    options: MatchOptions | None = None,
    needed: tuple[int, ...] = (),
) -> NodeMatch:
    """Match reference nodes to nodes of ``skeleton`` (see the module docstring).

    Parameters
    ----------
    needed
        Reference node ids that must get a partner if any credible one exists: when the
        one-to-one assignment leaves one of them out, it shares the best new node (at
        ``shared_node_penalty`` times the confidence).
    """
    from scipy.optimize import linear_sum_assignment

    opts = options or MatchOptions()
    n_ref, n_new = len(reference.nodes), len(skeleton.nodes)
    if n_ref == 0 or n_new == 0:
        return NodeMatch({}, {}, {})
    cost, _ = _cost_matrix(reference, skeleton, opts)
    big = 1e6
    finite = np.where(np.isfinite(cost), cost, big)
    augmented = np.hstack([finite, np.full((n_ref, n_ref), opts.max_cost)])
    rows, cols = linear_sum_assignment(augmented)
    node_map: dict[int, int] = {}
    confidence: dict[int, float] = {}
    costs: dict[int, float] = {}
    for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
        if j >= n_new or finite[i, j] >= opts.max_cost:
            continue
        c = float(finite[i, j])
        row_alt = np.delete(finite[i], j).min() if n_new > 1 else math.inf
        col_alt = np.delete(finite[:, j], i).min() if n_ref > 1 else math.inf
        node_map[i] = j
        costs[i] = c
        confidence[i] = _confidence(c, float(min(row_alt, col_alt)), opts)
    for i in needed:
        if i in node_map or not 0 <= i < n_ref:
            continue
        j = int(np.argmin(finite[i]))
        c = float(finite[i, j])
        if c >= opts.max_cost:
            continue
        row_alt = float(np.delete(finite[i], j).min()) if n_new > 1 else math.inf
        node_map[i] = j
        costs[i] = c
        confidence[i] = opts.shared_node_penalty * _confidence(c, row_alt, opts)
    return NodeMatch(node_map, confidence, costs)


# -- proposals ----------------------------------------------------------------------------------


def _family(cls: GarmentClass) -> str:
    if cls in TOP_CLASSES:
        return "top"
    return "legs" if cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS) else "skirt"


def _class_mismatch(
    plan: FoldingPlan, skeleton: SkeletonGraph, check: ClassCheck = "class"
) -> str | None:
    if skeleton.garment_class is not None and skeleton.garment_class != plan.garment_class:
        return (
            f"the plan is for {plan.garment_class.value!r} but the skeleton is of class "
            f"{skeleton.garment_class.value!r}"
        )
    seen = skeleton.shape_class
    if check == "off" or seen is None or seen == plan.garment_class:
        return None
    if check == "family" and _family(seen) == _family(plan.garment_class):
        return None
    return (
        f"the plan is for {plan.garment_class.value!r} but the garment's shape is that of "
        f"a {seen.value!r} (skeleton.class_inference); propose a plan of that class, or "
        "correct the class if the photo is misread"
    )


def _same_representation(reference: SkeletonGraph, skeleton: SkeletonGraph) -> bool:
    return len(reference.nodes) == len(skeleton.nodes) and bool(
        np.array_equal(reference.adjacency(), skeleton.adjacency())
    )


def _reseated(
    plan: FoldingPlan, skeleton: SkeletonGraph, node_map: Mapping[int, int], opts: MatchOptions
) -> dict[int, int]:
    """``node_map`` with each needed node that lies farther than ``reseat_beyond_size`` from
    the outline model's reading of its part (or has no partner) moved to the skeleton node
    nearest that reading, when one lies within ``reseat_within_size`` of it and no other
    needed node uses it.

    Why: the two readings of a part disagree where one is wrong; a node right at the
    model's reading, where the matched one is off, makes the rules' naming the likelier
    mistake (a hem corner named a sleeve end, a crotch at the prior)."""
    out = dict(node_map)
    if opts.reseat_beyond_size <= 0 or not skeleton.outline_parts_xy:
        return out
    xy = np.array([n.xy for n in skeleton.nodes], dtype=float)
    for ref in plan.used_nodes():
        part = plan.reference.node(ref).part
        reading = skeleton.outline_parts_xy.get(part) if part is not None else None
        if reading is None:
            continue
        d = np.hypot(xy[:, 0] - reading[0], xy[:, 1] - reading[1]) / skeleton.frame.size_px
        best = int(np.argmin(d))
        used = {out[r] for r in plan.used_nodes() if r in out and r != ref}
        off = d[out[ref]] > opts.reseat_beyond_size if ref in out else True
        if off and d[best] <= opts.reseat_within_size and best not in used:
            out[ref] = best
    return out


def _endpoint_confidence(
    plan: FoldingPlan, skeleton: SkeletonGraph, ref_node: int, node: int, match: float
) -> float:
    """A pick's or place's confidence: the agreement of its node with the outline model's
    reading of the part the reference node means (:func:`part_agreement`), else ``match``."""
    agreement = part_agreement(skeleton, node, plan.reference.node(ref_node).part)
    return match if agreement is None else agreement


def _build_actions(
    plan: FoldingPlan,
    skeleton: SkeletonGraph,
    node_map: Mapping[int, int],
    node_confidence: Mapping[int, float],
) -> tuple[ProposedAction, ...]:
    """The plan's actions on the matched nodes."""
    out = []
    for step, a in enumerate(plan.actions):
        pick, place = node_map[a.pick_node], node_map[a.place_node]
        features = action_features(plan, skeleton, step, pick, place, node_confidence)
        if features is not None:
            confidence = probability_right(features, garment_family(plan.garment_class))
        else:  # a skeleton without the outline's measurements (read from JSON)
            confidence = min(
                _endpoint_confidence(
                    plan, skeleton, a.pick_node, pick, node_confidence.get(a.pick_node, 0.0)
                ),
                _endpoint_confidence(
                    plan, skeleton, a.place_node, place, node_confidence.get(a.place_node, 0.0)
                ),
            )
        d_pick = skeleton.frame.offset_to_image(a.pick_offset_uv)
        d_place = skeleton.frame.offset_to_image(a.place_offset_uv)
        p_xy, q_xy = skeleton.nodes[pick].xy, skeleton.nodes[place].xy
        out.append(
            ProposedAction(
                step=step,
                pick_node=pick,
                pick_xy=(p_xy[0] + d_pick[0], p_xy[1] + d_pick[1]),
                place_node=place,
                place_xy=(q_xy[0] + d_place[0], q_xy[1] + d_place[1]),
                lift_height_m=a.lift_height_m,
                confidence=confidence,
                pick_offset_px=d_pick,
                place_offset_px=d_place,
                arm=a.arm,
            )
        )
    return tuple(out)


def propose(
    plan: FoldingPlan, skeleton: SkeletonGraph, *, options: MatchOptions | None = None
) -> Proposal:
    """Propose every action of ``plan`` on the new garment's ``skeleton``.

    Fast path (the paper's): same class, same adjacency matrix, same part labels and every
    needed node within ``max_distance_uv`` of where the reference puts it -> node ids carry
    over unchanged. Otherwise the nodes are matched (:func:`match_nodes`). A ``"mismatch"`` is
    returned when the class differs or a node the plan needs has no credible partner.
    """
    opts = options or MatchOptions()
    reason = _class_mismatch(plan, skeleton, opts.class_check)
    if reason is not None:
        return Proposal("mismatch", (), reason=reason, method="none")
    needed = plan.used_nodes()
    reference = plan.reference

    if _same_representation(reference, skeleton) and [n.part for n in reference.nodes] == [
        n.part for n in skeleton.nodes
    ]:
        # The paper's rule, which we trust when the part labels agree too; confidence falls
        # (to 0.5) as a node strays from where the reference puts it.
        _, dist = _cost_matrix(reference, skeleton, opts)
        node_conf = {
            i: float(1.0 - 0.5 * min(1.0, dist[i, i] / opts.max_distance_uv))
            for i in range(len(reference.nodes))
        }
        identity = _reseated(plan, skeleton, {i: i for i in range(len(reference.nodes))}, opts)
        return Proposal(
            "matched",
            _build_actions(plan, skeleton, identity, node_conf),
            node_map=identity,
            reason="same adjacency matrix and part labels as the reference skeleton",
            method="adjacency",
            node_confidence=node_conf,
        )

    match = match_nodes(reference, skeleton, options=opts, needed=needed)
    node_map = _reseated(plan, skeleton, match.node_map, opts)
    missing = [i for i in needed if i not in node_map]
    if missing:
        described = ", ".join(
            f"{i} ({reference.nodes[i].part or reference.nodes[i].kind})" for i in missing
        )
        return Proposal(
            "mismatch",
            (),
            node_map=match.node_map,
            reason=f"no credible match in the new skeleton for reference node(s) {described}",
            method="matching",
            node_confidence=match.confidence,
        )
    shared = len(set(node_map[i] for i in needed)) < len(needed)
    reason = (
        f"matched {len(match.node_map)}/{len(reference.nodes)} reference nodes to a skeleton "
        f"with {len(skeleton.nodes)} nodes by garment-frame position and graph structure"
        + ("; some needed nodes share a new node" if shared else "")
    )
    return Proposal(
        "matched",
        _build_actions(plan, skeleton, node_map, match.confidence),
        node_map=node_map,
        reason=reason,
        method="matching",
        node_confidence=match.confidence,
    )


def propose_by_adjacency(plan: FoldingPlan, skeleton: SkeletonGraph) -> Proposal:
    """The paper's replication rule, as a baseline: same adjacency matrix -> same node ids,
    anything else is a representation mismatch (no geometry, no confidence)."""
    reason = _class_mismatch(plan, skeleton, "off")
    if reason is not None:
        return Proposal("mismatch", (), reason=reason, method="none")
    if not _same_representation(plan.reference, skeleton):
        return Proposal(
            "mismatch",
            (),
            reason=(
                f"adjacency differs: reference has {len(plan.reference.nodes)} nodes/"
                f"{len(plan.reference.edges)} edges, new skeleton {len(skeleton.nodes)}/"
                f"{len(skeleton.edges)}"
            ),
            method="adjacency",
        )
    identity = {i: i for i in range(len(skeleton.nodes))}
    ones = dict.fromkeys(identity, 1.0)
    return Proposal(
        "matched",
        _build_actions(plan, skeleton, identity, ones),
        node_map=identity,
        reason="same adjacency matrix as the reference skeleton",
        method="adjacency",
        node_confidence=ones,
    )


def propose_action(
    plan: FoldingPlan,
    skeleton: SkeletonGraph,
    step: int,
    *,
    options: MatchOptions | None = None,
) -> ProposedAction:
    """The robot's "Propose Action" for one step, on the current (possibly operator-adjusted)
    skeleton; raises :class:`ProposalError` on a representation mismatch or a bad step."""
    if not 0 <= step < len(plan.actions):
        raise ProposalError(
            f"step {step} is not in the plan {plan.name!r} (steps 0..{len(plan.actions) - 1})"
        )
    proposal = propose(plan, skeleton, options=options)
    if proposal.representation == "mismatch":
        raise ProposalError(f"representation mismatch: {proposal.reason}")
    return proposal.actions[step]
