"""What the PyBullet workcell reports through its :class:`~baxter.backend.Telemetry`.

Why a module of its own: the simulation backend calls these few hooks at the points where
something happens (a physics step of a motion, a gripper event, a capture), and everything
else about reporting (the joint order, the gripper closure, rendering the stream frames at
their rate and size, the cloth's ground truth) stays here, out of the physics code.

The clock is the simulation's: ``SimScene.sim_time_s`` [s], advanced by every physics step.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from baxter.backend import (
    Arm,
    CameraFrame,
    GarmentTruth,
    GraspReport,
    GripperCommanded,
    JointStateSample,
    Telemetry,
    TrajectoryStarted,
)
from baxter.sim_scene import SimulationError
from baxter.stream_mirror import StreamMirror

if TYPE_CHECKING:
    from baxter.cloth import Cloth
    from baxter.joint_trajectory import JointTrajectory
    from baxter.sim_scene import SimScene

_log = logging.getLogger(__name__)


def trajectory_kind(trajectory: JointTrajectory) -> str:
    """``brake``, ``move`` (one phase: a park or retreat move) or ``fold``."""
    labels = [span.label for span in trajectory.phases]
    if labels and labels[0] == "brake":
        return "brake"
    return "move" if len(labels) <= 1 else "fold"


class SimReporter:
    """The telemetry of one simulated workcell (see the module docstring).

    ``cloth`` returns the garment on the table (for the stream renderer's copy of it);
    ``mirror_frames``: render the stream frames in a :class:`~baxter.stream_mirror.StreamMirror`
    process (else on the simulation's thread, as also when that process fails).
    """

    def __init__(
        self,
        scene: SimScene,
        *,
        cloth: Callable[[], Cloth | None] = lambda: None,
        mirror_frames: bool = True,
    ) -> None:
        self._scene = scene
        self._cloth = cloth
        self.telemetry = Telemetry(lambda: scene.sim_time_s, simulated=True)
        self._closed = {"left": 0.0, "right": 0.0}
        self._use_mirror = mirror_frames
        self._mirror: StreamMirror | None = None
        # the last step of a motion whose joint state was not due (reported when it ends)
        self._unreported: tuple[Arm, np.ndarray] | None = None

    def _joint_state(self, arm: Arm | None = None, v: np.ndarray | None = None) -> None:
        scene = self._scene
        velocities = np.zeros(14)
        if arm is not None and v is not None:
            velocities[slice(0, 7) if arm == "left" else slice(7, 14)] = v
        self.telemetry.emit(
            JointStateSample(
                stamp_s=scene.sim_time_s,
                positions_rad=np.concatenate([scene.arm_q("left"), scene.arm_q("right")]),
                velocities_rad_s=velocities,
                gripper_closed=(self._closed["left"], self._closed["right"]),
            )
        )

    def trajectory(self, arm: Arm, trajectory: JointTrajectory) -> None:
        """``arm`` starts playing ``trajectory`` now."""
        if self.telemetry.active:
            self.telemetry.emit(
                TrajectoryStarted(
                    self._scene.sim_time_s, arm, trajectory, trajectory_kind(trajectory)
                )
            )

    def stepped(self, arm: Arm, v: np.ndarray) -> None:
        """One physics step of a motion of ``arm`` (joint velocities ``v`` [rad/s]) is done:
        the joint state at the control rate, and a stream frame when one is due."""
        telemetry = self.telemetry
        if not telemetry.active:
            return
        now = self._scene.sim_time_s
        if telemetry.joint_state_due(now):
            self._joint_state(arm, v)
            self._unreported = None
        else:
            self._unreported = (arm, v)
        if telemetry.camera_frame_due(now):
            cam = self._scene.camera
            k = telemetry.camera_scale
            size = (max(16, round(cam.width * k)), max(16, round(cam.height * k)))
            if not self._frame_by_mirror(now, size if k < 1 else None):
                image = self._scene.render(size_px=size if k < 1 else None)
                telemetry.emit(CameraFrame(now, image, "stream"))

    @property
    def mirror(self) -> StreamMirror | None:
        """The stream renderer process, while one runs."""
        return self._mirror

    def motion_done(self) -> None:
        """A motion ended (or stopped): its last joint state, whether or not one was due, so
        that the recording ends where the arm is. Its last frames may still be in the
        renderer; they are all reported before the next capture (every garment ends with one)
        or the close."""
        if self._unreported is not None and self.telemetry.active:
            self._joint_state(*self._unreported)
        self._unreported = None

    def close(self) -> None:
        """End the stream renderer process, if one runs."""
        if self._mirror is not None:
            self._mirror.close()
            self._mirror = None

    def _start_mirror(self) -> None:
        if self._use_mirror and self._mirror is None and self.telemetry.streaming:
            scene = self._scene
            try:
                self._mirror = StreamMirror(
                    scene.config, on_frame=self._mirrored_frame, urdf_path=scene.urdf_path
                )
            except SimulationError as exc:
                self._give_up_mirror(exc)

    def _mirrored_frame(self, stamp_s: float, image: np.ndarray) -> None:
        self.telemetry.emit(CameraFrame(stamp_s, image, "stream"))

    def _frame_by_mirror(self, now: float, size: tuple[int, int] | None) -> bool:
        """Ask the renderer process for the frame of this instant; False: render it here."""
        self._start_mirror()
        mirror = self._mirror
        if mirror is None:
            return False
        scene, cloth = self._scene, self._cloth()
        try:
            mirror.show(cloth, scene.table_rgba)
            nodes = None if cloth is None else cloth.node_positions()
            mirror.request(now, scene.robot_joint_positions(), nodes, size)
        except SimulationError as exc:
            self._give_up_mirror(exc)
            return False
        return True

    def _show_mirror(self, cloth: Cloth | None) -> None:
        """Send the renderer the garment now: building its copy takes ~0.2 s, which would
        otherwise hold up the first motion's frames (and the motion, at MAX_IN_FLIGHT)."""
        if self._mirror is None:
            return
        try:
            self._mirror.show(cloth, self._scene.table_rgba)
        except SimulationError as exc:
            self._give_up_mirror(exc)

    def _drain_mirror(self) -> None:
        if self._mirror is None:
            return
        try:
            self._mirror.drain()
        except SimulationError as exc:
            self._give_up_mirror(exc)

    def _give_up_mirror(self, exc: SimulationError) -> None:
        _log.warning("%s; rendering the stream frames in the simulation from now on", exc)
        self._use_mirror = False
        self.close()

    def gripper(
        self, arm: Arm, *, closed: bool, grasped_vertices: int | None, p_world_tip: np.ndarray
    ) -> None:
        """The gripper of ``arm`` closed (having taken ``grasped_vertices``) or opened."""
        self._closed[arm] = 1.0 if closed else 0.0
        if not self.telemetry.active:
            return
        now = self._scene.sim_time_s
        self.telemetry.emit(GripperCommanded(now, arm, closed))
        if closed:
            tip = tuple(float(c) for c in p_world_tip)
            self.telemetry.emit(GraspReport(now, arm, grasped_vertices, (tip[0], tip[1], tip[2])))

    def opened_all(self) -> None:
        """Both grippers are open (a new garment is laid)."""
        self._closed = {"left": 0.0, "right": 0.0}

    def captured(self, image: np.ndarray, cloth: Cloth | None) -> None:
        """The workflow captured ``image``: the joints, the image and the cloth's ground truth."""
        if not self.telemetry.active:
            return
        self._drain_mirror()
        self._start_mirror()  # before the first motion, so that it is ready for its frames
        self._show_mirror(cloth)
        now = self._scene.sim_time_s
        self._joint_state()
        self.telemetry.emit(CameraFrame(now, image, "capture"))
        if cloth is not None:
            self.telemetry.emit(
                GarmentTruth(now, cloth.ground_truth_parts_world(), cloth.positions_world())
            )
