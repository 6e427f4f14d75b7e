"""The cell's limits on a real arm: the speed scale slows the same path down, the workspace
box refuses a fold before anything is sent (the robot receives nothing), and a cell with one
arm plans every fold for it."""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

from baxter.arm_fallback import plan_fold_either_arm
from baxter.backend import FoldRequest
from baxter.cell import WorkspaceBox
from baxter.cell_safety import (
    CellLimitError,
    WorkspaceError,
    check_workspace,
    restrict_arm,
    scaled_model,
)
from baxter.errors import IKError
from baxter.model import default_model
from tests.trees.cell_rig import parked_q

MODEL = default_model()
REQUEST = FoldRequest((0.55, 0.20, -0.2), (0.55, 0.05, -0.2), 0.1)


def _q0() -> np.ndarray:
    q = parked_q()
    return np.array([q[n] for n in MODEL.joint_names])


def test_half_speed_follows_the_same_path_about_twice_as_long() -> None:
    fast = plan_fold_either_arm(REQUEST, _q0(), model=MODEL)
    slow = plan_fold_either_arm(REQUEST, _q0(), model=scaled_model(MODEL, 0.5))
    assert fast.arm == slow.arm
    ratio = slow.duration_s / fast.duration_s
    assert 1.7 < ratio < 2.3
    arm = MODEL.arm(slow.arm)
    v = np.abs(np.asarray(slow.trajectory.velocities))
    assert np.all(v <= 0.5 * arm.v_max + 1e-9)
    assert slow.max_velocity_ratio <= 1.0  # against the scaled limits
    p_fast = arm.fk_positions(np.asarray(fast.trajectory.positions)[-1:])
    p_slow = arm.fk_positions(np.asarray(slow.trajectory.positions)[-1:])
    np.testing.assert_allclose(p_slow, p_fast, atol=1e-3)


def test_workspace_box_refuses_a_fold_that_leaves_it_naming_where() -> None:
    plan = plan_fold_either_arm(REQUEST, _q0(), model=MODEL)
    arm = MODEL.arm(plan.arm)
    check_workspace(plan, arm, WorkspaceBox())  # the default box holds it
    low_ceiling = WorkspaceBox(z_m=(-0.25, -0.15))  # the lift goes 10 cm above the table
    with pytest.raises(WorkspaceError, match=r"gripper's z = .* m is outside \[-0.250, -0.150\] m"):
        check_workspace(plan, arm, low_ceiling)
    with pytest.raises(WorkspaceError, match="nothing was sent to the robot"):
        check_workspace(plan, arm, WorkspaceBox(x_m=(1.0, 1.2)))  # never entered


def test_one_arm_cell_plans_for_it_and_refuses_the_other() -> None:
    assert restrict_arm(REQUEST, ("right",)).arm == "right"
    assert restrict_arm(REQUEST, ("left", "right")).arm is None
    with pytest.raises(
        CellLimitError, match=r"asks for the left arm but the cell allows only right"
    ):
        restrict_arm(replace(REQUEST, arm="left"), ("right",))


@pytest.mark.ros
def test_ros_backend_sends_nothing_for_a_fold_outside_the_box() -> None:
    from baxter.cell import load_cell
    from baxter.cell_backend import ros_backend_for_cell
    from baxter.cell_safety import WorkspaceError as Refused
    from tests.trees.cell_rig import LOOPBACK_CELL, fake_cell

    cell = load_cell(LOOPBACK_CELL)
    cell = replace(cell, robot=replace(cell.robot, workspace=WorkspaceBox(z_m=(-0.25, -0.15))))

    class NoCamera:
        def capture(self) -> np.ndarray:
            raise AssertionError("not asked for")

        def close(self) -> None:
            return None

    with fake_cell(cell, camera=False) as fake:
        backend = ros_backend_for_cell(cell, camera_source=NoCamera())
        try:
            with pytest.raises(Refused):
                backend.execute_fold(REQUEST, progress=lambda *_: None, stop=threading.Event())
        finally:
            backend.close()
        assert fake.robot.received == [] and fake.robot.gripper_commands == []


class NoCamera:
    def capture(self) -> np.ndarray:
        raise AssertionError("not asked for")

    def close(self) -> None:
        return None


def test_the_trajectory_preview_of_a_cell_calls_a_fold_outside_its_box_unreachable() -> None:
    """The operator sees "not reachable" with the reason before SEND (the preview plans as
    the cell's robot will), and the rehearsal plans at the cell's speed."""
    from baxter.cell import Cell
    from baxter.cell_backend import CellDryRun
    from baxter.fold_preview import preview_fold

    cell = Cell()
    low = replace(cell, robot=replace(cell.robot, workspace=WorkspaceBox(z_m=(-0.25, -0.15))))
    rehearsal = CellDryRun(low, camera_source=NoCamera())
    try:
        with pytest.raises(WorkspaceError) as info:
            preview_fold(rehearsal, REQUEST)
        assert isinstance(info.value, IKError)  # what the preview reports as unreachable
        path = preview_fold(CellDryRun(cell, camera_source=NoCamera()), REQUEST)
        assert path is not None
        fast = plan_fold_either_arm(REQUEST, _q0(), model=MODEL)
        assert path.duration_s > 1.7 * fast.duration_s  # at the cell's speed scale 0.5
    finally:
        rehearsal.close()
