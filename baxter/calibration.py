"""Camera-to-table calibration of a cell from images of a printed board lying on the table.

Why a board on the table: the skeleton's pixels become robot targets through the camera's
pose on the table (:meth:`baxter.cell.Cell.camera_model`); a board laid at a measured place
on the table (``[board]`` of the cell file) gives that pose directly, in the table frame,
with OpenCV's detectors: a ChArUco board (``cv2.aruco.CharucoDetector``, each corner named
by its markers, partly hidden boards work) or a plain chessboard (one even and one odd
square count, so that the colour of its corner square tells which way up it lies).

Strategy: detect the board's corners to sub-pixel precision; with the intrinsics (the cell's,
or estimated from several views with ``cv2.calibrateCamera``) solve the board's pose in the
camera (``cv2.solvePnP``, IPPE for a plane, refined by Levenberg-Marquardt), then
``T_table_camera = T_table_board @ inv(T_camera_board)``. The quality figures are the
reprojection error [px] and the same error on the table [mm]: each detected corner's viewing
ray meets the board plane that far from where the corner really is.

Frames: see :mod:`baxter.cell`; the board frame is OpenCV's (:class:`baxter.cell.BoardCell`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from baxter.cell import BoardCell, Cell
from skeleton.errors import FoldtreeError, InputError


class CalibrationError(FoldtreeError):
    """The board was not found, or too little of it to calibrate."""


#: A view with fewer corners found than this is not used [corners].
MIN_CORNERS = 6
#: Sub-pixel corner refinement: until it moves less than 1e-4 px, at most 100 rounds.
_SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)


@dataclass(frozen=True)
class BoardView:
    """The board corners found in one image: ``image_xy`` (N, 2) [px] and the same corners'
    ``board_xyz`` (N, 3) [m] in the board frame."""

    image_xy: np.ndarray
    board_xyz: np.ndarray
    image_size: tuple[int, int]  # (width, height) [px]


@dataclass(frozen=True)
class Calibration:
    """What calibration measured: the new cell and its quality figures.

    ``rms_px``/``max_px``: reprojection error of the pose view's corners [px];
    ``rms_mm``/``max_mm``: the same on the table [mm]; ``intrinsics_rms_px``: the RMS of
    ``cv2.calibrateCamera`` over all views (``None`` when the intrinsics were kept).
    """

    cell: Cell
    T_camera_board: np.ndarray
    corners: int
    views: int
    rms_px: float
    max_px: float
    rms_mm: float
    max_mm: float
    intrinsics_rms_px: float | None

    def summary(self) -> str:
        t = self.cell.camera.T_table_camera[:3, 3]
        text = (
            f"board: {self.corners} corners in the pose view ({self.views} view(s)); "
            f"reprojection error {self.rms_px:.3f} px RMS (max {self.max_px:.3f} px), "
            f"{self.rms_mm:.2f} mm RMS on the table (max {self.max_mm:.2f} mm); camera at "
            f"({t[0]:.4f}, {t[1]:.4f}, {t[2]:.4f}) m in the table frame"
        )
        if self.intrinsics_rms_px is not None:
            c = self.cell.camera
            text += (
                f"; intrinsics fx {c.fx:.2f} fy {c.fy:.2f} cx {c.cx:.2f} cy {c.cy:.2f} px "
                f"(calibrateCamera RMS {self.intrinsics_rms_px:.3f} px)"
            )
        return text


# -- the boards -------------------------------------------------------------------------------


def _charuco(board: BoardCell) -> cv2.aruco.CharucoBoard:
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, board.dictionary))
    return cv2.aruco.CharucoBoard(board.squares, board.square_m, board.marker_m, dictionary)


def board_image(board: BoardCell, *, px_per_square: int = 100) -> np.ndarray:
    """The board to print (or to render): RGB (rows * s, columns * s, 3) uint8, no margin;
    its pixel (0, 0) corner is the board's outer corner of square (0, 0)."""
    cols, rows = board.squares
    size = (cols * px_per_square, rows * px_per_square)
    if board.kind == "charuco":
        gray = _charuco(board).generateImage(size, marginSize=0, borderBits=1)
    else:
        j, i = np.indices((rows, cols))
        squares = np.where((i + j) % 2 == 0, 0, 255).astype(np.uint8)
        gray = np.kron(squares, np.ones((px_per_square, px_per_square), np.uint8))
    return np.repeat(gray[:, :, None], 3, axis=2)


def board_size_m(board: BoardCell) -> tuple[float, float]:
    """The printed board's size (along its x, along its y) [m]."""
    return (board.squares[0] * board.square_m, board.squares[1] * board.square_m)


