"""Proposals: replicating a plan's actions on the skeleton of a new garment."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plans.plan import FoldAction, FoldingPlan, load_plan
from plans.proposal import (
    PART_DISAGREEMENT_AT_ZERO_CONFIDENCE,
    MatchOptions,
    ProposalError,
    match_nodes,
    propose,
    propose_action,
    propose_by_adjacency,
)
from plans.proposal_check import action_is_correct, reference_part_of_node
from plans.proposal_eval import PlanScore, evaluate_plans, totals
from skeleton.garment_classes import GarmentClass
from skeleton.graph import SkeletonGraph
from tests.plans.plan_testdata import (
    SHIRT_EDGES,
    SHIRT_NODES,
    UVNode,
    make_skeleton,
    shirt,
    trousers,
)

SLEEVES_IN = (FoldAction(1, 3, 0.12), FoldAction(2, 3, 0.12))


def _shirt_plan(actions: tuple[FoldAction, ...] = SLEEVES_IN) -> FoldingPlan:
    return FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), actions, name="sleeves")


def _parts_xy(sk: SkeletonGraph) -> dict[str, tuple[float, float]]:
    return {nd.part: nd.xy for nd in sk.nodes if nd.part is not None}


def _xy_of_part(sk: SkeletonGraph, part: str) -> tuple[float, float]:
    node = sk.node_by_part(part)
    assert node is not None
    return node.xy


def _variant(nodes: list[UVNode], edges: list[tuple[int, int]], **kw: object) -> SkeletonGraph:
    return make_skeleton(nodes, edges, **kw)  # type: ignore[arg-type]


def test_identical_skeleton_uses_the_adjacency_fast_path_with_high_confidence() -> None:
    plan = _shirt_plan()
    p = propose(plan, shirt())
    assert p.representation == "matched"
    assert p.method == "adjacency"
    assert [(a.pick_node, a.place_node) for a in p.actions] == [(1, 3), (2, 3)]
    assert all(a.confidence > 0.95 for a in p.actions)


@pytest.mark.parametrize("angle_deg", [-30.0, 17.0, 30.0])
def test_proposal_maps_sleeve_end_on_rotated_shirt(angle_deg: float) -> None:
    new = shirt(angle_deg=angle_deg, origin_xy=(300.0, 260.0))
    p = propose(_shirt_plan(), new)
    assert p.representation == "matched"
    assert p.actions[0].pick_xy == pytest.approx(_xy_of_part(new, "left_sleeve_end"))
    assert p.actions[0].place_xy == pytest.approx(_xy_of_part(new, "chest"))
    assert p.actions[1].pick_xy == pytest.approx(_xy_of_part(new, "right_sleeve_end"))


def test_proposal_maps_sleeve_end_on_rescaled_shirt_with_other_proportions() -> None:
    nodes = list(SHIRT_NODES)
    nodes[1] = ((-0.40, 0.18), "end", "left_sleeve_end")  # shorter, higher sleeves
    nodes[2] = ((0.41, 0.17), "end", "right_sleeve_end")
    new = _variant(nodes, SHIRT_EDGES, size_px=120.0)
    p = propose(_shirt_plan(), new)
    assert p.representation == "matched"
    assert p.actions[0].pick_node == 1
    assert p.actions[0].pick_xy == pytest.approx(_xy_of_part(new, "left_sleeve_end"))


def test_offsets_are_applied_in_the_new_garments_frame() -> None:
    plan = _shirt_plan((FoldAction(4, 0, pick_offset_uv=(-0.1, 0.0), place_offset_uv=(0.0, 0.05)),))
    new = shirt(angle_deg=90.0, size_px=150.0)  # garment "up" points to image -x
    a = propose(plan, new).actions[0]
    hem, neck = _xy_of_part(new, "hem"), _xy_of_part(new, "neck")
    # Garment -u (its left) is image +y after a 90° counter-clockwise turn; 0.1 * 150 px.
    assert a.pick_xy == pytest.approx((hem[0], hem[1] + 15.0), abs=1e-6)
    assert a.place_xy == pytest.approx((neck[0] - 7.5, neck[1]), abs=1e-6)
    assert a.pick_offset_px == pytest.approx((0.0, 15.0), abs=1e-6)


def test_extra_spur_is_still_matched_to_the_right_parts() -> None:
    # A wrinkle spur off the body between chest and hem: two extra nodes, another adjacency.
    nodes = [*SHIRT_NODES, ((0.0, -0.12), "junction", None), ((0.22, -0.20), "end", None)]
    edges = [(0, 3), (1, 3), (2, 3), (3, 5), (5, 4), (5, 6)]
    new = _variant(nodes, edges, angle_deg=-20.0)
    plan = _shirt_plan((*SLEEVES_IN, FoldAction(4, 0)))
    assert propose_by_adjacency(plan, new).representation == "mismatch"
    p = propose(plan, new)
    assert p.representation == "matched", p.reason
    assert p.method == "matching"
    assert [(a.pick_node, a.place_node) for a in p.actions] == [(1, 3), (2, 3), (4, 0)]
    assert all(action_is_correct(plan, a, _parts_xy(new), 200.0) for a in p.actions)
    assert min(a.confidence for a in p.actions) > 0.6


@pytest.mark.parametrize("labelled", [True, False])
def test_extra_along_nodes_on_every_edge_are_not_mistaken_for_parts(labelled: bool) -> None:
    # Three "along" nodes subdivide every edge (a skeleton extracted with along spacing).
    nodes: list[UVNode] = [(uv, k, part if labelled else None) for uv, k, part in SHIRT_NODES]
    edges: list[tuple[int, int]] = []
    for u, v in SHIRT_EDGES:
        prev = u
        for t in (0.25, 0.5, 0.75):
            (pu, pv), (qu, qv) = SHIRT_NODES[u][0], SHIRT_NODES[v][0]
            nodes.append(((pu + t * (qu - pu), pv + t * (qv - pv)), "along", None))
            edges.append((prev, len(nodes) - 1))
            prev = len(nodes) - 1
        edges.append((prev, v))
    new = _variant(nodes, edges, angle_deg=15.0, size_px=170.0)
    plan = _shirt_plan((*SLEEVES_IN, FoldAction(4, 0)))
    p = propose(plan, new)
    assert p.representation == "matched" and p.method == "matching"
    assert [(a.pick_node, a.place_node) for a in p.actions] == [(1, 3), (2, 3), (4, 0)]


def test_unlabelled_and_reindexed_skeleton_is_matched_by_position_and_structure() -> None:
    order = [4, 2, 0, 3, 1]  # new id k holds reference node order[k]
    nodes = [(SHIRT_NODES[r][0], SHIRT_NODES[r][1], None) for r in order]
    inv = {r: k for k, r in enumerate(order)}
    edges = [(inv[u], inv[v]) for u, v in SHIRT_EDGES]
    new = _variant(nodes, edges, angle_deg=25.0, size_px=260.0)  # type: ignore[arg-type]
    p = propose(_shirt_plan(), new)
    assert p.representation == "matched"
    assert p.node_map == inv
    assert p.actions[0].pick_node == inv[1] and p.actions[0].place_node == inv[3]


def test_missing_junction_is_still_matched_with_lower_confidence() -> None:
    # The chest junction is split in two (sleeves join the body at different heights) and no
    # node carries the "chest" label: the chest maps to the nearer junction, less confidently.
    nodes: list[UVNode] = [
        ((0.0, 0.32), "end", "neck"),
        ((-0.48, 0.12), "end", "left_sleeve_end"),
        ((0.48, 0.12), "end", "right_sleeve_end"),
        ((0.0, 0.16), "junction", None),
        ((0.0, -0.38), "end", "hem"),
        ((0.0, 0.02), "junction", None),
    ]
    edges = [(0, 3), (1, 3), (3, 5), (2, 5), (5, 4)]
    new = _variant(nodes, edges)
    plan = _shirt_plan()
    clean = propose(plan, shirt())
    p = propose(plan, new)
    assert p.representation == "matched", p.reason
    assert p.actions[0].place_node in (3, 5)
    assert all(action_is_correct(plan, a, {**_parts_xy(shirt())}, 200.0) for a in p.actions)
    assert max(a.confidence for a in p.actions) < min(a.confidence for a in clean.actions)
    assert min(a.confidence for a in p.actions) > 0.2


def test_merged_nodes_let_needed_nodes_share_a_partner() -> None:
    # Trousers whose legs were extracted as one (a single leg end in the middle): the plan
    # "left leg end onto right leg end" needs two distinct partners but only one exists.
    nodes: list[UVNode] = [
        ((0.0, 0.42), "end", "waist"),
        ((0.0, 0.05), "junction", "crotch"),
        ((0.0, -0.45), "end", None),
    ]
    new = _variant(nodes, [(0, 1), (1, 2)], garment_class=GarmentClass.TROUSERS)
    plan = FoldingPlan(GarmentClass.TROUSERS, trousers(), (FoldAction(1, 2), FoldAction(2, 0)))
    m = match_nodes(plan.reference, new, needed=plan.used_nodes())
    assert m.node_map[1] == m.node_map[2] == 2
    assert m.node_map[0] == 0 and m.node_map[3] == 1
    # One leg end got the node in the one-to-one assignment, the other shares it, less sure.
    assert m.confidence[1] != m.confidence[2]
    assert min(m.confidence[1], m.confidence[2]) > 0.0
    assert propose(plan, new).representation == "matched"


def test_a_shared_partner_costs_exactly_the_shared_node_penalty() -> None:
    # The same merged-legs trousers: the leg end left out of the one-to-one assignment shares
    # the node at the penalty times the confidence it would have had on its own.
    nodes: list[UVNode] = [
        ((0.0, 0.42), "end", "waist"),
        ((0.0, 0.05), "junction", "crotch"),
        ((0.0, -0.45), "end", None),
    ]
    new = _variant(nodes, [(0, 1), (1, 2)], garment_class=GarmentClass.TROUSERS)
    plan = FoldingPlan(GarmentClass.TROUSERS, trousers(), (FoldAction(1, 2), FoldAction(2, 0)))
    needed = plan.used_nodes()
    full = match_nodes(plan.reference, new, needed=needed, options=MatchOptions())
    unpenalised = match_nodes(
        plan.reference, new, needed=needed, options=MatchOptions(shared_node_penalty=1.0)
    )
    shared = [i for i in (1, 2) if full.confidence[i] != unpenalised.confidence[i]]
    assert len(shared) == 1, "exactly one leg end shares its partner"
    (i,) = shared
    assert full.confidence[i] == pytest.approx(0.7 * unpenalised.confidence[i])
    other = 3 - i
    assert full.confidence[other] == pytest.approx(unpenalised.confidence[other])


def test_an_actions_confidence_is_that_of_its_least_certain_node() -> None:
    # The chest junction split in two makes the place node (the chest) uncertain while the
    # sleeve ends stay sure: each action is only as sure as its least certain node.
    nodes: list[UVNode] = [
        ((0.0, 0.32), "end", "neck"),
        ((-0.48, 0.12), "end", "left_sleeve_end"),
        ((0.48, 0.12), "end", "right_sleeve_end"),
        ((0.0, 0.16), "junction", None),
        ((0.0, -0.38), "end", "hem"),
        ((0.0, 0.02), "junction", None),
    ]
    new = _variant(nodes, [(0, 3), (1, 3), (3, 5), (2, 5), (5, 4)])
    p = propose(_shirt_plan(), new)
    assert p.representation == "matched", p.reason
    for plan_action, proposed in zip(SLEEVES_IN, p.actions, strict=True):
        c_pick = p.node_confidence[plan_action.pick_node]
        c_place = p.node_confidence[plan_action.place_node]
        assert c_pick != pytest.approx(c_place), "the test needs nodes of unequal confidence"
        assert proposed.confidence == pytest.approx(min(c_pick, c_place))
    assert p.confidence == pytest.approx(min(a.confidence for a in p.actions))


@pytest.mark.parametrize("off_size", [0.0, 0.05, 0.15, 0.4])
def test_an_action_is_as_sure_as_its_nodes_and_the_outline_models_parts_agree(
    off_size: float,
) -> None:
    plan, sk = _shirt_plan(), shirt()
    at_nodes = {n.part: n.xy for n in sk.nodes if n.part is not None}
    agreed = propose(plan, replace(sk, outline_parts_xy=at_nodes))
    assert all(a.confidence == pytest.approx(1.0) for a in agreed.actions)
    part = plan.reference.node(plan.actions[0].pick_node).part
    assert part is not None
    x, y = at_nodes[part]
    moved = {**at_nodes, part: (x + off_size * sk.frame.size_px, y)}
    p = propose(plan, replace(sk, outline_parts_xy=moved))
    expected = max(0.0, 1.0 - off_size / PART_DISAGREEMENT_AT_ZERO_CONFIDENCE)
    assert p.actions[0].confidence == pytest.approx(expected)
    for a, b in zip(p.actions, agreed.actions, strict=True):
        assert (a.pick_xy, a.place_xy) == (b.pick_xy, b.place_xy)
    # The paper's plain rule has no confidence to lower.
    assert all(a.confidence == 1.0 for a in propose_by_adjacency(plan, replace(sk)).actions)


def test_a_node_far_from_the_outline_models_part_moves_to_the_node_at_that_part() -> None:
    plan, sk = _shirt_plan(), shirt()
    at_nodes = {n.part: n.xy for n in sk.nodes if n.part is not None}
    ref = plan.actions[0].pick_node
    part = plan.reference.node(ref).part
    assert part is not None
    used = set(propose(plan, sk).node_map[r] for r in plan.used_nodes())
    far = max(
        (n for n in sk.nodes if n.id not in used),
        key=lambda n: math.dist(n.xy, at_nodes[part]),
    )
    assert math.dist(far.xy, at_nodes[part]) > 0.08 * sk.frame.size_px
    read_there = replace(sk, outline_parts_xy={**at_nodes, part: far.xy})
    moved = propose(plan, read_there)
    assert moved.node_map[ref] == far.id and moved.actions[0].pick_node == far.id
    assert moved.actions[0].confidence == pytest.approx(1.0)
    never = MatchOptions(reseat_beyond_size=0.0)
    assert propose(plan, read_there, options=never).node_map[ref] != far.id


def test_wrong_class_is_a_representation_mismatch() -> None:
    p = propose(_shirt_plan(), trousers())
    assert p.representation == "mismatch"
    assert p.actions == ()
    assert "trousers" in p.reason and "short_sleeve_top" in p.reason


@pytest.mark.parametrize(
    ("plan_file", "garment"),
    [
        ("trousers_2step", GarmentClass.SHORT_SLEEVE_TOP),
        ("short_sleeve_top_2step", GarmentClass.TROUSERS),
        ("skirt_1step", GarmentClass.LONG_SLEEVE_TOP),
    ],
)
def test_a_garment_of_another_class_under_a_plan_is_a_mismatch_with_a_reason(
    plan_file: str, garment: GarmentClass
) -> None:
    # The skeleton is extracted as the plan's class (as `foldtree propose` does), so its
    # parts are forced onto the plan's; the shape's own class tells the garment apart.
    from skeleton.pipeline import extract_skeleton
    from skeleton.synthetic import generate_garment

    plan = load_plan(PLANS_DIR / f"{plan_file}.json")
    gm = generate_garment(garment, np.random.default_rng(31))
    sk = extract_skeleton(gm.image_rgb, garment_class=plan.garment_class)
    assert sk.garment_class is plan.garment_class and sk.shape_class is not None
    p = propose(plan, sk)
    assert p.representation == "mismatch" and p.actions == ()
    assert f"the garment's shape is that of a {garment.value!r}" in p.reason
    # A garment of the plan's class is matched.
    same = generate_garment(plan.garment_class, np.random.default_rng(31))
    own = extract_skeleton(same.image_rgb, garment_class=plan.garment_class)
    assert own.shape_class is plan.garment_class
    assert propose(plan, own).representation == "matched"


def test_the_class_check_requires_the_very_class_by_default() -> None:
    # The pipeline's shape class names a sibling class of the plan's only when the cue rule
    # and the outline fit both read it (docs/skeleton.md, "The class check from rule and
    # fit"); "family" tells only tops, legged garments and skirts apart.
    plan = _shirt_plan()
    long_one = replace(shirt(), shape_class=GarmentClass.LONG_SLEEVE_TOP)
    mismatch = propose(plan, long_one)
    assert mismatch.representation == "mismatch"
    assert "'long_sleeve_top'" in mismatch.reason
    family = MatchOptions(class_check="family")
    assert propose(plan, long_one, options=family).representation == "matched"
    legs = replace(shirt(), shape_class=GarmentClass.SHORTS)
    assert propose(plan, legs).representation == "mismatch"
    assert propose(plan, legs, options=MatchOptions(class_check="off")).representation == (
        "matched"
    )


def test_missing_needed_part_is_a_representation_mismatch_naming_the_node() -> None:
    # A sleeveless top: nothing anywhere near the reference sleeve ends.
    nodes: list[UVNode] = [
        ((0.0, 0.32), "end", "neck"),
        ((0.0, 0.10), "along", None),
        ((0.0, -0.38), "end", "hem"),
    ]
    new = _variant(nodes, [(0, 1), (1, 2)])
    p = propose(_shirt_plan(), new)
    assert p.representation == "mismatch"
    assert "1 (left_sleeve_end)" in p.reason and "2 (right_sleeve_end)" in p.reason
    with pytest.raises(ProposalError, match="representation mismatch"):
        propose_action(_shirt_plan(), new, 0)


def test_skeleton_without_nodes_is_a_mismatch() -> None:
    empty = replace(shirt(), nodes=(), edges=())
    p = propose(_shirt_plan(), empty)
    assert p.representation == "mismatch"
    assert "1 (left_sleeve_end)" in p.reason


def test_propose_action_returns_one_step_and_rejects_unknown_steps() -> None:
    new = shirt(angle_deg=10.0)
    a = propose_action(_shirt_plan(), new, 1)
    assert a.step == 1 and a.pick_node == 2
    with pytest.raises(
        ProposalError, match=r"step 2 is not in the plan 'sleeves' \(steps 0\.\.1\)"
    ):
        propose_action(_shirt_plan(), new, 2)


def test_operator_moved_node_changes_the_proposed_point() -> None:
    new = shirt().with_node_moved(1, (150.0, 230.0))
    a = propose_action(_shirt_plan(), new, 0)
    assert a.pick_xy == pytest.approx((150.0, 230.0))


def test_action_check_accepts_right_parts_and_rejects_wrong_ones() -> None:
    plan = _shirt_plan()
    new = shirt(angle_deg=30.0)
    good = propose(plan, new).actions[0]
    parts = _parts_xy(new)
    assert action_is_correct(plan, good, parts, 200.0)
    # Picking the right sleeve instead of the left one is wrong.
    wrong = replace(good, pick_xy=parts["right_sleeve_end"])
    assert not action_is_correct(plan, wrong, parts, 200.0)
    # Nearest to the right part but farther than 10 % of the garment size is wrong too.
    lx, ly = parts["left_sleeve_end"]
    assert not action_is_correct(plan, replace(good, pick_xy=(lx - 25.0, ly)), parts, 200.0)
    assert action_is_correct(plan, replace(good, pick_xy=(lx - 15.0, ly)), parts, 200.0)


def test_action_check_removes_the_plans_offset_before_judging() -> None:
    plan = _shirt_plan((FoldAction(4, 0, pick_offset_uv=(-0.2, 0.0)),))
    new = shirt(angle_deg=-25.0)
    a = propose(plan, new).actions[0]
    parts = _parts_xy(new)
    assert math.dist(a.pick_xy, parts["hem"]) == pytest.approx(40.0)
    assert action_is_correct(plan, a, parts, 200.0)


def test_reference_part_of_an_along_node_is_the_nearest_labelled_part() -> None:
    nodes = [*SHIRT_NODES, ((-0.38, 0.12), "along", None)]
    ref = _variant(nodes, [(0, 3), (1, 5), (5, 3), (2, 3), (3, 4)])
    plan = FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, ref, (FoldAction(5, 3),))
    assert reference_part_of_node(plan, 5) == "left_sleeve_end"
    assert reference_part_of_node(plan, 3) == "chest"
    new = _variant(nodes, [(0, 3), (1, 5), (5, 3), (2, 3), (3, 4)], angle_deg=20.0)
    a = propose(plan, new).actions[0]
    assert action_is_correct(plan, a, _parts_xy(new), 200.0, frame=new.frame)


def test_confidences_stay_in_unit_interval_under_random_perturbations() -> None:
    rng = np.random.default_rng(7)
    plan = _shirt_plan((*SLEEVES_IN, FoldAction(4, 0)))
    for _ in range(30):
        jitter = rng.normal(0.0, 0.03, size=(len(SHIRT_NODES), 2))
        nodes = [
            ((uv[0] + float(d[0]), uv[1] + float(d[1])), kind, part)
            for (uv, kind, part), d in zip(SHIRT_NODES, jitter, strict=True)
        ]
        new = _variant(nodes, SHIRT_EDGES, angle_deg=float(rng.uniform(-30, 30)))
        p = propose(plan, new)
        assert p.representation == "matched"
        assert all(0.0 <= a.confidence <= 1.0 for a in p.actions)
        assert all(action_is_correct(plan, a, _parts_xy(new), 200.0) for a in p.actions)


@settings(max_examples=40, deadline=None)
@given(
    angle_deg=st.floats(-180.0, 180.0),
    size_px=st.floats(40.0, 600.0),
    origin=st.tuples(st.floats(-500.0, 1500.0), st.floats(-500.0, 1500.0)),
    drop_labels=st.booleans(),
)
def test_matching_is_invariant_to_the_garments_pose_and_scale_in_the_image(
    angle_deg: float, size_px: float, origin: tuple[float, float], drop_labels: bool
) -> None:
    # Same garment shape (with an extra spur, so the matcher, not the fast path, runs)
    # anywhere in the image, at any angle and scale: same correspondence.
    nodes = [*SHIRT_NODES, ((0.0, -0.12), "junction", None), ((0.22, -0.20), "end", None)]
    if drop_labels:
        nodes = [(uv, kind, None) for uv, kind, _ in nodes]
    edges = [(0, 3), (1, 3), (2, 3), (3, 5), (5, 4), (5, 6)]
    new = _variant(nodes, edges, angle_deg=angle_deg, size_px=size_px, origin_xy=origin)
    p = propose(_shirt_plan((*SLEEVES_IN, FoldAction(4, 0))), new)
    assert p.representation == "matched"
    assert {k: p.node_map[k] for k in (0, 1, 2, 3, 4)} == {0: 0, 1: 1, 2: 2, 3: 3, 4: 4}


# -- generated garments, skeletons extracted from the image (the real pipeline) ---------------

PLANS_DIR = Path(__file__).resolve().parents[2] / "plans"


def _proposal_on_generated(plan: FoldingPlan, seed: int, **garment_kw: Any) -> list[bool]:
    from skeleton.pipeline import extract_skeleton
    from skeleton.synthetic import generate_garment

    g = generate_garment(plan.garment_class, np.random.default_rng(seed), **garment_kw)
    sk = extract_skeleton(g.image_rgb, garment_class=plan.garment_class)
    p = propose(plan, sk)
    assert p.representation == "matched", p.reason
    size_px = float(np.sqrt(np.count_nonzero(g.mask)))
    return [action_is_correct(plan, a, g.parts_xy, size_px, frame=sk.frame) for a in p.actions]


@pytest.mark.parametrize(
    ("what", "garment_kw"),
    [
        ("rotated", {"rotation_deg": 30.0, "pattern": "plain"}),
        ("rotated the other way", {"rotation_deg": -30.0, "pattern": "stripes"}),
        ("rescaled", {"rotation_deg": 5.0, "size_scale": 0.75, "scale_px_per_m": 260.0}),
        ("recoloured and patterned", {"colour_rgb": (200, 40, 160), "pattern": "dots"}),
    ],
)
def test_proposal_maps_sleeve_ends_on_generated_shirts(what: str, garment_kw: Any) -> None:
    plan = load_plan(PLANS_DIR / "short_sleeve_top_2step.json")
    assert all(_proposal_on_generated(plan, 502, **garment_kw)), what


@pytest.fixture(scope="module")
def heldout_scores() -> list[PlanScore]:
    """Every example plan proposed on 10 held-out garments per class (about 5 s)."""
    plans = [load_plan(p) for p in sorted(PLANS_DIR.glob("*.json"))]
    return evaluate_plans(plans, garments_per_class=10)


def _per_plan(scores: list[PlanScore]) -> dict[str, str]:
    return {
        s.plan_name: f"{s.methods['matching'].accuracy:.2f} "
        f"(skeleton allows {s.methods['matching'].achievable}/{s.methods['matching'].actions})"
        for s in scores
    }


def test_matcher_is_right_on_95_percent_of_actions_the_skeleton_allows(
    heldout_scores: list[PlanScore],
) -> None:
    # Actions whose parts have some skeleton node on them: a wrong pick there is the matcher's.
    ok, n = totals(heldout_scores, "matching", achievable_only=True)
    assert n >= 100
    assert ok / n >= 0.95, f"{ok}/{n}; per plan {_per_plan(heldout_scores)}"
    base_ok, _ = totals(heldout_scores, "adjacency_only", achievable_only=True)
    assert base_ok < ok  # the paper's rule, on the same skeletons, does worse


def test_at_least_95_percent_of_actions_are_right_on_held_out_garments(
    heldout_scores: list[PlanScore],
) -> None:
    ok, n = totals(heldout_scores, "matching")
    assert ok / n >= 0.95, f"{ok}/{n} actions right; per plan {_per_plan(heldout_scores)}"


@pytest.mark.photos
def test_proposals_on_real_photos_are_valid_or_explained_mismatches(real_photos_dir: Path) -> None:
    import csv

    from skeleton.errors import FoldtreeError
    from skeleton.pipeline import extract_skeleton, load_image

    plan_of = {
        "tshirt": "short_sleeve_top_2step",
        "longsleeve": "long_sleeve_top_3step",
        "pants": "trousers_2step",
        "shorts": "shorts_2step",
        "skirt": "skirt_1step",
    }
    plans = {c: load_plan(PLANS_DIR / f"{p}.json") for c, p in plan_of.items()}
    with open(real_photos_dir / "manifest.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["class"] in plans]
    assert rows
    matched = 0
    for row in rows:
        plan = plans[row["class"]]
        try:
            sk = extract_skeleton(
                load_image(real_photos_dir / row["file"]), garment_class=plan.garment_class
            )
        except FoldtreeError as exc:
            # An extraction failure is an explained mismatch too, and counts as one.
            assert str(exc), row["file"]
            continue
        p = propose(plan, sk)
        if p.representation == "mismatch":
            assert p.actions == () and p.reason, row["file"]
            continue
        matched += 1
        w, h = sk.image_size
        assert len(p.actions) == len(plan.actions)
        for a in p.actions:
            assert 0 <= a.pick_node < len(sk.nodes) and 0 <= a.place_node < len(sk.nodes)
            for x, y in (a.pick_xy, a.place_xy):
                assert -0.1 * w <= x <= 1.1 * w and -0.1 * h <= y <= 1.1 * h, row["file"]
            assert 0.0 <= a.confidence <= 1.0
    # Measured: 50 of the 61 photos of these classes match. Without the class check 58 did
    # (2 long sleeve tops and 1 pair of shorts are explained mismatches); the check rejects
    # the photos whose shape the class rule reads as another family (shorts or long sleeves
    # as skirts, skirts as tops: docs/plans.md, "The class check"). A plan that matches
    # hardly any real garment is broken even if each mismatch is explained.
    assert matched >= 0.8 * len(rows), f"only {matched}/{len(rows)} photos matched their plan"


def test_a_part_the_rules_put_on_the_model_reading_is_as_sure_as_their_own_reading() -> None:
    # The node agrees with the model by construction; the rule's own reading (0.15 size off)
    # is the second reading, and the node is not reseated to it.
    plan, sk = _shirt_plan(), shirt()
    at_nodes = {n.part: n.xy for n in sk.nodes if n.part is not None}
    part = plan.reference.node(plan.actions[0].pick_node).part
    assert part is not None
    x, y = at_nodes[part]
    rule_reading = {part: (x + 0.15 * sk.frame.size_px, y)}
    p = propose(plan, replace(sk, outline_parts_xy=at_nodes, rule_parts_xy=rule_reading))
    agreed = propose(plan, replace(sk, outline_parts_xy=at_nodes))
    assert p.actions[0].confidence == pytest.approx(
        1.0 - 0.15 / PART_DISAGREEMENT_AT_ZERO_CONFIDENCE
    )
    assert p.node_map == agreed.node_map
