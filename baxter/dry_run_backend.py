"""The dry-run backend: rehearse a plan with real motion planning but without cloth physics.

Why: before running a plan on the robot (or spending minutes in the cloth simulation) a
researcher wants to see that every fold of every garment is reachable and what the robot would
do. The dry run renders each garment with the synthetic generator (:mod:`skeleton.synthetic`)
at the camera's true scale, plans every fold with the real planner
(:func:`baxter.trajectory.plan_fold`: IK + ruckig timing, the same as the simulation and the
real robot use) and walks through the planned trajectory, reporting its phases. The cloth does
not move: the "after" image is the garment with the executed folds drawn on it (pick point,
arc to the place point).

``time_scale`` 0 walks the trajectory instantly (tests, quick rehearsals), 1 in real time.
STOP is honoured between samples; the result then says how far the trajectory got.

It is also its own :class:`~baxter.backend.GarmentStage` (:meth:`DryRunBackend.lay_garment`),
laying garments where, and as large as, the PyBullet workcell lays them.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Mapping
from dataclasses import replace

import cv2
import numpy as np

from baxter.backend import (
    LAY_CENTRE_JITTER_M,
    LAY_YAW_JITTER_DEG,
    Arm,
    CameraFrame,
    FoldRequest,
    FoldResult,
    GarmentLayout,
    GarmentTruth,
    GripperCommanded,
    JointStateSample,
    ProgressCallback,
    Telemetry,
    TrajectoryStarted,
)
from baxter.joint_trajectory import JointTrajectory
from baxter.model import BaxterModel, default_model
from baxter.trajectory import FoldPlan
from skeleton.camera import CameraModel
from skeleton.errors import FoldtreeError, InputError
from skeleton.graph import XY

_log = logging.getLogger(__name__)


def _parked() -> np.ndarray:
    """Both arms' joints (14,) in their park poses (left s0..w2, then right) [rad]."""
    from baxter.sim_scene import park_q

    return np.concatenate([park_q("left"), park_q("right")])


def workcell_reach_depth_m() -> float:
    """Baxter's top-down reach on the table in x [m]; longer garments are scaled down to fit.

    Read from the PyBullet backend's ``SimOptions`` so that the dry run lays garments exactly
    as the simulation does, and calls reachable what the simulation folds.
    """
    from baxter.sim_backend import SimOptions

    return float(SimOptions().reach_depth_m)


def workcell_garment_centre_m() -> tuple[float, float]:
    """Where the workcell lays garments on the table (x, y) [m], in the robot's reach."""
    from baxter.sim_scene import SceneConfig

    return SceneConfig().garment_centre_m


def workcell_camera() -> CameraModel:
    """The simulated workcell's overhead camera (the PyBullet scene's, so that a dry run sees
    the garment exactly where the simulation and its reachable workspace put it)."""
    from baxter.sim_scene import SceneConfig

    return SceneConfig().camera_model()


