"""Execution on a real Baxter (or anything speaking ros2_control) over ROS 2.

What goes over the wire:

* the planned motion as ``trajectory_msgs/JointTrajectory`` on
  ``trajectory_topic.format(arm=...)`` (default ``/{arm}_arm_controller/joint_trajectory``, the
  topic interface of a ros2_control ``joint_trajectory_controller``). Every point carries
  positions, velocities and accelerations, so the controller's quintic interpolation
  reproduces the jerk-limited ruckig timing. The header stamp is zero: "start now, replace
  whatever runs", which is how the operator stop swaps in its braking trajectory;
* gripper commands as ``std_msgs/Float64MultiArray`` ``[finger_position_m]`` on
  ``gripper_topic.format(arm=...)`` (default ``/{arm}_gripper_controller/commands``, a
  ros2_control forward command controller; 0.0 closed, 0.020833 open, the URDF's finger range);
* the robot state is read from ``sensor_msgs/JointState`` on ``joint_state_topic`` (default
  ``/robot/joint_states``, Baxter's own topic), and plans start from it. Its gripper finger
  joint (``finger_joint``) tells a grasp of nothing: fingers that closed (almost) fully
  before the release held no cloth (:func:`grasp_failure`); a robot that does not publish the
  finger joint reports no grasp failures;
* camera images from ``sensor_msgs/Image`` on ``image_topic``, or from a
  :class:`~baxter.camera_source.CameraSource` passed in (a cell's camera: a topic of ``Image``
  or ``CompressedImage``, photos, a render); their geometry is the
  :class:`~skeleton.camera.CameraModel` passed in (calibrated offline, ``foldtree calibrate``).

A cell file (:mod:`baxter.cell`, :func:`baxter.cell_backend.ros_backend_for_cell`) adds its
limits: the robot's own joint names (``joint_names``, ours to theirs, both ways on the wire),
the arms allowed, the workspace box every planned sample is checked against before anything is
sent (:mod:`baxter.cell_safety`), and the speed scale (a slower ``model``; the operator stop
brakes with the full limits of ``brake_model``).

See ``docs/real_robot.md`` for reaching a real Baxter (ROS 1) through baxter_bridge.

Threading: the backend owns a :class:`~baxter.ros_node.RosNodeThread`: an ``rclpy.Context`` of
its own (it never touches the global one), one node, and a single-threaded executor spinning in a
daemon thread. Subscription callbacks only store the latest message under a lock; the methods
below are called from a worker thread of the behaviour tree and may block.
"""

from __future__ import annotations

import collections
import functools
import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from baxter.arm_fallback import plan_fold_either_arm
from baxter.backend import Arm, FoldRequest, FoldResult, ProgressCallback
from baxter.braking import braking_trajectory
from baxter.camera_source import CameraSource
from baxter.cell import WorkspaceBox
from baxter.cell_safety import CellLimitError, check_workspace, restrict_arm
from baxter.errors import BackendError
from baxter.joint_trajectory import JointTrajectory
from baxter.model import ArmModel, BaxterModel, default_model
from baxter.ros_node import RosNodeThread
from baxter.trajectory import FoldPlan, PlanOptions
from skeleton.camera import CameraModel

_LOG = logging.getLogger(__name__)

#: Re-exported: the brake moved to :mod:`baxter.braking` (both backends use it).
__all__ = [
    "GRIPPER_CLOSED_M",
    "GRIPPER_OPEN_M",
    "RosBackend",
    "RosBackendConfig",
    "braking_trajectory",
    "grasp_failure",
    "image_to_rgb",
    "subscribe_as_controllers",
]

