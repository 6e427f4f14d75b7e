"""Baxter's kinematic model: joint names, limits and fast forward kinematics from our URDF.

Why our own parser and FK: forward kinematics runs in the inner loop of the inverse kinematics
(hundreds of evaluations per planned fold), so it is a handful of batched 4x4 products in numpy
over the arm's serial chain, not a general-purpose kinematics library call. The chain is read
once from ``baxter/urdf/baxter.urdf`` (the same file PyBullet loads), so simulation, planning and
the real robot agree on every joint origin and limit.

Frames: ``base`` is Baxter's base frame (x forward, y left, z up) [m], which is also our world
frame. ``<arm>_hand`` is Rethink's hand frame at the wrist flange; ``<arm>_gripper`` is the tool
frame at the tips of the extended narrow fingers, z pointing out of the hand.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Literal

import numpy as np

from baxter.backend import Arm
from baxter.errors import RobotModelError

#: Joint name suffixes of one arm, shoulder to wrist.
JOINT_SUFFIXES: tuple[str, ...] = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")

#: Rethink's "neutral" pose [rad] (same values for both arms; the poses mirror each other in y).
NEUTRAL_Q: np.ndarray = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
NEUTRAL_Q.setflags(write=False)

#: Acceleration limits [rad/s^2] per joint s0..w2. Rethink publishes no acceleration or jerk
#: limits for Baxter; these are our conservative choices, well below what the series-elastic
#: joints can follow in position mode, so a stop from full speed takes about a second at most
#: and the trajectory controller never has to clip. Shoulder/elbow joints carry the arm's mass
#: and get half the wrist's values.
DEFAULT_A_MAX: tuple[float, ...] = (1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0)
#: Jerk limits [rad/s^3] per joint s0..w2 (our choice as well, see :data:`DEFAULT_A_MAX`): the
#: acceleration ramps from zero to a_max in 0.25 s, gentle for the series-elastic actuators
#: and for the cloth hanging from the gripper (faster ramps, 10/25 rad/s^3, shorten a fold by
#: about 10 % but let the cloth swing more in simulation).
DEFAULT_J_MAX: tuple[float, ...] = (6.0, 6.0, 6.0, 6.0, 16.0, 16.0, 16.0)

DEFAULT_URDF_PATH: Path = Path(__file__).resolve().parent / "urdf" / "baxter.urdf"

Frame = Literal["hand", "gripper"]


def _rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin_transform(joint: ET.Element) -> np.ndarray:
    origin = joint.find("origin")
    xyz = [0.0, 0.0, 0.0]
    rpy = [0.0, 0.0, 0.0]
    if origin is not None:
        xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
    T = np.eye(4)
    T[:3, :3] = _rpy_to_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def _as_frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ArmModel:
    """The serial chain and limits of one 7-DoF arm (s0..w2), in the base frame.

    Compared and hashed by identity (it holds arrays); build it with :func:`load_model`.

    Attributes
    ----------
    arm : "left" or "right"
    joint_names : the 7 joint names, shoulder to wrist (``left_s0`` ... ``left_w2``).
    q_min, q_max : (7,) position limits [rad] from the URDF.
    v_max : (7,) velocity limits [rad/s] from the URDF (Baxter's specification values).
    a_max, j_max : (7,) acceleration [rad/s^2] and jerk [rad/s^3] limits (documented parameters).
    T_base_joint0 : (4, 4) the fixed transform from ``base`` to the frame of joint s0 at q = 0.
    T_joint_origins : (6, 4, 4) origin of joints s1..w2 in the frame of the previous joint.
    T_w2_hand : (4, 4) ``<arm>_hand`` in the frame of joint w2.
    T_hand_gripper : (4, 4) the tool frame ``<arm>_gripper`` in the hand frame.
    """

    arm: Arm
    joint_names: tuple[str, ...]
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray
    T_base_joint0: np.ndarray = field(repr=False)
    T_joint_origins: np.ndarray = field(repr=False)
    T_w2_hand: np.ndarray = field(repr=False)
    T_hand_gripper: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        if len(self.joint_names) != 7:
            raise RobotModelError(f"an arm has 7 joints, got {self.joint_names!r}")
        for name in ("q_min", "q_max", "v_max", "a_max", "j_max"):
            value = _as_frozen(getattr(self, name))
            if value.shape != (7,):
                raise RobotModelError(f"{name} must have shape (7,), got {value.shape}")
            if name != "q_min" and name != "q_max" and not np.all(value > 0):
                raise RobotModelError(f"{name} must be positive, got {value}")
            object.__setattr__(self, name, value)
        if not np.all(self.q_min < self.q_max):
            raise RobotModelError(f"q_min must be below q_max: {self.q_min} vs {self.q_max}")
        for name in ("T_base_joint0", "T_joint_origins", "T_w2_hand", "T_hand_gripper"):
            object.__setattr__(self, name, _as_frozen(getattr(self, name)))
        # Tool offsets of each frame after joint w2, for the FK's last product.
        object.__setattr__(self, "_T_w2_gripper", _as_frozen(self.T_w2_hand @ self.T_hand_gripper))
        # Constants of fk_positions: each joint's fixed origin as (R^T, t), base to wrist.
        origins = np.concatenate([self.T_base_joint0[None], self.T_joint_origins])
        object.__setattr__(self, "_origin_Rt", _as_frozen(origins[:, :3, :3].transpose(0, 2, 1)))
        object.__setattr__(self, "_origin_t", _as_frozen(origins[:, :3, 3]))

    @property
    def dof(self) -> int:
        return 7

    def frame_offset(self, frame: Frame) -> np.ndarray:
        """``T_w2_<frame>``: the frame's pose in the frame of joint w2 (4x4)."""
        if frame == "hand":
            return self.T_w2_hand
        if frame == "gripper":
            return self._T_w2_gripper  # type: ignore[attr-defined]
        raise RobotModelError(f"unknown frame {frame!r}; valid: 'hand', 'gripper'")

    def within_limits(self, q: np.ndarray, *, tol: float = 1e-9) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.q_min - tol) and np.all(q <= self.q_max + tol))

    def joint_frames(self, q: np.ndarray) -> np.ndarray:
        """Poses of the 7 joint frames (after each joint's rotation) in the base frame.

        Parameters
        ----------
        q : (7,) or (N, 7) joint angles [rad].

        Returns
        -------
        (N, 7, 4, 4) ``T_base_joint_i``; joint i rotates about the z axis of its frame.
        """
        # Strategy: every Baxter joint turns about its local z axis, so each link step is the
        # fixed origin transform times Rz(q_i); we build all Rz at once and chain 7 batched
        # products, so N configurations cost about as much Python overhead as one.
        q2 = np.atleast_2d(np.asarray(q, dtype=float))
        n = q2.shape[0]
        c, s = np.cos(q2), np.sin(q2)
        Rz = np.zeros((n, 7, 4, 4))
        Rz[:, :, 0, 0] = c
        Rz[:, :, 0, 1] = -s
        Rz[:, :, 1, 0] = s
        Rz[:, :, 1, 1] = c
        Rz[:, :, 2, 2] = 1.0
        Rz[:, :, 3, 3] = 1.0
        frames = np.empty((n, 7, 4, 4))
        T = self.T_base_joint0 @ Rz[:, 0]
        frames[:, 0] = T
        for i in range(6):
            T = (T @ self.T_joint_origins[i]) @ Rz[:, i + 1]
            frames[:, i + 1] = T
        return frames

    def fk(self, q: np.ndarray, frame: Frame = "gripper") -> np.ndarray:
        """``T_base_<frame>`` for joints ``q`` [rad]: (4, 4) for (7,), (N, 4, 4) for (N, 7)."""
        q = np.asarray(q, dtype=float)
        T = self.joint_frames(q)[:, 6] @ self.frame_offset(frame)
        return T[0] if q.ndim == 1 else T

    def fk_position(self, q: np.ndarray, frame: Frame = "gripper") -> np.ndarray:
        """Position [m] of ``frame`` in the base frame: (3,) for (7,), (N, 3) for (N, 7)."""
        return self.fk(q, frame)[..., :3, 3]

    def fk_positions(self, q: np.ndarray, frame: Frame = "gripper") -> np.ndarray:
        """Positions (N, 3) [m] of ``frame`` in the base frame for many configurations (N, 7).

        The same forward kinematics as :meth:`fk_position` (equal to ~1e-15 m), for checking
        dozens to hundreds of trajectory samples: only the frame's origin is carried, from the
        tool back to the base. Per joint that is a rotation about z, done as one complex
        multiplication of (x + iy) by exp(i q) on a view of the (N, 3) points, and one fixed
        3x3 product, instead of N 4x4 products per joint (numpy has no fast path for stacks
        of tiny matrices: for 600 samples this is about 7x faster, for 50 about 1.7x).
        """
        q2 = np.atleast_2d(np.asarray(q, dtype=float))
        rot = np.exp(1j * q2.T)  # (7, N)
        p = np.empty((q2.shape[0], 3))
        p[:] = self.frame_offset(frame)[:3, 3]
        for i in range(6, -1, -1):
            xy = p[:, :2].view(np.complex128)[:, 0]  # x + iy, a view into p
            xy *= rot[i]
            p = p @ self._origin_Rt[i]  # type: ignore[attr-defined]
            p += self._origin_t[i]  # type: ignore[attr-defined]
        return p

    def clip(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.q_min, self.q_max)


