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

from baxter.rate_schedule import RateSchedule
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
    """What a fold did. ``completed``: the motion ran to its end (False when stopped);
    ``failure``: why it did not fold the cloth although it moved ("" when it did, or when the
    backend cannot tell): the gripper closed on nothing, or the cloth left it before the
    release. A backend that cannot plan the fold raises instead."""

    completed: bool
    arm: Arm
    duration_s: float  # trajectory duration [s]
    max_velocity_ratio: float  # max |v|/v_max over samples and joints
    max_acceleration_ratio: float  # max |a|/a_max over samples and joints
    gripper_path_deviation_m: float
    failure: str = ""
    #: silhouette IoU of the folded garment with the ideal geometric fold of this pick and
    #: place (:mod:`baxter.fold_fidelity`); None where the backend cannot see the cloth (the
    #: real robot, the dry run) or the fold did not complete. Below
    #: :data:`baxter.fold_fidelity.MIN_FOLD_IOU` the fold is an execution failure.
    fidelity_iou: float | None = None
    #: cloth vertices the gripper held (0: it closed on air); None where unknown
    grasped_vertices: int | None = None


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


# -- telemetry: what a backend reports of its robot while it works ------------------------------

#: The gripper closure a telemetry sample reports: 0 open, 1 closed.
GripperClosure = tuple[float, float]


@dataclass(frozen=True)
class JointStateSample:
    """Both arms at ``stamp_s`` [s, the backend's clock]: ``positions_rad`` and
    ``velocities_rad_s`` (14,) in :data:`ARM_JOINT_ORDER`, and each gripper's closure
    (left, right; 0 open, 1 closed)."""

    stamp_s: float
    positions_rad: np.ndarray
    velocities_rad_s: np.ndarray
    gripper_closed: GripperClosure


@dataclass(frozen=True)
class TrajectoryStarted:
    """``arm`` starts ``trajectory`` (a :class:`baxter.joint_trajectory.JointTrajectory`) at
    ``stamp_s``; ``kind`` says what it is for (``fold``, ``park``, ``brake``)."""

    stamp_s: float
    arm: Arm
    trajectory: object
    kind: str


@dataclass(frozen=True)
class GripperCommanded:
    stamp_s: float
    arm: Arm
    closed: bool


@dataclass(frozen=True)
class GraspReport:
    """What a closing gripper took hold of: cloth vertices (``None`` where unknown, e.g. a
    real robot) at the finger tips ``p_world_tip`` [m]."""

    stamp_s: float
    arm: Arm
    grasped_vertices: int | None
    p_world_tip: tuple[float, float, float] | None


@dataclass(frozen=True)
class CameraFrame:
    """An overhead image (H, W, 3) uint8 at ``stamp_s``; ``capture`` for an image the workflow
    asked for (full size), ``stream`` for the frames taken during motions (possibly scaled
    down, see :meth:`Telemetry.request_camera`)."""

    stamp_s: float
    image_rgb: np.ndarray
    kind: Literal["capture", "stream"]


@dataclass(frozen=True)
class GarmentTruth:
    """Simulation ground truth at ``stamp_s``: the garment's semantic parts and its cloth mesh
    vertices (N, 3) in the world frame [m] (N = 0 where there is no mesh, the dry run)."""

    stamp_s: float
    parts_world: Mapping[str, tuple[float, float, float]]
    vertices_world: np.ndarray


TelemetryEvent = (
    JointStateSample
    | TrajectoryStarted
    | GripperCommanded
    | GraspReport
    | CameraFrame
    | GarmentTruth
)
TelemetryObserver = Callable[[TelemetryEvent], None]

#: The order of :attr:`JointStateSample.positions_rad`: the left arm s0..w2, then the right.
ARM_JOINT_ORDER: tuple[str, ...] = tuple(
    f"{arm}_{j}" for arm in ("left", "right") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
)


#: The rate of the joint states a backend reports during a motion [Hz]: Baxter's control rate
#: (its ``/robot/joint_states`` and our trajectories' samples, ``PlanOptions.sample_rate_hz``).
#: The simulation steps faster (240 Hz) for the cloth's sake; its joints are reported at this.
JOINT_STATE_RATE_HZ = 100.0


class Telemetry:
    """Where a backend reports what its robot does, stamped on the backend's clock.

    Why in the backend: only it knows the control rate, the joint states it commands or
    reads, the trajectories it plans and what its gripper took hold of; a recorder or a live
    ROS 2 view subscribes here and the workflow stays out of it. ``clock`` is the one clock of
    every stamp: simulated time in a simulation (``simulated``), the system clock on a real
    robot. Observers are called on the backend's threads and must return quickly (a recorder
    queues). With no observer, a backend skips the work of reporting (:attr:`active`).
    """

    def __init__(
        self,
        clock: Callable[[], float],
        *,
        simulated: bool,
        joint_state_rate_hz: float = JOINT_STATE_RATE_HZ,
    ) -> None:
        self._clock = clock
        self.simulated = simulated
        self._observers: list[TelemetryObserver] = []
        self._lock = threading.Lock()
        self._camera = RateSchedule(what="camera")
        self.camera_scale = 1.0
        self._joint_states = RateSchedule(joint_state_rate_hz, what="joint state")

    def now_s(self) -> float:
        return float(self._clock())

    @property
    def active(self) -> bool:
        return bool(self._observers)

    def subscribe(self, observer: TelemetryObserver) -> Callable[[], None]:
        """Add ``observer``; returns the function that removes it again."""
        with self._lock:
            self._observers = [*self._observers, observer]

        def unsubscribe() -> None:
            with self._lock:
                self._observers = [o for o in self._observers if o is not observer]

        return unsubscribe

    def emit(self, event: TelemetryEvent) -> None:
        for observer in self._observers:
            observer(event)

    def request_camera(self, rate_hz: float | None, *, scale: float = 1.0) -> None:
        """Ask for :class:`CameraFrame` ``stream`` frames at ``rate_hz`` [Hz, on the clock]
        during motions (``None``: none), ``scale`` times the camera's size (a simulation renders
        them; a smaller image costs less)."""
        if not 0 < scale <= 1:
            raise InputError(f"camera scale must be in (0, 1], got {scale!r}")
        self._camera.set_rate(rate_hz)
        self.camera_scale = float(scale)

    @property
    def streaming(self) -> bool:
        """Whether someone listens and stream frames are asked for."""
        return self._camera.period_s is not None and bool(self._observers)

    def camera_frame_due(self, stamp_s: float) -> bool:
        """Whether a stream frame is due at ``stamp_s`` (then the next one is one period on)."""
        return bool(self._observers) and self._camera.due(stamp_s)

    def joint_state_due(self, stamp_s: float) -> bool:
        """Whether a :class:`JointStateSample` of a motion is due at ``stamp_s``: at the
        control rate (:data:`JOINT_STATE_RATE_HZ`), however often the backend steps."""
        return bool(self._observers) and self._joint_states.due(stamp_s)


class TelemetrySource(Protocol):
    """A backend that reports through a :class:`Telemetry` (all of ours do)."""

    @property
    def telemetry(self) -> Telemetry: ...