#: Finger joint positions [m] of the electric gripper (URDF l_gripper_l_finger_joint range).
GRIPPER_OPEN_M = 0.020833
GRIPPER_CLOSED_M = 0.0
#: A finger nearer than this to closed [m] has nothing between it and the other: even a thin
#: shirt is a few tenths of a millimetre per layer, and the fingers squeeze one to two.
MIN_GRASP_GAP_M = 0.0003
#: A measured joint state this close to a sample of the running fold [rad, every joint] is on
#: its path (the brake then starts from that sample).
ON_PATH_RAD = 0.02
#: Samples this much farther from the measured joints than the nearest are as near [rad]:
#: the arm holds still there (a gripper dwell), and it is at the latest of them.
HOLD_RAD = 1e-4
#: How long a gripper event waits for an arm running late [s] before it goes anyway.
EVENT_WAIT_S = 1.0
#: History depth of the command topics (trajectories, gripper), on both ends.
COMMAND_QUEUE_DEPTH = 10


@dataclass(frozen=True)
class RosBackendConfig:
    """Topics, timeouts and the camera of a ROS 2 robot.

    trajectory_topic / gripper_topic : format strings with ``{arm}`` ("left"/"right").
    joint_state_topic : where the robot's joint states arrive.
    image_topic : the table camera's ``sensor_msgs/Image`` topic.
    camera_model : calibrated geometry of that camera (None: ``camera()`` raises).
    joint_state_timeout_s : how long to wait for a first joint state before planning.
    image_timeout_s : how long ``capture_image`` waits for a fresh image.
    goal_tolerance_rad : final joint error accepted when checking that the robot followed.
    settle_timeout_s : extra time after the trajectory's end for the robot to arrive.
    node_name : the ROS node name.
    finger_joint : the gripper finger joint in the joint states, ``{side}`` "l" or "r".
    min_grasp_gap_m : a finger closer than this to closed [m] before the release held no cloth.
    gripper_open_m / gripper_closed_m : the finger positions commanded to open / close [m].
    joint_names : the robot's name of each of our joints (``left_s0`` -> its name); missing
        ones are the same.
    arms : the arms a fold may use.
    workspace : the box every planned gripper sample must lie in (``None``: no box).
    return_q : per arm, the pose [rad, s0..w2] it returns to after each fold (none: it stays
        where the fold ended, above the table).
    """

    trajectory_topic: str = "/{arm}_arm_controller/joint_trajectory"
    gripper_topic: str = "/{arm}_gripper_controller/commands"
    joint_state_topic: str = "/robot/joint_states"
    image_topic: str = "/cameras/table_camera/image"
    camera_model: CameraModel | None = None
    joint_state_timeout_s: float = 2.0
    image_timeout_s: float = 2.0
    goal_tolerance_rad: float = 0.02
    settle_timeout_s: float = 1.0
    node_name: str = "foldtree_baxter"
    finger_joint: str = "{side}_gripper_l_finger_joint"
    min_grasp_gap_m: float = MIN_GRASP_GAP_M
    gripper_open_m: float = GRIPPER_OPEN_M
    gripper_closed_m: float = GRIPPER_CLOSED_M
    joint_names: Mapping[str, str] = field(default_factory=dict)
    arms: tuple[Arm, ...] = ("left", "right")
    workspace: WorkspaceBox | None = None
    return_q: Mapping[str, tuple[float, ...]] = field(default_factory=dict)

    def robot_name(self, ours: str) -> str:
        return self.joint_names.get(ours, ours)

    def ours_by_robot_name(self) -> dict[str, str]:
        return {theirs: ours for ours, theirs in self.joint_names.items()}

    def __post_init__(self) -> None:
        for name in ("trajectory_topic", "gripper_topic"):
            value = getattr(self, name)
            try:
                value.format(arm="left")
            except (KeyError, IndexError) as exc:
                raise BackendError(f"{name} {value!r} may only contain the field {{arm}}") from exc
        for name in ("joint_state_timeout_s", "image_timeout_s", "settle_timeout_s"):
            if not getattr(self, name) > 0:
                raise BackendError(f"RosBackendConfig.{name} must be positive")


