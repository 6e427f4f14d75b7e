"""Every link frame of our Baxter URDF from the joint positions: what ``robot_state_publisher``
computes for ``/tf``, for viewers that show the robot moving (Foxglove, RViz2).

Why not the kinematic model (:mod:`baxter.model`): that one is the arms' serial chains only,
made fast for the IK; a viewer needs every link, the fingers and the head included, once per
published frame. Fixed joints give ``/tf_static`` (computed once); the moving ones (the 14 arm
joints, the head pan and the four finger joints) give ``/tf``.

The grippers: a closure of 0 is open, 1 closed; each finger joint moves between its URDF
limits (the left finger opens towards its upper limit, the mimicking right one towards its
lower, as in the simulation).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from baxter.errors import RobotModelError
from baxter.model import DEFAULT_URDF_PATH, _origin_transform

Quaternion = tuple[float, float, float, float]  # x, y, z, w


@dataclass(frozen=True, eq=False)
class UrdfJoint:
    """One joint: ``T_parent_origin`` (4, 4) places the joint in its parent link; the child
    link moves about (revolute) or along (prismatic) ``axis`` from there."""

    name: str
    type: str
    parent: str
    child: str
    T_parent_origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float


@dataclass(frozen=True)
class LinkTransform:
    """``child`` in ``parent``: origin ``t`` [m] and orientation ``q`` (x, y, z, w)."""

    parent: str
    child: str
    t: tuple[float, float, float]
    q: Quaternion


def quaternion_from_matrix(R: np.ndarray) -> Quaternion:
    """The unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    m = np.asarray(R, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        w, x = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x = (m[2, 1] - m[1, 2]) / s, 0.25 * s
        y, z = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        y, z = 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        y, z = (m[1, 2] + m[2, 1]) / s, 0.25 * s
    return (float(x), float(y), float(z), float(w))


def _q_mul(a: Quaternion, b: Quaternion) -> Quaternion:
    """The Hamilton product ``a b`` of two quaternions (x, y, z, w): ``b`` then ``a``."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _xyz(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _to_transform(joint: UrdfJoint, T: np.ndarray) -> LinkTransform:
    return LinkTransform(
        joint.parent, joint.child, _xyz(T[:3, 3]), quaternion_from_matrix(T[:3, :3])
    )


class LinkFrames:
    """The joints of one URDF and the link transforms they give (see the module docstring)."""

    def __init__(self, urdf_path: str | Path = DEFAULT_URDF_PATH) -> None:
        self.urdf_path = Path(urdf_path)
        try:
            root = ET.parse(self.urdf_path).getroot()
        except (OSError, ET.ParseError) as exc:
            raise RobotModelError(f"cannot read the URDF {self.urdf_path}: {exc}") from None
        joints: list[UrdfJoint] = []
        for el in root.iter("joint"):
            axis_el, limit = el.find("axis"), el.find("limit")
            axis = np.array(
                [
                    float(v)
                    for v in (
                        axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0"
                    ).split()
                ]
            )
            norm = float(np.linalg.norm(axis))
            joints.append(
                UrdfJoint(
                    name=el.get("name", ""),
                    type=el.get("type", "fixed"),
                    parent=el.find("parent").get("link", ""),  # type: ignore[union-attr]
                    child=el.find("child").get("link", ""),  # type: ignore[union-attr]
                    T_parent_origin=_origin_transform(el),
                    axis=axis / norm if norm > 0 else axis,
                    lower=float(limit.get("lower", "0")) if limit is not None else 0.0,
                    upper=float(limit.get("upper", "0")) if limit is not None else 0.0,
                )
            )
        self.joints = tuple(joints)
        self.moving = tuple(j for j in joints if j.type in ("revolute", "continuous", "prismatic"))
        self._origins = [
            (
                _xyz(j.T_parent_origin[:3, 3]),
                quaternion_from_matrix(j.T_parent_origin[:3, :3]),
                j.T_parent_origin[:3, :3].tolist(),
                _xyz(j.axis),
            )
            for j in self.moving
        ]
        self.root_link = root.find("link").get("name", "")  # type: ignore[union-attr]

    @property
    def moving_joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.moving)

    def static_transforms(self) -> list[LinkTransform]:
        """The fixed joints' transforms (``/tf_static``)."""
        return [_to_transform(j, j.T_parent_origin) for j in self.joints if j.type == "fixed"]

    def moving_transforms(self, positions: Mapping[str, float]) -> list[LinkTransform]:
        """The moving joints' transforms at ``positions`` [rad or m] by joint name (a missing
        joint is at 0).

        Composed as quaternions from each joint's origin, computed once: a recording asks for
        this at the ``/tf`` rate for the whole run, and 4x4 matrix products cost 20x more.
        """
        out: list[LinkTransform] = []
        for j, (t0, q0, R0, (ax, ay, az)) in zip(self.moving, self._origins, strict=True):
            value = float(positions.get(j.name, 0.0))
            if j.type == "prismatic":
                t = (
                    t0[0] + value * (R0[0][0] * ax + R0[0][1] * ay + R0[0][2] * az),
                    t0[1] + value * (R0[1][0] * ax + R0[1][1] * ay + R0[1][2] * az),
                    t0[2] + value * (R0[2][0] * ax + R0[2][1] * ay + R0[2][2] * az),
                )
                out.append(LinkTransform(j.parent, j.child, t, q0))
            else:
                s, c = math.sin(0.5 * value), math.cos(0.5 * value)
                out.append(
                    LinkTransform(j.parent, j.child, t0, _q_mul(q0, (ax * s, ay * s, az * s, c)))
                )
        return out

    def finger_positions(self, closure_left: float, closure_right: float) -> dict[str, float]:
        """The finger joints' positions [m] for each gripper's closure (0 open, 1 closed)."""
        out: dict[str, float] = {}
        for prefix, closure in (("l", closure_left), ("r", closure_right)):
            c = min(1.0, max(0.0, float(closure)))
            for j in self.moving:
                if not j.name.startswith(f"{prefix}_gripper_"):
                    continue
                opened, shut = (j.upper, j.lower) if "_l_finger" in j.name else (j.lower, j.upper)
                out[j.name] = opened + c * (shut - opened)
        return out

    def urdf_text(self) -> str:
        return self.urdf_path.read_text(encoding="utf-8")


@cache
def default_link_frames() -> LinkFrames:
    """The link frames of ``baxter/urdf/baxter.urdf`` (parsed once)."""
    return LinkFrames()
