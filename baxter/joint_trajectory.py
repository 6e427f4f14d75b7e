"""A time-stamped joint trajectory: what the planner produces and every backend executes.

Why a value of samples (not a ruckig object): PyBullet steps through it in simulated time, the
ROS backend sends it as ``trajectory_msgs/JointTrajectory``, and tests check every sample
against the limits; all three want plain arrays. The samples carry positions, velocities and
accelerations so a ros2_control ``joint_trajectory_controller`` interpolates with quintic
splines between them and reproduces the jerk-limited motion.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from baxter.errors import TrajectoryError

GripperCommand = Literal["close", "open"]

#: Phase labels of a pick-lift-place motion (and of an operator stop).
PHASES: tuple[str, ...] = (
    "approach",
    "descend",
    "grasp",
    "lift",
    "lower",
    "release",
    "retreat",
    "brake",
)


@dataclass(frozen=True)
class GripperEvent:
    """Open or close the gripper at ``time_s`` [s] from the trajectory start."""

    time_s: float
    command: GripperCommand

    def __post_init__(self) -> None:
        if self.command not in ("close", "open"):
            raise TrajectoryError(
                f"gripper command must be 'close' or 'open', not {self.command!r}"
            )


@dataclass(frozen=True)
class PhaseSpan:
    """The interval ``[t_start_s, t_end_s]`` [s] spent in phase ``label`` (one of PHASES)."""

    label: str
    t_start_s: float
    t_end_s: float

    def __post_init__(self) -> None:
        if self.label not in PHASES:
            raise TrajectoryError(f"unknown phase {self.label!r}; valid: {PHASES}")
        if self.t_end_s < self.t_start_s:
            raise TrajectoryError(f"phase {self.label}: end {self.t_end_s} before start")


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Samples of one arm's motion.

    Attributes
    ----------
    joint_names : the dof joint names, in column order.
    times_s : (N,) strictly increasing sample times [s], starting at 0.
    positions : (N, dof) [rad]; velocities (N, dof) [rad/s]; accelerations (N, dof) [rad/s^2].
    gripper_events : when to close/open the gripper.
    phases : consecutive phase spans covering ``[0, duration_s]``.
    """

    joint_names: tuple[str, ...]
    times_s: np.ndarray = field(repr=False)
    positions: np.ndarray = field(repr=False)
    velocities: np.ndarray = field(repr=False)
    accelerations: np.ndarray = field(repr=False)
    gripper_events: tuple[GripperEvent, ...] = ()
    phases: tuple[PhaseSpan, ...] = ()

    def __post_init__(self) -> None:
        dof = len(self.joint_names)
        t = _frozen(self.times_s)
        if t.ndim != 1 or t.size < 2:
            raise TrajectoryError(f"times_s must be 1-D with >= 2 samples, got shape {t.shape}")
        if abs(t[0]) > 1e-12 or np.any(np.diff(t) <= 0):
            raise TrajectoryError("times_s must start at 0 and increase strictly")
        object.__setattr__(self, "times_s", t)
        for name in ("positions", "velocities", "accelerations"):
            a = _frozen(getattr(self, name))
            if a.shape != (t.size, dof):
                raise TrajectoryError(f"{name} must have shape {(t.size, dof)}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise TrajectoryError(f"{name} contains NaN or inf")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "joint_names", tuple(self.joint_names))

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def state_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at ``t_s`` [s] (clamped to the trajectory).

        Between samples, positions use cubic Hermite interpolation from the sampled velocities
        (exact to O(dt^4) for the smooth motion); velocity and acceleration are interpolated
        linearly.
        """
        t = float(np.clip(t_s, 0.0, self.duration_s))
        i = int(
            np.clip(np.searchsorted(self.times_s, t, side="right") - 1, 0, self.times_s.size - 2)
        )
        t0, t1 = self.times_s[i], self.times_s[i + 1]
        h = t1 - t0
        u = (t - t0) / h
        p0, p1 = self.positions[i], self.positions[i + 1]
        v0, v1 = self.velocities[i], self.velocities[i + 1]
        h00 = 2 * u**3 - 3 * u**2 + 1
        h10 = u**3 - 2 * u**2 + u
        h01 = -2 * u**3 + 3 * u**2
        h11 = u**3 - u**2
        q = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1
        v = (1 - u) * v0 + u * v1
        a = (1 - u) * self.accelerations[i] + u * self.accelerations[i + 1]
        return q, v, a

    def phase_at(self, t_s: float) -> str:
        """The phase label at ``t_s`` [s] ('' when the trajectory has no phases)."""
        for span in self.phases:
            if t_s <= span.t_end_s:
                return span.label
        return self.phases[-1].label if self.phases else ""

    def phase_mask(self, *labels: str) -> np.ndarray:
        """(N,) bool: samples whose time lies inside a span with one of ``labels``."""
        mask = np.zeros(self.times_s.size, dtype=bool)
        for span in self.phases:
            if span.label in labels:
                mask |= (self.times_s >= span.t_start_s - 1e-9) & (
                    self.times_s <= span.t_end_s + 1e-9
                )
        return mask

    def max_velocity_ratio(self, v_max: np.ndarray) -> float:
        """max over samples and joints of |v| / v_max."""
        return float(np.max(np.abs(self.velocities) / np.asarray(v_max)))

    def max_acceleration_ratio(self, a_max: np.ndarray) -> float:
        """max over samples and joints of |a| / a_max."""
        return float(np.max(np.abs(self.accelerations) / np.asarray(a_max)))

    def to_ros_msg(self, *, frame_id: str = "base", stamp: Any = None) -> Any:
        """``trajectory_msgs/msg/JointTrajectory`` with one point per sample.

        ``stamp`` (a ``builtin_interfaces/Time``) left ``None`` means "start now" for a
        joint_trajectory_controller (header stamp zero).
        """
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectory as RosJointTrajectory
        from trajectory_msgs.msg import JointTrajectoryPoint

        msg = RosJointTrajectory()
        msg.header.frame_id = frame_id
        if stamp is not None:
            msg.header.stamp = stamp
        msg.joint_names = list(self.joint_names)
        points = []
        for k in range(self.times_s.size):
            pt = JointTrajectoryPoint()
            pt.positions = self.positions[k].tolist()
            pt.velocities = self.velocities[k].tolist()
            pt.accelerations = self.accelerations[k].tolist()
            sec = int(self.times_s[k])
            pt.time_from_start = Duration(sec=sec, nanosec=round((self.times_s[k] - sec) * 1e9))
            if pt.time_from_start.nanosec >= 1_000_000_000:
                pt.time_from_start = Duration(sec=sec + 1, nanosec=0)
            points.append(pt)
        msg.points = points
        return msg

    @staticmethod
    def from_ros_msg(msg: Any) -> JointTrajectory:
        """Inverse of :meth:`to_ros_msg` (gripper events and phases are not carried by ROS)."""
        n = len(msg.points)
        if n < 2:
            raise TrajectoryError(f"a JointTrajectory message needs >= 2 points, got {n}")
        t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points])
        dof = len(msg.joint_names)

        def col(attr: str) -> np.ndarray:
            rows = [list(getattr(p, attr)) or [0.0] * dof for p in msg.points]
            return np.array(rows, dtype=float)

        return JointTrajectory(
            joint_names=tuple(msg.joint_names),
            times_s=t - t[0],
            positions=col("positions"),
            velocities=col("velocities"),
            accelerations=col("accelerations"),
        )