@dataclass(frozen=True, eq=False)
class BaxterModel:
    """Both arms of Baxter, parsed from one URDF."""

    left: ArmModel
    right: ArmModel
    urdf_path: Path

    def arm(self, arm: Arm) -> ArmModel:
        if arm == "left":
            return self.left
        if arm == "right":
            return self.right
        raise RobotModelError(f"unknown arm {arm!r}; valid: 'left', 'right'")

    @property
    def joint_names(self) -> tuple[str, ...]:
        """All 14 arm joint names, left arm first."""
        return self.left.joint_names + self.right.joint_names


def _parse_arm(
    root: ET.Element,
    arm: Arm,
    path: Path,
    a_max: tuple[float, ...],
    j_max: tuple[float, ...],
) -> ArmModel:
    joints = {j.get("name"): j for j in root.findall("joint")}
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}  # type: ignore[union-attr]

    def need(name: str) -> ET.Element:
        if name not in joints:
            raise RobotModelError(f"{path}: joint {name!r} not found (needed for the {arm} arm)")
        return joints[name]

    names = tuple(f"{arm}_{s}" for s in JOINT_SUFFIXES)
    q_min, q_max, v_max = [], [], []
    origins = []
    for name in names:
        j = need(name)
        axis = j.find("axis")
        axis_xyz = [
            float(v) for v in (axis.get("xyz", "1 0 0") if axis is not None else "1 0 0").split()
        ]
        if not np.allclose(axis_xyz, [0, 0, 1]):
            raise RobotModelError(f"{path}: joint {name} axis {axis_xyz}; the FK expects z axes")
        limit = j.find("limit")
        if limit is None:
            raise RobotModelError(f"{path}: joint {name} has no <limit>")
        q_min.append(float(limit.get("lower", "nan")))
        q_max.append(float(limit.get("upper", "nan")))
        v_max.append(float(limit.get("velocity", "nan")))
        origins.append(_origin_transform(j))

    # Fixed chain from base to the parent link of s0.
    T = np.eye(4)
    link = need(names[0]).find("parent").get("link")  # type: ignore[union-attr]
    while link != "base":
        parent_joint = by_child.get(link)
        if parent_joint is None:
            raise RobotModelError(f"{path}: link {link!r} is not connected to 'base'")
        T = _origin_transform(parent_joint) @ T
        link = parent_joint.find("parent").get("link")  # type: ignore[union-attr]
    T_base_joint0 = T @ origins[0]

    hand = need(f"{arm}_hand")
    if hand.find("parent").get("link") != f"{arm}_wrist":  # type: ignore[union-attr]
        raise RobotModelError(f"{path}: {arm}_hand must be attached to {arm}_wrist")
    tool = by_child.get(f"{arm}_gripper")
    if tool is None or tool.find("parent").get("link") != f"{arm}_hand":  # type: ignore[union-attr]
        raise RobotModelError(f"{path}: link {arm}_gripper must be attached to {arm}_hand")
    return ArmModel(
        arm=arm,
        joint_names=names,
        q_min=np.array(q_min),
        q_max=np.array(q_max),
        v_max=np.array(v_max),
        a_max=np.array(a_max),
        j_max=np.array(j_max),
        T_base_joint0=T_base_joint0,
        T_joint_origins=np.stack(origins[1:]),
        T_w2_hand=_origin_transform(hand),
        T_hand_gripper=_origin_transform(tool),
    )


def load_model(
    urdf_path: Path | str = DEFAULT_URDF_PATH,
    *,
    a_max: tuple[float, ...] = DEFAULT_A_MAX,
    j_max: tuple[float, ...] = DEFAULT_J_MAX,
) -> BaxterModel:
    """Parse Baxter's URDF into a :class:`BaxterModel` (both arms' chains and limits)."""
    path = Path(urdf_path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise RobotModelError(f"cannot read URDF {path}: {exc}") from exc
    return BaxterModel(
        left=_parse_arm(root, "left", path, a_max, j_max),
        right=_parse_arm(root, "right", path, a_max, j_max),
        urdf_path=path,
    )


@cache
def default_model() -> BaxterModel:
    """The model of ``baxter/urdf/baxter.urdf`` with the default limits (parsed once)."""
    return load_model()
