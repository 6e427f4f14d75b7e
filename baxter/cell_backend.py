"""The execution backends of a cell file: the ROS 2 robot with the cell's camera and limits,
and the dry-run rehearsal seeing through the cell's camera; and the stage of a real cell,
where a person lays the garments.

Why here: :mod:`baxter.ros_backend` speaks to any robot over ROS 2 and
:mod:`baxter.dry_run_backend` rehearses the simulated workcell; a cell file says which topics,
names, limits and camera a particular lab has, and this module turns it into the backend's
configuration, once, for ``foldtree run``, ``foldtree cell check`` and the tests.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping

import numpy as np

from baxter.backend import FoldRequest, FoldResult, GarmentLayout, ProgressCallback
from baxter.camera_source import CameraSource, open_camera_source
from baxter.cell import Cell
from baxter.cell_safety import CellLimitError, check_workspace, restrict_arm, scaled_model
from baxter.model import BaxterModel, default_model
from baxter.ros_backend import RosBackend, RosBackendConfig
from baxter.trajectory import FoldPlan, PlanOptions
from skeleton.camera import CameraModel
from skeleton.graph import XY


def ros_config_for_cell(cell: Cell, *, node_name: str = "foldtree_baxter") -> RosBackendConfig:
    """The :class:`RosBackendConfig` of ``cell``: its topics, joint names, arms, gripper,
    workspace box and camera model."""
    r, g = cell.robot, cell.gripper
    return RosBackendConfig(
        trajectory_topic=r.trajectory_topic,
        gripper_topic=r.gripper_topic,
        joint_state_topic=r.joint_state_topic,
        image_topic=cell.camera.topic,
        camera_model=cell.camera_model(),
        image_timeout_s=cell.camera.timeout_s,
        node_name=node_name,
        finger_joint=g.finger_joint,
        min_grasp_gap_m=g.min_grasp_gap_m,
        gripper_open_m=g.open_m,
        gripper_closed_m=g.closed_m,
        joint_names=dict(r.joint_names),
        arms=r.arms,
        workspace=r.workspace,
        return_q={arm: safe_start_q(cell, arm) for arm in r.arms},
    )


def safe_start_q(cell: Cell, arm: str) -> tuple[float, ...]:
    """The arm's safe start pose [rad, s0..w2]: the cell's ``[robot.safe_start_q]``, else the
    park pose (out of the overhead camera's view)."""
    from baxter.sim_scene import park_q

    given = cell.robot.safe_start_q.get(arm)
    return given if given is not None else tuple(float(v) for v in park_q(arm))  # type: ignore[arg-type]


def ros_backend_for_cell(
    cell: Cell,
    *,
    camera_source: CameraSource | None = None,
    plan_options: PlanOptions | None = None,
) -> RosBackend:
    """A :class:`RosBackend` for ``cell``: planned at its speed scale (braked with the full
    limits), checked against its workspace box, seeing through ``camera_source`` (default:
    the cell's own, :func:`~baxter.camera_source.open_camera_source`)."""
    source = camera_source if camera_source is not None else open_camera_source(cell)
    model = default_model()
    try:
        return RosBackend(
            config=ros_config_for_cell(cell),
            model=scaled_model(model, cell.robot.speed_scale),
            brake_model=model,
            plan_options=plan_options or PlanOptions(),
            camera_source=source,
        )
    except Exception:
        source.close()
        raise


class CellDryRun:
    """The dry-run robot (:class:`~baxter.dry_run_backend.DryRunBackend`: real planning, no
    physics) behind the cell's camera: images come from the cell's source (a photo folder, a
    render), folds are planned from the park pose with the cell's speed scale, arms and
    workspace box, and nothing moves. A rehearsal of a real cell's run."""

    def __init__(self, cell: Cell, *, camera_source: CameraSource | None = None) -> None:
        from baxter.dry_run_backend import DryRunBackend

        self._cell = cell
        self._camera = cell.camera_model()
        self._dry = DryRunBackend(camera=self._camera)
        self._source = camera_source if camera_source is not None else open_camera_source(cell)
        self.telemetry = self._dry.telemetry
        self._model = scaled_model(default_model(), cell.robot.speed_scale)

    def scale_px_per_m(self) -> float:
        return self._dry.scale_px_per_m()

    def camera(self) -> CameraModel:
        return self._camera

    def capture_image(self) -> np.ndarray:
        return self._source.capture()

    @property
    def model(self) -> BaxterModel:
        """The model the rehearsal plans with: Baxter's at the cell's speed scale."""
        return self._model

    def plan_fold(self, request: FoldRequest) -> FoldPlan:
        """The fold as the cell's robot would plan it from its safe start pose, within the
        cell's limits (refused as on the robot: :class:`~baxter.cell_safety.CellLimitError`);
        also the trajectory preview's plan (:mod:`baxter.fold_preview`)."""
        from baxter.arm_fallback import plan_fold_either_arm

        cell = self._cell
        q_start = np.concatenate([safe_start_q(cell, "left"), safe_start_q(cell, "right")])
        plan = plan_fold_either_arm(
            restrict_arm(request, cell.robot.arms), q_start, model=self._model
        )
        if plan.arm not in cell.robot.arms:
            raise CellLimitError(
                f"only the {plan.arm} arm can make this fold, and the cell allows "
                f"{', '.join(cell.robot.arms)} (robot.arms of the cell file)"
            )
        check_workspace(plan, self._model.arm(plan.arm), cell.robot.workspace)
        return plan

    def execute_fold(
        self, request: FoldRequest, *, progress: ProgressCallback, stop: threading.Event
    ) -> FoldResult:
        """Plan ``request`` within the cell's limits (refused as on the robot), then walk it
        (the dry run plans it again from where its arms are: the same fold)."""
        plan = self.plan_fold(request)
        return self._dry.execute_fold(
            FoldRequest(
                request.p_world_pick, request.p_world_place, request.lift_height_m, plan.arm
            ),
            progress=progress,
            stop=stop,
        )

    def close(self) -> None:
        self._dry.close()
        self._source.close()


class OperatorStage:
    """:class:`~baxter.backend.GarmentStage` of a real cell: a person lays the garment. There
    is nothing to do here and no ground truth; the tree waits for the operator's "garment
    placed" before it captures (:class:`behaviours.operator_waits.WaitForGarmentPlaced`)."""

    confirms_placement = True

    def lay_garment(self, garment: GarmentLayout) -> Mapping[str, XY] | None:
        return None