def T_board_image_origin(board: BoardCell) -> np.ndarray:
    """Where :func:`board_image`'s pixel (0, 0) corner lies in the board frame (4x4)."""
    T = np.eye(4)
    if board.kind == "chessboard":
        T[:2, 3] = (-board.square_m, -board.square_m)
    return T


def _gray(image_rgb: np.ndarray) -> np.ndarray:
    img = np.asarray(image_rgb)
    if img.ndim == 2:
        return img.astype(np.uint8)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise InputError(f"a board image must be (H, W) or (H, W, 3), got {img.shape}")
    return cv2.cvtColor(np.ascontiguousarray(img[:, :, :3], dtype=np.uint8), cv2.COLOR_RGB2GRAY)


def detect_board(image_rgb: np.ndarray, board: BoardCell) -> BoardView:
    """The board's corners in ``image_rgb``.

    Raises
    ------
    CalibrationError
        Fewer than :data:`MIN_CORNERS` corners were found.
    """
    gray = _gray(image_rgb)
    h, w = gray.shape
    if board.kind == "charuco":
        view = _detect_charuco(gray, board)
    else:
        view = _detect_chessboard(gray, board)
    if view is None or len(view[0]) < MIN_CORNERS:
        found = 0 if view is None else len(view[0])
        raise CalibrationError(
            f"the {board.kind} board ({board.squares[0]}x{board.squares[1]} squares of "
            f"{board.square_m * 1000:.0f} mm) was not found in the {w}x{h} image ({found} "
            "corners); check that the whole board is in view, lit evenly, and that [board] "
            "of the cell file describes the printed board"
        )
    return BoardView(view[0], view[1], (w, h))


def _detect_charuco(gray: np.ndarray, board: BoardCell) -> tuple[np.ndarray, np.ndarray] | None:
    charuco = _charuco(board)
    params = cv2.aruco.CharucoParameters()
    detector = cv2.aruco.CharucoDetector(charuco, params)
    corners, ids, _, _ = detector.detectBoard(gray)
    if corners is None or ids is None or len(ids) == 0:
        return None
    xyz = np.asarray(charuco.getChessboardCorners(), dtype=float)[np.ravel(ids).astype(int)]
    # the detector interpolates the corners from the markers and refines them already; a
    # second refinement window reaches into the markers and pulls the corners off
    return np.asarray(corners, dtype=float).reshape(-1, 2), xyz


def _detect_chessboard(gray: np.ndarray, board: BoardCell) -> tuple[np.ndarray, np.ndarray] | None:
    nx, ny = board.squares[0] - 1, board.squares[1] - 1
    found, corners = cv2.findChessboardCorners(
        gray, (nx, ny), flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    )
    if not found:
        return None
    corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), _SUBPIX).reshape(-1, 2)
    if not _origin_square_is_black(gray, corners, nx):
        corners = corners[::-1].copy()  # the board lies the other way up: turn it by 180 deg
    j, i = np.indices((ny, nx))
    xyz = np.stack([i.ravel(), j.ravel(), np.zeros(nx * ny)], axis=1) * board.square_m
    return corners.astype(float), xyz


def _origin_square_is_black(gray: np.ndarray, corners: np.ndarray, nx: int) -> bool:
    """Whether the square outside the first corner (diagonally away from the board) is darker
    than its neighbour along the first row: square (0, 0) of the printed board is black."""
    c0, dx, dy = corners[0], corners[1] - corners[0], corners[nx] - corners[0]

    def level(p: np.ndarray) -> float:
        h, w = gray.shape
        x, y = round(min(max(p[0], 0), w - 1)), round(min(max(p[1], 0), h - 1))
        return float(gray[max(y - 1, 0) : y + 2, max(x - 1, 0) : x + 2].mean())

    return level(c0 - 0.5 * dx - 0.5 * dy) < level(c0 + 0.5 * dx - 0.5 * dy)


# -- the pose and the figures -------------------------------------------------------------


