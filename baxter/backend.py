"""The interface between the folding workflow and whatever executes the robot's motions.

Why a protocol: the behaviour tree must not care whether a fold runs in PyBullet or on a real
Baxter reached over ROS 2. Both backends take a :class:`FoldRequest` in world coordinates and
report progress; both can be stopped at any moment, braking smoothly within the joint limits.

A simulated workcell is also a :class:`GarmentStage`: it lays the garment of a
:class:`GarmentLayout` on the table itself and knows where its parts really are. On a real
robot a person lays the garment; the stage then returns no ground truth.

Frames: ``world`` is Baxter's base frame (x forward, y left, z up) [m]; the table surface is the
plane ``z = table_height_m`` of the camera model (:mod:`skeleton.camera`). Pixel coordinates
are ``(x, y)`` [px], x to the right, y down.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from skeleton.camera import CameraModel
from skeleton.errors import InputError
from skeleton.garment_classes import GarmentClass
from skeleton.graph import XY

Arm = Literal["left", "right"]

#: The lift heights a fold accepts: the middle node is more than 0 and at most this far above
#: the table [m]. Above 0.5 m Baxter's reach over the table is poor and the cloth swings; the
#: paper's trajectories stay well below. Plans, ``foldtree sim fold`` and the operator's
#: decisions all check against this one range.
MAX_LIFT_HEIGHT_M = 0.5
LIFT_HEIGHT_RANGE_TEXT = f"(0, {MAX_LIFT_HEIGHT_M}] m"


def lift_height_in_range(lift_height_m: float) -> bool:
    """Whether ``lift_height_m`` [m] is a finite height in :data:`LIFT_HEIGHT_RANGE_TEXT`."""
    return math.isfinite(lift_height_m) and 0.0 < lift_height_m <= MAX_LIFT_HEIGHT_M


#: A simulated garment is laid turned by up to this much either way [deg] ...
LAY_YAW_JITTER_DEG = 15.0
#: ... and with its centre up to this far from the workcell's garment centre, per axis [m].
LAY_CENTRE_JITTER_M = 0.03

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


@dataclass(frozen=True, kw_only=True)
class GarmentLayout:
    """What a simulated stage needs to lay one garment: its class and the seed of its pose and
    shape, its size relative to the class's nominal one, colour [RGB 0-255], fabric pattern
    (``None``: plain) and turn [deg] (``None``: drawn from the seed within
    +-:data:`LAY_YAW_JITTER_DEG`). A real stage ignores them."""

    garment_class: GarmentClass
    seed: int = 0
    size_scale: float = 1.0
    colour_rgb: tuple[int, int, int] | None = None
    pattern: str | None = None
    rotation_deg: float | None = None

    def __post_init__(self) -> None:
        if not self.size_scale > 0:
            raise InputError(f"garment size_scale must be > 0, got {self.size_scale}")


class GarmentStage(Protocol):
    """Puts a garment in front of the robot; may block (the tree calls it from a worker)."""

    def lay_garment(self, garment: GarmentLayout) -> Mapping[str, XY] | None:
        """Lay ``garment`` flat on the table; return its true part positions [px] in the
        camera image (simulation), or ``None`` when they are unknown (a real robot)."""
        ...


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
