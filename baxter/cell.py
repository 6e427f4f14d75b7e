"""A folding cell described in one file: the robot's topics and limits, the gripper, the camera
and its calibration, and who lays the garments.

Why a file: a lab's Baxter, overhead camera and table differ from the simulated workcell in
topic names, joint names, table height, camera intrinsics and pose. ``foldtree cell check``,
``foldtree calibrate`` and ``foldtree run --backend ros --cell CELL`` all read the same file, and
calibration writes its result back into it (atomically), so the cell is configured in one
place. ``cells/example.toml`` is a complete example with every field explained.

The file is TOML (read with :mod:`tomllib`). It is validated when it is loaded: an unknown key
(a typo), a missing required key or a value out of range raises :class:`CellError` naming the
file, the field (``camera.fx``), the value and what to do.

Frames: ``world`` is Baxter's base frame (x forward, y left, z up) [m]. The ``table`` frame is
the world frame moved down onto the table top: the same axes, its origin at
``(0, 0, robot.table_height_m)`` in the world. ``camera.T_table_camera`` maps camera-frame
points (OpenCV: x right, y down, z along the optical axis) to table-frame points.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from baxter.atomic_file import write_atomic
from baxter.cell_toml import dumps_toml
from skeleton.camera import CameraModel
from skeleton.errors import InputError

ArmName = Literal["left", "right"]
CameraSourceKind = Literal["ros", "pybullet", "folder"]
ImageMessage = Literal["Image", "CompressedImage"]
PlacementConfirm = Literal["operator", "enter", "auto"]
BoardKind = Literal["charuco", "chessboard"]

#: The speed scale of a cell that does not give one: half of Baxter's joint limits, the speed
#: for a first run on a real arm.
DEFAULT_SPEED_SCALE = 0.5
#: Rethink's joint names of one arm, shoulder to wrist (``{arm}`` is "left" or "right").
RETHINK_JOINTS: tuple[str, ...] = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
#: A cell file larger than this is not a cell file [bytes].
MAX_CELL_BYTES = 256 * 1024
#: The ArUco dictionaries a ChArUco board may use (OpenCV's names).
ARUCO_DICTIONARIES: tuple[str, ...] = (
    "DICT_4X4_50",
    "DICT_4X4_100",
    "DICT_5X5_50",
    "DICT_5X5_100",
    "DICT_6X6_50",
    "DICT_6X6_250",
)


#: The focal length [px] of the simulated workcell's camera (640x480, 48 degrees vertical field
#: of view): a cell's default camera is that one.
_SIM_FOCAL_PX = 0.5 * 480 / math.tan(math.radians(24.0))


class CellError(InputError):
    """A cell file that cannot be used: missing, unreadable, not TOML, or a bad field."""


@dataclass(frozen=True)
class WorkspaceBox:
    """The box the gripper's finger tips must stay inside, in the world frame [m]: every
    sample of a planned fold is checked against it before anything moves."""

    x_m: tuple[float, float] = (0.25, 0.90)
    y_m: tuple[float, float] = (-0.70, 0.70)
    z_m: tuple[float, float] = (-0.25, 0.45)

    def violation(self, p_world: Sequence[float]) -> str:
        """Why ``p_world`` [m] lies outside the box ("" when it is inside)."""
        for axis, value, (lo, hi) in zip(
            "xyz", p_world, (self.x_m, self.y_m, self.z_m), strict=True
        ):
            if not lo <= value <= hi:
                return f"{axis} = {value:.3f} m is outside [{lo:.3f}, {hi:.3f}] m"
        return ""


@dataclass(frozen=True)
class RobotCell:
    """The robot's topics, joints, arms and the limits a run keeps on it."""

    joint_state_topic: str = "/robot/joint_states"
    trajectory_topic: str = "/{arm}_arm_controller/joint_trajectory"
    gripper_topic: str = "/{arm}_gripper_controller/commands"
    arms: tuple[ArmName, ...] = ("left", "right")
    #: the robot's name of each of our joints (``left_s0`` ...); empty: Rethink's own names
    joint_names: Mapping[str, str] = field(default_factory=dict)
    speed_scale: float = DEFAULT_SPEED_SCALE
    table_height_m: float = -0.2
    workspace: WorkspaceBox = field(default_factory=WorkspaceBox)
    #: the arms' safe start pose [rad] (s0..w2 per arm); empty: the park poses
    safe_start_q: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    safe_start_tolerance_rad: float = 0.15

    def robot_joint_name(self, ours: str) -> str:
        return self.joint_names.get(ours, ours)


