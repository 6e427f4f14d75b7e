"""Pinned plans: performance work on the planner must not change what it plans.

A plan is pinned by what a fold depends on physically: the arm, the duration [s] (within
1 ms), the sample count, the number of via states, the gripper path deviation [m] and the
gripper's path through space (its length, peak height and mean position [m], each within
10 µm; the IK accepts 0.1 mm, so a drift of the solver shows long before it matters).

Why not the joint positions: the gripper points straight down with its yaw free, and the arm
has a redundant joint, so the joint-space solution is not unique. Across numpy/BLAS builds
(measured here with ``OPENBLAS_CORETYPE=Sandybridge`` and ``Nehalem``) the same plans differ
by up to 0.053 rad in the wrist, i.e. up to 3 degrees of gripper yaw, while the gripper's
position path agrees to 1e-13 m and the durations to 1e-12 s. Pinning joints bit for bit made
this test fail on other CPUs without anything being wrong.
"""

from __future__ import annotations

import numpy as np
import pytest

from baxter.backend import FoldRequest
from baxter.model import NEUTRAL_Q, default_model
from baxter.trajectory import plan_fold

Point = tuple[float, float, float]
Pin = tuple[str, float, int, int, float, float, float, tuple[float, float, float]]

#: (pick, place, lift height, arm or None) -> (arm, duration [s], samples, via states,
#: gripper path deviation [m], gripper path length [m], peak gripper height [m], mean gripper
#: position [m]), all in the robot's base frame.
PINNED: list[tuple[tuple[Point, Point, float, str | None], Pin]] = [
    (
        ((0.65, 0.30, -0.15), (0.65, 0.05, -0.15), 0.15, None),
        ("left", 8.085090, 810, 17, 0.005346, 1.192636, 0.062618, (0.656517, 0.269988, -0.071675)),
    ),
    (
        ((0.65, -0.30, -0.15), (0.65, -0.05, -0.15), 0.10, None),
        (
            "right",
            8.369625,
            838,
            20,
            0.005099,
            1.116905,
            0.062618,
            (0.656412, -0.272761, -0.081252),
        ),
    ),
    (
        ((0.60, 0.10, -0.15), (0.75, 0.25, -0.10), 0.20, "left"),
        ("left", 9.566225, 958, 20, 0.007903, 1.518594, 0.076745, (0.674906, 0.234815, -0.027865)),
    ),
    (
        ((0.70, -0.10, -0.15), (0.60, -0.30, -0.15), 0.05, "right"),
        (
            "right",
            7.022451,
            704,
            14,
            0.004769,
            1.246866,
            0.062618,
            (0.668114, -0.267871, -0.087611),
        ),
    ),
    (
        ((0.55, 0.35, -0.15), (0.78, 0.02, -0.15), 0.25, "left"),
        (
            "left",
            10.149084,
            1016,
            23,
            0.006410,
            1.421322,
            0.100017,
            (0.660343, 0.267834, -0.042587),
        ),
    ),
]

PATH_TOL_M = 1e-5
DURATION_TOL_S = 1e-3


@pytest.mark.parametrize(("case", "expected"), PINNED)
def test_plan_matches_the_pinned_duration_and_gripper_path(
    case: tuple[Point, Point, float, str | None], expected: Pin
) -> None:
    pick, place, lift_m, arm = case
    plan = plan_fold(
        FoldRequest(pick, place, lift_m, arm=arm),  # type: ignore[arg-type]
        np.concatenate([NEUTRAL_Q, NEUTRAL_Q]),
    )
    tr = plan.trajectory
    arm_name, duration_s, samples, n_via, deviation_m, length_m, peak_m, mean_m = expected
    assert plan.arm == arm_name
    assert tr.duration_s == pytest.approx(duration_s, abs=DURATION_TOL_S)
    assert tr.times_s.size == samples
    assert len(plan.waypoint_phases) == n_via
    assert plan.gripper_path_deviation_m == pytest.approx(deviation_m, abs=PATH_TOL_M)
    T_base_gripper = default_model().arm(plan.arm).fk(tr.positions)
    p_base_gripper = T_base_gripper[:, :3, 3]
    path_length_m = float(np.linalg.norm(np.diff(p_base_gripper, axis=0), axis=1).sum())
    assert path_length_m == pytest.approx(length_m, abs=PATH_TOL_M)
    assert float(p_base_gripper[:, 2].max()) == pytest.approx(peak_m, abs=PATH_TOL_M)
    np.testing.assert_allclose(p_base_gripper.mean(axis=0), mean_m, rtol=0, atol=PATH_TOL_M)
