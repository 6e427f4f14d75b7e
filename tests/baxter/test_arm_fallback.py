"""Planning with whichever arm reaches the whole pick-lift-place path."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from baxter.arm_fallback import plan_fold_either_arm
from baxter.backend import FoldRequest
from baxter.errors import IKError
from baxter.kinematics import choose_arm
from baxter.model import default_model
from baxter.sim_scene import park_q
from baxter.trajectory import PlanOptions, plan_fold

MODEL = default_model()
TABLE_Z = -0.2
# From the park pose (where both backends start a fold) the arm choice goes to the left arm.
Q0 = np.concatenate([park_q("left"), park_q("right")])
# At (0.263, 0.146) the left arm reaches the table but not the pre-grasp point 10 cm above it.
NEAR = FoldRequest((0.263, 0.146, TABLE_Z), (0.45, 0.0, TABLE_Z), 0.1)


def test_choose_arm_alone_picks_an_arm_that_cannot_reach_the_pre_grasp() -> None:
    # The premise of the fallback: without it this fold is unplannable.
    assert choose_arm(NEAR.p_world_pick, NEAR.p_world_place, Q0, model=MODEL) == "left"
    with pytest.raises(IKError):
        plan_fold(NEAR, Q0, model=MODEL)


def test_fold_near_the_robot_is_planned_with_the_other_arm() -> None:
    plan = plan_fold_either_arm(NEAR, Q0, model=MODEL)
    assert plan.arm == "right"
    assert plan.max_velocity_ratio <= 1.0 + 1e-9


def test_a_request_naming_its_arm_is_not_silently_moved_to_the_other_arm() -> None:
    with pytest.raises(IKError):
        plan_fold_either_arm(replace(NEAR, arm="left"), Q0, model=MODEL)


def test_a_fold_no_arm_reaches_names_every_arms_reason() -> None:
    far = FoldRequest((1.6, 0.0, TABLE_Z), (1.5, 0.0, TABLE_Z), 0.1)
    with pytest.raises(IKError, match="no arm can execute the fold") as info:
        plan_fold_either_arm(far, Q0, model=MODEL)
    assert "left arm:" in str(info.value) and "right arm:" in str(info.value)


# A trouser leg end near the body folded onto the other leg (the IKError of leg onto leg on
# some seeds): from the posture nearest the park pose neither arm's path is continuous.
ACROSS = FoldRequest((0.26, 0.0, TABLE_Z), (0.26, -0.2, TABLE_Z), 0.12)


def test_a_leg_onto_leg_near_the_body_needs_another_pre_grasp_posture() -> None:
    for arm in ("left", "right"):
        with pytest.raises(IKError, match="no continuous top-down solution"):
            plan_fold(replace(ACROSS, arm=arm), Q0, model=MODEL)


def test_a_leg_onto_leg_near_the_body_is_planned_from_another_posture() -> None:
    plan = plan_fold_either_arm(ACROSS, Q0, model=MODEL)
    q = plan.trajectory.positions
    arm = MODEL.arm(plan.arm)
    assert np.all(q >= arm.q_min - 1e-9) and np.all(q <= arm.q_max + 1e-9)
    assert plan.gripper_path_deviation_m <= 0.01 + 1e-9
    assert plan.max_velocity_ratio <= 1.0 + 1e-9
    # the finger tips pass over the pick and the place points
    tips = arm.fk_positions(q)
    for p in (ACROSS.p_world_pick, ACROSS.p_world_place):
        assert np.min(np.linalg.norm(tips - np.asarray(p), axis=1)) < 0.01


def test_a_pre_grasp_out_of_reach_near_the_body_is_planned_lower() -> None:
    # A shorts leg end close to the body folded 0.3 m across: no arm holds the gripper
    # straight down 10 cm above it along a continuous path, whatever the posture.
    near_body = FoldRequest((0.23, 0.14, TABLE_Z), (0.24, -0.16, TABLE_Z), 0.12)
    for arm in ("left", "right"):
        with pytest.raises(IKError):
            plan_fold(
                replace(near_body, arm=arm), Q0, model=MODEL, options=PlanOptions(branch_seeds=64)
            )
    plan = plan_fold_either_arm(near_body, Q0, model=MODEL)
    tips = MODEL.arm(plan.arm).fk_positions(plan.trajectory.positions)
    for p in (near_body.p_world_pick, near_body.p_world_place):
        assert np.min(np.linalg.norm(tips - np.asarray(p), axis=1)) < 0.01
    assert tips[:, 2].max() >= TABLE_Z + 0.05