@dataclass(frozen=True)
class GripperCell:
    """The gripper's finger joint (``{side}`` "l"/"r") and its positions [m from closed]."""

    finger_joint: str = "{side}_gripper_l_finger_joint"
    open_m: float = 0.020833
    closed_m: float = 0.0
    min_grasp_gap_m: float = 0.0003


@dataclass(frozen=True)
class CameraCell:
    """The table camera: where its images come from, its intrinsics [px], distortion
    (OpenCV's k1 k2 p1 p2 [k3 ...]) and its pose on the table (``T_table_camera``, 4x4 [m])."""

    source: CameraSourceKind = "ros"
    topic: str = "/cameras/table_camera/image"
    message: ImageMessage = "Image"
    folder: Path | None = None
    texture: Path | None = None
    texture_size_m: tuple[float, float] = (0.6, 0.45)
    texture_centre_xy_m: tuple[float, float] = (0.55, 0.0)
    width: int = 640
    height: int = 480
    fx: float = _SIM_FOCAL_PX
    fy: float = _SIM_FOCAL_PX
    cx: float = 319.5
    cy: float = 239.5
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    T_table_camera: np.ndarray = field(
        default_factory=lambda: _overhead_T_table_camera((0.555, 0.0), 1.05), repr=False
    )
    min_rate_hz: float = 5.0
    timeout_s: float = 2.0

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def has_distortion(self) -> bool:
        return any(abs(k) > 0 for k in self.distortion)


@dataclass(frozen=True)
class StagingCell:
    """Who lays the garments (a person, always, on a real cell) and how the tree learns that
    one lies on the table: ``operator`` (a "garment placed" decision from the headset or the
    console page), ``enter`` (Enter on the terminal of the run) or ``auto`` (at once: a fake
    camera that shows a garment whenever asked)."""

    laid_by: Literal["operator"] = "operator"
    confirm: PlacementConfirm = "operator"


@dataclass(frozen=True)
class BoardCell:
    """The calibration board and where it lies on the table.

    ``squares`` (columns, rows) of the printed board, ``square_m`` a square's side [m],
    ``marker_m`` the ArUco marker's side on a ChArUco board [m]. The board's frame is
    OpenCV's: its origin at the outer corner of its first square (ChArUco) or at its first
    inner corner (chessboard), x along the columns of the printed image (to the right), y
    along its rows (down), so z points into the table under a board lying face up. It lies
    at ``origin_xy_m`` in the table frame, its x axis turned by ``yaw_deg`` from the table's
    x about the table's z (yaw 0: columns along the robot's +x, rows towards the robot's
    right, -y).
    """

    kind: BoardKind = "charuco"
    squares: tuple[int, int] = (10, 7)
    square_m: float = 0.05
    marker_m: float = 0.0375
    dictionary: str = "DICT_5X5_100"
    origin_xy_m: tuple[float, float] = (0.40, 0.16)
    yaw_deg: float = 0.0

    @property
    def T_table_board(self) -> np.ndarray:
        """The board's pose in the table frame (4x4 [m])."""
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        T = np.eye(4)
        T[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1, -1, -1])
        T[:2, 3] = self.origin_xy_m
        return T


