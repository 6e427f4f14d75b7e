"""The PyBullet scene: Baxter on a fixed base, a table in front of it and an overhead RGB camera.

Why the camera is built from :class:`skeleton.camera.CameraModel`: the skeleton pipeline
back-projects pixels with that model, so the rendered image must follow it exactly. The view
matrix is the inverse of ``T_world_camera`` (with OpenCV's y-down/z-forward axes turned into
OpenGL's y-up/z-backward ones) and the projection matrix is built from ``fx, fy, cx, cy``; a test
renders a marker and checks it lands on :meth:`CameraModel.world_to_pixel`.

Why the robot does not collide: it is driven kinematically (joint states are set from the
trajectory at every physics step), so contacts could only push the cloth around the fingers in
ways a real gripper does not; grasping is modelled by anchoring cloth nodes to the finger tips.

The scene runs in its own PyBullet client in DIRECT mode (no GUI, no global default client), so
several scenes and tests can coexist in one process.

Frames: ``world`` = Baxter's base frame (x forward, y left, z up) [m].
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

import numpy as np

from baxter.backend import Arm
from baxter.errors import BackendError
from skeleton.camera import CameraModel
from skeleton.errors import InputError

#: Arm joints, shoulder to wrist.
_ARM_SUFFIXES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")

#: A pose [rad] per arm (s0..w2) that keeps the arms out of the overhead camera's view: the
#: shoulders swing outwards and the hands are lifted beside the table. The right arm mirrors the
#: left (s0, e0, w0, w2 change sign).
PARK_Q_LEFT: tuple[float, ...] = (0.9, -0.9, 0.0, 1.6, 0.0, 0.9, 0.0)


def park_q(arm: Arm) -> np.ndarray:
    """The observation ("park") pose of one arm [rad], see :data:`PARK_Q_LEFT`."""
    q = np.array(PARK_Q_LEFT, dtype=float)
    if arm == "right":
        q[[0, 2, 4, 6]] *= -1
    return q


class SimulationError(BackendError):
    """The PyBullet scene could not be built (missing URDF, bad configuration)."""


@dataclass(frozen=True)
class SceneConfig:
    """Geometry and rendering settings of the simulated workcell.

    The table top is ``table_height_m`` in the base frame (Baxter's base origin sits about 0.9 m
    above the floor, so -0.2 m is a standard 0.7 m table) and its centre ``table_centre_x_m`` in
    front of the robot. The camera looks straight down from ``camera_height_m`` above the table
    near the garment's usual position, image "up" pointing away from the robot.

    Why these numbers: with the gripper pointing down, Baxter reaches the table plane at
    z = -0.2 m and 10 cm above it (pre-grasp) for x in about [0.2, 0.8] m on its centre line
    and |y| <= 0.6 m further out (``benchmarks/baxter_planning.py --workspace``), so garments
    are laid around x = 0.51 m; the camera looks down at
    ``camera_target_m``, a little further out so that the robot's torso stays outside the
    image, and its view of the table (x in [0.09, 1.02] m, |y| <= 0.62 m) ends inside the
    table top, so the image background is table only. The physics step is 1/240 s because
    the cloth's springs are integrated explicitly (:class:`~baxter.cloth.ClothParams`); the
    table's friction (2.0, times the cloth's) is above the cloth's on itself so a flap slides
    over the layer below without dragging it.
    """

    table_height_m: float = -0.2
    table_centre_x_m: float = 0.57
    table_size_m: tuple[float, float] = (1.06, 1.9)  # extent along world x, y
    garment_centre_m: tuple[float, float] = (0.51, 0.0)
    camera_target_m: tuple[float, float] = (0.555, 0.0)
    camera_height_m: float = 1.05
    camera_fov_y_deg: float = 48.0
    image_size_px: tuple[int, int] = (640, 480)
    physics_dt_s: float = 1.0 / 240.0
    solver_iterations: int = 10
    table_rgba: tuple[float, float, float, float] = (0.80, 0.76, 0.70, 1.0)
    table_friction: float = 2.0
    floor_rgba: tuple[float, float, float, float] = (0.35, 0.35, 0.37, 1.0)

    def __post_init__(self) -> None:
        if not 1e-4 <= self.physics_dt_s <= 0.05:
            raise InputError(f"physics_dt_s must be in [1e-4, 0.05] s, got {self.physics_dt_s}")
        if not (math.isfinite(self.table_friction) and self.table_friction >= 0):
            raise InputError(f"table_friction must be >= 0, got {self.table_friction}")
        if self.solver_iterations < 1:
            raise InputError(f"solver_iterations must be >= 1, got {self.solver_iterations}")
        if self.camera_height_m <= 0.2:
            raise InputError(f"camera_height_m must be > 0.2 m, got {self.camera_height_m}")
        if not 10.0 <= self.camera_fov_y_deg <= 120.0:
            raise InputError(f"camera_fov_y_deg must be in [10, 120], got {self.camera_fov_y_deg}")
        if min(self.image_size_px) < 16:
            raise InputError(f"image_size_px too small: {self.image_size_px}")

    def camera_model(self) -> CameraModel:
        gx, gy = self.camera_target_m
        width, height = self.image_size_px
        return CameraModel.overhead(
            width=width,
            height=height,
            fov_y_deg=self.camera_fov_y_deg,
            p_world_eye=(gx, gy, self.table_height_m + self.camera_height_m),
            p_world_target=(gx, gy, self.table_height_m),
            up_world=(1.0, 0.0, 0.0),
            table_height_m=self.table_height_m,
        )


def view_matrix(camera: CameraModel) -> list[float]:
    """PyBullet's (column-major, OpenGL) view matrix of an OpenCV-convention camera."""
    T_gl_cv = np.diag([1.0, -1.0, -1.0, 1.0])  # OpenGL camera: y up, looking along -z
    T_world_gl = camera.T_world_camera @ T_gl_cv
    V = np.linalg.inv(T_world_gl)
    return [float(x) for x in V.T.reshape(-1)]