class DryRunBackend:
    """:class:`~baxter.backend.ExecutionBackend` that plans for real and renders garments.

    Parameters
    ----------
    camera
        The overhead camera (default :func:`workcell_camera`).
    time_scale
        0: walk each trajectory instantly; 1: in real time (sleeps in the worker thread).
    """

    def __init__(self, *, camera: CameraModel | None = None, time_scale: float = 0.0) -> None:
        if not (time_scale >= 0 and np.isfinite(time_scale)):
            raise InputError(f"time_scale must be >= 0, got {time_scale!r}")
        self._camera = camera or workcell_camera()
        self._time_scale = float(time_scale)
        self._lock = threading.Lock()
        self._image: np.ndarray | None = None
        self._overlay: np.ndarray | None = None
        self._off_cloth_px: np.ndarray | None = None  # (H, W) distance to the garment [px]
        self._q: np.ndarray | None = None  # (14,) joints: left arm s0..w2, then right arm
        self.folds_planned = 0
        self._parts_px: dict[str, XY] = {}
        self._gripper_closed = [0.0, 0.0]  # left, right
        # the rehearsal's simulated time [s]: each walked trajectory advances it by its duration
        self._sim_time_s = 0.0
        #: what the rehearsal reports, on its simulated clock (:class:`~baxter.backend.Telemetry`)
        self.telemetry = Telemetry(lambda: self._sim_time_s, simulated=True)

    # -- the stage side (laying garments) ---------------------------------------------------
    def scale_px_per_m(self) -> float:
        return 1.0 / self._camera.metres_per_pixel_on_table()

    def lay_garment(self, garment: GarmentLayout) -> dict[str, XY]:
        """:class:`~baxter.backend.GarmentStage`: render ``garment`` on the table; return its
        true part positions [px].

        Like the simulated workcell: garments longer than the reach depth are scaled to fit,
        laid around the workcell's garment centre (+-:data:`~baxter.backend.LAY_CENTRE_JITTER_M`),
        turned by up to +-:data:`~baxter.backend.LAY_YAW_JITTER_DEG`. The length is that of the
        shape actually drawn (a second render with the fitted scale and the same seed draws the
        same shape, scaled), not an estimate.
        """
        from skeleton.synthetic import SyntheticGarment, generate_garment

        cam = self._camera
        gx, gy = workcell_garment_centre_m()

        def render(size_scale: float) -> SyntheticGarment:
            rng = np.random.default_rng(garment.seed)
            dx, dy = rng.uniform(-LAY_CENTRE_JITTER_M, LAY_CENTRE_JITTER_M, size=2)
            centre = cam.world_to_pixel((gx + dx, gy + dy, cam.table_height_m))
            rotation = garment.rotation_deg
            if rotation is None:
                rotation = rng.uniform(-LAY_YAW_JITTER_DEG, LAY_YAW_JITTER_DEG)
            return generate_garment(
                garment.garment_class,
                rng,
                image_size=(cam.width, cam.height),
                rotation_deg=float(rotation),
                scale_px_per_m=self.scale_px_per_m(),
                size_scale=size_scale,
                centre_xy=centre,
                pattern=garment.pattern,  # type: ignore[arg-type]
                colour_rgb=garment.colour_rgb,
            )

        scene = render(garment.size_scale)
        length_m = float(scene.shape.extent_m[1])
        reach_m = workcell_reach_depth_m()
        if length_m > reach_m:
            scene = render(garment.size_scale * reach_m / length_m)
        return self.show_garment(scene.image_rgb, scene.mask, scene.parts_xy)

    def show_garment(
        self, image_rgb: np.ndarray, mask: np.ndarray, parts_px: Mapping[str, XY]
    ) -> dict[str, XY]:
        """Lay a garment whose camera image (H, W, 3) uint8, garment ``mask`` (H, W) bool and
        part positions [px] are known (a rendered garment, or a labelled photo); returns the
        parts. The image must have the camera's size."""
        image = np.asarray(image_rgb)
        if image.shape != (self._camera.height, self._camera.width, 3) or image.dtype != np.uint8:
            raise InputError(
                f"dry run: a garment image must be ({self._camera.height}, "
                f"{self._camera.width}, 3) uint8, the camera's size; "
                f"got {image.shape} {image.dtype}"
            )
        if np.shape(mask) != image.shape[:2]:
            raise InputError(f"dry run: the garment mask {np.shape(mask)} is not the image's size")
        off_cloth = cv2.distanceTransform(
            (~np.asarray(mask, bool)).astype(np.uint8), cv2.DIST_L2, 5
        )
        with self._lock:
            self._image = image.copy()
            self._overlay = image.copy()
            self._parts_px = dict(parts_px)
            self._off_cloth_px = off_cloth
        self._q = _parked()  # the arms wait in their park poses, as in the simulation
        return dict(parts_px)

    # -- ExecutionBackend ---------------------------------------------------------------------
    def camera(self) -> CameraModel:
        return self._camera

    def capture_image(self) -> np.ndarray:
        with self._lock:
            if self._overlay is None:
                raise FoldtreeError("dry run: no garment has been laid yet (lay_garment first)")
            image = self._overlay.copy()
        if self.telemetry.active:
            self._report_capture(image)
        return image

    @property
    def model(self) -> BaxterModel:
        """The robot model the rehearsal plans with (Baxter's, as the simulation's)."""
        return default_model()

    def plan_fold(self, request: FoldRequest) -> FoldPlan:
        """:class:`~baxter.fold_preview.FoldPlanner`: the plan :meth:`execute_fold` would
        walk now (from the joints where the last fold left the arms)."""
        from baxter.arm_fallback import plan_fold_either_arm

        q = self._q if self._q is not None else _parked()
        return plan_fold_either_arm(request, q)

    def execute_fold(
        self, request: FoldRequest, *, progress: ProgressCallback, stop: threading.Event
    ) -> FoldResult:
        from baxter.arm_fallback import plan_fold_either_arm

        if self._q is None:
            # Start where the simulated workcell starts (the park pose, arms out of the
            # camera's view), and plan with the same arm fallback, so that a rehearsal calls
            # reachable exactly what the simulation executes.
            self._q = _parked()
        q = self._q
        progress("planning", 0.0)
        plan = plan_fold_either_arm(request, q)
        self.folds_planned += 1
        traj = plan.trajectory
        times = np.asarray(traj.times_s)
        duration = float(traj.duration_s)
        t_prev = 0.0
        stopped_at: float | None = None
        last_phase = ""
        t_start = self._sim_time_s
        if self.telemetry.active:
            self.telemetry.emit(TrajectoryStarted(t_start, plan.arm, traj, "fold"))
        for i, t in enumerate(times):
            if stop.is_set():
                stopped_at = float(t)
                break
            self._sim_time_s = t_start + float(t)
            if self.telemetry.active:
                self._report_sample(plan.arm, traj, i)
            phase = traj.phase_at(float(t))
            if phase != last_phase or i % 10 == 0:
                progress(phase, float(t) / duration if duration > 0 else 1.0)
                last_phase = phase
            if self._time_scale > 0:
                time.sleep(self._time_scale * max(0.0, float(t) - t_prev))
            t_prev = float(t)
        arm_slice = slice(0, 7) if plan.arm == "left" else slice(7, 14)
        self._sim_time_s = t_start + (duration if stopped_at is None else stopped_at)
        if stopped_at is not None:
            # braked where it was, as the simulation leaves it
            k = int(np.searchsorted(times, stopped_at))
            q[arm_slice] = np.asarray(traj.positions[min(k, len(times) - 1)])
            progress("stopped", stopped_at / duration if duration > 0 else 0.0)
            return plan.result(completed=False, duration_s=stopped_at)
        # back to its park pose after the fold, as the simulation's arm goes: every fold then
        # starts where the simulation's starts, whatever came before it
        if self.telemetry.active:
            self._report_park_move(plan.arm, traj)
        q[arm_slice] = _parked()[arm_slice]
        failure = self._grasp_failure(request)
        if not failure:
            self._draw_fold(request)
        progress("done", 1.0)
        return replace(plan.result(), failure=failure)

    def _grasp_failure(self, request: FoldRequest) -> str:
        """Why the simulation would grasp nothing at the pick point: it lies farther from the
        garment than the simulation's gripper reaches for the nearest cloth node (twice its
        grasp radius); "" when it would grasp. The cloth does not move in a dry run, so only
        the garment as laid counts."""
        from baxter.sim_backend import SimOptions

        with self._lock:
            off_cloth = self._off_cloth_px
        if off_cloth is None:
            return ""
        x, y = self._camera.world_to_pixel(request.p_world_pick)
        h, w = off_cloth.shape
        col, row = min(max(round(x), 0), w - 1), min(max(round(y), 0), h - 1)
        gap_m = float(off_cloth[row, col]) * self._camera.metres_per_pixel_on_table()
        if gap_m <= 2 * SimOptions().grasp_radius_m:
            return ""
        return f"nothing grasped: the pick point is {gap_m:.3f} m from the garment"

    def close(self) -> None:
        with self._lock:
            self._image = self._overlay = self._off_cloth_px = None

    # -- telemetry ------------------------------------------------------------------------------
    def _report_sample(self, arm: str, traj: JointTrajectory, i: int) -> None:
        """Sample ``i`` of ``traj`` is reached (the clock is at it): its gripper events, the
        joint state of both arms, and a stream frame when one is due."""
        side = 0 if arm == "left" else 1
        t_prev = float(traj.times_s[i - 1]) if i > 0 else -1.0
        now = self._sim_time_s
        for event in traj.gripper_events:
            if t_prev < event.time_s <= float(traj.times_s[i]):
                shut = event.command == "close"
                self._gripper_closed[side] = 1.0 if shut else 0.0
                self.telemetry.emit(GripperCommanded(now, "left" if side == 0 else "right", shut))
        q = np.array(self._q if self._q is not None else np.zeros(14), dtype=float)
        v = np.zeros(14)
        q[7 * side : 7 * side + 7] = traj.positions[i]
        v[7 * side : 7 * side + 7] = traj.velocities[i]
        closed = (self._gripper_closed[0], self._gripper_closed[1])
        self.telemetry.emit(JointStateSample(now, q, v, closed))
        if self.telemetry.camera_frame_due(now):
            with self._lock:
                image = None if self._overlay is None else self._overlay.copy()
            if image is not None:
                self.telemetry.emit(CameraFrame(now, self._scaled(image), "stream"))

    def _report_park_move(self, arm: Arm, fold: JointTrajectory) -> None:
        """The arm's move from the fold's end back to its park pose, as the simulation plays
        it (a jerk-limited joint move), so the recorded joint states never jump."""
        from baxter.model import default_model
        from baxter.sim_backend import joint_move_trajectory

        q_end = np.asarray(fold.positions[-1], dtype=float)
        q_park = _parked()[slice(0, 7) if arm == "left" else slice(7, 14)]
        if np.allclose(q_end, q_park, atol=1e-6):
            return
        dt_s = float(fold.times_s[1] - fold.times_s[0]) if len(fold.times_s) > 1 else 0.01
        move = joint_move_trajectory(default_model().arm(arm), q_end, q_park, dt_s=dt_s)
        t_start = self._sim_time_s
        self.telemetry.emit(TrajectoryStarted(t_start, arm, move, "move"))
        for i, t in enumerate(move.times_s):
            self._sim_time_s = t_start + float(t)
            self._report_sample(arm, move, i)

    def _scaled(self, image: np.ndarray) -> np.ndarray:
        k = self.telemetry.camera_scale
        if k >= 1:
            return image
        h, w = image.shape[:2]
        size = (max(16, round(w * k)), max(16, round(h * k)))
        return cv2.resize(image, size, interpolation=cv2.INTER_AREA)

    def _report_capture(self, image: np.ndarray) -> None:
        """A capture: the joints at rest, the image, and where the garment's parts lie."""
        from baxter.sim_scene import park_q

        now = self._sim_time_s
        q = self._q if self._q is not None else np.concatenate([park_q("left"), park_q("right")])
        closed = (self._gripper_closed[0], self._gripper_closed[1])
        self.telemetry.emit(JointStateSample(now, np.array(q, dtype=float), np.zeros(14), closed))
        self.telemetry.emit(CameraFrame(now, image, "capture"))
        with self._lock:
            parts = dict(self._parts_px)
        cam = self._camera
        truth = {name: cam.pixel_to_table(xy) for name, xy in parts.items()}
        self.telemetry.emit(GarmentTruth(now, truth, np.zeros((0, 3))))

    # -- the drawing of executed folds ----------------------------------------------------------
    def _draw_fold(self, request: FoldRequest) -> None:
        cam = self._camera
        pick = cam.world_to_pixel(request.p_world_pick)
        place = cam.world_to_pixel(request.p_world_place)
        with self._lock:
            if self._overlay is None:
                return
            img = self._overlay
            p = (round(pick[0]), round(pick[1]))
            q = (round(place[0]), round(place[1]))
            cv2.circle(img, p, 6, (80, 200, 255), 2, cv2.LINE_AA)
            cv2.arrowedLine(img, p, q, (30, 60, 220), 2, cv2.LINE_AA, tipLength=0.08)
            cv2.circle(img, q, 6, (30, 60, 220), -1, cv2.LINE_AA)
