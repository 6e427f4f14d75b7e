"""``foldtree cell check``: connect to what a cell file names and report what answers.

Why before a run: on a real cell most first failures are a topic spelt differently, a bridge
not started, a ``ROS_DOMAIN_ID`` that differs, a camera at 2 Hz, or an arm left somewhere
odd. Each check here names what it listened to and gives one verdict, so the lab fixes the
file or the setup before the robot is asked to move. Nothing is published and nothing moves.

The checks: joint states arriving (and at what rate), the arms' joints in them, the arms at
their safe start pose, a controller listening on every trajectory and gripper topic, camera
frames arriving (at what rate and size), and the calibrated camera seeing the workspace.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from baxter.cell import RETHINK_JOINTS, Cell
from baxter.ros_node import RosNodeThread
from skeleton.errors import FoldtreeError

Verdict = Literal["PASS", "FAIL"]


@dataclass(frozen=True)
class CheckResult:
    """One check's verdict and what it found (or what to do)."""

    name: str
    verdict: Verdict
    detail: str

    @property
    def passed(self) -> bool:
        return self.verdict == "PASS"

    def line(self) -> str:
        return f"{self.verdict} {self.name}: {self.detail}"


def _domain() -> str:
    return os.environ.get("ROS_DOMAIN_ID", "0")


@dataclass
class _Listener:
    """Joint states of one topic, counted with their arrival times (callback thread)."""

    count: int = 0
    first_s: float = 0.0
    last_s: float = 0.0
    msg: Any = None

    def on_msg(self, msg: Any, now_s: float) -> None:
        if self.count == 0:
            self.first_s = now_s
        self.count += 1
        self.last_s = now_s
        self.msg = msg

    def rate_hz(self) -> float:
        if self.count < 2 or self.last_s <= self.first_s:
            return 0.0
        return (self.count - 1) / (self.last_s - self.first_s)


def check_cell(
    cell: Cell, *, listen_s: float = 2.0, clock: Callable[[], float] = time.monotonic
) -> list[CheckResult]:
    """Run every check of the module docstring on ``cell`` (listening ``listen_s`` seconds)."""
    from sensor_msgs.msg import JointState

    results: list[CheckResult] = []
    lock = threading.Lock()
    joints = _Listener()

    def on_joint_state(msg: Any) -> None:
        with lock:
            joints.on_msg(msg, clock())

    ros = RosNodeThread("foldtree_cell_check")
    try:
        node = ros.node
        node.create_subscription(JointState, cell.robot.joint_state_topic, on_joint_state, 10)
        camera = _CameraProbe(cell)
        try:
            deadline = clock() + listen_s
            command_topics = _command_topics(cell)
            while clock() < deadline:
                with lock:
                    enough = joints.count >= 10
                if enough and camera.enough() and _all_listened(node, command_topics):
                    break
                time.sleep(0.02)
            with lock:
                state = _Listener(joints.count, joints.first_s, joints.last_s, joints.msg)
            results += _joint_checks(cell, state, node, listen_s)
            results += [_controllers_check(node, command_topics)]
            results += camera.results(listen_s)
        finally:
            camera.close()
    finally:
        ros.close()
    results.append(_view_check(cell))
    return results


def _command_topics(cell: Cell) -> list[str]:
    r = cell.robot
    return [t.format(arm=arm) for arm in r.arms for t in (r.trajectory_topic, r.gripper_topic)]


def _all_listened(node: Any, topics: list[str]) -> bool:
    return all(node.count_subscribers(t) > 0 for t in topics)


def _other_types(node: Any, topic: str) -> str:
    """What the ROS graph knows of ``topic`` (its types), for a message naming it."""
    for name, types in node.get_topic_names_and_types():
        if name == topic:
            return f"; the topic exists with type {', '.join(types)}"
    return ""


def _joint_checks(cell: Cell, state: _Listener, node: Any, listen_s: float) -> list[CheckResult]:
    topic = cell.robot.joint_state_topic
    if state.count == 0:
        return [
            CheckResult(
                "joint states",
                "FAIL",
                f"no sensor_msgs/JointState on {topic!r} within {listen_s:.1f} s"
                f"{_other_types(node, topic)}: is the robot (or baxter_bridge) running on "
                f"ROS_DOMAIN_ID {_domain()}, and is robot.joint_state_topic right?",
            )
        ]
    out = [
        CheckResult(
            "joint states", "PASS", f"{state.count} on {topic!r} ({state.rate_hz():.1f} Hz)"
        )
    ]
    msg = state.msg
    position = dict(zip([str(n) for n in msg.name], [float(p) for p in msg.position], strict=False))
    r = cell.robot
    wanted = {
        f"{arm}_{j}": r.robot_joint_name(f"{arm}_{j}") for arm in r.arms for j in RETHINK_JOINTS
    }
    missing = [theirs for theirs in wanted.values() if theirs not in position]
    if missing:
        out.append(
            CheckResult(
                "arm joints",
                "FAIL",
                f"{len(missing)} joint(s) of the {'/'.join(r.arms)} arm(s) missing from the joint "
                f"states: {', '.join(missing[:7])}; the message names "
                f"{', '.join(list(position)[:8])}...: set [robot.joint_names] of the cell file",
            )
        )
        return out
    out.append(CheckResult("arm joints", "PASS", f"all {len(wanted)} joints of {'/'.join(r.arms)}"))
    out.append(_safe_start_check(cell, {ours: position[theirs] for ours, theirs in wanted.items()}))
    return out