def grasp_failure(finger_m: float | None, *, min_gap_m: float, arm: str) -> str:
    """Why a gripper whose finger is at ``finger_m`` [m from closed] before the release holds
    no cloth: closed (almost) fully on nothing; "" when it holds some or the position is
    unknown (``None``)."""
    if finger_m is None or finger_m >= min_gap_m:
        return ""
    return (
        f"nothing grasped: the {arm} gripper closed to {finger_m * 1000:.2f} mm, nothing "
        f"between its fingers (less than {min_gap_m * 1000:.2f} mm)"
    )


@dataclass
class _Latest:
    """The last message of a topic and how many have arrived (guarded by the backend's lock)."""

    msg: Any = None
    count: int = 0
    stamp: float = 0.0


@dataclass
class RosBackend:
    """An :class:`~baxter.backend.ExecutionBackend` that drives the robot over ROS 2.

    ``clock`` (monotonic seconds) and ``sleep`` are injectable for tests; by default real time.
    ``model`` plans the folds (a cell's speed scale slows it down); ``brake_model`` (default:
    ``model``) times the operator stop's brake. ``camera_source`` (default: none) replaces the
    ``image_topic`` subscription; the backend closes it.
    """

    config: RosBackendConfig = field(default_factory=RosBackendConfig)
    model: BaxterModel = field(default_factory=default_model)
    plan_options: PlanOptions = field(default_factory=PlanOptions)
    clock: Callable[[], float] = time.monotonic
    brake_model: BaxterModel | None = None
    camera_source: CameraSource | None = None

    def __post_init__(self) -> None:
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Image, JointState
        from std_msgs.msg import Float64MultiArray
        from trajectory_msgs.msg import JointTrajectory as RosJointTrajectory

        self._lock = threading.Condition()
        self._joint_state = _Latest()
        self._image = _Latest()
        self._ours = self.config.ours_by_robot_name()
        #: The last trajectories published, in order (the last one is what the robot runs).
        self.published: collections.deque[JointTrajectory] = collections.deque(maxlen=16)
        self._ros = RosNodeThread(self.config.node_name)
        try:
            node = self._ros.node
            self._traj_pubs = {
                arm: node.create_publisher(
                    RosJointTrajectory,
                    self.config.trajectory_topic.format(arm=arm),
                    COMMAND_QUEUE_DEPTH,
                )
                for arm in ("left", "right")
            }
            self._gripper_pubs = {
                arm: node.create_publisher(
                    Float64MultiArray,
                    self.config.gripper_topic.format(arm=arm),
                    COMMAND_QUEUE_DEPTH,
                )
                for arm in ("left", "right")
            }
            node.create_subscription(
                JointState,
                self.config.joint_state_topic,
                lambda m: self._store(self._joint_state, m),
                qos_profile_sensor_data,
            )
            if self.camera_source is None:
                node.create_subscription(
                    Image,
                    self.config.image_topic,
                    lambda m: self._store(self._image, m),
                    qos_profile_sensor_data,
                )
        except Exception:
            self._ros.close()
            raise

    # ---------------------------------------------------------------- infrastructure
    def _store(self, slot: _Latest, msg: Any) -> None:
        with self._lock:
            slot.msg = msg
            slot.count += 1
            slot.stamp = self.clock()
            self._lock.notify_all()

    def close(self) -> None:
        """Stop spinning, destroy the node and shut the private context down (idempotent); the
        camera source too."""
        self._ros.close()
        if self.camera_source is not None:
            self.camera_source.close()

    def __enter__(self) -> RosBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---------------------------------------------------------------- robot state
    def joint_positions(self, *, timeout_s: float | None = None) -> dict[str, float]:
        """The latest joint state as ``{name: position}``; waits for the first one."""
        timeout = self.config.joint_state_timeout_s if timeout_s is None else timeout_s
        with self._lock:
            if not self._lock.wait_for(lambda: self._joint_state.count > 0, timeout=timeout):
                raise BackendError(
                    f"no sensor_msgs/JointState on {self.config.joint_state_topic!r} within "
                    f"{timeout} s; is the robot (or baxter_bridge) running on ROS_DOMAIN_ID "
                    "of this process?"
                )
            msg = self._joint_state.msg
        ours = self._ours
        return {
            ours.get(str(n), str(n)): float(p) for n, p in zip(msg.name, msg.position, strict=False)
        }

    def camera(self) -> CameraModel:
        if self.config.camera_model is None:
            raise BackendError(
                "RosBackend has no camera model: pass RosBackendConfig(camera_model=...) with "
                "the calibrated table camera"
            )
        return self.config.camera_model

    def scale_px_per_m(self) -> float:
        """The camera's scale on the table [px/m] (the console's side view uses it)."""
        return 1.0 / self.camera().metres_per_pixel_on_table()

    def capture_image(self) -> np.ndarray:
        """The next image of the camera source, or arriving on ``image_topic``, as RGB
        (H, W, 3) uint8."""
        if self.camera_source is not None:
            return self.camera_source.capture()
        with self._lock:
            seen = self._image.count
            if not self._lock.wait_for(
                lambda: self._image.count > seen, timeout=self.config.image_timeout_s
            ):
                raise BackendError(
                    f"no sensor_msgs/Image on {self.config.image_topic!r} within "
                    f"{self.config.image_timeout_s} s; check the camera driver and the topic name"
                )
            msg = self._image.msg
        return image_to_rgb(msg)

    # ---------------------------------------------------------------- motion
    def plan(
        self, request: FoldRequest, *, should_stop: Callable[[], bool] | None = None
    ) -> FoldPlan:
        """Plan ``request`` from the robot's current joints.

        Without an arm in the request, an arm choice that cannot reach the whole path (e.g. the
        pre-grasp point above a pick near the robot) falls back to the other arm, as in
        simulation (:func:`baxter.arm_fallback.plan_fold_either_arm`). With one arm allowed
        (``config.arms``) the fold is planned for it; with a workspace box, a plan leaving it
        raises :class:`~baxter.cell_safety.WorkspaceError` and nothing is sent.
        """
        plan = plan_fold_either_arm(
            restrict_arm(request, self.config.arms),
            self.joint_positions(),
            model=self.model,
            options=self.plan_options,
            should_stop=should_stop,
        )
        if plan.arm not in self.config.arms:
            raise CellLimitError(
                f"only the {plan.arm} arm can make this fold, and the cell allows "
                f"{', '.join(self.config.arms)} (robot.arms of the cell file)"
            )
        if self.config.workspace is not None:
            check_workspace(plan, self.model.arm(plan.arm), self.config.workspace)
        return plan

    def plan_fold(self, request: FoldRequest) -> FoldPlan:
        """:class:`~baxter.fold_preview.FoldPlanner`: :meth:`plan` from the joints now."""
        return self.plan(request)

    def publish_trajectory(self, arm: Arm, trajectory: JointTrajectory) -> None:
        """Send ``trajectory`` to the arm's controller (replacing what it runs).

        Waits (up to ``joint_state_timeout_s``) until the controller has subscribed: a
        trajectory published before the topics are matched would be lost silently.
        """
        pub = self._traj_pubs[arm]
        deadline = self.clock() + self.config.joint_state_timeout_s
        while pub.get_subscription_count() == 0:
            if self.clock() > deadline:
                raise BackendError(
                    f"nothing subscribes to {pub.topic_name!r}: is the {arm} arm's "
                    "joint_trajectory_controller (or baxter.ros_trajectory_streamer) running?"
                )
            time.sleep(0.01)
        msg = trajectory.to_ros_msg()
        if self.config.joint_names:
            msg.joint_names = [self.config.robot_name(n) for n in msg.joint_names]
        pub.publish(msg)
        self.published.append(trajectory)

    def command_gripper(self, arm: Arm, command: str) -> None:
        from std_msgs.msg import Float64MultiArray

        cfg = self.config
        value = cfg.gripper_closed_m if command == "close" else cfg.gripper_open_m
        self._gripper_pubs[arm].publish(Float64MultiArray(data=[value]))

    def _grasp_failure(self, arm: Arm) -> str:
        """Before the release: why the gripper of ``arm`` holds no cloth ("" when it does, or
        when the robot does not publish its finger joint)."""
        name = self.config.finger_joint.format(side=arm[0])
        finger_m = self.joint_positions().get(name)
        if finger_m is not None:
            finger_m -= self.config.gripper_closed_m
        return grasp_failure(finger_m, min_gap_m=self.config.min_grasp_gap_m, arm=arm)

    def execute_fold(
        self, request: FoldRequest, *, progress: ProgressCallback, stop: threading.Event
    ) -> FoldResult:
        """Plan from the current joints, publish, follow; brake smoothly if ``stop`` is set."""
        plan = self.plan(request, should_stop=stop.is_set)
        return self.execute_plan(plan, progress=progress, stop=stop)

    def execute_plan(
        self, plan: FoldPlan, *, progress: ProgressCallback, stop: threading.Event
    ) -> FoldResult:
        """Send a planned fold and follow it by time; gripper events at their times, and not
        before the arm got there (:meth:`_arm_time`: a trajectory that reached the controller
        late runs late; the gripper waits for the arm, at most :data:`EVENT_WAIT_S`)."""
        traj = plan.trajectory
        arm = self.model.arm(plan.arm)
        self.publish_trajectory(plan.arm, traj)
        t0 = self.clock()
        events = list(traj.gripper_events)
        period = 0.02
        failure = ""

        def gripper(command: str) -> None:
            nonlocal failure
            if command == "open" and not failure:
                failure = self._grasp_failure(plan.arm)
            self.command_gripper(plan.arm, command)

        while True:
            t = self.clock() - t0
            while events and self._event_due(plan, arm, events[0].time_s, t):
                gripper(events.pop(0).command)
            if stop.is_set():
                return self._brake(plan, arm, min(t, traj.duration_s), progress)
            if t >= traj.duration_s and not events:
                break
            t_shown = min(t, traj.duration_s)
            progress(traj.phase_at(t_shown), t_shown / traj.duration_s)
            stop.wait(period)
        for event in events:
            gripper(event.command)
        progress(traj.phase_at(traj.duration_s), 1.0)
        if not self._await_arrival(arm, traj.positions[-1], stop):
            return self._hold(plan, arm, self.clock() - t0, progress)
        self._return_to_start(plan, stop, progress)
        return replace(plan.result(completed=True), failure=failure)

    def _return_to_start(
        self, plan: FoldPlan, stop: threading.Event, progress: ProgressCallback
    ) -> None:
        """After a fold, the arm's jerk-limited joint move back to its start pose
        (``config.return_q``), out of the camera's view for the next capture, as the
        simulated workcell's arm goes back to its park pose. STOP brakes it like a fold."""
        q_return = self.config.return_q.get(plan.arm)
        if q_return is None:
            return
        from baxter.sim_backend import joint_move_trajectory

        arm = self.model.arm(plan.arm)
        dt_s = 1.0 / self.plan_options.sample_rate_hz
        move = joint_move_trajectory(
            arm, plan.trajectory.positions[-1], np.asarray(q_return, dtype=float), dt_s=dt_s
        )
        self.publish_trajectory(plan.arm, move)
        t0 = self.clock()
        while (t := self.clock() - t0) < move.duration_s:
            if stop.is_set():
                q, v, a = move.state_at(t)
                self.publish_trajectory(
                    plan.arm, braking_trajectory(self._brake_arm(plan.arm), q, v, a)
                )
                _LOG.info("operator stop while the arm returned to its start: braking")
                return
            progress("return", 1.0)
            stop.wait(0.02)
        self._await_arrival(arm, move.positions[-1], stop)

    def _brake(
        self, plan: FoldPlan, arm: ArmModel, t_stop: float, progress: ProgressCallback
    ) -> FoldResult:
        t_arm = self._where_on_path(plan, arm, t_stop)
        q, v, a = plan.trajectory.state_at(t_arm)
        brake = braking_trajectory(self._brake_arm(plan.arm), q, v, a)
        self.publish_trajectory(plan.arm, brake)
        _LOG.info(
            "operator stop at t=%.2f s (the arm at t=%.2f s of the fold): braking for %.2f s",
            t_stop,
            t_arm,
            brake.duration_s,
        )
        progress("brake", t_arm / plan.duration_s)
        return FoldResult(
            completed=False,
            arm=plan.arm,
            duration_s=t_arm + brake.duration_s,
            max_velocity_ratio=plan.max_velocity_ratio,
            max_acceleration_ratio=plan.max_acceleration_ratio,
            gripper_path_deviation_m=plan.gripper_path_deviation_m,
        )

    def _hold(
        self, plan: FoldPlan, arm: ArmModel, elapsed_s: float, progress: ProgressCallback
    ) -> FoldResult:
        """Stop pressed while the arm was still closing in on the trajectory's end (a
        controller lags behind the commanded time): hold the arm where it is now."""
        state = self.joint_positions()
        q = np.array([state[n] for n in arm.joint_names])
        zero = np.zeros_like(q)
        self.publish_trajectory(
            plan.arm, braking_trajectory(self._brake_arm(plan.arm), q, zero, zero)
        )
        _LOG.info("operator stop while settling at t=%.2f s: holding the arm", elapsed_s)
        progress("brake", 1.0)
        return FoldResult(
            completed=False,
            arm=plan.arm,
            duration_s=elapsed_s,
            max_velocity_ratio=plan.max_velocity_ratio,
            max_acceleration_ratio=plan.max_acceleration_ratio,
            gripper_path_deviation_m=plan.gripper_path_deviation_m,
        )

    def _where_on_path(self, plan: FoldPlan, arm: ArmModel, t_nominal: float) -> float:
        """The time of ``plan`` [s] the arm is at (:meth:`_arm_time`), ``t_nominal`` when
        that is not known: where the operator stop's brake starts."""
        t_arm = self._arm_time(plan, arm, t_nominal)
        return t_nominal if t_arm is None else t_arm

    def _arm_time(self, plan: FoldPlan, arm: ArmModel, t_nominal: float) -> float | None:
        """The time of ``plan`` [s] the arm is at according to its latest joint state.

        Why: the backend times a fold from its sending, the controller from its arrival; a
        large trajectory message on a busy link arrives tenths of a second later (0.44 s was
        measured for a 16 s fold on a loaded machine). A brake from the nominal state would
        start ahead of the arm (a jump), a gripper closed on the nominal time would close
        before the arm is down. The sample nearest the measured
        joints, in the last second up to ``t_nominal``, is where the arm is (while it holds
        still, the latest of the samples within :data:`HOLD_RAD` of it); ``None`` when no
        state is at hand or
        the arm is off the path (a real arm lagging by more than that at speed: then the
        clock is all there is)."""
        try:
            state = self.joint_positions(timeout_s=0.0)
        except BackendError:
            return None
        if not all(n in state for n in arm.joint_names):
            return None
        q_meas = np.array([state[n] for n in arm.joint_names])
        traj = plan.trajectory
        times = np.asarray(traj.times_s)
        window = np.flatnonzero((times >= t_nominal - 1.0) & (times <= t_nominal + 1e-9))
        if window.size == 0:
            return None
        gaps = np.max(np.abs(np.asarray(traj.positions)[window] - q_meas), axis=1)
        best = float(gaps.min())
        if best > ON_PATH_RAD:
            return None
        near = np.flatnonzero(gaps <= best + HOLD_RAD)  # several only where the arm holds
        return float(times[window[near[-1]]])

    def _event_due(self, plan: FoldPlan, arm: ArmModel, event_s: float, t: float) -> bool:
        """Whether a gripper event at ``event_s`` of the fold is due at ``t`` [s since it was
        sent]: its time has come and the arm got there (or it waited :data:`EVENT_WAIT_S`)."""
        if t < event_s:
            return False
        if t >= event_s + EVENT_WAIT_S:
            _LOG.warning("the arm is not where the gripper event at %.2f s expects it", event_s)
            return True
        t_arm = self._arm_time(plan, arm, min(t, plan.trajectory.duration_s))
        return t_arm is None or t_arm >= event_s - 1.0 / self.plan_options.sample_rate_hz

    def _brake_arm(self, arm: Arm) -> ArmModel:
        return (self.brake_model or self.model).arm(arm)

    def _await_arrival(self, arm: ArmModel, q_goal: np.ndarray, stop: threading.Event) -> bool:
        """Feedback check: the joint states reach the final point within the goal tolerance.

        Returns False when ``stop`` is set first (the operator's stop is honoured while the
        arm settles too); raises when the arm does not arrive in time."""
        deadline = self.clock() + self.config.settle_timeout_s
        err = np.inf
        while self.clock() < deadline:
            if stop.is_set():
                return False
            state = self.joint_positions()
            if all(n in state for n in arm.joint_names):
                q = np.array([state[n] for n in arm.joint_names])
                err = float(np.max(np.abs(q - q_goal)))
                if err <= self.config.goal_tolerance_rad:
                    return True
            stop.wait(0.02)
        raise BackendError(
            f"the {arm.arm} arm did not reach the end of the trajectory (joint error {err:.3f} "
            f"rad > {self.config.goal_tolerance_rad} rad after {self.config.settle_timeout_s} s); "
            f"is the controller listening on {self.config.trajectory_topic.format(arm=arm.arm)!r}?"
        )


