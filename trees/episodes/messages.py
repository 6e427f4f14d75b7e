"""The ROS 2 messages of an episode, serialized to CDR (:mod:`trees.episodes.cdr`).

Each function takes plain values (times in nanoseconds on the run's clock, frames by name,
arrays in SI units) and returns the message's bytes. The field order follows the Jazzy
definitions in :mod:`trees.episodes.msg_definitions`; the tests decode every one of them with
the ``mcap_ros2`` decoder against those definitions.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from trees.episodes.cdr import CdrWriter, put_time

RGBA = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]

#: ``visualization_msgs/Marker`` types and actions used here.
SPHERE, LINE_STRIP, LINE_LIST, SPHERE_LIST, TEXT_VIEW_FACING, ARROW = 2, 4, 5, 7, 9, 0
ADD, DELETEALL = 0, 3


def string_msg(text: str) -> bytes:
    """``std_msgs/String``."""
    w = CdrWriter()
    w.string(text)
    return w.getvalue()


def joint_state(
    stamp_ns: int, names: Sequence[str], positions: np.ndarray, velocities: np.ndarray
) -> bytes:
    """``sensor_msgs/JointState`` (no efforts)."""
    return JointStateTemplate(names).encode(stamp_ns, positions, velocities)


class JointStateTemplate:
    """``sensor_msgs/JointState`` of fixed joint names, encoded by filling a template.

    Why: the run records joint states at the control rate, and encoding the 16 names anew for
    every sample cost the writer thread more than everything else it records. With the names
    and the frame fixed, every field keeps its offset: only the stamp and the two arrays change.
    """

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        self.names = tuple(names)
        n = len(self.names)
        w = CdrWriter()
        w.header(0, frame_id)
        w.strings(self.names)
        w.f64_seq(np.zeros(n))
        self._positions_at = w.size - 8 * n
        w.f64_seq(np.zeros(n))
        self._velocities_at = w.size - 8 * n
        w.f64_seq(())
        self._template = w.getvalue()
        self._n = n

    def encode(self, stamp_ns: int, positions: np.ndarray, velocities: np.ndarray) -> bytes:
        buf = bytearray(self._template)
        put_time(buf, 4, stamp_ns)
        self._put(buf, self._positions_at, positions, "positions")
        self._put(buf, self._velocities_at, velocities, "velocities")
        return bytes(buf)

    def _put(self, buf: bytearray, offset: int, values: np.ndarray, what: str) -> None:
        array = np.ascontiguousarray(values, dtype="<f8").reshape(-1)
        if array.size != self._n:
            raise ValueError(f"a JointState of {self._n} joints got {array.size} {what}")
        buf[offset : offset + 8 * self._n] = array.tobytes()


def compressed_image(stamp_ns: int, frame_id: str, data: bytes, fmt: str = "jpeg") -> bytes:
    """``sensor_msgs/CompressedImage``."""
    w = CdrWriter()
    w.header(stamp_ns, frame_id)
    w.string(fmt)
    w.bytes_seq(data)
    return w.getvalue()


def camera_info(stamp_ns: int, frame_id: str, *, width: int, height: int, K: np.ndarray) -> bytes:
    """``sensor_msgs/CameraInfo`` of an undistorted pinhole camera with intrinsics ``K``."""
    k = np.asarray(K, dtype=float).reshape(3, 3)
    P = np.zeros((3, 4))
    P[:, :3] = k
    w = CdrWriter()
    w.header(stamp_ns, frame_id)
    w.u32(height)
    w.u32(width)
    w.string("plumb_bob")
    w.f64_seq(np.zeros(5))
    w.f64_fixed(k, 9)
    w.f64_fixed(np.eye(3), 9)
    w.f64_fixed(P, 12)
    w.u32(0)
    w.u32(0)
    for _ in range(4):  # roi: x_offset, y_offset, height, width (0: the full image)
        w.u32(0)
    w.bool(False)
    return w.getvalue()


def joint_trajectory(
    stamp_ns: int,
    frame_id: str,
    names: Sequence[str],
    times_s: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
) -> bytes:
    """``trajectory_msgs/JointTrajectory``, one point per sample; the header stamp is when the
    trajectory started (``time_from_start`` counts from it)."""
    w = CdrWriter()
    w.header(stamp_ns, frame_id)
    w.strings(names)
    w.u32(len(times_s))
    for k, t in enumerate(times_s):
        w.f64_seq(positions[k])
        w.f64_seq(velocities[k])
        w.f64_seq(accelerations[k])
        w.f64_seq(())
        w.time(round(float(t) * 1e9))
    return w.getvalue()


@dataclass(frozen=True)
class Transform:
    """``parent`` -> ``child``: the child frame's origin ``t`` [m] and orientation ``q``
    (x, y, z, w) in the parent frame."""

    parent: str
    child: str
    t: Vec3
    q: tuple[float, float, float, float]


def tf_message(stamp_ns: int, transforms: Sequence[Transform]) -> bytes:
    """``tf2_msgs/TFMessage``."""
    template = TfTemplate([(tr.parent, tr.child) for tr in transforms])
    return template.encode(stamp_ns, [(*tr.t, *tr.q) for tr in transforms])


class TfTemplate:
    """``tf2_msgs/TFMessage`` of a fixed list of (parent, child) frames, encoded by filling
    a template (the reason is :class:`JointStateTemplate`'s: ``/tf`` goes at 30 Hz with 19
    frames, each with two frame names)."""

    def __init__(self, frames: Sequence[tuple[str, str]]) -> None:
        self.frames = tuple(frames)
        w = CdrWriter()
        w.u32(len(self.frames))
        self._slots: list[tuple[int, int]] = []  # (stamp offset, translation offset)
        for parent, child in self.frames:
            w.u32(0)  # aligns the stamp to 4, as the header would
            stamp_at = w.size - 4
            w.u32(0)
            w.string(parent)
            w.string(child)
            w.f64s(0.0, 0.0, 0.0)
            t_at = w.size - 24
            w.f64s(0.0, 0.0, 0.0, 1.0)
            self._slots.append((stamp_at, t_at))
        self._template = w.getvalue()

    def encode(self, stamp_ns: int, poses: Sequence[Sequence[float]]) -> bytes:
        """``poses``: per frame, ``(tx, ty, tz, qx, qy, qz, qw)`` [m, unit quaternion]."""
        if len(poses) != len(self._slots):
            raise ValueError(f"a TFMessage of {len(self._slots)} frames got {len(poses)} poses")
        buf = bytearray(self._template)
        for (stamp_at, t_at), pose in zip(self._slots, poses, strict=True):
            put_time(buf, stamp_at, stamp_ns)
            struct.pack_into("<7d", buf, t_at, *pose)
        return bytes(buf)


@dataclass(frozen=True)
class Marker:
    """One ``visualization_msgs/Marker`` (the fields we use; the others stay empty)."""

    ns: str
    id: int
    type: int
    position: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (0.01, 0.01, 0.01)
    color: RGBA = (1.0, 1.0, 1.0, 1.0)
    points: Sequence[Vec3] = field(default=())
    text: str = ""
    action: int = ADD


def marker_array(stamp_ns: int, frame_id: str, markers: Sequence[Marker]) -> bytes:
    """``visualization_msgs/MarkerArray``; markers live until replaced (lifetime 0)."""
    w = CdrWriter()
    w.u32(len(markers))
    for m in markers:
        w.header(stamp_ns, frame_id)
        w.string(m.ns)
        w.i32(m.id)
        w.i32(m.type)
        w.i32(m.action)
        w.f64s(*m.position, 0.0, 0.0, 0.0, 1.0)
        w.f64s(*m.scale)
        for c in m.color:
            w.f32(c)
        w.time(0)  # lifetime
        w.bool(False)  # frame_locked
        w.u32(len(m.points))
        for p in m.points:
            w.f64s(*p)
        w.u32(0)  # colors
        w.string("")  # texture_resource
        w.header(0, "")  # texture (CompressedImage)
        w.string("")
        w.bytes_seq(b"")
        w.u32(0)  # uv_coordinates
        w.string(m.text)
        w.string("")  # mesh_resource
        w.string("")  # mesh_file
        w.bytes_seq(b"")
        w.bool(False)  # mesh_use_embedded_materials
    return w.getvalue()


def point_cloud_xyz(stamp_ns: int, frame_id: str, points: np.ndarray) -> bytes:
    """``sensor_msgs/PointCloud2`` of (N, 3) points [m] as float32 x, y, z."""
    xyz = np.ascontiguousarray(points, dtype="<f4").reshape(-1, 3)
    w = CdrWriter()
    w.header(stamp_ns, frame_id)
    w.u32(1)
    w.u32(len(xyz))
    w.u32(3)
    for i, name in enumerate("xyz"):
        w.string(name)
        w.u32(4 * i)
        w.u8(7)  # FLOAT32
        w.u32(1)
    w.bool(False)
    w.u32(12)
    w.u32(12 * len(xyz))
    w.bytes_seq(xyz.tobytes())
    w.bool(True)
    return w.getvalue()
