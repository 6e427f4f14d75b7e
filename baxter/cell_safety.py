"""The limits a cell puts on a real arm before anything moves: the speed scale, the workspace
box and the arms allowed.

Why here and not in the planner: the planner's limits are Baxter's (joint limits, collisions
with its own body and the table); a lab adds its own, from the cell file, on top: a first run
at half speed, a box that keeps the gripper away from a wall or a shelf, one arm only. They
are checked on the finished plan, every 10 ms sample of it, so nothing the check did not see
is sent.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from baxter.backend import FoldRequest
from baxter.cell import WorkspaceBox
from baxter.errors import BackendError, IKError
from baxter.model import ArmModel, BaxterModel
from baxter.trajectory import FoldPlan


class CellLimitError(IKError):
    """A fold the robot could make but the cell file forbids (an arm it does not allow, a
    path leaving its workspace box): not reachable in this cell, like a pose the IK cannot
    reach, so the trajectory preview says so and the fold is an execution failure."""


class WorkspaceError(CellLimitError):
    """A planned fold would take the gripper outside the cell's workspace box."""


def scaled_model(model: BaxterModel, speed_scale: float) -> BaxterModel:
    """``model`` with every joint's velocity limit times ``speed_scale``, its acceleration
    limit times its square and its jerk limit times its cube: a plan timed with it follows the
    same path, ``1 / speed_scale`` times slower."""
    if not 0 < speed_scale <= 1:
        raise BackendError(f"speed_scale must be in (0, 1], got {speed_scale!r}")
    if speed_scale == 1:
        return model

    def arm(a: ArmModel) -> ArmModel:
        return dataclasses.replace(
            a,
            v_max=a.v_max * speed_scale,
            a_max=a.a_max * speed_scale**2,
            j_max=a.j_max * speed_scale**3,
        )

    return dataclasses.replace(model, left=arm(model.left), right=arm(model.right))


def check_workspace(plan: FoldPlan, arm: ArmModel, box: WorkspaceBox) -> None:
    """Raise :class:`WorkspaceError` naming the first sample of ``plan`` whose gripper (finger
    tips) lies outside ``box`` once it has entered it; nothing when all are inside.

    Why "once it has entered": a fold starts where the arm stands, and a parked arm stands
    beside the table, outside the box; its move into the box is the robot's own joint motion
    from a known pose. From the first sample inside on, the whole fold (approach to the
    pre-grasp point included, once inside) must stay inside. A fold that never enters the box
    is refused too."""
    traj = plan.trajectory
    p = arm.fk_positions(np.asarray(traj.positions))
    lo = np.array([box.x_m[0], box.y_m[0], box.z_m[0]])
    hi = np.array([box.x_m[1], box.y_m[1], box.z_m[1]])
    out = np.any((p < lo) | (p > hi), axis=1)
    inside = np.flatnonzero(~out)
    if inside.size == 0:
        k = len(out) - 1
    else:
        later = np.flatnonzero(out[int(inside[0]) :])
        if later.size == 0:
            return
        k = int(inside[0]) + int(later[0])
    why = box.violation(p[k])
    raise WorkspaceError(
        f"the planned {plan.arm} arm fold leaves the cell's workspace box at t = "
        f"{float(traj.times_s[k]):.2f} s ({phase(plan, k)}): the gripper's {why} "
        "(robot.workspace of the cell file); nothing was sent to the robot"
    )


def phase(plan: FoldPlan, k: int) -> str:
    return plan.trajectory.phase_at(float(plan.trajectory.times_s[k]))


def restrict_arm(request: FoldRequest, arms: tuple[str, ...]) -> FoldRequest:
    """``request`` with its arm fixed when the cell allows only one; a request for an arm the
    cell does not allow is refused."""
    if request.arm is not None:
        if request.arm not in arms:
            raise CellLimitError(
                f"the fold asks for the {request.arm} arm but the cell allows only "
                f"{', '.join(arms)} (robot.arms of the cell file)"
            )
        return request
    if len(arms) == 1:
        return dataclasses.replace(request, arm=arms[0])  # type: ignore[arg-type]
    return request
