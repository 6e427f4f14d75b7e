"""The ROS 2 backend against a fake Baxter: real rclpy nodes over loopback, real time."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("rclpy")

from baxter.backend import FoldRequest
from baxter.errors import BackendError
from baxter.joint_trajectory import JointTrajectory
from baxter.kinematics import ik_top_down
from baxter.model import NEUTRAL_Q, default_model
from baxter.ros_backend import RosBackend, RosBackendConfig, grasp_failure
from baxter.ros_fake_robot import FakeBaxterRobot
from baxter.trajectory import PlanOptions
from skeleton.errors import InputError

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
    # The robot runs a few ms behind the backend's clock (transport): wait for its end. Both
    # checks are absolute (rtol=0): the wait used np.allclose's default rtol=1e-5, so it
    # stopped waiting 3e-7 rad before the end and the rtol=1e-7 assertion then failed (flaky).
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        q = robot.joint_positions()
        if np.allclose([q[n] for n in sent.joint_names], sent.positions[-1], rtol=0, atol=1e-9):
            break
        time.sleep(0.01)
    np.testing.assert_allclose(
        [q[n] for n in sent.joint_names], sent.positions[-1], rtol=0, atol=1e-9
    )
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

    def progress(phase: str, fraction: float) -> None:  # the operator presses stop mid-lift
        if fraction * plan.duration_s >= t_stop:
            stop.set()

    result = backend.execute_plan(plan, progress=progress, stop=stop)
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
    # The fake robot follows the brake to rest at its last point.
    deadline = time.monotonic() + brake.duration_s + 5.0
    err = np.inf
    while err > 1e-6 and time.monotonic() < deadline:
        q = robot.joint_positions()
        err = np.max(np.abs(np.array([q[n] for n in arm.joint_names]) - brake.positions[-1]))
        time.sleep(0.02)
    assert err <= 1e-6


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


def _min_jerk(q0: np.ndarray, q1: np.ndarray, duration_s: float) -> JointTrajectory:
    """A minimum-jerk joint move sampled at 100 Hz (positions, velocities, accelerations)."""
    t = np.linspace(0.0, duration_s, int(duration_s * 100) + 1)
    u = (t / duration_s)[:, None]
    d = q1 - q0
    return JointTrajectory(
        joint_names=MODEL.left.joint_names,
        times_s=t,
        positions=q0 + d * (10 * u**3 - 15 * u**4 + 6 * u**5),
        velocities=d * (30 * u**2 - 60 * u**3 + 30 * u**4) / duration_s,
        accelerations=d * (60 * u - 180 * u**2 + 120 * u**3) / duration_s**2,
    )


def test_streamer_turns_the_trajectory_into_a_position_stream(config: RosBackendConfig) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from baxter.ros_trajectory_streamer import TrajectoryStreamer

    command_topic = config.trajectory_topic.replace("joint_trajectory", "position_commands")
    streamer = TrajectoryStreamer(config=config, output="joint_state", command_topic=command_topic)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("stream_listener", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    got: list[tuple[float, np.ndarray]] = []

    def on_command(msg: JointState) -> None:
        got.append((time.monotonic(), np.array(msg.position)))

    node.create_subscription(JointState, command_topic.format(arm="left"), on_command, 100)
    backend = RosBackend(config=config)
    try:
        q0 = np.array([_start_q()[n] for n in MODEL.left.joint_names])
        q1 = q0 + np.array([0.1, -0.1, 0.05, 0.1, 0.0, -0.1, 0.2])
        traj = _min_jerk(q0, q1, 1.0)
        backend.publish_trajectory("left", traj)  # waits until the streamer subscribed
        t_sent = time.monotonic()
        while time.monotonic() < t_sent + traj.duration_s + 2.0:
            executor.spin_once(timeout_sec=0.05)
            if got and got[-1][0] > t_sent + traj.duration_s + 0.3:
                break
        after = [(t - t_sent, q) for t, q in got if t >= t_sent]
        assert after, "no position commands streamed"
        np.testing.assert_allclose(after[-1][1], q1, atol=1e-9)  # holds the last point
        moving = [(t, q) for t, q in after if 0.1 < t < traj.duration_s - 0.1]
        assert len(moving) > 20  # about 100 Hz
        # Every command lies on the trajectory, at most 0.3 s behind (transport on a loaded
        # machine), never ahead of it.
        lags = np.linspace(0.0, 0.3, 61)
        for t, q in moving:
            assert min(np.max(np.abs(q - traj.state_at(t - lag)[0])) for lag in lags) < 0.005
    finally:
        backend.close()
        streamer.close()
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()


def test_streamer_without_baxter_messages_names_the_missing_package() -> None:
    try:
        import baxter_core_msgs  # type: ignore[import-not-found]  # noqa: F401
    except ImportError:
        from baxter.ros_trajectory_streamer import TrajectoryStreamer

        with pytest.raises(BackendError, match="baxter_core_msgs"):
            TrajectoryStreamer(output="baxter")
    else:
        pytest.skip("baxter_core_msgs is installed here")


def test_braking_from_a_moving_state_ends_at_rest_within_limits() -> None:
    from baxter.braking import braking_trajectory

    arm = MODEL.left
    q = 0.5 * (arm.q_min + arm.q_max)
    v = 0.4 * arm.v_max * np.array([1, -1, 1, -1, 1, -1, 1])
    a = 0.5 * arm.a_max
    brake = braking_trajectory(arm, q, v, a)
    assert np.all(brake.positions >= arm.q_min) and np.all(brake.positions <= arm.q_max)
    np.testing.assert_allclose(brake.positions[0], q)
    np.testing.assert_allclose(brake.velocities[-1], 0.0, atol=1e-12)
    assert brake.max_velocity_ratio(arm.v_max) <= 1.0 + 1e-9
    assert brake.max_acceleration_ratio(arm.a_max) <= 1.0 + 1e-9
    assert brake.phases[0].label == "brake"


def test_ruckig_failures_become_trajectory_errors() -> None:
    from baxter.braking import braking_trajectory
    from baxter.errors import TrajectoryError

    with pytest.raises(TrajectoryError, match="ruckig"):
        braking_trajectory(MODEL.left, NEUTRAL_Q, np.full(7, np.nan), np.zeros(7))


def test_publishing_without_a_controller_is_a_clear_error(config: RosBackendConfig) -> None:
    from dataclasses import replace

    with RosBackend(config=replace(config, joint_state_timeout_s=0.3)) as b:
        traj = _min_jerk(NEUTRAL_Q, NEUTRAL_Q + 0.1, 0.5)
        with pytest.raises(BackendError, match="nothing subscribes"):
            b.publish_trajectory("left", traj)


def test_braking_trajectory_is_still_importable_from_ros_backend() -> None:
    # It moved to baxter.braking (both backends use it); old imports keep working.
    from baxter import braking, ros_backend

    assert ros_backend.braking_trajectory is braking.braking_trajectory


def test_plan_near_the_robot_falls_back_to_the_arm_that_reaches_the_pre_grasp(
    config: RosBackendConfig, backend: RosBackend
) -> None:
    # Regression (issue 3, gap a): from the park pose choose_arm picks the left arm for a pick
    # at (0.263, 0.146), which it reaches on the table but not 10 cm above; the sim backend fell
    # back to the right arm, the ROS backend raised IKError. Both now plan through
    # baxter.arm_fallback.
    from dataclasses import replace

    from baxter.sim_scene import park_q

    q_park = dict(
        zip(MODEL.joint_names, np.concatenate([park_q("left"), park_q("right")]), strict=True)
    )
    table_z = -0.2
    request = FoldRequest((0.263, 0.146, table_z), (0.45, 0.0, table_z), 0.1)
    backend.plan_options = replace(OPTIONS, approach_height_m=0.10)
    with FakeBaxterRobot(config=config, q_initial=q_park):
        plan = backend.plan(request)
    assert plan.arm == "right"
    # The plan starts from the fake robot's joints (read over ROS), not from a default.
    q_right = np.array([q_park[n] for n in MODEL.right.joint_names])
    np.testing.assert_allclose(plan.trajectory.positions[0], MODEL.right.clip(q_right), atol=1e-9)


def test_stop_while_the_arm_settles_holds_it_where_it_is(config: RosBackendConfig) -> None:
    # A controller 0.6 s behind the commanded time: when the trajectory ends the arm is still
    # on its way, and the backend waits for it. A stop then must hold the arm, not let it go on.
    lagging = FakeBaxterRobot(config=config, q_initial=_start_q(), tracking_lag_s=0.6)
    backend = RosBackend(config=config, plan_options=OPTIONS)
    try:
        stop = threading.Event()
        plan = backend.plan(FoldRequest(PICK, PLACE, 0.06, arm="left"))

        def progress(phase: str, fraction: float) -> None:  # pressed as the trajectory ends
            if fraction >= 1.0:
                stop.set()

        result = backend.execute_plan(plan, progress=progress, stop=stop)
        assert not result.completed
        assert result.duration_s >= plan.duration_s
        hold = backend.published[-1]
        assert hold is not plan.trajectory
        np.testing.assert_allclose(hold.velocities[-1], 0.0, atol=1e-9)
        arm = MODEL.left
        deadline = time.monotonic() + 5.0
        while len(lagging.received) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(lagging.received) == 2  # the hold replaced the fold on the robot
        time.sleep(0.8)  # longer than the lag: an arm still following the fold would move on
        q = lagging.joint_positions()
        q_now = np.array([q[n] for n in arm.joint_names])
        np.testing.assert_allclose(q_now, hold.positions[-1], atol=1e-9)
        goal_err = np.max(np.abs(q_now - plan.trajectory.positions[-1]))
        assert goal_err > 1e-3  # it stopped short of the fold's end
    finally:
        backend.close()
        lagging.close()


def test_fake_robot_refuses_a_negative_lag(config: RosBackendConfig) -> None:
    with pytest.raises(InputError, match="tracking_lag_s"):
        FakeBaxterRobot(config=config, tracking_lag_s=-1.0)


@pytest.mark.parametrize(
    ("closed_finger_m", "failure"),
    [(0.0015, ""), (0.0, "nothing grasped: the left gripper closed to 0.00 mm")],
    ids=["cloth_between_the_fingers", "closed_on_nothing"],
)
def test_the_gripper_state_tells_a_fold_that_held_cloth_from_one_that_closed_on_nothing(
    config: RosBackendConfig, closed_finger_m: float, failure: str
) -> None:
    with (
        FakeBaxterRobot(config=config, q_initial=_start_q(), closed_finger_m=closed_finger_m),
        RosBackend(config=config, plan_options=OPTIONS) as backend,
    ):
        result = backend.execute_fold(
            FoldRequest(PICK, PLACE, 0.06, arm="left"),
            progress=lambda phase, frac: None,
            stop=threading.Event(),
        )
    assert result.completed
    assert result.failure.startswith(failure) and bool(result.failure) == bool(failure)


def test_grasp_failure_needs_the_finger_position_to_judge() -> None:
    assert grasp_failure(None, min_gap_m=0.0003, arm="left") == ""  # not published: unknown
    assert grasp_failure(0.0003, min_gap_m=0.0003, arm="left") == ""
    assert grasp_failure(0.0001, min_gap_m=0.0003, arm="right").startswith(
        "nothing grasped: the right gripper closed to 0.10 mm"
    )


def test_stop_brakes_from_where_a_lagging_arm_is_not_from_where_it_should_be(
    config: RosBackendConfig,
) -> None:
    """A trajectory that reaches the controller late (a large message on a busy link) runs
    behind the backend's clock; the brake must start where the arm is, on the fold's path,
    not a lag ahead of it (a jump)."""
    lag_s = 0.3
    with (
        FakeBaxterRobot(config=config, q_initial=_start_q(), tracking_lag_s=lag_s) as robot,
        RosBackend(config=replace(config, settle_timeout_s=5.0), plan_options=OPTIONS) as backend,
    ):
        plan = backend.plan(FoldRequest(PICK, PLACE, 0.06, arm="left"))
        t_lift = next(p for p in plan.trajectory.phases if p.label == "lift")
        t_stop = 0.5 * (t_lift.t_start_s + t_lift.t_end_s)
        stop = threading.Event()

        def progress(phase: str, fraction: float) -> None:
            if fraction * plan.duration_s >= t_stop:
                stop.set()

        result = backend.execute_plan(plan, progress=progress, stop=stop)
        brake = backend.published[-1]
        # the brake is published, not yet necessarily received: wait for it to arrive
        deadline_s = time.monotonic() + 5.0
        while len(robot.received) < 2 and time.monotonic() < deadline_s:
            time.sleep(0.01)
        q_arm = robot.joint_positions()
        fold_received, brake_received = robot.received[0], robot.received[-1]
    assert not result.completed
    assert brake_received is not fold_received, "the brake never reached the robot"
    t_arm = result.duration_s - brake.duration_s
    # Where the arm really was on its fold when the brake reached it, on the robot's own
    # clock. A correct brake starts from the arm's last reported state, so at most a state
    # period and a message's transport before that (tenths of a second on a loaded
    # machine); a brake from the backend's clock would start lag_s (0.3 s) ahead of it.
    t_arm_robot = brake_received.received_s - fold_received.received_s - lag_s
    assert -0.2 < t_arm - t_arm_robot < 0.1, (t_arm, t_arm_robot)
    assert t_arm > t_stop - lag_s - 0.1
    q_left = np.array([q_arm[n] for n in MODEL.left.joint_names])
    # braked from the arm's own state: it comes to rest close to where it was
    assert np.max(np.abs(brake.positions[0] - plan.trajectory.state_at(t_arm)[0])) < 1e-9
    assert np.max(np.abs(q_left - brake.positions[0])) < 0.1


def test_the_gripper_waits_for_a_lagging_arm_to_get_there(config: RosBackendConfig) -> None:
    """The gripper closes when the arm is down at the pick, not when the backend's clock says
    it should be: with the arm 0.3 s behind, a close on the clock would grasp 0.3 s early,
    above the cloth."""
    lag_s = 0.3
    with (
        FakeBaxterRobot(config=config, q_initial=_start_q(), tracking_lag_s=lag_s) as robot,
        RosBackend(config=replace(config, settle_timeout_s=5.0), plan_options=OPTIONS) as backend,
    ):
        plan = backend.plan(FoldRequest(PICK, PLACE, 0.06, arm="left"))
        result = backend.execute_plan(plan, progress=lambda *_: None, stop=threading.Event())
        fold = robot.received[0]
        sent = list(zip(robot.gripper_commands, robot.gripper_times_s, strict=True))
    assert result.completed
    events = plan.trajectory.gripper_events
    assert [e.command for e in events] == ["close", "open"]
    assert len(sent) == 2
    for event, (_, received_s) in zip(events, sent, strict=True):
        t_arm = received_s - fold.received_s - lag_s  # where the arm was on its fold
        assert t_arm >= event.time_s - 0.05, (
            f"{event.command} came {event.time_s - t_arm:.2f} s early"
        )
        assert t_arm <= event.time_s + 0.25
