"""Planning is bounded: a fold to a point no arm can reach is refused before anything is
sampled, planning has a time budget, and a STOP request ends it (issue 10, finding 4: a point
1e12 px off the image made the planner allocate 207 GiB)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from baxter.arm_fallback import plan_fold_either_arm
from baxter.backend import FoldRequest
from baxter.errors import IKError, TrajectoryError
from baxter.trajectory import PlanOptions

TABLE_Z = -0.2
Q0 = np.zeros(14)
REACHABLE = FoldRequest((0.7, 0.3, TABLE_Z), (0.6, 0.1, TABLE_Z), 0.1)


@pytest.mark.parametrize("far_m", [3.0, 1e3, 1e9, float("inf"), float("nan")])
def test_a_point_out_of_any_arms_reach_is_refused_at_once(far_m: float) -> None:
    t0 = time.monotonic()
    with pytest.raises(IKError, match="out of reach"):
        plan_fold_either_arm(FoldRequest((far_m, 0.0, TABLE_Z), (0.6, 0.1, TABLE_Z), 0.1), Q0)
    assert time.monotonic() - t0 < 1.0


def test_a_stop_request_ends_planning_with_a_reason() -> None:
    with pytest.raises(TrajectoryError, match="planning stopped by the operator"):
        plan_fold_either_arm(REACHABLE, Q0, should_stop=lambda: True)


def test_planning_beyond_its_time_budget_ends_with_a_reason() -> None:
    with pytest.raises(TrajectoryError, match="planning took more than"):
        plan_fold_either_arm(REACHABLE, Q0, options=PlanOptions(time_budget_s=1e-9))