def projection_matrix(
    camera: CameraModel, *, near_m: float = 0.05, far_m: float = 5.0
) -> list[float]:
    """PyBullet's (column-major) projection matrix reproducing the pinhole intrinsics.

    Pixel centres are at integer coordinates (``cx = (W - 1) / 2`` is the image centre), so the
    principal point enters as ``cx + 0.5`` against the normalised device coordinates.
    """
    W, H = camera.width, camera.height
    P = np.zeros((4, 4))
    P[0, 0] = 2 * camera.fx / W
    P[0, 2] = 1 - 2 * (camera.cx + 0.5) / W
    P[1, 1] = 2 * camera.fy / H
    # TinyRenderer writes image rows one pixel higher than the OpenGL convention (measured with
    # rendered markers, see tests/test_sim_scene.py), hence + 1.5 rather than + 0.5.
    P[1, 2] = -(1 - 2 * (camera.cy + 1.5) / H)
    P[2, 2] = -(far_m + near_m) / (far_m - near_m)
    P[2, 3] = -2 * far_m * near_m / (far_m - near_m)
    P[3, 2] = -1.0
    return [float(x) for x in P.T.reshape(-1)]


@dataclass
class _ArmHandles:
    joint_indices: list[int]
    finger_indices: list[int]
    finger_open: list[float]
    finger_closed: list[float]
    gripper_link: int
    q: np.ndarray = field(default_factory=lambda: np.zeros(7))


