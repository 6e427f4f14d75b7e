"""A stand-in Baxter on ROS 2: a real node that executes trajectories perfectly.

Why: to exercise :class:`~baxter.ros_backend.RosBackend` end to end without hardware (tests,
dry runs of a study setup). It subscribes to the same topics as the real robot's controllers
(``trajectory_topic`` per arm, ``gripper_topic`` per arm), follows the latest trajectory like a
ros2_control ``joint_trajectory_controller`` does (a new message replaces the running one from
the moment it arrives), and publishes ``sensor_msgs/JointState`` of all 14 arm joints at
``rate_hz``. It can also publish camera images. ``tracking_lag_s`` makes it follow the
commanded trajectory that much late, as a real controller lags: the backend then waits for the
arm to settle after the trajectory's end.

It speaks the robot's joint names of ``config.joint_names`` (a cell's), as a real driver with
other names would. :class:`FakeCamera` is the camera beside it: a node publishing
``sensor_msgs/Image`` or ``CompressedImage`` frames at a rate, from whatever image it is given
(tests give it rendered garments).

Both run in their own ``rclpy.Context`` with their own executor thread
(:class:`~baxter.ros_node.RosNodeThread`), like the backend.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from baxter.joint_trajectory import JointTrajectory
from baxter.model import NEUTRAL_Q, BaxterModel, default_model
from baxter.ros_backend import GRIPPER_OPEN_M, RosBackendConfig, subscribe_as_controllers
from baxter.ros_node import RosNodeThread
from skeleton.errors import InputError


@dataclass(frozen=True)
class ReceivedTrajectory:
    arm: str
    trajectory: JointTrajectory
    received_s: float


class FakeBaxterRobot:
    """A perfectly tracking Baxter on ROS 2 (see module docstring)."""

    def __init__(
        self,
        *,
        config: RosBackendConfig | None = None,
        model: BaxterModel | None = None,
        q_initial: dict[str, float] | None = None,
        rate_hz: float = 100.0,
        tracking_lag_s: float = 0.0,
        clock: Callable[[], float] = time.monotonic,
        closed_finger_m: float | None = None,
    ) -> None:
        from sensor_msgs.msg import Image, JointState

        if not tracking_lag_s >= 0.0:
            raise InputError(f"tracking_lag_s must be >= 0 s, got {tracking_lag_s!r}")
        self.config = config if config is not None else RosBackendConfig()
        self.model = model if model is not None else default_model()
        self._lag_s = float(tracking_lag_s)
        self._clock = clock
        self._lock = threading.Lock()
        names = self.model.joint_names
        self._q = {n: float(v) for n, v in zip(names, np.tile(NEUTRAL_Q, 2), strict=True)}
        if q_initial:
            self._q.update(q_initial)
        # With ``closed_finger_m`` the robot publishes its finger joints too: open, or this far
        # from closed once the gripper was told to close (0: it closed on nothing).
        self._closed_finger_m = closed_finger_m
        if closed_finger_m is not None:
            for side in "lr":
                self._q[self.config.finger_joint.format(side=side)] = GRIPPER_OPEN_M
        self._active: dict[str, ReceivedTrajectory] = {}
        self.received: list[ReceivedTrajectory] = []
        self.gripper_commands: list[tuple[str, float]] = []
        #: when each gripper command arrived [s, on ``clock``]
        self.gripper_times_s: list[float] = []
        self._JointState = JointState
        self._Image = Image
        self._ours = self.config.ours_by_robot_name()

        self._ros = RosNodeThread("fake_baxter")
        node = self._ros.node
        try:
            subscribe_as_controllers(
                node, self.config, on_trajectory=self._on_trajectory, on_gripper=self._on_gripper
            )
            self._state_pub = node.create_publisher(JointState, self.config.joint_state_topic, 10)
            self._image_pub = node.create_publisher(Image, self.config.image_topic, 10)
            node.create_timer(1.0 / rate_hz, self._publish_state)
        except Exception:
            self._ros.close()
            raise

    def _on_trajectory(self, arm: str, msg: object) -> None:
        if self._ours:
            msg.joint_names = [self._ours.get(n, n) for n in msg.joint_names]  # type: ignore[attr-defined]
        rec = ReceivedTrajectory(arm, JointTrajectory.from_ros_msg(msg), self._clock())
        with self._lock:
            self._active[arm] = rec
            self.received.append(rec)

    def _on_gripper(self, arm: str, msg: object) -> None:
        command = float(msg.data[0])  # type: ignore[attr-defined]
        with self._lock:
            self.gripper_commands.append((arm, command))
            self.gripper_times_s.append(self._clock())
            if self._closed_finger_m is not None:
                finger = self.config.finger_joint.format(side=arm[0])
                closing = command < GRIPPER_OPEN_M / 2
                self._q[finger] = self._closed_finger_m if closing else GRIPPER_OPEN_M

    def set_joints(self, q: dict[str, float]) -> None:
        """Stand the arm at ``q`` ({our joint name: rad}) from now on (a person moved it)."""
        with self._lock:
            self._active.clear()
            self._q.update(q)

    def joint_positions(self) -> dict[str, float]:
        """The simulated joints now (advancing the active trajectories)."""
        now = self._clock()
        with self._lock:
            for rec in self._active.values():
                q, _, _ = rec.trajectory.state_at(max(now - rec.received_s - self._lag_s, 0.0))
                self._q.update(zip(rec.trajectory.joint_names, q.tolist(), strict=True))
            return dict(self._q)

    def _publish_state(self) -> None:
        q = self.joint_positions()
        msg = self._JointState()
        msg.header.stamp = self._ros.node.get_clock().now().to_msg()
        msg.name = [self.config.robot_name(n) for n in q]
        msg.position = list(q.values())
        self._state_pub.publish(msg)

    def publish_image(self, rgb: np.ndarray) -> None:
        """Publish an RGB (H, W, 3) uint8 image as ``rgb8`` on the image topic."""
        self._image_pub.publish(image_msg(self._Image(), rgb))

    def close(self) -> None:
        """Stop the node and shut its private context down (idempotent)."""
        self._ros.close()

    def __enter__(self) -> FakeBaxterRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def image_msg(msg: Any, rgb: np.ndarray) -> Any:
    """``msg`` (a ``sensor_msgs/Image``) filled with the RGB (H, W, 3) uint8 image as rgb8."""
    img = np.ascontiguousarray(rgb, dtype=np.uint8)
    msg.height, msg.width = int(img.shape[0]), int(img.shape[1])
    msg.encoding = "rgb8"
    msg.step = int(img.shape[1] * 3)
    msg.data = img.tobytes()
    return msg


class FakeCamera:
    """A camera node: publishes the latest image it was given (:meth:`show`) on ``topic`` at
    ``rate_hz``, as ``Image`` (rgb8) or ``CompressedImage`` (JPEG). Nothing before the first
    :meth:`show`; ``frames`` counts what it published."""

    def __init__(
        self,
        topic: str,
        *,
        message: str = "Image",
        rate_hz: float = 15.0,
        node_name: str = "fake_camera",
    ) -> None:
        from sensor_msgs.msg import CompressedImage, Image

        if message not in ("Image", "CompressedImage"):
            raise InputError(f"message {message!r} is not one of: Image, CompressedImage")
        if not rate_hz > 0:
            raise InputError(f"rate_hz must be > 0, got {rate_hz!r}")
        self._message = message
        self._types = {"Image": Image, "CompressedImage": CompressedImage}
        self._lock = threading.Lock()
        self._image: np.ndarray | None = None
        self._encoded: bytes = b""
        self.frames = 0
        self._ros = RosNodeThread(node_name)
        try:
            self._pub = self._ros.node.create_publisher(self._types[message], topic, 10)
            self._ros.node.create_timer(1.0 / rate_hz, self._publish)
        except Exception:
            self._ros.close()
            raise

    def show(self, rgb: np.ndarray) -> None:
        """Publish ``rgb`` (H, W, 3) uint8 from the next frame on."""
        img = np.ascontiguousarray(rgb, dtype=np.uint8)
        encoded = b""
        if self._message == "CompressedImage":
            import cv2

            ok, buf = cv2.imencode(".jpg", img[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 95])
            if not ok:
                raise InputError("cannot JPEG-encode the image")
            encoded = buf.tobytes()
        with self._lock:
            self._image, self._encoded = img, encoded

    def _publish(self) -> None:
        with self._lock:
            img, encoded = self._image, self._encoded
        if img is None:
            return
        msg = self._types[self._message]()
        if self._message == "CompressedImage":
            msg.format = "jpeg"
            msg.data = encoded
        else:
            image_msg(msg, img)
        self._pub.publish(msg)
        self.frames += 1

    def close(self) -> None:
        self._ros.close()

    def __enter__(self) -> FakeCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