def solve_board_pose(view: BoardView, K: np.ndarray, distortion: Sequence[float]) -> np.ndarray:
    """``T_camera_board`` (4x4 [m]) from one view (IPPE, refined by Levenberg-Marquardt)."""
    obj = np.ascontiguousarray(view.board_xyz, dtype=np.float64)
    img = np.ascontiguousarray(view.image_xy, dtype=np.float64)
    dist = np.asarray(distortion, dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationError("solvePnP found no board pose for the corners detected")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    if T[2, 3] <= 0:
        raise CalibrationError("the board's pose puts it behind the camera")
    return T


def reprojection_errors(
    view: BoardView, T_camera_board: np.ndarray, K: np.ndarray, distortion: Sequence[float]
) -> tuple[np.ndarray, np.ndarray]:
    """Per corner: the reprojection error [px] and the error on the board plane [m] (the
    detected corner's undistorted viewing ray meets the plane z = 0 of the board that far
    from the corner)."""
    R, t = T_camera_board[:3, :3], T_camera_board[:3, 3]
    dist = np.asarray(distortion, dtype=np.float64)
    projected, _ = cv2.projectPoints(view.board_xyz, cv2.Rodrigues(R)[0], t, K, dist)
    err_px = np.linalg.norm(projected.reshape(-1, 2) - view.image_xy, axis=1)
    rays = cv2.undistortPoints(view.image_xy.reshape(-1, 1, 2), K, dist).reshape(-1, 2)
    d_cam = np.column_stack([rays, np.ones(len(rays))])
    d_board = d_cam @ R  # R.T @ d for every row
    o_board = -R.T @ t
    s = -o_board[2] / d_board[:, 2]
    hits = o_board + s[:, None] * d_board
    err_m = np.linalg.norm(hits[:, :2] - view.board_xyz[:, :2], axis=1)
    return err_px, err_m


def estimate_intrinsics(
    views: Sequence[BoardView],
) -> tuple[np.ndarray, tuple[float, ...], float]:
    """``K``, the distortion (k1 k2 p1 p2 k3) and the RMS [px] of ``cv2.calibrateCamera`` over
    ``views`` (at least three, of the board turned and tilted differently)."""
    if len(views) < 3:
        raise InputError(
            f"estimating the intrinsics needs at least 3 views of the board, got {len(views)}: "
            "give more images with --intrinsics (the board tilted and turned differently)"
        )
    sizes = {v.image_size for v in views}
    if len(sizes) != 1:
        raise InputError(f"the calibration images differ in size: {sorted(sizes)}")
    (w, h) = sizes.pop()
    obj = [np.ascontiguousarray(v.board_xyz, dtype=np.float32) for v in views]
    img = [np.ascontiguousarray(v.image_xy, dtype=np.float32).reshape(-1, 1, 2) for v in views]
    rms, K, dist, _, _ = cv2.calibrateCamera(obj, img, (w, h), None, None)
    return np.asarray(K, dtype=float), tuple(float(k) for k in np.ravel(dist)[:5]), float(rms)


def calibrate(
    cell: Cell,
    pose_image_rgb: np.ndarray,
    *,
    intrinsics_images: Sequence[np.ndarray] = (),
    estimate: bool = False,
) -> Calibration:
    """Calibrate ``cell``'s camera from ``pose_image_rgb`` (the board lying at the cell's
    ``[board]`` place); with ``estimate``, first the intrinsics from it and
    ``intrinsics_images``. Returns the calibrated cell (not written) and the figures."""
    board = cell.board
    pose_view = detect_board(pose_image_rgb, board)
    w, h = pose_view.image_size
    cam = cell.camera
    if (w, h) != (cam.width, cam.height) and not estimate:
        raise InputError(
            f"the image is {w}x{h} px but the cell's camera is {cam.width}x{cam.height}: give "
            "an image of that camera, or estimate its intrinsics with --intrinsics"
        )
    K, dist, intr_rms = cam.K, cam.distortion, None
    views = 1
    if estimate:
        others = [detect_board(img, board) for img in intrinsics_images]
        views = 1 + len(others)
        K, dist, intr_rms = estimate_intrinsics([pose_view, *others])
    T_camera_board = solve_board_pose(pose_view, K, dist)
    err_px, err_m = reprojection_errors(pose_view, T_camera_board, K, dist)
    T_table_camera = board.T_table_board @ np.linalg.inv(T_camera_board)
    changes: dict[str, object] = {"T_table_camera": T_table_camera}
    if estimate:
        changes.update(
            width=w,
            height=h,
            fx=float(K[0, 0]),
            fy=float(K[1, 1]),
            cx=float(K[0, 2]),
            cy=float(K[1, 2]),
            distortion=tuple(dist),
        )
    return Calibration(
        cell=cell.with_camera(**changes),
        T_camera_board=T_camera_board,
        corners=len(pose_view.image_xy),
        views=views,
        rms_px=float(np.sqrt(np.mean(err_px**2))),
        max_px=float(err_px.max()),
        rms_mm=float(np.sqrt(np.mean(err_m**2)) * 1000),
        max_mm=float(err_m.max() * 1000),
        intrinsics_rms_px=intr_rms,
    )


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """The angle [deg] of the rotation between ``R_a`` and ``R_b`` (3x3)."""
    c = (np.trace(R_a.T @ R_b) - 1) / 2
    return math.degrees(math.acos(min(1.0, max(-1.0, c))))
