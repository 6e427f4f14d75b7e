"""Errors of the robot side: kinematics, trajectory timing and execution.

All derive from :class:`skeleton.errors.FoldtreeError`, so the CLI and the behaviours can report
them in one place. Third-party failures (ruckig, rclpy) are wrapped at the boundary into these.
"""

from __future__ import annotations

from skeleton.errors import FoldtreeError, InputError


class RobotModelError(InputError):
    """The URDF could not be read or lacks a joint/link that the model needs."""


class IKError(FoldtreeError):
    """No joint configuration inside the limits reaches the requested gripper pose.

    Raised instead of returning a "best effort" solution, so that an unreachable fold is
    reported to the operator rather than executed somewhere else on the table.
    """


class TrajectoryError(FoldtreeError):
    """The motion could not be timed within the joint limits (ruckig error or rejected result)."""


class BackendError(FoldtreeError):
    """The execution backend failed (no joint states, no camera image, robot not reachable)."""