class SimScene:
    """Baxter, a table and an overhead camera in a fresh deformable PyBullet world.

    Parameters
    ----------
    config : geometry and rendering settings.
    urdf_path : Baxter's URDF (default: ``baxter/urdf/baxter.urdf``).
    """

    def __init__(self, config: SceneConfig | None = None, *, urdf_path: str | None = None) -> None:
        import pybullet as p

        self._p = p
        self.config = config if config is not None else SceneConfig()
        self.camera = self.config.camera_model()
        self.client_id: int = p.connect(p.DIRECT)
        if self.client_id < 0:
            raise SimulationError("could not start a PyBullet DIRECT client")
        self.sim_time_s = 0.0
        try:
            self._build(urdf_path)
        except Exception:
            self.close()
            raise

    # -- construction ---------------------------------------------------------------------------

    def _build(self, urdf_path: str | None) -> None:
        p, cid, cfg = self._p, self.client_id, self.config
        p.resetSimulation(p.RESET_USE_DEFORMABLE_WORLD, physicsClientId=cid)
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setPhysicsEngineParameter(
            fixedTimeStep=cfg.physics_dt_s,
            numSolverIterations=cfg.solver_iterations,
            numSubSteps=0,
            physicsClientId=cid,
        )
        # Table: a box whose top is the camera model's table plane.
        sx, sy = cfg.table_size_m
        thickness = 0.04
        half = [sx / 2, sy / 2, thickness / 2]
        centre = [cfg.table_centre_x_m, 0.0, cfg.table_height_m - thickness / 2]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=list(cfg.table_rgba), physicsClientId=cid
        )
        self.table_id = p.createMultiBody(0, col, vis, basePosition=centre, physicsClientId=cid)
        self.table_rgba = cfg.table_rgba
        p.changeDynamics(self.table_id, -1, lateralFriction=cfg.table_friction, physicsClientId=cid)
        # Floor (visual only, 0.9 m below the base frame) so the image background is not white.
        floor_half = [3.0, 3.0, 0.005]
        floor_vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=floor_half, rgbaColor=list(cfg.floor_rgba), physicsClientId=cid
        )
        self.floor_id = p.createMultiBody(
            0, -1, floor_vis, basePosition=[0, 0, -0.93], physicsClientId=cid
        )
        # Baxter.
        if urdf_path is None:
            from baxter.model import DEFAULT_URDF_PATH

            urdf_path = str(DEFAULT_URDF_PATH)
        self.urdf_path = urdf_path
        try:
            self.robot_id = p.loadURDF(
                urdf_path, basePosition=[0, 0, 0], useFixedBase=True, physicsClientId=cid
            )
        except p.error as exc:
            raise SimulationError(
                f"PyBullet could not load the robot URDF {urdf_path}: {exc}"
            ) from exc
        self._joint_index: dict[str, int] = {}
        self._link_index: dict[str, int] = {}
        for j in range(p.getNumJoints(self.robot_id, physicsClientId=cid)):
            info = p.getJointInfo(self.robot_id, j, physicsClientId=cid)
            self._joint_index[info[1].decode()] = j
            self._link_index[info[12].decode()] = j
            p.setCollisionFilterGroupMask(self.robot_id, j, 0, 0, physicsClientId=cid)
        p.setCollisionFilterGroupMask(self.robot_id, -1, 0, 0, physicsClientId=cid)
        # The grasp proxy: an invisible point body the grasped cloth is anchored to, moved to
        # the finger tips at every step. Why not the gripper link itself: the planner leaves
        # the gripper's yaw free, and cloth anchored to the link turned with it, twisting a
        # held hem by tens of degrees; a pinch holds the cloth at a point it can pivot about.
        self.grasp_proxy_id = p.createMultiBody(
            0, -1, -1, basePosition=[0.0, 0.0, -1.0], physicsClientId=cid
        )
        self._arms: dict[str, _ArmHandles] = {}
        for arm in ("left", "right"):
            joints = [self._require_joint(f"{arm}_{s}") for s in _ARM_SUFFIXES]
            prefix = arm[0]
            fingers = [
                self._require_joint(f"{prefix}_gripper_l_finger_joint"),
                self._require_joint(f"{prefix}_gripper_r_finger_joint"),
            ]
            lo_hi = [p.getJointInfo(self.robot_id, f, physicsClientId=cid)[8:10] for f in fingers]
            # Left finger opens towards its upper limit, the mimicking right one towards its lower.
            finger_open = [lo_hi[0][1], lo_hi[1][0]]
            finger_closed = [lo_hi[0][0], lo_hi[1][1]]
            self._arms[arm] = _ArmHandles(
                joint_indices=joints,
                finger_indices=fingers,
                finger_open=list(finger_open),
                finger_closed=list(finger_closed),
                gripper_link=self.link_index(f"{arm}_gripper"),
            )
            self.set_arm_state(arm, park_q(arm))
            self.set_gripper(arm, closed=False)

    def _require_joint(self, name: str) -> int:
        try:
            return self._joint_index[name]
        except KeyError:
            raise SimulationError(
                f"the robot URDF has no joint {name!r} (Rethink naming expected)"
            ) from None

    def link_index(self, name: str) -> int:
        """PyBullet link index of the URDF link ``name``."""
        try:
            return self._link_index[name]
        except KeyError:
            valid = ", ".join(sorted(self._link_index))
            raise InputError(f"the robot has no link {name!r}; links: {valid}") from None

    # -- robot ----------------------------------------------------------------------------------

    def gripper_link(self, arm: Arm) -> int:
        return self._arms[arm].gripper_link

    def arm_q(self, arm: Arm) -> np.ndarray:
        """The commanded joint positions of one arm [rad] (s0..w2)."""
        return self._arms[arm].q.copy()

    def set_arm_state(self, arm: Arm, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set one arm's joint positions [rad] and velocities [rad/s] (kinematic control)."""
        p, cid = self._p, self.client_id
        h = self._arms[arm]
        q = np.asarray(q, dtype=float)
        qd = np.zeros(7) if qd is None else np.asarray(qd, dtype=float)
        for j, qi, vi in zip(h.joint_indices, q, qd, strict=True):
            p.resetJointState(self.robot_id, j, float(qi), float(vi), physicsClientId=cid)
        p.setJointMotorControlArray(
            self.robot_id,
            h.joint_indices,
            p.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=qd.tolist(),
            forces=[500.0] * 7,
            physicsClientId=cid,
        )
        h.q = q.copy()

    def set_gripper(self, arm: Arm, *, closed: bool) -> None:
        p, cid = self._p, self.client_id
        h = self._arms[arm]
        target = h.finger_closed if closed else h.finger_open
        for j, value in zip(h.finger_indices, target, strict=True):
            p.resetJointState(self.robot_id, j, float(value), 0.0, physicsClientId=cid)
        p.setJointMotorControlArray(
            self.robot_id,
            h.finger_indices,
            p.POSITION_CONTROL,
            targetPositions=list(target),
            forces=[50.0, 50.0],
            physicsClientId=cid,
        )

    def gripper_position(self, arm: Arm) -> np.ndarray:
        """World position [m] of the tool frame ``<arm>_gripper`` (finger tips)."""
        state = self._p.getLinkState(
            self.robot_id,
            self._arms[arm].gripper_link,
            computeForwardKinematics=1,
            physicsClientId=self.client_id,
        )
        return np.asarray(state[4], dtype=float)

    def move_grasp_proxy(
        self, p_world: np.ndarray, quat_xyzw: tuple[float, float, float, float] = (0, 0, 0, 1)
    ) -> None:
        """Put the grasp proxy (see :meth:`_build`) at ``p_world`` [m], turned by ``quat_xyzw``."""
        self._p.resetBasePositionAndOrientation(
            self.grasp_proxy_id,
            [float(v) for v in p_world],
            [float(v) for v in quat_xyzw],
            physicsClientId=self.client_id,
        )

    # -- simulation -----------------------------------------------------------------------------

    @property
    def dt_s(self) -> float:
        return self.config.physics_dt_s

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` fixed steps."""
        for _ in range(n):
            self._p.stepSimulation(physicsClientId=self.client_id)
        self.sim_time_s += n * self.config.physics_dt_s

    def render(self, size_px: tuple[int, int] | None = None) -> np.ndarray:
        """The overhead camera's RGB image (H, W, 3) uint8 (TinyRenderer, CPU); ``size_px``
        (W, H) renders the same view smaller (its cost grows with the pixels)."""
        p, cam = self._p, self.camera
        width, height = size_px if size_px is not None else (cam.width, cam.height)
        _, _, rgba, _, _ = p.getCameraImage(
            width,
            height,
            viewMatrix=view_matrix(cam),
            projectionMatrix=projection_matrix(cam),
            renderer=p.ER_TINY_RENDERER,
            lightDirection=[0.4, 0.3, 1.0],
            lightColor=[1.0, 1.0, 1.0],
            lightAmbientCoeff=0.55,
            lightDiffuseCoeff=0.5,
            lightSpecularCoeff=0.05,
            shadow=0,
            physicsClientId=self.client_id,
        )
        img = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
        return np.ascontiguousarray(img[:, :, :3])

    def add_marker(
        self,
        p_world: tuple[float, float, float],
        *,
        radius_m: float = 0.01,
        rgba: tuple[float, float, float, float] = (1, 0, 0, 1),
    ) -> int:
        """A small visual-only sphere (for calibration checks and debugging images)."""
        p, cid = self._p, self.client_id
        vis = p.createVisualShape(
            p.GEOM_SPHERE, radius=radius_m, rgbaColor=list(rgba), physicsClientId=cid
        )
        return int(p.createMultiBody(0, -1, vis, basePosition=list(p_world), physicsClientId=cid))

    def set_table_colour(self, rgba: tuple[float, float, float, float]) -> None:
        """Change the table top's colour (e.g. a dark cloth under a white garment)."""
        self._p.changeVisualShape(
            self.table_id, -1, rgbaColor=list(rgba), physicsClientId=self.client_id
        )
        self.table_rgba = rgba

    def robot_joint_positions(self) -> list[float]:
        """Every joint's position of the robot [rad or m], by PyBullet joint index (arms,
        grippers, head): the pose a copy of the scene needs to look the same."""
        p, cid, robot = self._p, self.client_id, self.robot_id
        n = p.getNumJoints(robot, physicsClientId=cid)
        return [float(s[0]) for s in p.getJointStates(robot, range(n), physicsClientId=cid)]

    def pose_robot(self, joint_positions: list[float]) -> None:
        """Put every joint at ``joint_positions`` (:meth:`robot_joint_positions`), at rest;
        for a copy of a scene that is rendered, never stepped."""
        p, cid, robot = self._p, self.client_id, self.robot_id
        for j, q in enumerate(joint_positions):
            p.resetJointState(robot, j, q, 0.0, physicsClientId=cid)

    def disable_collisions(self) -> None:
        """No body collides with any other: for a copy of a scene that is rendered, never
        simulated, whose refreshing step (:meth:`sync_soft_body_visuals`) then costs ~0.5 ms
        instead of ~4 ms of collision detection."""
        p, cid = self._p, self.client_id
        for i in range(p.getNumBodies(physicsClientId=cid)):
            body = p.getBodyUniqueId(i, physicsClientId=cid)
            for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
                p.setCollisionFilterGroupMask(body, link, 0, 0, physicsClientId=cid)

    def sync_soft_body_visuals(self) -> None:
        """Make the renderer show soft-body nodes moved by ``resetMeshData``, which it takes
        only from a physics step: one step of 1 us without gravity (the nodes move < 1 um).
        Only for a copy of a scene that is rendered, never simulated (it changes the time
        step and gravity for good)."""
        p, cid = self._p, self.client_id
        p.setGravity(0, 0, 0, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=1e-6, physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)

    def remove_body(self, body_id: int) -> None:
        self._p.removeBody(body_id, physicsClientId=self.client_id)

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if self.client_id >= 0:
            with contextlib.suppress(self._p.error):
                self._p.disconnect(physicsClientId=self.client_id)
            self.client_id = -1

    def __enter__(self) -> SimScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = [
    "PARK_Q_LEFT",
    "SceneConfig",
    "SimScene",
    "SimulationError",
    "park_q",
    "projection_matrix",
    "view_matrix",
]
