"""The default execution backend: Baxter folds a simulated garment in PyBullet.

What it does with a :class:`~baxter.backend.FoldRequest`: plan the pick-lift-place motion from
the current joints (:func:`baxter.trajectory.plan_fold`: IK + ruckig timing), then play the
trajectory in *simulated* time: at every physics step the arm's joints are set to the
trajectory's state at that instant (kinematic control, exactly the planned motion), the physics
advances the cloth, and the gripper events close/open the gripper, which anchors/releases the
cloth nodes between the finger tips. After the fold the arm returns to its park pose, out of
the overhead camera's view, so the next image shows the garment unoccluded.

Why simulated time: the workflow wants results, not a real-time show; the cloth simulation
runs a few times faster than real time on one core at the default mesh and step. Wall-clock
figures are kept in :attr:`PyBulletBackend.stats` (and ``benchmarks/sim_speed.py``).

Operator stop: ``stop`` is checked at every physics step. When it is set, the arm brakes from
its current state (position, velocity, acceleration) to rest with ruckig's velocity interface
(:func:`baxter.braking.braking_trajectory`, the same brake the real robot gets:
jerk-limited, within the limits), the gripper opens so the garment drops, and
:class:`~baxter.backend.FoldResult` comes back with ``completed=False``.

Thread safety: PyBullet clients are not thread-safe, so every method takes one lock; the
behaviour tree calls them from its worker thread.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from dataclasses import fields as dataclass_fields
from typing import TYPE_CHECKING, Any

import numpy as np

from baxter.backend import (
    LAY_CENTRE_JITTER_M,
    LAY_YAW_JITTER_DEG,
    Arm,
    FoldRequest,
    FoldResult,
    GarmentLayout,
    ProgressCallback,
    Telemetry,
)
from baxter.cloth import Cloth, ClothParams, garment_to_world, triangulate_outline
from baxter.cloth_texture import fabric_texture, parse_pattern, second_colour
from baxter.sim_scene import SceneConfig, SimScene, park_q
from baxter.sim_telemetry import SimReporter
from skeleton.camera import CameraModel
from skeleton.errors import InputError

if TYPE_CHECKING:
    from baxter.cloth_grasp import FoldGrasp
    from baxter.fold_fidelity import FoldFidelity
    from baxter.joint_trajectory import JointTrajectory
    from baxter.model import ArmModel, BaxterModel
    from baxter.trajectory import FoldPlan, PlanOptions
    from skeleton.garment_shapes import GarmentShape

_log = logging.getLogger(__name__)

#: Saturated garment colours (RGBA) a new garment is drawn from; the table is a light neutral.
GARMENT_COLOURS: tuple[tuple[float, float, float, float], ...] = (
    (0.15, 0.30, 0.75, 1.0),  # blue
    (0.75, 0.15, 0.15, 1.0),  # red
    (0.10, 0.50, 0.25, 1.0),  # green
    (0.45, 0.20, 0.55, 1.0),  # purple
    (0.85, 0.45, 0.10, 1.0),  # orange
    (0.10, 0.45, 0.50, 1.0),  # teal
)

#: Table surfaces the scene switches between so that the garment always stands out (a user puts
#: a dark cloth under a white shirt): light beech, dark walnut, mid grey, and a green cutting
#: mat, the one surface that stands out from both white and black (a white shirt with a black
#: print lost its print to the grey table's outline).
TABLE_COLOURS: tuple[tuple[float, float, float, float], ...] = (
    (0.80, 0.76, 0.70, 1.0),
    (0.30, 0.22, 0.16, 1.0),
    (0.42, 0.44, 0.47, 1.0),
    (0.20, 0.42, 0.30, 1.0),
)

#: A grasped cloth node farther than this from the gripper when it opens has left the
#: fingers on the way [m]: the held nodes are anchored to the grasp proxy at the finger tips,
#: so they stay within millimetres of it unless the anchoring failed.
DROP_DISTANCE_M = 0.10

#: Smallest CIE76 colour difference (Lab) between garment and table before the table changes.
MIN_TABLE_CONTRAST_LAB = 30.0


def _lab(rgb: tuple[float, ...]) -> np.ndarray:
    from skimage.color import rgb2lab

    return np.asarray(rgb2lab(np.asarray(rgb[:3], dtype=float).reshape(1, 1, 3))).reshape(3)


def table_colour_for(
    garment_rgb: tuple[float, ...],
    current: tuple[float, float, float, float],
    *,
    pattern_rgb: tuple[float, ...] | None = None,
) -> tuple[float, float, float, float]:
    """``current`` if every colour of the garment contrasts with it enough, else the one of
    :data:`TABLE_COLOURS` whose smallest contrast to them is largest (colours in 0..1).

    The pattern's second colour counts too: white dots on a beige table vanish into it, and
    the segmentation then cuts the garment into pieces, as it would on a real table.
    """
    colours = [_lab(garment_rgb)] + ([_lab(pattern_rgb)] if pattern_rgb is not None else [])

    def contrast(table: tuple[float, ...]) -> float:
        t = _lab(table)
        return min(float(np.linalg.norm(t - c)) for c in colours)

    if contrast(current) >= MIN_TABLE_CONTRAST_LAB:
        return current
    return max(TABLE_COLOURS, key=contrast)


@dataclass(frozen=True)
class SimOptions:
    """Settings of the simulated workcell and of how motions are played.

    mesh_edge_m : target triangle edge of the garment mesh [m] (coarser = faster).
    settle_max_s / settle_speed_mps : a new garment is simulated until no vertex moves faster
        than ``settle_speed_mps`` [m/s], for at most ``settle_max_s`` [s] of simulated time.
    jaw_reach_m / jaw_depth_m : the gripper holds the cloth within ``jaw_depth_m`` of the line
        through the pick point across the fold direction, up to ``jaw_reach_m`` from the pick
        along it, as far as the cloth runs on from the pinch (:mod:`baxter.cloth_grasp`).
    jaw_follow_edge_m : the jaws also hold the cloth's edge where it curves away from the jaw
        line towards the place point by up to this much (a skirt's hem, whose arc sags up to
        6 cm; 0 turns it off).
    grasp_radius_m : the cloth within this distance of the pick point is what the gripper
        pinches first (all its layers); the place height and the fold's ideal use it too.
    check_every_steps : the cloth stability guard runs every this many physics steps.
    park_after_fold : return the arm to its park pose (out of the camera's view) after a fold.
    pin_at_rest / rest_still_s : once the gripper has let go of the cloth and no vertex has
        moved faster than ``settle_speed_mps`` for ``rest_still_s`` [s], the cloth is held
        where it lies (:meth:`baxter.cloth.Cloth.pin`) until the gripper next closes on it:
        PyBullet's flap laid on a layer otherwise creeps through it while it lies still
        (trousers, a leg onto the other: on top 1.00 after the release, 0.60 after the
        parking, 0.42 when the next fold's jaws closed; ``docs/simulation.md``). 0.2 s: a
        trouser leg folded onto its waist (tuning seed 21) lay still for 0.2 s after the
        release and then sank through the waist within a second (on top 1.00 -> 0.67 with
        0.3 s, the sinking vertices moving faster than 3 cm/s).
    reach_depth_m / fit_to_reach : Baxter's top-down reach on the table spans only about 0.55 m
        in x (towards/away from it, x = 0.22..0.78 m), and skeleton end nodes sit on the
        outline a few cm beyond the parts, so with ``fit_to_reach`` a garment longer than
        ``reach_depth_m`` (neck/waist to hem/leg ends; adult trousers are 0.9 m, T-shirts
        0.6 m) is scaled down to that length; otherwise its ends would be out of reach.
        (Turning it by 90 degrees would fit the reach too, but the skeleton pipeline expects
        garments roughly upright.)
    max_realtime_factor : when set, motions are played no faster than this many simulated
        seconds per wall second (1.0 = the real robot's pace), so a headset operator watching
        the camera sees the robot move as it would, and has time to press STOP mid-motion.
        ``None`` (default) plays as fast as the physics steps.
    class_cloth : ``(garment class, ClothParams field, value)`` settings of one class's cloth
        that differ from ``cloth`` (:meth:`cloth_for`). The skirt's damping is 0.2: its hem
        is folded onto its waist as one flap 0.4-0.5 m wide, which at 0.1 sank into the layer
        below after the release (on top 0.41-0.42 at worst on seeds 500-509 and 600-609,
        0.71-0.88 at 0.2), while 0.2 for every class broke folds onto a stack and a trouser leg
        onto the waist (``docs/simulation.md``).
    """

    scene: SceneConfig = field(default_factory=SceneConfig)
    cloth: ClothParams = field(default_factory=ClothParams)
    mesh_edge_m: float = 0.035
    settle_max_s: float = 1.5
    settle_speed_mps: float = 0.03
    jaw_reach_m: float = 0.5
    jaw_depth_m: float = 0.02
    jaw_follow_edge_m: float = 0.08
    grasp_radius_m: float = 0.035
    check_every_steps: int = 4
    park_after_fold: bool = True
    pin_at_rest: bool = True
    rest_still_s: float = 0.2
    reach_depth_m: float = 0.48
    fit_to_reach: bool = True
    max_realtime_factor: float | None = None
    class_cloth: tuple[tuple[str, str, float], ...] = (("skirt", "damping_stiffness", 0.2),)

    def cloth_for(self, garment_class: str) -> ClothParams:
        """The cloth settings of a garment of ``garment_class``: ``cloth`` with that class's
        ``class_cloth`` entries."""
        changes: dict[str, Any] = {n: v for cls, n, v in self.class_cloth if cls == garment_class}
        return replace(self.cloth, **changes) if changes else self.cloth

    def __post_init__(self) -> None:
        if self.max_realtime_factor is not None and not self.max_realtime_factor > 0:
            raise InputError(
                f"max_realtime_factor must be > 0 (or None), got {self.max_realtime_factor}"
            )
        if not 0.01 <= self.mesh_edge_m <= 0.2:
            raise InputError(f"mesh_edge_m must be in [0.01, 0.2] m, got {self.mesh_edge_m}")
        if self.settle_max_s < 0 or self.settle_speed_mps <= 0:
            raise InputError("settle_max_s must be >= 0 and settle_speed_mps > 0")
        if not self.jaw_follow_edge_m >= 0:
            raise InputError(f"jaw_follow_edge_m must be >= 0, got {self.jaw_follow_edge_m}")
        for name in ("jaw_reach_m", "jaw_depth_m", "grasp_radius_m"):
            if not getattr(self, name) > 0:
                raise InputError(f"SimOptions.{name} must be > 0, got {getattr(self, name)}")
        if not self.rest_still_s >= 0:
            raise InputError(f"rest_still_s must be >= 0, got {self.rest_still_s}")
        if self.check_every_steps < 1:
            raise InputError(f"check_every_steps must be >= 1, got {self.check_every_steps}")
        fields = {f.name for f in dataclass_fields(ClothParams)}
        for cls, name, _value in self.class_cloth:
            if name not in fields:
                raise InputError(
                    f"SimOptions.class_cloth: {cls}'s {name!r} is not a ClothParams setting "
                    f"(one of {', '.join(sorted(fields))})"
                )
        for cls in {cls for cls, _name, _value in self.class_cloth}:
            self.cloth_for(cls)  # ClothParams checks the values


@dataclass
class SimStats:
    """Simulated and wall-clock time spent stepping the physics (for speed reports)."""

    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    steps: int = 0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf


def _no_progress(phase: str, fraction: float) -> None:
    return None


def joint_move_trajectory(
    arm: ArmModel, q0: np.ndarray, q1: np.ndarray, *, dt_s: float, label: str = "retreat"
) -> JointTrajectory:
    """A jerk-limited point-to-point joint motion from rest at ``q0`` to rest at ``q1``."""
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    from baxter.errors import TrajectoryError
    from baxter.joint_trajectory import JointTrajectory, PhaseSpan

    otg = Ruckig(7)
    inp = InputParameter(7)
    inp.current_position = np.asarray(q0, dtype=float).tolist()
    inp.current_velocity = [0.0] * 7
    inp.current_acceleration = [0.0] * 7
    inp.target_position = np.asarray(q1, dtype=float).tolist()
    inp.target_velocity = [0.0] * 7
    inp.target_acceleration = [0.0] * 7
    inp.max_velocity = arm.v_max.tolist()
    inp.max_acceleration = arm.a_max.tolist()
    inp.max_jerk = arm.j_max.tolist()
    traj = Trajectory(7)
    result = otg.calculate(inp, traj)
    if result not in (Result.Working, Result.Finished):
        raise TrajectoryError(f"ruckig could not time the move to {np.round(q1, 3)}: {result}")
    duration = max(float(traj.duration), dt_s)
    times = np.linspace(0.0, duration, max(2, math.ceil(duration / dt_s) + 1))
    states = [traj.at_time(float(t)) for t in times]
    return JointTrajectory(
        joint_names=arm.joint_names,
        times_s=times,
        positions=np.array([s[0] for s in states]),
        velocities=np.array([s[1] for s in states]),
        accelerations=np.array([s[2] for s in states]),
        phases=(PhaseSpan(label, 0.0, float(times[-1])),),
    )


class PyBulletBackend:
    """:class:`~baxter.backend.ExecutionBackend` on a simulated Baxter and a cloth garment.

    Parameters
    ----------
    options : scene, cloth and playback settings.
    model : Baxter's kinematic model (default: the URDF the scene loads).
    plan_options : options of :func:`baxter.trajectory.plan_fold`.
    """

    def __init__(
        self,
        options: SimOptions | None = None,
        *,
        model: BaxterModel | None = None,
        plan_options: PlanOptions | None = None,
    ) -> None:
        from baxter.model import default_model

        self.options = options if options is not None else SimOptions()
        self.model = model if model is not None else default_model()
        self.plan_options = plan_options
        self.scene = SimScene(self.options.scene, urdf_path=str(self.model.urdf_path))
        self.cloth: Cloth | None = None
        self.shape: GarmentShape | None = None
        self.stats = SimStats()
        self.last_plan: FoldPlan | None = None
        #: the braking motion of the last stop (for inspection), None before any stop
        self.last_brake: JointTrajectory | None = None
        self.grasped_vertices = 0
        #: (K, 3) where the cloth vertices the gripper closed on last lay when it closed [m]
        #: (empty before any grasp): how many layers it held shows in their heights
        self.p_world_grasped = np.empty((0, 3))
        #: indices of those vertices: the fold's ideal carries what the grasp held
        self._held_vertices = np.empty(0, dtype=np.int64)
        #: the last completed fold's figures against its ideal fold, None before any
        self.last_fidelity: FoldFidelity | None = None
        self._fold_direction_xy: np.ndarray | None = None
        self._fold_grasp: FoldGrasp | None = None
        #: what the workcell reports (joint states, trajectories, grippers, frames, truth)
        self.reporter = SimReporter(self.scene, cloth=lambda: self.cloth)
        self._grasp_failure = ""
        #: since the gripper let go: the vertices at the last check and how long [s] no vertex
        #: has moved faster than ``settle_speed_mps`` (None: not watching for rest)
        self._rest_watch: tuple[np.ndarray, float] | None = None
        self._lock = threading.RLock()

    # -- ExecutionBackend -----------------------------------------------------------------------

    def camera(self) -> CameraModel:
        return self.scene.camera

    def capture_image(self) -> np.ndarray:
        """The overhead camera's current RGB image (H, W, 3) uint8."""
        with self._lock:
            image = self.scene.render()
            self.reporter.captured(image, self.cloth)
            return image

    @property
    def telemetry(self) -> Telemetry:
        """:class:`~baxter.backend.TelemetrySource`: stamped on the simulation's clock."""
        return self.reporter.telemetry

    def close(self) -> None:
        with self._lock:
            self.reporter.close()
            self.scene.close()

    def joint_state(self) -> dict[str, float]:
        """Commanded positions [rad] of all 14 arm joints, by name."""
        with self._lock:
            state: dict[str, float] = {}
            for arm in ("left", "right"):
                names = self.model.arm(arm).joint_names
                state.update(zip(names, self.scene.arm_q(arm).tolist(), strict=True))
            return state

    def execute_fold(
        self,
        request: FoldRequest,
        *,
        progress: ProgressCallback = _no_progress,
        stop: threading.Event | None = None,
    ) -> FoldResult:
        """Plan and play one fold; brakes and returns ``completed=False`` when ``stop`` is set.

        Raises
        ------
        IKError, TrajectoryError : the fold cannot be planned (nothing moved).
        ClothSimulationError : the cloth simulation blew up.
        """
        stop = stop if stop is not None else threading.Event()
        with self._lock:
            if self.cloth is not None and self.cloth.is_grasped:
                self.cloth.release()
            plan = self._plan(request, should_stop=stop.is_set)
            self.last_plan = plan
            self.last_fidelity = None
            arm = plan.arm
            self.grasped_vertices = 0
            self.p_world_grasped = np.empty((0, 3))
            self._held_vertices = np.empty(0, dtype=np.int64)
            p_world_before = None if self.cloth is None else self.cloth.positions_world()
            self._fold_direction_xy = np.subtract(request.p_world_place, request.p_world_pick)[:2]
            self._fold_grasp = None
            self._grasp_failure = ""
            t_stop = self._play(arm, plan.trajectory, progress=progress, stop=stop)
            if t_stop is not None:
                braked = self._brake(arm, plan.trajectory, t_stop, progress)
                if self.cloth is not None:
                    self.cloth.release()
                self.scene.set_gripper(arm, closed=False)
                self._report_gripper(arm, close=False)
                return replace(
                    plan.result(completed=False, duration_s=t_stop + braked),
                    grasped_vertices=self.grasped_vertices,
                )
            if self.options.park_after_fold:
                park = joint_move_trajectory(
                    self.model.arm(arm), self.scene.arm_q(arm), park_q(arm), dt_s=self.scene.dt_s
                )
                t_park = self._play(arm, park, progress=lambda ph, f: progress(ph, 1.0), stop=stop)
                if t_park is not None:  # the fold itself is complete; only the parking stops
                    self._brake(arm, park, t_park, progress)
            if self.cloth is not None and p_world_before is not None:
                self.last_fidelity = self.fidelity_now(request, p_world_before)
                self._note_poor_fold(self.last_fidelity)
            progress("done", 1.0)
            return replace(
                plan.result(completed=True),
                fidelity_iou=None if self.last_fidelity is None else self.last_fidelity.iou,
                grasped_vertices=self.grasped_vertices,
                failure=self._grasp_failure,
            )

    def fidelity_now(self, request: FoldRequest, p_world_before: np.ndarray) -> FoldFidelity:
        """The fold's figures against its ideal (:func:`baxter.fold_fidelity.measure_fold`) for
        the cloth as it lies now and the cloth the fold's grasp held: what :meth:`execute_fold`
        reports after parking, and what a progress callback can watch during the fold (a flap
        that goes into the layer below may do so while carried or lying still afterwards)."""
        from baxter.fold_fidelity import measure_fold

        cloth = self.cloth
        if cloth is None:  # pragma: no cover - checked by the caller
            raise InputError("no garment on the table")
        fidelity = measure_fold(
            cloth.mesh.vertices_m,
            cloth.mesh.triangles,
            p_world_before,
            cloth.positions_world(),
            np.asarray(request.p_world_pick),
            np.asarray(request.p_world_place),
            reach_m=self.options.grasp_radius_m,
            held=self._held_vertices,
        )
        _log.info(
            "fold fidelity: IoU %.3f, on top %s, residual stretch %.3f (%d vertices grasped)",
            fidelity.iou,
            "n/a" if fidelity.on_top_fraction is None else f"{fidelity.on_top_fraction:.2f}",
            fidelity.residual_stretch,
            self.grasped_vertices,
        )
        return fidelity

    def _note_poor_fold(self, fidelity: FoldFidelity) -> None:
        """A fold far from its ideal (IoU below :data:`~baxter.fold_fidelity.MIN_FOLD_IOU`) is
        an execution failure, unless the grasp already failed (that is the cause)."""
        from baxter.fold_fidelity import MIN_FOLD_IOU

        if fidelity.iou < MIN_FOLD_IOU and not self._grasp_failure:
            self._grasp_failure = (
                f"folded far from the ideal fold: silhouette IoU {fidelity.iou:.2f} "
                f"< {MIN_FOLD_IOU}"
            )

    def plan_fold(self, request: FoldRequest) -> FoldPlan:
        """:class:`~baxter.fold_preview.FoldPlanner`: the plan :meth:`execute_fold` would play
        now, the robot unmoved."""
        with self._lock:
            return self._plan(request)

    def _plan(
        self, request: FoldRequest, *, should_stop: Callable[[], bool] | None = None
    ) -> FoldPlan:
        """Plan the fold from the current joints; an arm choice that cannot reach the whole
        path falls back to the other arm (:func:`baxter.arm_fallback.plan_fold_either_arm`)."""
        from baxter.arm_fallback import plan_fold_either_arm

        return plan_fold_either_arm(
            self._placed_on_top(request),
            self.joint_state(),
            model=self.model,
            options=self.plan_options,
            should_stop=should_stop,
        )

    def _placed_on_top(self, request: FoldRequest) -> FoldRequest:
        """``request`` with the place point raised so the held cloth is put down on the cloth
        already lying there rather than pushed into it.

        Why: the pick and place points come from the camera at table height. The gripper
        closes at the pick with the cloth up to ``z_pick_top`` above its tip and turns it
        over (:class:`~baxter.cloth_grasp.FoldGrasp`), so at the place the held cloth hangs
        that far *below* the tip. Lowered to the table, it would be dragged into the layers
        lying there, which the self-collision then shoves aside (the whole garment slid, the
        flap lay inside the layer below). So the tip stops where the lowest held layer lies
        one layer spacing (twice the collision margin) above the cloth at the place point.
        """
        if self.cloth is None:
            return request
        pos = self.cloth.positions_world()
        reach = self.options.grasp_radius_m

        def top_z(p_world: tuple[float, float, float]) -> float | None:
            near = np.linalg.norm(pos[:, :2] - np.asarray(p_world[:2]), axis=1) <= reach
            return float(pos[near, 2].max()) if near.any() else None

        z_pick, z_place = top_z(request.p_world_pick), top_z(request.p_world_place)
        if z_pick is None or z_place is None:
            return request
        held_below_tip = max(0.0, z_pick - request.p_world_pick[2])
        spacing = 2.0 * self.cloth.params.collision_margin_m
        x, y, z = request.p_world_place
        return replace(request, p_world_place=(x, y, max(z, z_place + spacing + held_below_tip)))

    def park(self, *, stop: threading.Event | None = None) -> None:
        """Move both arms to their park poses (out of the camera's view) in simulated time."""
        stop = stop if stop is not None else threading.Event()
        with self._lock:
            for arm in ("left", "right"):
                q0 = self.scene.arm_q(arm)
                if np.allclose(q0, park_q(arm), atol=1e-6):
                    continue
                move = joint_move_trajectory(
                    self.model.arm(arm), q0, park_q(arm), dt_s=self.scene.dt_s
                )
                t_stop = self._play(arm, move, progress=_no_progress, stop=stop)
                if t_stop is not None:
                    self._brake(arm, move, t_stop, _no_progress)
                    return

    # -- garments -------------------------------------------------------------------------------

    def reset_garment(
        self,
        garment: GarmentShape | str,
        rng: np.random.Generator | None = None,
        *,
        yaw_rad: float = 0.0,
        centre_m: tuple[float, float] | None = None,
        size_scale: float = 1.0,
        rgba: tuple[float, float, float, float] | None = None,
        pattern: str = "plain",
    ) -> GarmentShape:
        """Lay a new garment flat on the table (removing the old one) and let it settle.

        ``garment`` is a :class:`~skeleton.garment_shapes.GarmentShape` or a class name, whose
        shape is then drawn with ``rng`` (:func:`skeleton.garment_shapes.garment_shape`). The
        garment's centre goes to ``centre_m`` (default: the scene's garment centre) with its
        "up" pointing away from the robot turned counter-clockwise by ``yaw_rad``; garments
        longer than :attr:`SimOptions.reach_depth_m` are scaled to fit (``fit_to_reach``), and
        the returned shape is the one laid. ``rgba`` is the fabric's colour (default: drawn
        from :data:`GARMENT_COLOURS`), ``pattern`` one of ``plain, stripes, dots, print``
        (:mod:`baxter.cloth_texture`). When the colour is too close to the table's, the table
        changes to a contrasting surface (:func:`table_colour_for`). Both arms jump to their
        park poses first (the garment is placed while the robot waits).
        """
        from skeleton.garment_classes import parse_garment_class
        from skeleton.garment_shapes import GarmentShape, garment_shape

        rng = rng if rng is not None else np.random.default_rng(0)
        if isinstance(garment, GarmentShape):
            shape = garment
        else:
            shape = garment_shape(parse_garment_class(str(garment)), rng, size_scale=size_scale)
        pattern_name = parse_pattern(pattern)
        if rgba is None:
            rgba = GARMENT_COLOURS[int(rng.integers(len(GARMENT_COLOURS)))]
        length = shape.extent_m[1]
        if self.options.fit_to_reach and length > self.options.reach_depth_m:
            k = self.options.reach_depth_m / length
            shape = GarmentShape(
                garment_class=shape.garment_class,
                outline_m=shape.outline_m * k,
                parts_m={name: (x * k, y * k) for name, (x, y) in shape.parts_m.items()},
            )
        cfg = self.options.scene
        cx, cy = centre_m if centre_m is not None else cfg.garment_centre_m
        with self._lock:
            if self.cloth is not None:
                self.cloth.remove()
                self.cloth = None
            self._rest_watch = None
            for arm in ("left", "right"):
                self.scene.set_arm_state(arm, park_q(arm))
                self.scene.set_gripper(arm, closed=False)
            self.reporter.opened_all()
            second = None if pattern_name == "plain" else second_colour(np.asarray(rgba[:3]))
            table = table_colour_for(
                rgba,
                self.options.scene.table_rgba,
                pattern_rgb=None if second is None else tuple(float(c) for c in second),
            )
            if table != self.scene.table_rgba:
                self.scene.set_table_colour(table)
            mesh = triangulate_outline(shape.outline_m, edge_m=self.options.mesh_edge_m)
            span = np.ptp(mesh.vertices_m, axis=0)
            texture = fabric_texture(
                pattern_name, size_m=(float(span[0]), float(span[1])), rgb=rgba[:3], rng=rng
            )
            params = self.options.cloth_for(shape.garment_class.value)
            lift = 2 * params.collision_margin_m + 0.002
            T = garment_to_world(
                p_world_centre=(cx, cy, cfg.table_height_m + lift), yaw_rad=yaw_rad
            )
            self.cloth = Cloth(
                self.scene.client_id,
                mesh,
                T_world_garment=T,
                parts_m=shape.parts_m,
                params=params,
                rgba=(1.0, 1.0, 1.0, 1.0),
                texture_rgb=texture,
            )
            self.shape = shape
            self.settle()
        return shape

    def lay_garment(self, garment: GarmentLayout) -> dict[str, tuple[float, float]]:
        """:class:`~baxter.backend.GarmentStage`: lay ``garment`` (:meth:`reset_garment`) and
        return where its parts are in the camera image [px].

        The pose comes from ``garment.seed``: the turn (unless ``rotation_deg`` is given)
        within +-:data:`~baxter.backend.LAY_YAW_JITTER_DEG`, then the centre within
        +-:data:`~baxter.backend.LAY_CENTRE_JITTER_M` of the scene's garment centre; the same
        generator then draws the shape.
        """
        rng = np.random.default_rng(garment.seed)
        jitter = LAY_YAW_JITTER_DEG
        yaw_deg = garment.rotation_deg
        if yaw_deg is None:
            yaw_deg = rng.uniform(-jitter, jitter)
        cx, cy = self.options.scene.garment_centre_m
        dx, dy = rng.uniform(-LAY_CENTRE_JITTER_M, LAY_CENTRE_JITTER_M, size=2)
        rgba = None
        if garment.colour_rgb is not None:
            r, g, b = (c / 255.0 for c in garment.colour_rgb)
            rgba = (r, g, b, 1.0)
        self.reset_garment(
            garment.garment_class.value,
            rng,
            yaw_rad=math.radians(float(yaw_deg)),
            centre_m=(float(cx + dx), float(cy + dy)),
            size_scale=garment.size_scale,
            rgba=rgba,
            pattern=garment.pattern or "plain",
        )
        return self.ground_truth_parts_px()

    def settle(self, *, max_s: float | None = None) -> float:
        """Step until the cloth is at rest (see :class:`SimOptions`); returns the simulated time."""
        max_s = self.options.settle_max_s if max_s is None else max_s
        with self._lock:
            if self.cloth is None:
                return 0.0
            n_check = self.options.check_every_steps
            t = 0.0
            prev = self.cloth.check_stable(self.scene.sim_time_s)
            while t < max_s:
                self._step(n_check)
                t += n_check * self.scene.dt_s
                pos = self.cloth.check_stable(self.scene.sim_time_s)
                self._watch_rest(pos, n_check)
                speed = float(np.linalg.norm(pos - prev, axis=1).max()) / (
                    n_check * self.scene.dt_s
                )
                prev = pos
                if speed < self.options.settle_speed_mps:
                    break
            return t

    def ground_truth_parts_world(self) -> dict[str, tuple[float, float, float]]:
        """Where each semantic part of the garment is now [m] (simulation ground truth)."""
        with self._lock:
            if self.cloth is None:
                raise InputError("no garment on the table; call reset_garment() first")
            return self.cloth.ground_truth_parts_world()

    def ground_truth_parts_px(self) -> dict[str, tuple[float, float]]:
        """The ground-truth parts projected into the camera image ``(x, y)`` [px]."""
        with self._lock:
            if self.cloth is None:
                raise InputError("no garment on the table; call reset_garment() first")
            return self.cloth.ground_truth_parts_px(self.scene.camera)

    # -- playback -------------------------------------------------------------------------------

    def _step(self, n: int) -> None:
        t0 = time.perf_counter()
        self.scene.step(n)
        self.stats.wall_time_s += time.perf_counter() - t0
        self.stats.sim_time_s += n * self.scene.dt_s
        self.stats.steps += n

    def _play(
        self,
        arm: Arm,
        traj: JointTrajectory,
        *,
        progress: ProgressCallback,
        stop: threading.Event,
    ) -> float | None:
        """Play ``traj`` on ``arm`` in simulated time; returns the time of a stop, else None."""
        dt = self.scene.dt_s
        duration = traj.duration_s
        n_steps = max(1, math.ceil(duration / dt - 1e-9))
        events = sorted(traj.gripper_events, key=lambda e: e.time_s)
        next_event = 0
        check = self.options.check_every_steps
        pace = self.options.max_realtime_factor
        wall_start = time.monotonic()
        last_phase = ""
        self.reporter.trajectory(arm, traj)
        for k in range(1, n_steps + 1):
            t = min(k * dt, duration)
            if pace is not None:
                ahead_s = (k - 1) * dt / pace - (time.monotonic() - wall_start)
                if ahead_s > 0:
                    stop.wait(ahead_s)  # wakes at once when the operator stops
            if stop.is_set():
                self.reporter.motion_done()
                return (k - 1) * dt
            q, v, _ = traj.state_at(t)
            self.scene.set_arm_state(arm, q, v)
            if self.cloth is not None and self.cloth.is_grasped and self._fold_grasp is not None:
                tip = self.scene.gripper_position(arm)
                self.scene.move_grasp_proxy(tip, self._fold_grasp.turn_quaternion(tip))
            while next_event < len(events) and events[next_event].time_s <= t + 1e-9:
                self._gripper(arm, close=events[next_event].command == "close")
                self._report_gripper(arm, close=events[next_event].command == "close")
                next_event += 1
            self._step(1)
            self.reporter.stepped(arm, v)
            if self.cloth is not None and k % check == 0:
                self._watch_rest(self.cloth.check_stable(self.scene.sim_time_s), check)
            phase = traj.phase_at(t)
            if phase != last_phase or k % 12 == 0 or k == n_steps:
                progress(phase, t / duration)
                last_phase = phase
        self.reporter.motion_done()
        return None

    def _watch_rest(self, pos: np.ndarray, steps: int) -> None:
        """Pin the cloth (:meth:`Cloth.pin`) once it has lain still for ``rest_still_s``
        since the gripper let go; ``pos`` are its vertices now, ``steps`` physics steps after
        the last call."""
        if self._rest_watch is None or self.cloth is None:
            return
        prev, still_s = self._rest_watch
        dt = steps * self.scene.dt_s
        speed = float(np.linalg.norm(pos - prev, axis=1).max()) / dt
        still_s = still_s + dt if speed < self.options.settle_speed_mps else 0.0
        if still_s >= self.options.rest_still_s:
            self.cloth.pin(self.scene.table_id)
            self._rest_watch = None
            _log.debug("cloth pinned at rest at t=%.2f s", self.scene.sim_time_s)
        else:
            self._rest_watch = (pos, still_s)

    def _brake(
        self, arm: Arm, traj: JointTrajectory, t_s: float, progress: ProgressCallback
    ) -> float:
        from baxter.braking import braking_trajectory

        q, v, a = traj.state_at(t_s)
        brake = braking_trajectory(
            self.model.arm(arm), q, v, a, sample_rate_hz=1.0 / self.scene.dt_s
        )
        self.last_brake = brake
        self._play(arm, brake, progress=lambda ph, f: progress("brake", f), stop=threading.Event())
        # Hold the final pose at rest.
        self.scene.set_arm_state(arm, brake.positions[-1], np.zeros(7))
        return brake.duration_s

    def _gripper(self, arm: Arm, *, close: bool) -> None:
        """Close (grasp the cloth at the finger tips) or open (let it go) ``arm``'s gripper;
        notes in ``_grasp_failure`` a grasp of nothing, or a cloth no longer at the gripper
        when it opens (what the fold's :class:`~baxter.backend.FoldResult` reports).

        The held cloth is anchored to the scene's grasp proxy, not to the gripper link, and
        turned over about the jaw line while it is carried (:mod:`baxter.cloth_grasp`).
        """
        self.scene.set_gripper(arm, closed=close)
        if self.cloth is None:
            return
        tip = self.scene.gripper_position(arm)
        if close:
            self._rest_watch = None
            self._close_on_cloth(tip)
            return
        held = self.cloth.anchored_vertices
        if held.size and not self._grasp_failure:
            gap = float(np.min(np.linalg.norm(self.cloth.positions_world()[held] - tip, axis=1)))
            if gap > DROP_DISTANCE_M:
                self._grasp_failure = (
                    f"dropped the cloth: the grasped cloth was {gap:.3f} m from the gripper "
                    "when it opened"
                )
        self.cloth.release()
        self._fold_grasp = None
        if self.options.pin_at_rest:
            self._rest_watch = (self.cloth.positions_world(), 0.0)

    def _close_on_cloth(self, tip: np.ndarray) -> None:
        """Anchor the cloth the closing fingers at ``tip`` hold to the grasp proxy."""
        from baxter.cloth_grasp import FoldGrasp

        cloth = self.cloth
        if cloth is None:  # pragma: no cover - checked by the caller
            return
        self.scene.move_grasp_proxy(tip)
        direction = self._fold_direction_xy
        if direction is not None and float(np.linalg.norm(direction)) > 1e-6:
            self._fold_grasp = FoldGrasp(tip[:2], direction)
        self.grasped_vertices = cloth.grasp(
            tip,
            body_id=self.scene.grasp_proxy_id,
            link_index=-1,
            radius_m=self.options.grasp_radius_m,
            jaw_direction_xy=direction,
            jaw_reach_m=self.options.jaw_reach_m,
            jaw_depth_m=self.options.jaw_depth_m,
            edge_follow_m=self.options.jaw_follow_edge_m,
        )
        self.p_world_grasped = cloth.positions_world()[cloth.anchored_vertices]
        self._held_vertices = cloth.anchored_vertices.copy()
        _log.info("grasped %d cloth vertices at %s", self.grasped_vertices, np.round(tip, 3))
        if self.grasped_vertices == 0:
            nearest = float(np.min(np.linalg.norm(cloth.positions_world() - tip, axis=1)))
            self._grasp_failure = (
                f"nothing grasped: the gripper closed {nearest:.3f} m from the nearest cloth vertex"
            )

    def _report_gripper(self, arm: Arm, *, close: bool) -> None:
        grasped = self.grasped_vertices if close and self.cloth is not None else None
        tip = self.scene.gripper_position(arm)
        self.reporter.gripper(arm, closed=close, grasped_vertices=grasped, p_world_tip=tip)

    def __enter__(self) -> PyBulletBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
