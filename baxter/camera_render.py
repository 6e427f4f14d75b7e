"""The PyBullet camera looking at a flat image laid on the table (a board, a garment photo).

Why: the calibration and the camera sources of a cell are tested on images whose truth is
known exactly. This renders an RGB image (a printed board, a rendered garment) lying flat on
the table at a known place through a :class:`~skeleton.camera.CameraModel` (any pose, any
intrinsics), with PyBullet's CPU renderer: the same view and projection matrices as the
simulated workcell (:mod:`baxter.sim_scene`).
The image is a textured quad 0.5 mm above a plain table top, lit flat (ambient only), so a
pixel shows the texture's own colour.

Frames: world = Baxter's base frame [m]. The texture's image x (columns) runs along
``T_world_texture``'s x axis, its image y (rows) along its y axis, the outer corner of its
pixel (0, 0) at that frame's origin; the frame's z is normal to the table (up or down).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from baxter.sim_scene import projection_matrix, view_matrix
from skeleton.camera import CameraModel
from skeleton.errors import FoldtreeError, InputError

#: How far above the table top the texture lies [m] (keeps it in front in the depth buffer).
TEXTURE_LIFT_M = 0.0005
TABLE_RGB = (0.80, 0.76, 0.70)


def texture_pose(
    centre_xy_m: tuple[float, float], size_m: tuple[float, float], table_height_m: float
) -> np.ndarray:
    """``T_world_texture`` of a texture ``size_m`` (along world y, along world x) centred on
    ``centre_xy_m``, laid so that the overhead camera of the workcell (image up = world +x)
    shows it upright: image x along world -y, image y along world -x."""
    T = np.eye(4)
    T[:3, :3] = [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]
    w, h = size_m
    T[:3, 3] = [centre_xy_m[0] + h / 2, centre_xy_m[1] + w / 2, table_height_m]
    return T


class TableRenderer:
    """A PyBullet DIRECT client holding a table and one textured quad; :meth:`render` draws
    what ``camera`` sees. Not thread safe: one caller at a time (a camera source locks)."""

    def __init__(self, *, table_height_m: float, table_size_m: float = 3.0) -> None:
        import pybullet as p

        self._p = p
        self._cid = p.connect(p.DIRECT)
        if self._cid < 0:
            raise FoldtreeError("could not start a PyBullet DIRECT client for the camera")
        self._table_height_m = float(table_height_m)
        self._quad: int | None = None
        self._tmp = tempfile.TemporaryDirectory(prefix="foldtree-texture-")
        self._n = 0
        half = [table_size_m / 2, table_size_m / 2, 0.02]
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=[*TABLE_RGB, 1.0], physicsClientId=self._cid
        )
        p.createMultiBody(
            0,
            -1,
            vis,
            basePosition=[0.5, 0.0, table_height_m - 0.02],
            physicsClientId=self._cid,
        )

    def lay(
        self, texture_rgb: np.ndarray, *, T_world_texture: np.ndarray, size_m: tuple[float, float]
    ) -> None:
        """Lay ``texture_rgb`` (H, W, 3) uint8 as a ``size_m`` (along its x, along its y) [m]
        quad at ``T_world_texture`` (its z must be the table's up or down; replaces the last)."""
        p, cid = self._p, self._cid
        img = np.ascontiguousarray(texture_rgb, dtype=np.uint8)
        if img.ndim != 3 or img.shape[2] != 3 or min(img.shape[:2]) < 2:
            raise InputError(f"a texture must be an (H, W, 3) uint8 image, got {img.shape}")
        if self._quad is not None:
            p.removeBody(self._quad, physicsClientId=cid)
        import cv2

        self._n += 1
        path = Path(self._tmp.name) / f"texture{self._n}.png"
        if not cv2.imwrite(str(path), img[:, :, ::-1]):
            raise FoldtreeError(f"could not write the texture to {path}")
        w, h = size_m
        T = np.asarray(T_world_texture, dtype=float)
        lift = TEXTURE_LIFT_M * np.array([0.0, 0.0, 1.0])
        corners = [
            T[:3, :3] @ np.array([x, y, 0.0]) + T[:3, 3] + lift
            for x, y in ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h))
        ]
        # PyBullet's loader puts the image's last row at v = 0: the first row is at v = 1
        uvs = [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)]
        normal = [0.0, 0.0, 1.0]
        vis = p.createVisualShape(
            p.GEOM_MESH,
            vertices=[list(map(float, c)) for c in corners],
            indices=[0, 1, 2, 0, 2, 3, 0, 2, 1, 0, 3, 2],
            uvs=[list(uv) for uv in uvs],
            normals=[normal] * 4,
            physicsClientId=cid,
        )
        self._quad = p.createMultiBody(0, -1, vis, physicsClientId=cid)
        tex = p.loadTexture(str(path), physicsClientId=cid)
        p.changeVisualShape(self._quad, -1, textureUniqueId=tex, physicsClientId=cid)
        os.unlink(path)

    def render(self, camera: CameraModel) -> np.ndarray:
        """What ``camera`` sees: RGB (H, W, 3) uint8."""
        p = self._p
        _, _, rgba, _, _ = p.getCameraImage(
            camera.width,
            camera.height,
            viewMatrix=view_matrix(camera),
            projectionMatrix=projection_matrix(camera),
            renderer=p.ER_TINY_RENDERER,
            lightAmbientCoeff=1.0,
            lightDiffuseCoeff=0.0,
            lightSpecularCoeff=0.0,
            shadow=0,
            physicsClientId=self._cid,
        )
        img = np.asarray(rgba, dtype=np.uint8).reshape(camera.height, camera.width, 4)
        return np.ascontiguousarray(img[:, :, :3])

    def close(self) -> None:
        if self._cid >= 0:
            self._p.disconnect(physicsClientId=self._cid)
            self._cid = -1
        self._tmp.cleanup()

    def __enter__(self) -> TableRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
