"""Pinned plans: performance work on the planner must not change what it plans.

The figures below were computed with the planner of commit 8c3cf60 (before the speed-ups of
the planning benchmark). A plan is pinned by its arm, duration, sample count and integer
checksums of its positions and velocities rounded to 1e-6 rad (rad/s), weighted by the index
so that a reordering shows too. Any drift in IK, via states, ruckig timing or sampling that
moves a sample by a micro-radian fails here. If the planner's behaviour is changed on purpose,
recompute the figures and say why in the commit.

Why performance work must keep the arithmetic bit for bit: ruckig's choice between equally
valid profiles of a non-limiting joint can flip on a 1e-15 change of a segment's boundary
state (measured: a 7e-15 rad change of a via point moved samples by up to 0.03 rad). So the IK and
via-state arithmetic is kept operation for operation, and these pins hold for a given build of
numpy, its BLAS and ruckig (computed with numpy 2.4, OpenBLAS, ruckig 0.19.4); on another
build, check the plans' limits and shape, then recompute the pins.
"""

from __future__ import annotations

import numpy as np
import pytest

from baxter.backend import FoldRequest
from baxter.model import NEUTRAL_Q
from baxter.trajectory import plan_fold

Point = tuple[float, float, float]

#: (pick, place, lift height, arm or None) -> (arm, duration [s], samples, position checksum,
#: velocity checksum, via point count, gripper path deviation [m]).
PINNED: list[
    tuple[tuple[Point, Point, float, str | None], tuple[str, float, int, int, int, int, float]]
] = [
    (
        ((0.65, 0.30, -0.15), (0.65, 0.05, -0.15), 0.15, None),
        ("left", 8.085090033, 810, 38158096363, -3696496493, 17, 0.0053463),
    ),
    (
        ((0.65, -0.30, -0.15), (0.65, -0.05, -0.15), 0.10, None),
        ("right", 8.369625237, 838, 89750314167, 5357200591, 20, 0.0050995),
    ),
    (
        ((0.60, 0.10, -0.15), (0.75, 0.25, -0.10), 0.20, "left"),
        ("left", 9.56622488, 958, 42283302831, -2725771559, 20, 0.0079025),
    ),
    (
        ((0.70, -0.10, -0.15), (0.60, -0.30, -0.15), 0.05, "right"),
        ("right", 7.022451498, 704, 75069051682, 3275458604, 14, 0.0047694),
    ),
    (
        ((0.55, 0.35, -0.15), (0.78, 0.02, -0.15), 0.25, "left"),
        ("left", 10.149084486, 1016, 46635785638, -4256290992, 23, 0.0064098),
    ),
]


def _checksum(values: np.ndarray) -> int:
    micro = np.round(values * 1e6).astype(np.int64)
    weights = (np.arange(micro.size) % 97 + 1).reshape(micro.shape)
    return int(np.sum(micro * weights))


@pytest.mark.parametrize(("case", "expected"), PINNED)
def test_plan_matches_the_figures_pinned_before_the_speed_ups(
    case: tuple[Point, Point, float, str | None],
    expected: tuple[str, float, int, int, int, int, float],
) -> None:
    pick, place, lift_m, arm = case
    plan = plan_fold(
        FoldRequest(pick, place, lift_m, arm=arm),  # type: ignore[arg-type]
        np.concatenate([NEUTRAL_Q, NEUTRAL_Q]),
    )
    tr = plan.trajectory
    arm_name, duration_s, samples, pos_sum, vel_sum, n_via, deviation_m = expected
    assert plan.arm == arm_name
    assert tr.duration_s == pytest.approx(duration_s, abs=1e-9)
    assert tr.times_s.size == samples
    assert len(plan.waypoint_phases) == n_via
    assert _checksum(tr.positions) == pos_sum
    assert _checksum(tr.velocities) == vel_sum
    assert plan.gripper_path_deviation_m == pytest.approx(deviation_m, abs=1e-7)
