"""Baxter's URDF and forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from baxter.errors import RobotModelError
from baxter.model import DEFAULT_URDF_PATH, NEUTRAL_Q, default_model, load_model


@pytest.mark.parametrize(("arm", "y_sign"), [("left", 1.0), ("right", -1.0)])
def test_neutral_pose_puts_hand_at_published_position(arm: str, y_sign: float) -> None:
    p = default_model().arm(arm).fk_position(NEUTRAL_Q, "hand")  # type: ignore[arg-type]
    np.testing.assert_allclose(p, [0.634, y_sign * 0.829, 0.219], atol=0.005)


def test_joint_names_limits_and_velocity_spec_values() -> None:
    left = default_model().left
    assert left.joint_names == tuple(
        f"left_{s}" for s in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
    )
    np.testing.assert_allclose(left.v_max, [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
    np.testing.assert_allclose(left.q_min[:2], [-1.70167993878, -2.147])
    np.testing.assert_allclose(left.q_max[3], 2.618)


def test_gripper_frame_is_at_finger_tips_along_hand_z() -> None:
    arm = default_model().left
    T_hand = arm.fk(NEUTRAL_Q, "hand")
    T_grip = arm.fk(NEUTRAL_Q, "gripper")
    np.testing.assert_allclose(T_grip[:3, 3], T_hand[:3, 3] + 0.1577 * T_hand[:3, 2], atol=1e-9)


def test_batched_fk_equals_single_fk() -> None:
    arm = default_model().right
    rng = np.random.default_rng(3)
    Q = arm.q_min + (arm.q_max - arm.q_min) * rng.uniform(size=(5, 7))
    batch = arm.fk(Q)
    for k in range(5):
        np.testing.assert_allclose(batch[k], arm.fk(Q[k]), atol=1e-12)


@pytest.mark.sim
def test_fk_agrees_with_pybullet_on_random_poses() -> None:
    pybullet = pytest.importorskip("pybullet")
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(DEFAULT_URDF_PATH), useFixedBase=True, physicsClientId=client)
        n = pybullet.getNumJoints(body, physicsClientId=client)
        info = [pybullet.getJointInfo(body, i, physicsClientId=client) for i in range(n)]
        joint_idx = {i[1].decode(): i[0] for i in info}
        link_idx = {i[12].decode(): i[0] for i in info}
        assert {"l_gripper_l_finger_joint", "r_gripper_r_finger_joint"} <= set(joint_idx)
        arm = default_model().left
        rng = np.random.default_rng(0)
        for _ in range(3):
            q = arm.q_min + (arm.q_max - arm.q_min) * rng.uniform(size=7)
            for name, v in zip(arm.joint_names, q, strict=True):
                pybullet.resetJointState(body, joint_idx[name], v, physicsClientId=client)
            for frame in ("hand", "gripper"):
                state = pybullet.getLinkState(
                    body,
                    link_idx[f"left_{frame}"],
                    computeForwardKinematics=True,
                    physicsClientId=client,
                )
                np.testing.assert_allclose(state[4], arm.fk_position(q, frame), atol=1e-5)
    finally:
        pybullet.disconnect(client)


def test_missing_urdf_is_a_clear_model_error(tmp_path: object) -> None:
    with pytest.raises(RobotModelError, match="cannot read URDF"):
        load_model("/nonexistent/baxter.urdf")


@pytest.mark.parametrize("frame", ["gripper", "hand"])
@pytest.mark.parametrize("arm", ["left", "right"])
def test_fk_positions_of_many_configurations_equal_the_full_forward_kinematics(
    arm: str, frame: str
) -> None:
    model_arm = default_model().arm(arm)  # type: ignore[arg-type]
    rng = np.random.default_rng(3)
    q = model_arm.q_min + (model_arm.q_max - model_arm.q_min) * rng.uniform(size=(300, 7))
    expected = model_arm.fk_position(q, frame)  # type: ignore[arg-type]
    np.testing.assert_allclose(model_arm.fk_positions(q, frame), expected, atol=1e-12)  # type: ignore[arg-type]
    # one configuration, as (7,) or (1, 7), gives one row
    np.testing.assert_allclose(model_arm.fk_positions(q[0], frame), expected[:1], atol=1e-12)  # type: ignore[arg-type]
