"""Where a cell's camera images come from: a ROS 2 image topic, a folder of photos, or the
PyBullet camera rendering an image laid on the table.

Why one interface: a real cell streams ``sensor_msgs/Image`` or ``CompressedImage``; a
rehearsal with the dry-run robot reads photos taken beforehand; tests and the fake camera
render known scenes. The run, ``foldtree cell check`` and ``foldtree calibrate`` capture
through :class:`CameraSource` and need not know which.

Images are returned RGB (H, W, 3) uint8 as the camera delivers them (distorted);
:class:`Undistorted` removes the cell's lens distortion, keeping the intrinsics, so that the
pinhole :class:`~skeleton.camera.CameraModel` of the cell maps the result to the table.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import cv2
import numpy as np

from baxter.cell import CameraCell, Cell
from baxter.errors import BackendError
from baxter.ros_node import RosNodeThread
from skeleton.errors import InputError

_log = logging.getLogger(__name__)

#: The photo formats a folder source reads.
PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
#: How many arrival times a ROS source keeps for its rate [frames].
RATE_WINDOW = 64


class CameraSource(Protocol):
    """A camera: ``capture`` returns a fresh RGB (H, W, 3) uint8 image (may block)."""

    def capture(self) -> np.ndarray: ...

    def close(self) -> None: ...


def decode_image_msg(msg: Any) -> np.ndarray:
    """``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8, mono8) or ``CompressedImage`` (JPEG,
    PNG) -> RGB (H, W, 3) uint8."""
    if hasattr(msg, "encoding"):
        from baxter.ros_backend import image_to_rgb

        return image_to_rgb(msg)
    data = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if bgr is None:
        raise BackendError(
            f"cannot decode a CompressedImage of format {getattr(msg, 'format', '?')!r} "
            f"({data.size} bytes); the camera should send JPEG or PNG"
        )
    return np.ascontiguousarray(bgr[:, :, ::-1])


class RosImageSource:
    """The latest image of a ROS 2 topic (``Image`` or ``CompressedImage``), in a node of its
    own (:class:`~baxter.ros_node.RosNodeThread`). :meth:`capture` waits for the next frame
    after the call; :meth:`rate_hz` is the arrival rate over the last frames."""

    def __init__(
        self,
        topic: str,
        *,
        message: str = "Image",
        timeout_s: float = 2.0,
        node_name: str = "foldtree_camera",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import CompressedImage, Image

        types = {"Image": Image, "CompressedImage": CompressedImage}
        if message not in types:
            raise InputError(f"image message {message!r} is not one of: Image, CompressedImage")
        self.topic, self.message, self.timeout_s = topic, message, float(timeout_s)
        self._clock = clock
        self._lock = threading.Condition()
        self._msg: Any = None
        self._count = 0
        self._arrivals: collections.deque[float] = collections.deque(maxlen=RATE_WINDOW)
        self._ros = RosNodeThread(node_name)
        try:
            self._ros.node.create_subscription(
                types[message], topic, self._on_image, qos_profile_sensor_data
            )
        except Exception:
            self._ros.close()
            raise

    def _on_image(self, msg: Any) -> None:
        with self._lock:
            self._msg = msg
            self._count += 1
            self._arrivals.append(self._clock())
            self._lock.notify_all()

    @property
    def frames(self) -> int:
        with self._lock:
            return self._count

    def wait_frames(self, n: int, *, timeout_s: float) -> int:
        """Wait until ``n`` frames arrived in all (or ``timeout_s`` passed); how many did."""
        with self._lock:
            self._lock.wait_for(lambda: self._count >= n, timeout=timeout_s)
            return self._count

    def rate_hz(self) -> float:
        """Frames per second over the last :data:`RATE_WINDOW` arrivals (0 before two)."""
        with self._lock:
            times = list(self._arrivals)
        if len(times) < 2 or times[-1] <= times[0]:
            return 0.0
        return (len(times) - 1) / (times[-1] - times[0])

    def capture(self) -> np.ndarray:
        with self._lock:
            seen = self._count
            if not self._lock.wait_for(lambda: self._count > seen, timeout=self.timeout_s):
                raise BackendError(
                    f"no sensor_msgs/{self.message} on {self.topic!r} within {self.timeout_s} s; "
                    "check the camera driver, the topic name (camera.topic of the cell file) "
                    "and ROS_DOMAIN_ID"
                )
            msg = self._msg
        return decode_image_msg(msg)

    def close(self) -> None:
        self._ros.close()


class FolderSource:
    """The photos of a folder in name order, one per capture, starting again after the last
    (a rehearsal of more garments than photos shows them again, and says so)."""

    def __init__(self, folder: Path) -> None:
        if not folder.is_dir():
            raise InputError(
                f"camera.folder {str(folder)!r} is not a folder; give the folder of photos"
            )
        self.paths = sorted(p for p in folder.iterdir() if p.suffix.lower() in PHOTO_SUFFIXES)
        if not self.paths:
            raise InputError(
                f"camera.folder {str(folder)!r} holds no photos ({', '.join(PHOTO_SUFFIXES)})"
            )
        self._next = 0
        self._lock = threading.Lock()

    def capture(self) -> np.ndarray:
        with self._lock:
            path = self.paths[self._next % len(self.paths)]
            if self._next == len(self.paths):
                _log.warning("camera folder: all %d photos shown, starting again", len(self.paths))
            self._next += 1
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise InputError(f"cannot read the photo {path}")
        return np.ascontiguousarray(bgr[:, :, ::-1])

    def close(self) -> None:
        return None


class PyBulletSource:
    """The PyBullet camera of the cell looking at ``texture`` laid flat on the table
    (:class:`~baxter.camera_render.TableRenderer`): a camera with a known scene. The render
    is a pinhole image, with no lens distortion."""

    def __init__(self, cell: Cell, texture_rgb: np.ndarray | None = None) -> None:
        from baxter.camera_render import TableRenderer, texture_pose

        self._cell = cell
        self._camera = cell.camera_model()
        self._renderer = TableRenderer(table_height_m=cell.robot.table_height_m)
        self._lock = threading.Lock()
        cam = cell.camera
        self._pose = texture_pose(
            cam.texture_centre_xy_m, cam.texture_size_m, self._camera.table_height_m
        )
        if texture_rgb is None:
            path = cell.resolve(cam.texture)
            bgr = None if path is None else cv2.imread(str(path), cv2.IMREAD_COLOR)
            if bgr is None:
                self._renderer.close()
                raise InputError(f"cannot read camera.texture {str(path)!r} (an image file)")
            texture_rgb = np.ascontiguousarray(bgr[:, :, ::-1])
        self.lay(texture_rgb)

    def lay(
        self,
        texture_rgb: np.ndarray,
        *,
        T_world_texture: np.ndarray | None = None,
        size_m: tuple[float, float] | None = None,
    ) -> None:
        """Lay another image on the table (default: where and as large as the cell says)."""
        with self._lock:
            self._renderer.lay(
                texture_rgb,
                T_world_texture=self._pose if T_world_texture is None else T_world_texture,
                size_m=self._cell.camera.texture_size_m if size_m is None else size_m,
            )

    def capture(self) -> np.ndarray:
        with self._lock:
            return self._renderer.render(self._camera)

    def close(self) -> None:
        self._renderer.close()


class Undistorted:
    """``source``'s images with the lens distortion of ``camera`` removed, same intrinsics."""

    def __init__(self, source: CameraSource, camera: CameraCell) -> None:
        self.source = source
        K, dist = camera.K, np.asarray(camera.distortion, dtype=float)
        size = (camera.width, camera.height)
        self._maps = cv2.initUndistortRectifyMap(K, dist, None, K, size, cv2.CV_32FC1)
        self._size = size

    def capture(self) -> np.ndarray:
        image = self.source.capture()
        h, w = image.shape[:2]
        if (w, h) != self._size:
            raise BackendError(
                f"the camera sends {w}x{h} images but the cell file says "
                f"{self._size[0]}x{self._size[1]} (camera.width, camera.height): recalibrate "
                "with 'foldtree calibrate --cell CELL --intrinsics'"
            )
        return cv2.remap(image, self._maps[0], self._maps[1], cv2.INTER_LINEAR)

    def close(self) -> None:
        self.source.close()


def open_camera_source(cell: Cell, *, undistort: bool = True) -> CameraSource:
    """The camera source the cell names (``camera.source``), undistorted when the cell has
    a distortion (and ``undistort``)."""
    cam = cell.camera
    source: CameraSource
    if cam.source == "ros":
        source = RosImageSource(cam.topic, message=cam.message, timeout_s=cam.timeout_s)
    elif cam.source == "folder":
        folder = cell.resolve(cam.folder)
        if folder is None:
            raise InputError("camera.source = 'folder' needs camera.folder")
        source = FolderSource(folder)
    else:
        return PyBulletSource(cell)
    if undistort and cam.has_distortion:
        return Undistorted(source, cam)
    return source