@dataclass(frozen=True)
class Cell:
    """A folding cell (see the module docstring); ``path`` is the file it came from."""

    name: str = "cell"
    robot: RobotCell = field(default_factory=RobotCell)
    gripper: GripperCell = field(default_factory=GripperCell)
    camera: CameraCell = field(default_factory=CameraCell)
    staging: StagingCell = field(default_factory=StagingCell)
    board: BoardCell = field(default_factory=BoardCell)
    path: Path | None = None

    @property
    def T_world_table(self) -> np.ndarray:
        T = np.eye(4)
        T[2, 3] = self.robot.table_height_m
        return T

    def camera_model(self) -> CameraModel:
        """The pinhole camera of the table (undistorted images), posed in the world frame."""
        cam = self.camera
        return CameraModel(
            width=cam.width,
            height=cam.height,
            fx=cam.fx,
            fy=cam.fy,
            cx=cam.cx,
            cy=cam.cy,
            T_world_camera=self.T_world_table @ cam.T_table_camera,
            table_height_m=self.robot.table_height_m,
        )

    def with_camera(self, **changes: Any) -> Cell:
        return replace(self, camera=replace(self.camera, **changes))

    def resolve(self, path: Path | None) -> Path | None:
        """``path`` relative to the cell file's folder (a path in the file is relative to it)."""
        if path is None or path.is_absolute() or self.path is None:
            return path
        return self.path.parent / path


def _overhead_T_table_camera(target_xy_m: tuple[float, float], height_m: float) -> np.ndarray:
    """A camera ``height_m`` above the table point ``target_xy_m`` looking straight down, image
    up along the table's +x (away from the robot)."""
    T = np.eye(4)
    # camera x (image right) = table -y, camera y (image down) = table -x, camera z = table -z
    T[:3, :3] = [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]
    T[:3, 3] = [target_xy_m[0], target_xy_m[1], height_m]
    return T


# -- reading ----------------------------------------------------------------------------------


class _Table:
    """One table of the file being read: typed getters that name the field on every error, and
    a check that no unknown key (a typo) is left."""

    def __init__(self, file: str, prefix: str, doc: Mapping[str, Any]) -> None:
        self.file, self.prefix, self.doc = file, prefix, doc
        self.used: set[str] = set()

    def name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def fail(self, key: str, value: object, problem: str) -> CellError:
        return CellError(f"{self.file}: {self.name(key)} = {value!r}: {problem}")

    def get(self, key: str, default: Any) -> Any:
        self.used.add(key)
        return self.doc.get(key, default)

    def table(self, key: str) -> _Table:
        value = self.get(key, {})
        if not isinstance(value, Mapping):
            raise self.fail(key, value, "must be a table ([" + self.name(key) + "])")
        return _Table(self.file, self.name(key), value)

    def text(self, key: str, default: str, *, choices: Sequence[str] = ()) -> str:
        value = self.get(key, default)
        if not isinstance(value, str) or not value:
            raise self.fail(key, value, "must be a non-empty string")
        if choices and value not in choices:
            raise self.fail(key, value, f"must be one of: {', '.join(choices)}")
        return value

    def topic(self, key: str, default: str, *, arm_field: bool = False) -> str:
        value = self.text(key, default)
        if not value.startswith("/") or any(c.isspace() for c in value):
            raise self.fail(key, value, "a ROS topic starts with '/' and has no spaces")
        if arm_field:
            try:
                value.format(arm="left")
            except (KeyError, IndexError, ValueError):
                raise self.fail(key, value, "may only contain the field {arm}") from None
        elif "{" in value:
            raise self.fail(key, value, "has no {fields} (only the per-arm topics do)")
        return value

    def number(
        self,
        key: str,
        default: float | None,
        *,
        lo: float = -math.inf,
        hi: float = math.inf,
        lo_open: bool = False,
        unit: str = "",
    ) -> float:
        value = self.get(key, default)
        if value is None:
            raise CellError(f"{self.file}: {self.name(key)} is missing; give it a number{unit}")
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise self.fail(key, value, f"must be a finite number{unit}")
        below = value <= lo if lo_open else value < lo
        if below or value > hi:
            left = "(" if lo_open else "["
            raise self.fail(key, value, f"must be in {left}{lo}, {hi}]{unit}")
        return float(value)

    def integer(self, key: str, default: int, *, lo: int, hi: int) -> int:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise self.fail(key, value, f"must be an integer in [{lo}, {hi}]")
        return int(value)

    def numbers(
        self, key: str, default: Sequence[float], *, length: int | tuple[int, ...]
    ) -> tuple[float, ...]:
        value = self.get(key, list(default))
        lengths = (length,) if isinstance(length, int) else length
        ok = isinstance(value, list) and len(value) in lengths
        if ok and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        ):
            return tuple(float(v) for v in value)
        wanted = " or ".join(str(n) for n in lengths)
        raise self.fail(key, value, f"must be a list of {wanted} finite numbers")

    def interval(self, key: str, default: tuple[float, float], unit: str) -> tuple[float, float]:
        lo, hi = self.numbers(key, default, length=2)
        if not lo < hi:
            raise self.fail(key, [lo, hi], f"must be [low, high] with low < high [{unit}]")
        return (lo, hi)

    def path(self, key: str) -> Path | None:
        value = self.get(key, None)
        if value is None:
            return None
        if not isinstance(value, str) or not value:
            raise self.fail(key, value, "must be a path (a non-empty string)")
        return Path(value)

    def finish(self) -> None:
        unknown = sorted(set(self.doc) - self.used)
        if unknown:
            where = f"[{self.prefix}]" if self.prefix else "the top level"
            raise CellError(
                f"{self.file}: unknown key {self.name(unknown[0])!r} in {where}; valid keys: "
                f"{', '.join(sorted(self.used))} (see cells/example.toml)"
            )


