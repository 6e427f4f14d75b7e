"""Pinhole camera model: maps skeleton nodes [px] to 3-D points on the table [m] for the robot.

Why a table-plane model: the garment lies flat, so a single calibrated camera suffices to turn a
pixel into a world point by intersecting its viewing ray with the plane ``z = table_height_m``
(world = Baxter's base frame, z up). The same model drives the PyBullet camera, so what the
simulation renders and what the pipeline back-projects agree exactly.

Camera frame convention (OpenCV): x right, y down, z forward along the optical axis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from skeleton.errors import InputError


def look_at(
    p_world_eye: Sequence[float], p_world_target: Sequence[float], up_world: Sequence[float]
) -> np.ndarray:
    """``T_world_camera`` (4x4) of an OpenCV camera at ``eye`` looking at ``target``.

    ``up_world`` is the world direction that should appear as image -y (up on screen).
    """
    eye = np.asarray(p_world_eye, dtype=float)
    z = np.asarray(p_world_target, dtype=float) - eye
    z /= np.linalg.norm(z)
    up = np.asarray(up_world, dtype=float)
    x = np.cross(z, up)  # image right = forward x up... (OpenCV: y down)
    if np.linalg.norm(x) < 1e-9:
        raise InputError("look_at: 'up' is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics ``fx, fy, cx, cy`` [px], image size [px], pose ``T_world_camera`` and the table.

    ``T_world_camera`` maps camera-frame points to world points (4x4, metres).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    T_world_camera: np.ndarray = field(repr=False)
    table_height_m: float = 0.0

    def __post_init__(self) -> None:
        T = np.asarray(self.T_world_camera, dtype=float)
        if T.shape != (4, 4) or not np.allclose(T[3], [0, 0, 0, 1]):
            raise InputError(f"T_world_camera must be a 4x4 homogeneous transform, got {T!r}")
        object.__setattr__(self, "T_world_camera", T)

    @staticmethod
    def overhead(
        *,
        width: int = 640,
        height: int = 480,
        fov_y_deg: float = 60.0,
        p_world_eye: Sequence[float] = (0.75, 0.0, 1.6),
        p_world_target: Sequence[float] = (0.75, 0.0, 0.0),
        up_world: Sequence[float] = (1.0, 0.0, 0.0),
        table_height_m: float = 0.0,
    ) -> CameraModel:
        """A camera looking straight down at the table; image up is world +x (away from the
        robot) by default, so a garment laid with its neck away from Baxter appears upright."""
        fy = 0.5 * height / math.tan(math.radians(fov_y_deg) / 2)
        return CameraModel(
            width=width,
            height=height,
            fx=fy,
            fy=fy,
            cx=(width - 1) / 2,
            cy=(height - 1) / 2,
            T_world_camera=look_at(p_world_eye, p_world_target, up_world),
            table_height_m=table_height_m,
        )

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    @property
    def fov_y_deg(self) -> float:
        return math.degrees(2 * math.atan(0.5 * self.height / self.fy))

    def pixel_to_table(self, xy: Sequence[float]) -> tuple[float, float, float]:
        """World point [m] where the viewing ray of pixel ``(x, y)`` meets the table plane."""
        ray_cam = np.array([(xy[0] - self.cx) / self.fx, (xy[1] - self.cy) / self.fy, 1.0])
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        ray_world = R @ ray_cam
        if abs(ray_world[2]) < 1e-12:
            raise InputError(f"pixel {tuple(xy)} looks parallel to the table; it never meets it")
        s = (self.table_height_m - t[2]) / ray_world[2]
        if s <= 0:
            raise InputError(f"pixel {tuple(xy)} looks away from the table")
        p = t + s * ray_world
        return (float(p[0]), float(p[1]), float(p[2]))

    def world_to_pixel(self, p_world: Sequence[float]) -> tuple[float, float]:
        """Projection of a world point [m] to pixel ``(x, y)`` [px]."""
        T_camera_world = np.linalg.inv(self.T_world_camera)
        p = T_camera_world @ np.array([p_world[0], p_world[1], p_world[2], 1.0])
        if p[2] <= 0:
            raise InputError(f"world point {tuple(p_world)} is behind the camera")
        return (float(self.fx * p[0] / p[2] + self.cx), float(self.fy * p[1] / p[2] + self.cy))

    def metres_per_pixel_on_table(self) -> float:
        """Approximate ground sampling distance at the image centre [m/px]."""
        a = np.array(self.pixel_to_table((self.cx, self.cy)))
        b = np.array(self.pixel_to_table((self.cx + 1.0, self.cy)))
        return float(np.linalg.norm(b - a))
