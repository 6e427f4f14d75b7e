"""The plan an operator defines after a representation error, turned into a FoldingPlan."""

from __future__ import annotations

import pytest

from behaviours.workflow_state import ShownAction
from plans.proposal import propose
from skeleton.garment_classes import GarmentClass
from tests.plans.plan_testdata import shirt
from trees.new_plan import plan_from_actions


@pytest.mark.parametrize("angle_deg", [0.0, 35.0, -120.0])
def test_points_off_the_skeleton_come_back_where_the_operator_put_them(angle_deg: float) -> None:
    # The plan stores an off-node point as its nearest node plus an offset in the garment's
    # frame; proposed on the very garment it was defined on, every point must land where the
    # operator placed it, on a rotated garment too (a flipped offset would mirror it).
    sk = shirt(angle_deg=angle_deg, origin_xy=(320.0, 240.0))
    left, chest = sk.node_by_part("left_sleeve_end"), sk.node_by_part("chest")
    assert left is not None and chest is not None
    pick_xy = (left.xy[0] + 9.0, left.xy[1] - 6.0)
    place_xy = (chest.xy[0] - 4.0, chest.xy[1] + 11.0)
    shown = [
        ShownAction(0, None, None, pick_xy, place_xy, 0.12, source="operator"),
        ShownAction(1, chest.id, None, chest.xy, (chest.xy[0] + 15.0, chest.xy[1]), 0.2),
    ]
    plan = plan_from_actions(GarmentClass.SHORT_SLEEVE_TOP, sk, shown, name="by hand")
    assert plan.actions[0].pick_node == left.id and plan.actions[0].place_node == chest.id
    assert [a.lift_height_m for a in plan.actions] == [0.12, 0.2]
    p = propose(plan, sk)
    assert p.representation == "matched", p.reason
    for action, proposed in zip(shown, p.actions, strict=True):
        assert proposed.pick_xy == pytest.approx(action.pick_xy, abs=1e-6)
        assert proposed.place_xy == pytest.approx(action.place_xy, abs=1e-6)


def test_a_plan_cannot_be_anchored_on_a_skeleton_without_nodes() -> None:
    from dataclasses import replace

    from skeleton.errors import InputError

    empty = replace(shirt(), nodes=(), edges=())
    with pytest.raises(InputError, match="without nodes"):
        plan_from_actions(GarmentClass.SHORT_SLEEVE_TOP, empty, [], name="x")
