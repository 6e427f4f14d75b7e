"""Top-down inverse kinematics: accuracy, limits, continuity, clear failures."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from baxter.errors import IKError
from baxter.kinematics import Z_DOWN, choose_arm, ik_path, ik_top_down, jacobian
from baxter.model import NEUTRAL_Q, default_model

MODEL = default_model()


def test_analytic_jacobian_matches_finite_differences() -> None:
    arm = MODEL.left
    rng = np.random.default_rng(1)
    q = arm.q_min + (arm.q_max - arm.q_min) * rng.uniform(size=7)
    T, J = jacobian(arm, q[None])
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        Tp, Tm = arm.fk(q + dq), arm.fk(q - dq)
        np.testing.assert_allclose(J[0, :3, i], (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps), atol=1e-6)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * eps) @ T[0, :3, :3].T
        omega = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(J[0, 3:, i], omega, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(0.45, 0.78),  # (0.80, 0, -0.25) is out of reach: no seed of 2000 converges
    y=st.floats(0.0, 0.40),
    z=st.floats(-0.25, 0.10),
    arm_name=st.sampled_from(["left", "right"]),
)
def test_fk_of_ik_hits_table_targets_within_1mm_inside_limits(
    x: float, y: float, z: float, arm_name: str
) -> None:
    arm = MODEL.arm(arm_name)  # type: ignore[arg-type]
    target = np.array([x, y if arm_name == "left" else -y, z])
    q = ik_top_down(arm, target, NEUTRAL_Q)
    T = arm.fk(q)
    assert np.linalg.norm(T[:3, 3] - target) < 1e-3
    assert T[:3, 2] @ Z_DOWN > np.cos(0.01)
    assert arm.within_limits(q)


def test_unreachable_target_raises_ik_error_naming_the_point() -> None:
    with pytest.raises(IKError, match=r"cannot reach \(2, 0, 0\)"):
        ik_top_down(MODEL.left, [2.0, 0.0, 0.0], NEUTRAL_Q)


def test_path_solutions_are_continuous_and_accurate() -> None:
    arm = MODEL.left
    P = np.linspace([0.6, 0.3, -0.15], [0.7, 0.0, 0.0], 25)
    Q = ik_path(arm, P, NEUTRAL_Q)
    assert np.max(np.abs(np.diff(Q, axis=0))) < 0.2
    assert np.max(np.linalg.norm(arm.fk_position(Q) - P, axis=1)) < 1e-3


def test_choose_arm_prefers_the_arm_on_the_fold_side() -> None:
    q = np.concatenate([NEUTRAL_Q, NEUTRAL_Q])
    assert choose_arm((0.65, 0.35, -0.15), (0.65, 0.15, -0.15), q) == "left"
    assert choose_arm((0.65, -0.35, -0.15), (0.65, -0.15, -0.15), q) == "right"


def test_choose_arm_raises_when_neither_arm_reaches() -> None:
    with pytest.raises(IKError, match="neither arm"):
        choose_arm((1.5, 0.0, -0.15), (1.5, 0.1, -0.15), NEUTRAL_Q)
