"""Pick-lift-place plans: limits, continuity, lift height, exact end states, path deviation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from baxter.backend import FoldRequest
from baxter.errors import IKError, TrajectoryError
from baxter.joint_trajectory import JointTrajectory
from baxter.model import NEUTRAL_Q, default_model
from baxter.trajectory import FoldPlan, PlanOptions, plan_fold

MODEL = default_model()
REQUEST = FoldRequest((0.65, 0.30, -0.15), (0.65, 0.05, -0.15), 0.15)


@pytest.fixture(scope="module")
def plan() -> FoldPlan:
    return plan_fold(REQUEST, np.concatenate([NEUTRAL_Q, NEUTRAL_Q]))


def test_no_sample_exceeds_position_velocity_or_acceleration_limits(plan: FoldPlan) -> None:
    arm = MODEL.arm(plan.arm)
    tr = plan.trajectory
    assert np.all(tr.positions >= arm.q_min - 1e-9) and np.all(tr.positions <= arm.q_max + 1e-9)
    assert plan.max_velocity_ratio <= 1.0 + 1e-6
    assert plan.max_acceleration_ratio <= 1.0 + 1e-6
    assert tr.max_velocity_ratio(arm.v_max) == pytest.approx(plan.max_velocity_ratio)


def test_samples_join_continuously_in_position_velocity_and_acceleration(plan: FoldPlan) -> None:
    arm = MODEL.arm(plan.arm)
    tr = plan.trajectory
    dt = np.diff(tr.times_s)[:, None]
    # Between 100 Hz samples, the change is bounded by the limits: no jumps at segment joints.
    assert np.all(np.abs(np.diff(tr.positions, axis=0)) <= arm.v_max * dt + 1e-9)
    assert np.all(np.abs(np.diff(tr.velocities, axis=0)) <= arm.a_max * dt + 1e-9)
    assert np.all(np.abs(np.diff(tr.accelerations, axis=0)) <= arm.j_max * dt + 1e-6)


def test_lift_reaches_the_middle_node_height(plan: FoldPlan) -> None:
    arm = MODEL.arm(plan.arm)
    tr = plan.trajectory
    mask = tr.phase_mask("lift", "lower")
    z = arm.fk_position(tr.positions[mask])[:, 2]
    top_z = 0.5 * (REQUEST.p_world_pick[2] + REQUEST.p_world_place[2]) + REQUEST.lift_height_m
    assert plan.p_world_top[2] == pytest.approx(top_z)
    assert z.max() == pytest.approx(top_z, abs=2e-3)


def test_end_states_are_exact_and_at_rest(plan: FoldPlan) -> None:
    arm = MODEL.arm(plan.arm)
    tr = plan.trajectory
    np.testing.assert_allclose(tr.positions[0], NEUTRAL_Q, atol=1e-12)
    np.testing.assert_allclose(tr.velocities[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(tr.accelerations[[0, -1]], 0.0, atol=1e-9)
    p_end = arm.fk_position(tr.positions[-1])
    expected = np.array(REQUEST.p_world_place) + np.array([0, 0, PlanOptions().approach_height_m])
    np.testing.assert_allclose(p_end, expected, atol=1e-3)


def test_gripper_is_at_pick_when_closing_and_at_place_when_opening(plan: FoldPlan) -> None:
    arm = MODEL.arm(plan.arm)
    tr = plan.trajectory
    (close, release) = tr.gripper_events
    assert (close.command, release.command) == ("close", "open")
    np.testing.assert_allclose(
        arm.fk_position(tr.state_at(close.time_s)[0]), REQUEST.p_world_pick, atol=1e-3
    )
    np.testing.assert_allclose(
        arm.fk_position(tr.state_at(release.time_s)[0]), REQUEST.p_world_place, atol=1e-3
    )
    labels = [p.label for p in tr.phases]
    assert labels == ["approach", "descend", "grasp", "lift", "lower", "release", "retreat"]


def test_gripper_stays_within_1cm_of_the_cartesian_path(plan: FoldPlan) -> None:
    assert plan.gripper_path_deviation_m <= 0.01


def test_unreachable_fold_is_an_ik_error() -> None:
    with pytest.raises(IKError):
        plan_fold(FoldRequest((1.4, 0.3, -0.15), (1.4, 0.0, -0.15), 0.1, arm="left"), NEUTRAL_Q)


def test_negative_lift_height_is_rejected() -> None:
    with pytest.raises(TrajectoryError, match="lift_height_m"):
        plan_fold(FoldRequest((0.65, 0.3, -0.15), (0.65, 0.0, -0.15), -0.1), NEUTRAL_Q)


def test_ros_message_round_trip_keeps_samples(plan: FoldPlan) -> None:
    pytest.importorskip("trajectory_msgs")
    msg = plan.trajectory.to_ros_msg()
    assert list(msg.joint_names) == list(MODEL.arm(plan.arm).joint_names)
    back = JointTrajectory.from_ros_msg(msg)
    np.testing.assert_allclose(back.times_s, plan.trajectory.times_s, atol=1e-9)
    np.testing.assert_allclose(back.positions, plan.trajectory.positions)
    np.testing.assert_allclose(back.velocities, plan.trajectory.velocities)


@settings(max_examples=12, deadline=None)
@given(
    pick_x=st.floats(0.50, 0.78),
    pick_y=st.floats(0.05, 0.40),
    place_x=st.floats(0.50, 0.78),
    place_y=st.floats(0.0, 0.35),
    table_z=st.floats(-0.20, -0.05),
    lift=st.floats(0.03, 0.25),
)
@example(pick_x=0.6875, pick_y=0.25, place_x=0.75, place_y=0.25, table_z=-0.1875, lift=0.125)
def test_random_table_folds_stay_within_limits_and_near_the_path(
    pick_x: float, pick_y: float, place_x: float, place_y: float, table_z: float, lift: float
) -> None:
    req = FoldRequest((pick_x, pick_y, table_z), (place_x, place_y, table_z), lift, arm="left")
    plan = plan_fold(req, NEUTRAL_Q)
    arm = MODEL.left
    tr = plan.trajectory
    assert np.all(tr.positions >= arm.q_min - 1e-9) and np.all(tr.positions <= arm.q_max + 1e-9)
    assert plan.max_velocity_ratio <= 1.0 + 1e-6 and plan.max_acceleration_ratio <= 1.0 + 1e-6
    assert plan.gripper_path_deviation_m <= 0.01
    top = arm.fk_position(tr.positions[tr.phase_mask("lift", "lower")])[:, 2].max()
    # The middle node is reached (within 2 mm from below); joint-space interpolation between
    # IK via points may carry the gripper above it, but never beyond the 1 cm path
    # tolerance (a short, high fold overshot by 3.5 mm: found by hypothesis in CI).
    assert table_z + lift - 2e-3 <= top <= table_z + lift + 0.01


def test_ik_from_neutral_converges_to_far_targets_regression() -> None:
    # Regression: undamped full Gauss-Newton steps from the neutral pose diverged for targets
    # 0.5 m away; the per-iteration error clamp makes the warm start converge.
    from baxter.kinematics import IKOptions, solve_batch

    _q, ok = solve_batch(
        MODEL.left, np.array([[0.65, 0.25, -0.05]]), NEUTRAL_Q[None], options=IKOptions()
    )
    assert ok[0]


def test_fold_without_motion_is_rejected() -> None:
    with pytest.raises(TrajectoryError, match="nothing to fold"):
        plan_fold(FoldRequest((0.65, 0.3, -0.15), (0.65, 0.3, -0.15), 0.0), NEUTRAL_Q)


def test_zero_lift_drags_along_the_table() -> None:
    plan = plan_fold(FoldRequest((0.65, 0.3, -0.15), (0.65, 0.15, -0.15), 0.0), NEUTRAL_Q)
    arm = MODEL.arm(plan.arm)
    z = arm.fk_position(plan.trajectory.positions[plan.trajectory.phase_mask("lift", "lower")])
    assert np.all(np.abs(z[:, 2] + 0.15) <= 0.01)