def subscribe_as_controllers(
    node: Any,
    config: RosBackendConfig,
    *,
    on_trajectory: Callable[[str, Any], None],
    on_gripper: Callable[[str, Any], None],
) -> None:
    """Subscribe ``node`` to the commands a :class:`RosBackend` with ``config`` sends, both arms.

    Why: whatever stands where the robot's controllers are (the fake robot in tests, the
    trajectory streamer in front of a real Baxter) must listen on exactly the topics, message
    types and depth the backend publishes with; one function keeps the two ends from drifting
    apart. The callbacks get the arm (``"left"``/``"right"``) and the ROS message:
    ``trajectory_msgs/JointTrajectory`` and ``std_msgs/Float64MultiArray`` ``[finger_m]``.
    """
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory as RosJointTrajectory

    for arm in ("left", "right"):
        node.create_subscription(
            RosJointTrajectory,
            config.trajectory_topic.format(arm=arm),
            functools.partial(on_trajectory, arm),
            COMMAND_QUEUE_DEPTH,
        )
        node.create_subscription(
            Float64MultiArray,
            config.gripper_topic.format(arm=arm),
            functools.partial(on_gripper, arm),
            COMMAND_QUEUE_DEPTH,
        )


def image_to_rgb(msg: Any) -> np.ndarray:
    """``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8, mono8) -> RGB (H, W, 3) uint8."""
    enc = str(msg.encoding).lower()
    channels = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}.get(enc)
    if channels is None:
        raise BackendError(
            f"unsupported image encoding {msg.encoding!r}; use rgb8, bgr8, rgba8, bgra8 or mono8"
        )
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    buf = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if buf.size < h * step or step < w * channels:
        raise BackendError(f"image data too short: {buf.size} bytes for {h}x{w} step {step}")
    img = buf[: h * step].reshape(h, step)[:, : w * channels].reshape(h, w, channels)
    if enc == "mono8":
        return np.repeat(img, 3, axis=2)
    if enc.startswith("bgr"):
        img = img[:, :, [2, 1, 0]]
    return np.ascontiguousarray(img[:, :, :3])
