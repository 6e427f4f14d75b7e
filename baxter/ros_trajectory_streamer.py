"""Turn our trajectories into the position stream Baxter's joint controllers take (ROS 2).

Why: Baxter has no ros2_control ``joint_trajectory_controller``. Its ROS 1 software, reached
through ``baxter_bridge`` (baxter_common_ros2), takes ``baxter_core_msgs/JointCommand`` in
position mode on ``/robot/limb/<arm>/joint_command`` at a steady rate. This node stands where
the trajectory controller would: it subscribes to the topic :class:`~baxter.ros_backend.RosBackend`
publishes on, follows the latest trajectory like ``joint_trajectory_controller`` does (a new
message replaces the running one from the moment it arrives; after the end it holds the last
point) and streams position commands at ``rate_hz``. Gripper commands (finger position [m])
become ``baxter_core_msgs/EndEffectorCommand`` ("go" to a position in percent).

Output formats: ``"baxter"`` (JointCommand / EndEffectorCommand; needs the baxter_core_msgs
package from baxter_common_ros2 built and sourced) or ``"joint_state"`` (``sensor_msgs/JointState``
positions, for position controllers such as topic_based_ros2_control; also what the tests use).

Run: ``python -m baxter.ros_trajectory_streamer [--output baxter|joint_state]``.
"""

from __future__ import annotations

import argparse
import json
import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Literal

from baxter.errors import BackendError
from baxter.joint_trajectory import JointTrajectory
from baxter.ros_backend import GRIPPER_OPEN_M, RosBackendConfig, subscribe_as_controllers
from baxter.ros_node import RosNodeThread
from skeleton.errors import FoldtreeError

_LOG = logging.getLogger(__name__)

Output = Literal["baxter", "joint_state"]

#: baxter_core_msgs/JointCommand.POSITION_MODE
POSITION_MODE = 1
#: Hardware id of Rethink's electric gripper in EndEffectorCommand.
ELECTRIC_GRIPPER_ID = 65538


class TrajectoryStreamer:
    """A ROS 2 node streaming position commands from the latest trajectory of each arm."""

    def __init__(
        self,
        *,
        config: RosBackendConfig | None = None,
        output: Output = "baxter",
        command_topic: str = "/robot/limb/{arm}/joint_command",
        gripper_command_topic: str = "/robot/end_effector/{arm}_gripper/command",
        rate_hz: float = 100.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if output not in ("baxter", "joint_state"):
            raise BackendError(f"output must be 'baxter' or 'joint_state', not {output!r}")
        self.config = config if config is not None else RosBackendConfig()
        self.output = output
        self._clock = clock
        self._lock = threading.Lock()
        self._active: dict[str, tuple[JointTrajectory, float]] = {}
        cmd_type, grip_type = self._message_types(output)
        self._cmd_type, self._grip_type = cmd_type, grip_type

        self._ros = RosNodeThread("foldtree_trajectory_streamer")
        node = self._ros.node
        self._cmd_pubs: dict[str, Any] = {}
        self._grip_pubs: dict[str, Any] = {}
        try:
            subscribe_as_controllers(
                node, self.config, on_trajectory=self._on_trajectory, on_gripper=self._on_gripper
            )
            for arm in ("left", "right"):
                self._cmd_pubs[arm] = node.create_publisher(
                    cmd_type, command_topic.format(arm=arm), 10
                )
                if grip_type is not None:
                    self._grip_pubs[arm] = node.create_publisher(
                        grip_type, gripper_command_topic.format(arm=arm), 10
                    )
            node.create_timer(1.0 / rate_hz, self._stream)
        except Exception:
            self._ros.close()
            raise

    @staticmethod
    def _message_types(output: Output) -> tuple[Any, Any]:
        if output == "joint_state":
            from sensor_msgs.msg import JointState

            return JointState, None
        try:
            from baxter_core_msgs.msg import (  # type: ignore[import-not-found]
                EndEffectorCommand,
                JointCommand,
            )
        except ImportError as exc:
            raise BackendError(
                "baxter_core_msgs is not importable: build and source baxter_common_ros2 "
                "(see docs/real_robot.md), or use output='joint_state'"
            ) from exc
        return JointCommand, EndEffectorCommand

    def _on_trajectory(self, arm: str, msg: Any) -> None:
        try:
            traj = JointTrajectory.from_ros_msg(msg)
        except Exception as exc:  # a bad message must not kill the stream of the other arm
            _LOG.error("ignoring a malformed trajectory for the %s arm: %s", arm, exc)
            return
        with self._lock:
            self._active[arm] = (traj, self._clock())

    def _on_gripper(self, arm: str, msg: Any) -> None:
        if self._grip_type is None or not msg.data:
            return
        percent = max(0.0, min(100.0, 100.0 * float(msg.data[0]) / GRIPPER_OPEN_M))
        cmd = self._grip_type()
        cmd.id = ELECTRIC_GRIPPER_ID
        cmd.command = "go"
        cmd.args = json.dumps({"position": percent})
        self._grip_pubs[arm].publish(cmd)

    def _stream(self) -> None:
        now = self._clock()
        with self._lock:
            active = dict(self._active)
        for arm, (traj, t0) in active.items():
            q, _, _ = traj.state_at(now - t0)
            msg = self._cmd_type()
            if self.output == "joint_state":
                msg.name = list(traj.joint_names)
                msg.position = q.tolist()
            else:
                msg.mode = POSITION_MODE
                msg.names = list(traj.joint_names)
                msg.command = q.tolist()
            self._cmd_pubs[arm].publish(msg)

    def close(self) -> None:
        """Stop streaming and shut the node's private context down (idempotent)."""
        self._ros.close()


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--output", choices=("baxter", "joint_state"), default="baxter")
    ap.add_argument("--trajectory-topic", default=RosBackendConfig.trajectory_topic)
    ap.add_argument("--gripper-topic", default=RosBackendConfig.gripper_topic)
    ap.add_argument("--command-topic", default="/robot/limb/{arm}/joint_command")
    ap.add_argument("--rate-hz", type=float, default=100.0)
    args = ap.parse_args(argv)
    if not args.rate_hz > 0:
        ap.error(f"--rate-hz must be positive, got {args.rate_hz}")
    logging.basicConfig(level=logging.INFO)
    try:
        config = RosBackendConfig(
            trajectory_topic=args.trajectory_topic, gripper_topic=args.gripper_topic
        )
        streamer = TrajectoryStreamer(
            config=config,
            output=args.output,
            command_topic=args.command_topic,
            rate_hz=args.rate_hz,
        )
    except FoldtreeError as exc:
        raise SystemExit(f"ros_trajectory_streamer: error: {exc}") from None
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return 0
    finally:
        streamer.close()


if __name__ == "__main__":
    raise SystemExit(main())
