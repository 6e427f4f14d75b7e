"""The gripper path a fold would take, planned before the operator sends it (the paper's
trajectory preview).

Why the planner's own path and not a sketch: what the operator approves must be what the arm
will do. The path comes from the same planning call the execution makes (IK through the
pick, the middle node and the place, timed by ruckig), from the robot's joints now, and is
carried through Baxter's forward kinematics to the tool frame. Planning takes tens to
hundreds of milliseconds, so callers run it in a worker (:mod:`behaviours.path_preview`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from baxter.backend import Arm, FoldRequest
from baxter.model import BaxterModel
from baxter.trajectory import FoldPlan

#: Samples of the previewed path (evenly spaced in time): a smooth curve over the ~3 s the
#: cloth is carried of a ~9 s fold.
PREVIEW_SAMPLES = 120


@runtime_checkable
class FoldPlanner(Protocol):
    """A backend that can plan a fold without moving (all of ours can)."""

    @property
    def model(self) -> BaxterModel: ...

    def plan_fold(self, request: FoldRequest) -> FoldPlan: ...


@dataclass(frozen=True)
class GripperPath:
    """The tool frame's path over a planned fold.

    times_s : (N,) from the start of the fold [s].
    p_world_m : (N, 3) tool-frame positions [m] in the world (= robot base) frame.
    phases : the phase at each sample (``pre_grasp``, ``descend``, ``lift``, ...).
    """

    arm: Arm
    times_s: np.ndarray
    p_world_m: np.ndarray
    phases: tuple[str, ...]

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])


def gripper_path(
    plan: FoldPlan, model: BaxterModel, *, samples: int = PREVIEW_SAMPLES
) -> GripperPath:
    """Sample ``plan``'s trajectory evenly in time and carry it to the tool frame."""
    traj = plan.trajectory
    times = np.linspace(0.0, traj.duration_s, max(2, samples))
    q = np.array([traj.state_at(float(t))[0] for t in times])
    p_world = model.arm(plan.arm).fk_positions(q)
    phases = tuple(traj.phase_at(float(t)) for t in times)
    return GripperPath(plan.arm, times, np.asarray(p_world, dtype=float), phases)


def preview_fold(backend: Any, request: FoldRequest) -> GripperPath | None:
    """The path ``backend`` would take for ``request`` now, or ``None`` when the backend
    cannot plan without moving. Raises what planning raises (IK or trajectory errors: the fold
    is not reachable)."""
    planner = _planner_of(backend)
    if planner is None:
        return None
    plan_fold, model = planner
    return gripper_path(plan_fold(request), model)


def _planner_of(backend: Any) -> tuple[Callable[[FoldRequest], FoldPlan], BaxterModel] | None:
    if isinstance(backend, FoldPlanner):
        return backend.plan_fold, backend.model
    return None
