"""``--ros``: the recorded messages published live, received by a real rclpy node over
loopback (a dry run with ``--ros --no-record``)."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from baxter.ros_node import RosNodeThread
from trees.cli import main

PLAN2 = str(Path(__file__).resolve().parents[2] / "plans" / "short_sleeve_top_2step.json")


@pytest.mark.ros
@pytest.mark.slow
def test_ros_publishes_joint_states_the_robot_description_and_tree_status_live(
    tmp_path: Path,
) -> None:
    received: dict[str, list[Any]] = {"joints": [], "urdf": [], "tree": []}
    lock = threading.Lock()

    def keep(key: str) -> Any:
        def callback(msg: Any) -> None:
            with lock:
                received[key].append(msg)

        return callback

    latched = QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
    )
    with RosNodeThread("episodes_live_test") as ros:
        ros.node.create_subscription(JointState, "/joint_states", keep("joints"), 100)
        ros.node.create_subscription(String, "/robot_description", keep("urdf"), latched)
        ros.node.create_subscription(String, "/tree/status", keep("tree"), 100)
        out = tmp_path / "live"
        argv = ["run", "--class", "short_sleeve_top", "--plan", PLAN2, "--out", str(out)]
        assert main([*argv, "--backend", "dry-run", "--ros", "--no-record"]) == 0
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            with lock:
                if received["joints"] and received["urdf"] and received["tree"]:
                    break
            time.sleep(0.05)
    assert not (out / "episodes").exists()
    with lock:
        assert len(received["joints"]) > 100
        assert received["joints"][-1].name[:2] == ["left_s0", "left_s1"]
        assert (
            received["urdf"][0].data.lstrip().startswith("<?xml")
            or "<robot" in received["urdf"][0].data
        )
        assert '"root_status"' in received["tree"][0].data
