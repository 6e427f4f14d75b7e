"""The proposal's stated rules, one by one: the matcher's option bounds, the confidence formula
of the module docstring, the paper's adjacency baseline, and what a proposed action carries
over from the plan (lift, arm, offsets in the new garment's frame)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from plans.plan import FoldAction, FoldingPlan
from plans.proposal import (
    MatchOptions,
    ProposedAction,
    _confidence,
    _part_index,
    _similarity,
    match_nodes,
    propose,
    propose_by_adjacency,
)
from skeleton.garment_classes import GarmentClass
from tests.plans.plan_testdata import SHIRT_EDGES, SHIRT_NODES, UVNode, make_skeleton, shirt

WEIGHTS = "w_position w_part w_kind w_degree w_structure max_distance_uv max_cost margin_scale"


@pytest.mark.parametrize("name", WEIGHTS.split())
@pytest.mark.parametrize("value", [-0.01, math.inf, math.nan])
def test_every_weight_must_be_finite_and_non_negative(name: str, value: float) -> None:
    with pytest.raises(ValueError, match=rf"^MatchOptions\.{name} = .* must be finite and >= 0$"):
        MatchOptions(**{name: value})  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["w_position", "w_part", "w_kind", "w_degree", "w_structure"])
def test_a_weight_of_zero_switches_its_term_off(name: str) -> None:
    assert getattr(MatchOptions(**{name: 0.0}), name) == 0.0  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["max_cost", "margin_scale", "max_distance_uv"])
def test_the_scales_must_be_positive(name: str) -> None:
    with pytest.raises(
        ValueError, match=r"^MatchOptions\.max_cost, margin_scale, max_distance_uv must be > 0$"
    ):
        MatchOptions(**{name: 0.0})  # type: ignore[arg-type]
    assert getattr(MatchOptions(**{name: 1e-9}), name) == 1e-9  # type: ignore[arg-type]


def test_alignment_is_affine_or_similarity() -> None:
    assert MatchOptions(alignment="similarity").alignment == "similarity"
    assert MatchOptions(alignment="affine").alignment == "affine"
    with pytest.raises(
        ValueError, match=r"^MatchOptions\.alignment = 'rigid' must be 'affine' or 'similarity'$"
    ):
        MatchOptions(alignment="rigid")  # type: ignore[arg-type]


@pytest.mark.parametrize("weight", [0.0, 1.0])
def test_the_junction_label_weight_may_be_0_or_1(weight: float) -> None:
    assert MatchOptions(junction_label_weight=weight).junction_label_weight == weight


@pytest.mark.parametrize("weight", [-0.01, 1.01])
def test_the_junction_label_weight_is_in_the_unit_interval(weight: float) -> None:
    with pytest.raises(
        ValueError, match=rf"^MatchOptions\.junction_label_weight = {weight!r} must be in \[0, 1\]$"
    ):
        MatchOptions(junction_label_weight=weight)


def test_the_shared_node_penalty_is_in_zero_one_closed_above() -> None:
    assert MatchOptions(shared_node_penalty=1.0).shared_node_penalty == 1.0
    for bad in (0.0, 1.01):
        with pytest.raises(
            ValueError, match=rf"^MatchOptions\.shared_node_penalty = {bad!r} must be in \(0, 1\]$"
        ):
            MatchOptions(shared_node_penalty=bad)


def _action(confidence: float) -> ProposedAction:
    return ProposedAction(0, 1, (0.0, 0.0), 2, (1.0, 1.0), 0.1, confidence)


def test_a_proposed_actions_confidence_is_in_the_closed_unit_interval() -> None:
    assert _action(0.0).confidence == 0.0 and _action(1.0).confidence == 1.0
    for bad in (-0.01, 1.01):
        with pytest.raises(ValueError, match=rf"^confidence = {bad!r} must be in \[0, 1\]$"):
            _action(bad)


# The module docstring: confidence = (1 - cost / max_cost) x an ambiguity factor in [0.5, 1]
# that falls (to 0.5) as another node comes as close as the chosen one.
OPTS = MatchOptions(max_cost=0.8, margin_scale=0.2)


@pytest.mark.parametrize(
    ("cost", "alternative", "expected"),
    [
        (0.0, math.inf, 1.0),  # a perfect match, nothing else near
        (0.2, math.inf, 0.75),  # quality 1 - 0.2/0.8
        (0.2, 0.6, 0.75),  # the alternative a whole margin_scale (or more) worse
        (0.2, 0.3, 0.75 * 0.75),  # half a margin: ambiguity 0.75
        (0.2, 0.2, 0.75 * 0.5),  # a tie: ambiguity 0.5
        (0.2, 0.1, 0.75 * 0.5),  # a better alternative cannot push it below 0.5
        (0.8, math.inf, 0.0),  # at max_cost
        (1.6, math.inf, 0.0),  # beyond it: never negative
    ],
)
def test_confidence_follows_the_documented_formula(
    cost: float, alternative: float, expected: float
) -> None:
    assert _confidence(cost, alternative, OPTS) == pytest.approx(expected, abs=1e-12)


def test_the_first_node_labelled_with_a_part_represents_it() -> None:
    nodes: list[UVNode] = [
        ((0.0, 0.3), "end", None),
        ((0.0, 0.1), "junction", "chest"),
        ((0.1, 0.1), "junction", "chest"),
        ((0.0, -0.4), "end", "hem"),
    ]
    skeleton = make_skeleton(nodes, [(0, 1), (1, 2), (2, 3)])
    assert _part_index(skeleton) == {"chest": 1, "hem": 3}


# -- the paper's adjacency rule (the baseline) ---------------------------------------------------
SLEEVES_IN = (FoldAction(1, 3, 0.12, arm="left"), FoldAction(2, 3, 0.3, arm="right"))


def _plan(actions: tuple[FoldAction, ...] = SLEEVES_IN) -> FoldingPlan:
    return FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), actions, name="sleeves")


def test_adjacency_carries_node_ids_over_with_full_confidence() -> None:
    new = shirt(angle_deg=20.0, size_px=150.0, origin_xy=(300.0, 250.0))
    p = propose_by_adjacency(_plan(), new)
    assert (p.representation, p.method) == ("matched", "adjacency")
    assert p.reason == "same adjacency matrix as the reference skeleton"
    assert p.node_map == {i: i for i in range(5)}
    assert p.node_confidence == dict.fromkeys(range(5), 1.0)
    assert [(a.pick_node, a.place_node, a.confidence) for a in p.actions] == [
        (1, 3, 1.0),
        (2, 3, 1.0),
    ]
    assert [a.pick_xy for a in p.actions] == [new.node(1).xy, new.node(2).xy]


def test_adjacency_calls_any_other_graph_a_mismatch_saying_how_it_differs() -> None:
    spur: list[UVNode] = [*SHIRT_NODES, ((0.2, -0.2), "end", None)]
    new = make_skeleton(spur, [*SHIRT_EDGES, (3, 5)])
    p = propose_by_adjacency(_plan(), new)
    assert (p.representation, p.method, p.actions) == ("mismatch", "adjacency", ())
    assert p.reason == "adjacency differs: reference has 5 nodes/4 edges, new skeleton 6/5"
    assert p.node_map == {} and p.confidence == 0.0


def test_adjacency_refuses_another_class_but_trusts_the_extracted_one() -> None:
    p = propose_by_adjacency(_plan(), shirt(garment_class=GarmentClass.TROUSERS))
    assert (p.representation, p.method, p.actions) == ("mismatch", "none", ())
    assert "'short_sleeve_top'" in p.reason and "'trousers'" in p.reason
    # the shape suggesting another class does not matter to the baseline (class check "off")
    looks_like_trousers = replace(shirt(), shape_class=GarmentClass.TROUSERS)
    assert propose_by_adjacency(_plan(), looks_like_trousers).representation == "matched"


@pytest.mark.parametrize("propose_with", [propose, propose_by_adjacency])
def test_a_proposed_action_keeps_the_plans_lift_and_arm(propose_with: object) -> None:
    p = propose_with(_plan(), shirt(angle_deg=10.0))  # type: ignore[operator]
    assert [(a.lift_height_m, a.arm, a.step) for a in p.actions] == [
        (0.12, "left", 0),
        (0.3, "right", 1),
    ]


@pytest.mark.parametrize("angle_deg", [0.0, 90.0, -35.0])
def test_both_offsets_move_the_points_in_the_new_garments_frame(angle_deg: float) -> None:
    action = FoldAction(1, 3, pick_offset_uv=(0.05, -0.1), place_offset_uv=(-0.02, 0.15))
    new = shirt(angle_deg=angle_deg, size_px=180.0)
    (proposed,) = propose(_plan((action,)), new).actions
    d_pick = new.frame.offset_to_image((0.05, -0.1))
    d_place = new.frame.offset_to_image((-0.02, 0.15))
    assert proposed.pick_offset_px == pytest.approx(d_pick)
    assert proposed.place_offset_px == pytest.approx(d_place)
    p, q = new.node(1).xy, new.node(3).xy
    assert proposed.pick_xy == pytest.approx((p[0] + d_pick[0], p[1] + d_pick[1]))
    assert proposed.place_xy == pytest.approx((q[0] + d_place[0], q[1] + d_place[1]))


def test_the_json_of_a_proposal_is_what_propose_json_prints() -> None:
    p = propose_by_adjacency(_plan(), shirt())
    doc = p.to_json_dict()
    assert doc["representation"] == "matched" and doc["reason"] == p.reason
    first = doc["actions"][0]
    a = p.actions[0]
    assert first == {
        "step": 0,
        "pick": {"node": 1, "xy": [a.pick_xy[0], a.pick_xy[1]]},
        "place": {"node": 3, "xy": [a.place_xy[0], a.place_xy[1]]},
        "lift_height_m": 0.12,
        "confidence": 1.0,
    }
    assert len(doc["actions"]) == 2 and doc["actions"][1]["step"] == 1
    mismatch = propose_by_adjacency(_plan(), shirt(garment_class=GarmentClass.TROUSERS))
    assert mismatch.to_json_dict() == {
        "representation": "mismatch",
        "actions": [],
        "reason": mismatch.reason,
    }


def test_an_actions_json_confidence_is_rounded_to_four_places() -> None:
    assert _action(0.123456).to_json_dict()["confidence"] == 0.1235


def _turn(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def test_the_similarity_fit_recovers_scale_turn_and_shift() -> None:
    src = np.array([[0.0, 0.3], [-0.5, 0.1], [0.5, 0.12], [0.05, -0.4]])
    rot = _turn(0.4)
    dst = 1.3 * src @ rot.T + np.array([0.2, -0.1])
    scale, fitted, t = _similarity(src, dst)
    assert scale == pytest.approx(1.3, abs=1e-9)
    assert fitted == pytest.approx(rot, abs=1e-9)
    assert t == pytest.approx([0.2, -0.1], abs=1e-9)


def test_the_similarity_fit_never_mirrors() -> None:
    # the best fit to a mirrored garment is still a proper rotation (a garment is not turned
    # over between two photos); its scale shrinks to the part that a rotation can explain
    src = np.array([[0.0, 0.3], [-0.5, 0.1], [0.5, 0.12], [0.05, -0.4]])
    mirrored = src * np.array([-1.0, 1.0])
    scale, rot, _ = _similarity(src, mirrored)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    assert 0.0 <= scale < 1.0


def test_similarity_alignment_matches_a_turned_rescaled_shirt_by_its_sleeve_ends() -> None:
    # only the two sleeve ends are labelled: the similarity fitted on them absorbs a garment
    # frame that is 20 deg off and a garment 30 % larger than the frame says
    nodes: list[UVNode] = [
        (tuple(1.3 * _turn(math.radians(20)) @ np.array(uv)), kind, part)  # type: ignore[misc]
        for uv, kind, part in SHIRT_NODES
    ]
    nodes = [(uv, kind, part if "sleeve" in (part or "") else None) for uv, kind, part in nodes]
    new = make_skeleton(nodes, SHIRT_EDGES)
    opts = MatchOptions(alignment="similarity")
    match = match_nodes(shirt(), new, options=opts)
    assert match.node_map == {i: i for i in range(5)}
