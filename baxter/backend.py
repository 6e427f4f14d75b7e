"""The interface between the folding workflow and whatever executes the robot's motions.

Why a protocol: the behaviour tree must not care whether a fold runs in PyBullet or on a real
Baxter reached over ROS 2. Both backends take a :class:`FoldRequest` in world coordinates and
report progress; both can be stopped at any moment, braking smoothly within the joint limits.

Frames: ``world`` is Baxter's base frame (x forward, y left, z up) [m]; the table surface is the
plane ``z = table_height_m`` of the camera model (:mod:`skeleton.camera`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from skeleton.camera import CameraModel

Arm = Literal["left", "right"]

#: progress(phase, fraction_of_action) - called from the executing thread, must return quickly.
ProgressCallback = Callable[[str, float], None]


@dataclass(frozen=True)
class FoldRequest:
    """One pick-lift-place action in the world frame.

    ``lift_height_m`` is the middle node: the gripper passes ``lift_height_m`` above the
    midpoint of pick and place.
    """

    p_world_pick: tuple[float, float, float]
    p_world_place: tuple[float, float, float]
    lift_height_m: float
    arm: Arm | None = None  # None: chosen by reachability


@dataclass(frozen=True)
class FoldResult:
    completed: bool  # False when stopped
    arm: Arm
    duration_s: float  # trajectory duration [s]
    max_velocity_ratio: float  # max |v|/v_max over samples and joints
    max_acceleration_ratio: float  # max |a|/a_max over samples and joints
    gripper_path_deviation_m: float
    #: silhouette IoU of the folded garment with the ideal geometric fold of this pick and
    #: place (:mod:`baxter.fold_fidelity`); None where the backend cannot see the cloth (the
    #: real robot, the dry run) or the fold did not complete. Below
    #: :data:`baxter.fold_fidelity.MIN_FOLD_IOU` the fold is an execution failure.
    fidelity_iou: float | None = None
    #: cloth vertices the gripper held (0: it closed on air); None where unknown
    grasped_vertices: int | None = None


class ExecutionBackend(Protocol):
    """What the behaviour tree needs from a robot. Methods may block: the tree calls them from a
    worker thread, never from a tick."""

    def camera(self) -> CameraModel:
        """The calibrated camera looking at the table (pixels -> world)."""
        ...

    def capture_image(self) -> np.ndarray:
        """A fresh RGB image (H, W, 3) uint8 of the table."""
        ...

    def execute_fold(
        self, request: FoldRequest, *, progress: ProgressCallback, stop: threading.Event
    ) -> FoldResult:
        """Plan (IK + ruckig timing) and execute one fold; returns early, braked, if ``stop``
        is set."""
        ...

    def close(self) -> None: ...
