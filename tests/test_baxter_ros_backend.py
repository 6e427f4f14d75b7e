"""The ROS 2 backend against a fake Baxter: real rclpy nodes over loopback, real time."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

pytest.importorskip("rclpy")

from baxter.backend import FoldRequest
from baxter.errors import BackendError
from baxter.kinematics import ik_top_down
from baxter.model import NEUTRAL_Q, default_model
from baxter.ros_backend import RosBackend, RosBackendConfig
from baxter.ros_fake_robot import FakeBaxterRobot
from baxter.trajectory import PlanOptions

pytestmark = pytest.mark.ros

MODEL = default_model()
# A short fold so the real-time tests stay fast: start just above the pick point.
PICK, PLACE = (0.65, 0.25, -0.15), (0.65, 0.17, -0.15)
OPTIONS = PlanOptions(approach_height_m=0.04, gripper_dwell_s=0.1)


def _start_q() -> dict[str, float]:
    q_left = ik_top_down(MODEL.left, np.array(PICK) + np.array([0, 0, 0.04]), NEUTRAL_Q)
    q = dict(zip(MODEL.joint_names, np.tile(NEUTRAL_Q, 2), strict=True))
    q.update(zip(MODEL.left.joint_names, q_left, strict=True))
    return q


@pytest.fixture
def config(request: pytest.FixtureRequest) -> RosBackendConfig:
    # Unique topics per test: parallel or leftover nodes cannot interfere.
    tag = request.node.name.replace("[", "_").replace("]", "").replace("-", "_")
    return RosBackendConfig(
        trajectory_topic=f"/{tag}/{{arm}}_arm_controller/joint_trajectory",
        gripper_topic=f"/{tag}/{{arm}}_gripper_controller/commands",
        joint_state_topic=f"/{tag}/robot/joint_states",
        image_topic=f"/{tag}/camera/image",
        joint_state_timeout_s=5.0,
        image_timeout_s=1.0,
        settle_timeout_s=2.0,
    )


@pytest.fixture
def robot(config: RosBackendConfig) -> Iterator[FakeBaxterRobot]:
    fake = FakeBaxterRobot(config=config, q_initial=_start_q())
    yield fake
    fake.close()


@pytest.fixture
def backend(config: RosBackendConfig) -> Iterator[RosBackend]:
    b = RosBackend(config=config, plan_options=OPTIONS)
    yield b
    b.close()


def test_backend_executes_a_fold_on_the_fake_robot(
    robot: FakeBaxterRobot, backend: RosBackend
) -> None:
    phases: list[str] = []
    result = backend.execute_fold(
        FoldRequest(PICK, PLACE, 0.06, arm="left"),
        progress=lambda phase, frac: phases.append(phase),
        stop=threading.Event(),
    )
    assert result.completed and result.arm == "left"
    assert result.max_velocity_ratio <= 1.0 and result.max_acceleration_ratio <= 1.0
    # The fake robot got exactly our trajectory, and ended where it ends.
    assert len(robot.received) == 1
    sent = backend.published[0]
    np.testing.assert_allclose(robot.received[0].trajectory.positions, sent.positions)
    q = robot.joint_positions()
    np.testing.assert_allclose([q[n] for n in sent.joint_names], sent.positions[-1], atol=1e-6)
    p_end = MODEL.left.fk_position(sent.positions[-1])
    np.testing.assert_allclose(p_end, np.array(PLACE) + np.array([0, 0, 0.04]), atol=1e-3)
    assert [c for _, c in robot.gripper_commands] == [0.0, pytest.approx(0.020833)]
    assert {"descend", "lift", "lower", "retreat"} <= set(phases)


def test_stop_mid_motion_publishes_a_braking_trajectory_within_limits(
    robot: FakeBaxterRobot, backend: RosBackend
) -> None:
    stop = threading.Event()
    plan = backend.plan(FoldRequest(PICK, PLACE, 0.06, arm="left"))
    t_lift = next(p for p in plan.trajectory.phases if p.label == "lift")
    t_stop = 0.5 * (t_lift.t_start_s + t_lift.t_end_s)  # mid-lift: moving fast
    timer = threading.Timer(t_stop, stop.set)
    timer.start()
    try:
        result = backend.execute_plan(plan, progress=lambda *_: None, stop=stop)
    finally:
        timer.cancel()
    assert not result.completed
    brake = backend.published[-1]
    arm = MODEL.left
    np.testing.assert_allclose(brake.velocities[-1], 0.0, atol=1e-9)
    assert brake.max_velocity_ratio(arm.v_max) <= 1.0 + 1e-9
    assert brake.max_acceleration_ratio(arm.a_max) <= 1.0 + 1e-9
    assert np.all(np.abs(np.diff(brake.accelerations, axis=0)) <= arm.j_max * 0.01 + 1e-6)
    # It starts from the state of the running trajectory, which was moving.
    q0, v0, _ = plan.trajectory.state_at(result.duration_s - brake.duration_s)
    np.testing.assert_allclose(brake.positions[0], q0, atol=1e-9)
    assert np.max(np.abs(v0)) > 0.01
    deadline = time.monotonic() + 5.0
    while len(robot.received) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert len(robot.received) == 2  # the brake replaced the fold on the robot
    time.sleep(brake.duration_s + 0.1)
    q = robot.joint_positions()
    np.testing.assert_allclose([q[n] for n in arm.joint_names], brake.positions[-1], atol=1e-6)


def test_capture_image_returns_the_published_frame(
    robot: FakeBaxterRobot, backend: RosBackend
) -> None:
    frame = np.zeros((4, 6, 3), dtype=np.uint8)
    frame[1, 2] = (10, 20, 30)
    got: list[np.ndarray] = []
    reader = threading.Thread(target=lambda: got.append(backend.capture_image()))
    reader.start()
    deadline = time.monotonic() + 3.0
    while reader.is_alive() and time.monotonic() < deadline:
        robot.publish_image(frame)
        reader.join(timeout=0.05)
    assert got and np.array_equal(got[0], frame)


def test_capture_image_without_camera_is_a_clear_error(backend: RosBackend) -> None:
    with pytest.raises(BackendError, match="no sensor_msgs/Image"):
        backend.capture_image()
    with pytest.raises(BackendError, match="no camera model"):
        backend.camera()


def test_no_joint_states_is_a_clear_error(config: RosBackendConfig) -> None:
    from dataclasses import replace

    with (
        RosBackend(config=replace(config, joint_state_timeout_s=0.3)) as b,
        pytest.raises(BackendError, match="no sensor_msgs/JointState"),
    ):
        b.joint_positions()