def _safe_start_check(cell: Cell, q: dict[str, float]) -> CheckResult:
    from baxter.cell_backend import safe_start_q

    r = cell.robot
    worst = (0.0, "")
    for arm in r.arms:
        start = safe_start_q(cell, arm)
        for j, target in zip(RETHINK_JOINTS, start, strict=True):
            off = abs(q[f"{arm}_{j}"] - target)
            if off > worst[0]:
                worst = (off, f"{arm}_{j}")
    tol = r.safe_start_tolerance_rad
    pose = "robot.safe_start_q" if r.safe_start_q else "the park pose"
    if worst[0] > tol:
        return CheckResult(
            "safe start",
            "FAIL",
            f"{worst[1]} is {worst[0]:.3f} rad from {pose} (tolerance {tol} rad): move the arm "
            "there (e.g. with Baxter's zero-g mode) before the first fold",
        )
    return CheckResult("safe start", "PASS", f"every joint within {worst[0]:.3f} rad of {pose}")


def _controllers_check(node: Any, topics: list[str]) -> CheckResult:
    deaf = [t for t in topics if node.count_subscribers(t) == 0]
    if deaf:
        return CheckResult(
            "controllers",
            "FAIL",
            f"nothing subscribes to {', '.join(repr(t) for t in deaf)}: start the "
            "joint_trajectory_controller / gripper controller (or python -m "
            "baxter.ros_trajectory_streamer), or fix robot.trajectory_topic / gripper_topic",
        )
    return CheckResult("controllers", "PASS", f"listening on {len(topics)} command topic(s)")


class _CameraProbe:
    """The cell's camera source, opened for the check; ROS frames are counted as they come."""

    def __init__(self, cell: Cell) -> None:
        from baxter.camera_source import RosImageSource, open_camera_source

        self._cell = cell
        self._error = ""
        self._source: Any = None
        try:
            self._source = open_camera_source(cell, undistort=False)
        except FoldtreeError as exc:
            self._error = str(exc)
        self._ros = self._source if isinstance(self._source, RosImageSource) else None

    def enough(self) -> bool:
        return self._ros is None or self._ros.frames >= 10

    def results(self, listen_s: float) -> list[CheckResult]:
        cam = self._cell.camera
        if self._source is None:
            return [CheckResult("camera", "FAIL", self._error)]
        if self._ros is not None:
            frames, rate = self._ros.frames, self._ros.rate_hz()
            where = f"sensor_msgs/{cam.message} on {cam.topic!r}"
            if frames == 0:
                return [
                    CheckResult(
                        "camera",
                        "FAIL",
                        f"no {where} within {listen_s:.1f} s: is the camera driver running on "
                        f"ROS_DOMAIN_ID {_domain()}, and are camera.topic and camera.message "
                        "right?",
                    )
                ]
            if rate < cam.min_rate_hz:
                return [
                    CheckResult(
                        "camera",
                        "FAIL",
                        f"{frames} frames of {where} at {rate:.1f} Hz, below camera.min_rate_hz "
                        f"{cam.min_rate_hz} Hz",
                    )
                ]
        try:
            image = self._source.capture()
        except FoldtreeError as exc:
            return [CheckResult("camera", "FAIL", str(exc))]
        h, w = image.shape[:2]
        if (w, h) != (cam.width, cam.height):
            return [
                CheckResult(
                    "camera",
                    "FAIL",
                    f"images are {w}x{h} px but the cell says {cam.width}x{cam.height} "
                    "(camera.width/height): recalibrate with --intrinsics",
                )
            ]
        what = (
            f"{self._ros.frames} frames at {self._ros.rate_hz():.1f} Hz on {cam.topic!r}"
            if self._ros is not None
            else f"source {cam.source}"
        )
        return [CheckResult("camera", "PASS", f"{what}, {w}x{h} px")]

    def close(self) -> None:
        if self._source is not None:
            self._source.close()


def _view_check(cell: Cell) -> CheckResult:
    """The calibrated camera sees the middle of the workspace on the table, at what scale."""
    model = cell.camera_model()
    box = cell.robot.workspace
    centre = ((box.x_m[0] + box.x_m[1]) / 2, (box.y_m[0] + box.y_m[1]) / 2, model.table_height_m)
    try:
        x, y = model.world_to_pixel(centre)
    except FoldtreeError:
        x, y = -1.0, -1.0
    if not (0 <= x < model.width and 0 <= y < model.height):
        return CheckResult(
            "calibration",
            "FAIL",
            f"the middle of the workspace ({centre[0]:.2f}, {centre[1]:.2f}) m is not in the "
            "image: run 'foldtree calibrate --cell CELL'",
        )
    mm_per_px = model.metres_per_pixel_on_table() * 1000
    return CheckResult(
        "calibration",
        "PASS",
        f"the workspace's middle at pixel ({x:.0f}, {y:.0f}); {mm_per_px:.2f} mm per pixel "
        "on the table",
    )


def all_passed(results: list[CheckResult]) -> bool:
    return all(r.passed for r in results)