def load_cell(path: str | Path) -> Cell:
    """Read and validate the cell file ``path``.

    Raises
    ------
    CellError
        The file is missing, unreadable, too large, not TOML, or a field is bad (the message
        names the field, its value and what is expected).
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise CellError(
            f"cannot read the cell file {p}: {exc.strerror or exc} (copy cells/example.toml "
            "and edit it)"
        ) from None
    if len(raw) > MAX_CELL_BYTES:
        raise CellError(
            f"{p}: {len(raw)} bytes is too large for a cell file (at most {MAX_CELL_BYTES})"
        )
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise CellError(f"{p}: not a valid TOML file: {exc}") from None
    return replace(cell_from_dict(doc, file=str(p)), path=p)


def cell_from_dict(doc: Mapping[str, Any], *, file: str = "<cell>") -> Cell:
    """A :class:`Cell` from the parsed TOML ``doc`` (see :func:`load_cell`)."""
    top = _Table(file, "", doc)
    name = top.text("name", "cell")
    cell = Cell(
        name=name,
        robot=_robot(top.table("robot")),
        gripper=_gripper(top.table("gripper")),
        camera=_camera(top.table("camera")),
        staging=_staging(top.table("staging")),
        board=_board(top.table("board")),
    )
    top.finish()
    return cell


def _robot(t: _Table) -> RobotCell:
    d = RobotCell()
    arms_value = t.get("arms", list(d.arms))
    if (
        not isinstance(arms_value, list)
        or not arms_value
        or len(set(arms_value)) != len(arms_value)
        or not set(arms_value) <= {"left", "right"}
    ):
        raise t.fail("arms", arms_value, 'must be a list of "left" and/or "right"')
    names = t.table("joint_names")
    joint_names: dict[str, str] = {}
    for arm in ("left", "right"):
        given = names.get(arm, None)
        if given is None:
            continue
        if not (
            isinstance(given, list)
            and len(given) == 7
            and all(isinstance(n, str) and n for n in given)
        ):
            raise names.fail(arm, given, f"must list the robot's 7 {arm} arm joint names, s0..w2")
        joint_names.update({f"{arm}_{j}": n for j, n in zip(RETHINK_JOINTS, given, strict=True)})
    names.finish()
    ws = t.table("workspace")
    box = WorkspaceBox(
        x_m=ws.interval("x_m", d.workspace.x_m, "m"),
        y_m=ws.interval("y_m", d.workspace.y_m, "m"),
        z_m=ws.interval("z_m", d.workspace.z_m, "m"),
    )
    ws.finish()
    start = t.table("safe_start_q")
    safe_start: dict[str, tuple[float, ...]] = {}
    for arm in ("left", "right"):
        if arm in start.doc:
            safe_start[arm] = start.numbers(arm, (), length=7)
    start.finish()
    table_height = t.number("table_height_m", d.table_height_m, lo=-0.5, hi=0.3, unit=" [m]")
    if not box.z_m[0] <= table_height <= box.z_m[1]:
        raise ws.fail("z_m", list(box.z_m), f"must contain the table height {table_height} m")
    robot = RobotCell(
        joint_state_topic=t.topic("joint_state_topic", d.joint_state_topic),
        trajectory_topic=t.topic("trajectory_topic", d.trajectory_topic, arm_field=True),
        gripper_topic=t.topic("gripper_topic", d.gripper_topic, arm_field=True),
        arms=tuple(arms_value),
        joint_names=joint_names,
        speed_scale=t.number(
            "speed_scale",
            d.speed_scale,
            lo=0.0,
            hi=1.0,
            lo_open=True,
            unit=" (of the joint limits)",
        ),
        table_height_m=table_height,
        workspace=box,
        safe_start_q=safe_start,
        safe_start_tolerance_rad=t.number(
            "safe_start_tolerance_rad", d.safe_start_tolerance_rad, lo=0.0, hi=1.0, lo_open=True
        ),
    )
    t.finish()
    return robot


def _gripper(t: _Table) -> GripperCell:
    d = GripperCell()
    finger = t.text("finger_joint", d.finger_joint)
    try:
        finger.format(side="l")
    except (KeyError, IndexError, ValueError):
        raise t.fail("finger_joint", finger, "may only contain the field {side}") from None
    gripper = GripperCell(
        finger_joint=finger,
        open_m=t.number("open_m", d.open_m, lo=0.0, hi=0.2, lo_open=True, unit=" [m]"),
        closed_m=t.number("closed_m", d.closed_m, lo=0.0, hi=0.2, unit=" [m]"),
        min_grasp_gap_m=t.number(
            "min_grasp_gap_m", d.min_grasp_gap_m, lo=0.0, hi=0.05, unit=" [m]"
        ),
    )
    if not gripper.closed_m < gripper.open_m:
        raise t.fail("closed_m", gripper.closed_m, f"must be below open_m ({gripper.open_m} m)")
    t.finish()
    return gripper


def _camera(t: _Table) -> CameraCell:
    d = CameraCell()
    source = t.text("source", d.source, choices=("ros", "pybullet", "folder"))
    width = t.integer("width", d.width, lo=16, hi=16384)
    height = t.integer("height", d.height, lo=16, hi=16384)
    folder = t.path("folder")
    if source == "folder" and folder is None:
        raise CellError(
            f"{t.file}: camera.source = 'folder' needs camera.folder, the folder of photos"
        )
    texture = t.path("texture")
    if source == "pybullet" and texture is None:
        raise CellError(
            f"{t.file}: camera.source = 'pybullet' needs camera.texture, the image laid on the "
            "table that the PyBullet camera renders"
        )
    T = t.get("T_table_camera", None)
    cam = CameraCell(
        source=source,  # type: ignore[arg-type]
        topic=t.topic("topic", d.topic),
        message=t.text("message", d.message, choices=("Image", "CompressedImage")),  # type: ignore[arg-type]
        folder=folder,
        texture=texture,
        texture_size_m=_positive_pair(t, "texture_size_m", d.texture_size_m),
        texture_centre_xy_m=t.numbers("texture_centre_xy_m", d.texture_centre_xy_m, length=2),  # type: ignore[arg-type]
        width=width,
        height=height,
        fx=t.number("fx", d.fx, lo=1.0, hi=1e5, unit=" [px]"),
        fy=t.number("fy", d.fy, lo=1.0, hi=1e5, unit=" [px]"),
        cx=t.number("cx", (width - 1) / 2, lo=0.0, hi=width, unit=" [px]"),
        cy=t.number("cy", (height - 1) / 2, lo=0.0, hi=height, unit=" [px]"),
        distortion=t.numbers("distortion", d.distortion, length=(4, 5, 8)),
        T_table_camera=d.T_table_camera if T is None else _transform(t, "T_table_camera", T),
        min_rate_hz=t.number("min_rate_hz", d.min_rate_hz, lo=0.0, hi=1000.0, lo_open=True),
        timeout_s=t.number("timeout_s", d.timeout_s, lo=0.0, hi=60.0, lo_open=True, unit=" [s]"),
    )
    t.finish()
    return cam


def _positive_pair(t: _Table, key: str, default: tuple[float, float]) -> tuple[float, float]:
    a, b = t.numbers(key, default, length=2)
    if not (a > 0 and b > 0):
        raise t.fail(key, [a, b], "must be two positive sizes [m]")
    return (a, b)


def _transform(t: _Table, key: str, value: Any) -> np.ndarray:
    """A 4x4 rigid transform (rotation orthonormal to 1e-6, last row 0 0 0 1)."""
    ok = (
        isinstance(value, list)
        and len(value) == 4
        and all(isinstance(r, list) and len(r) == 4 for r in value)
        and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for r in value
            for v in r
        )
    )
    if not ok:
        raise t.fail(key, value, "must be a 4x4 matrix: 4 rows of 4 finite numbers")
    T = np.asarray(value, dtype=float)
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1]) or not np.allclose(R.T @ R, np.eye(3), atol=1e-6):
        raise t.fail(
            key,
            value,
            "is not a rigid transform (rotation must be orthonormal, last row 0 0 0 1); run "
            "'foldtree calibrate --cell CELL' to measure it",
        )
    if np.linalg.det(R) < 0:
        raise t.fail(key, value, "is a reflection (determinant -1), not a rotation")
    if T[2, 3] <= 0:
        raise t.fail(key, value, "puts the camera at or below the table (z <= 0)")
    return T


def _staging(t: _Table) -> StagingCell:
    staging = StagingCell(
        laid_by=t.text("laid_by", "operator", choices=("operator",)),  # type: ignore[arg-type]
        confirm=t.text("confirm", "operator", choices=("operator", "enter", "auto")),  # type: ignore[arg-type]
    )
    t.finish()
    return staging


def _board(t: _Table) -> BoardCell:
    d = BoardCell()
    kind = t.text("kind", d.kind, choices=("charuco", "chessboard"))
    squares_value = t.get("squares", list(d.squares))
    if not (
        isinstance(squares_value, list)
        and len(squares_value) == 2
        and all(
            isinstance(n, int) and not isinstance(n, bool) and 3 <= n <= 40 for n in squares_value
        )
    ):
        raise t.fail("squares", squares_value, "must be [columns, rows], integers in 3..40")
    cols, rows = squares_value
    if kind == "chessboard" and (cols + rows) % 2 == 0:
        raise t.fail(
            "squares",
            squares_value,
            "a chessboard needs one even and one odd count (e.g. [10, 7]): otherwise it looks "
            "the same turned by 180 degrees and its pose is ambiguous",
        )
    square = t.number("square_m", d.square_m, lo=0.0, hi=0.5, lo_open=True, unit=" [m]")
    marker = t.number("marker_m", d.marker_m, lo=0.0, hi=0.5, lo_open=True, unit=" [m]")
    if kind == "charuco" and not marker < square:
        raise t.fail("marker_m", marker, f"must be smaller than square_m ({square} m)")
    board = BoardCell(
        kind=kind,  # type: ignore[arg-type]
        squares=(cols, rows),
        square_m=square,
        marker_m=marker,
        dictionary=t.text("dictionary", d.dictionary, choices=ARUCO_DICTIONARIES),
        origin_xy_m=t.numbers("origin_xy_m", d.origin_xy_m, length=2),  # type: ignore[arg-type]
        yaw_deg=t.number("yaw_deg", d.yaw_deg, lo=-180.0, hi=180.0, unit=" [deg]"),
    )
    t.finish()
    return board


# -- writing ----------------------------------------------------------------------------------


def cell_to_dict(cell: Cell) -> dict[str, Any]:
    """The TOML document of ``cell`` (every field, defaults included); loads back equal."""
    r, g, c, s, b = cell.robot, cell.gripper, cell.camera, cell.staging, cell.board
    robot: dict[str, Any] = {
        "joint_state_topic": r.joint_state_topic,
        "trajectory_topic": r.trajectory_topic,
        "gripper_topic": r.gripper_topic,
        "arms": list(r.arms),
        "speed_scale": r.speed_scale,
        "table_height_m": r.table_height_m,
        "safe_start_tolerance_rad": r.safe_start_tolerance_rad,
        "workspace": {
            "x_m": list(r.workspace.x_m),
            "y_m": list(r.workspace.y_m),
            "z_m": list(r.workspace.z_m),
        },
    }
    if r.joint_names:
        robot["joint_names"] = {
            arm: [r.robot_joint_name(f"{arm}_{j}") for j in RETHINK_JOINTS]
            for arm in ("left", "right")
            if f"{arm}_s0" in r.joint_names
        }
    if r.safe_start_q:
        robot["safe_start_q"] = {arm: list(q) for arm, q in r.safe_start_q.items()}
    camera: dict[str, Any] = {"source": c.source, "topic": c.topic, "message": c.message}
    if c.folder is not None:
        camera["folder"] = str(c.folder)
    if c.texture is not None:
        camera["texture"] = str(c.texture)
    camera.update(
        texture_size_m=list(c.texture_size_m),
        texture_centre_xy_m=list(c.texture_centre_xy_m),
        width=c.width,
        height=c.height,
        fx=c.fx,
        fy=c.fy,
        cx=c.cx,
        cy=c.cy,
        distortion=list(c.distortion),
        T_table_camera=[[float(v) for v in row] for row in c.T_table_camera],
        min_rate_hz=c.min_rate_hz,
        timeout_s=c.timeout_s,
    )
    return {
        "name": cell.name,
        "robot": robot,
        "gripper": {
            "finger_joint": g.finger_joint,
            "open_m": g.open_m,
            "closed_m": g.closed_m,
            "min_grasp_gap_m": g.min_grasp_gap_m,
        },
        "camera": camera,
        "staging": {"laid_by": s.laid_by, "confirm": s.confirm},
        "board": {
            "kind": b.kind,
            "squares": list(b.squares),
            "square_m": b.square_m,
            "marker_m": b.marker_m,
            "dictionary": b.dictionary,
            "origin_xy_m": list(b.origin_xy_m),
            "yaw_deg": b.yaw_deg,
        },
    }


def write_cell(cell: Cell, path: str | Path, *, note: str = "") -> Path:
    """Write ``cell`` to ``path`` atomically (every field; ``note`` becomes a comment at the
    top, e.g. what calibration measured). Comments of an earlier file are not kept."""
    p = Path(path)
    header = "foldtree cell file (cells/example.toml explains every field)"
    text = dumps_toml(cell_to_dict(cell), header=f"{header}\n{note}" if note else header)
    try:
        write_atomic(p, text)
    except OSError as exc:
        raise CellError(f"cannot write the cell file {p}: {exc.strerror or exc}") from None
    return p
