"""Planning a fold with whichever arm can execute all of it.

Why: :func:`baxter.kinematics.choose_arm` judges reachability at the pick and place points only.
Near the robot (x below about 0.3 m) one arm reaches those but not the pre-grasp and retreat
points ``approach_height_m`` above them, which the other arm, reaching across the body, does.
Both execution backends (PyBullet and ROS 2) plan through :func:`plan_fold_either_arm` so that
such folds run on the real robot exactly as they do in simulation.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from baxter.backend import Arm, FoldRequest
from baxter.errors import IKError

if TYPE_CHECKING:
    from baxter.model import BaxterModel
    from baxter.trajectory import FoldPlan, PlanOptions

_LOG = logging.getLogger(__name__)

_ARMS: tuple[Arm, Arm] = ("left", "right")

#: Other postures at the pre-grasp point tried, with each arm, when neither arm's path
#: continues from the posture nearest its current joints (``PlanOptions.branch_seeds``).
BRANCH_SEEDS = 64
#: The pre-grasp and retreat height [m] tried last: close to the robot's body (x below about
#: 0.27 m, a trouser or shorts leg folded onto the other) the left arm cannot hold the gripper
#: straight down 10 cm above the table, and the right arm's path from there jumps, while both
#: reach 5 cm up (a grid of such folds, x 0.20-0.26 m, y 0.10-0.26 m, 0.2-0.3 m across: 9 of
#: 30 unplannable with the other postures alone, none with them and 5 cm).
LOW_APPROACH_M = 0.05


def _fallbacks(base: PlanOptions) -> list[PlanOptions]:
    """Plan options to try after ``base`` failed with both arms, least change first: other
    postures at the pre-grasp point, then also a lower pre-grasp point."""
    out: list[PlanOptions] = []
    branches = base if base.branch_seeds > 0 else replace(base, branch_seeds=BRANCH_SEEDS)
    if branches is not base:
        out.append(branches)
    if base.approach_height_m > LOW_APPROACH_M:
        out.append(replace(branches, approach_height_m=LOW_APPROACH_M))
    return out


def plan_fold_either_arm(
    request: FoldRequest,
    q_current: dict[str, float] | np.ndarray,
    *,
    model: BaxterModel | None = None,
    options: PlanOptions | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> FoldPlan:
    """:func:`baxter.trajectory.plan_fold`, retrying with each arm when the arm choice fails.

    A request that names its arm is planned for that arm only (the caller decided). Otherwise
    the planner's own choice is tried first; if it raises :class:`IKError` (a point of the
    path, typically the pre-grasp, is out of that arm's reach), the left and then the right arm
    are planned explicitly and the first that succeeds is returned; if neither does, each arm
    again from other postures at the pre-grasp point (:data:`BRANCH_SEEDS`: near the robot's
    body the posture nearest the current joints can run into a joint limit part way along the
    fold where another posture follows it all), then also with the pre-grasp and retreat
    points lower (:data:`LOW_APPROACH_M`). ``should_stop``: see
    :func:`baxter.trajectory.plan_fold`.

    Raises
    ------
    IKError : no arm can execute the whole path; the message lists every arm's reason.
    TrajectoryError : the motion cannot be timed (not retried: timing does not depend on
        reachability).
    """
    from baxter.trajectory import PlanOptions, plan_fold

    try:
        return plan_fold(request, q_current, model=model, options=options, should_stop=should_stop)
    except IKError as first:
        if request.arm is not None:
            raise
        reasons = [str(first)]
        base = options if options is not None else PlanOptions()
        tries = [(arm, base) for arm in _ARMS]
        for fallback in _fallbacks(base):
            tries += [(arm, fallback) for arm in _ARMS]
        for arm, arm_options in tries:
            try:
                plan = plan_fold(
                    replace(request, arm=arm),
                    q_current,
                    model=model,
                    options=arm_options,
                    should_stop=should_stop,
                )
            except IKError as exc:
                if arm_options is base:
                    reasons.append(f"{arm} arm: {exc}")
                continue
            _LOG.info("arm choice failed (%s); the %s arm executes the fold", first, arm)
            return plan
        raise IKError("no arm can execute the fold: " + " | ".join(reasons)) from first
