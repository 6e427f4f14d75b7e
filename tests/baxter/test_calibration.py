"""Calibration on boards rendered by the PyBullet camera at known poses: the recovered
camera-to-table transform is within 2 mm and 0.2 degrees of the true one."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from baxter.calibration import (
    CalibrationError,
    T_board_image_origin,
    board_image,
    board_size_m,
    calibrate,
    detect_board,
    rotation_angle_deg,
)
from baxter.camera_render import TableRenderer
from baxter.cell import BoardCell, Cell
from skeleton.camera import CameraModel, look_at

pytestmark = pytest.mark.sim

TABLE_Z = -0.2


def _camera(
    eye: tuple[float, float, float], target: tuple[float, float], size: tuple[int, int]
) -> CameraModel:
    w, h = size
    f = 0.5 * h / np.tan(np.radians(24.0))
    T = look_at(eye, (*target, TABLE_Z), (1.0, 0.0, 0.0))
    return CameraModel(w, h, f, f, (w - 1) / 2, (h - 1) / 2, T, table_height_m=TABLE_Z)


def _cell(board: BoardCell, camera: CameraModel) -> Cell:
    return replace(Cell(), board=board).with_camera(
        width=camera.width,
        height=camera.height,
        fx=camera.fx,
        fy=camera.fy,
        cx=camera.cx,
        cy=camera.cy,
    )


def _render(renderer: TableRenderer, cell: Cell, camera: CameraModel) -> np.ndarray:
    board = cell.board
    T_world_board = cell.T_world_table @ board.T_table_board
    renderer.lay(
        board_image(board, px_per_square=120),
        T_world_texture=T_world_board @ T_board_image_origin(board),
        size_m=board_size_m(board),
    )
    return renderer.render(camera)


@pytest.fixture
def renderer() -> object:
    with TableRenderer(table_height_m=TABLE_Z) as r:
        yield r


CHARUCO = BoardCell(kind="charuco", squares=(10, 7), square_m=0.05, marker_m=0.0375)
CHESS = BoardCell(kind="chessboard", squares=(10, 7), square_m=0.05)


@pytest.mark.parametrize(
    ("board", "eye", "target"),
    [
        (
            replace(CHARUCO, origin_xy_m=(0.40, 0.12), yaw_deg=7.0),
            (0.30, 0.15, 0.75),
            (0.56, -0.02),
        ),
        (
            replace(CHARUCO, origin_xy_m=(0.35, 0.20), yaw_deg=-20.0),
            (0.62, -0.10, 0.85),
            (0.55, 0.05),
        ),
        (replace(CHESS, origin_xy_m=(0.40, 0.12), yaw_deg=7.0), (0.30, 0.15, 0.75), (0.56, -0.02)),
        (
            replace(CHESS, origin_xy_m=(0.70, -0.10), yaw_deg=180.0),
            (0.40, 0.30, 0.60),
            (0.45, 0.07),
        ),
    ],
    ids=["charuco-tilted", "charuco-turned", "chessboard-tilted", "chessboard-upside-down"],
)
def test_recovers_camera_pose_within_2mm_and_0_2deg(
    renderer: TableRenderer,
    board: BoardCell,
    eye: tuple[float, float, float],
    target: tuple[float, float],
) -> None:
    camera = _camera(eye, target, (1280, 960))
    cell = _cell(board, camera)
    image = _render(renderer, cell, camera)
    result = calibrate(cell, image)
    T_true = np.linalg.inv(cell.T_world_table) @ camera.T_world_camera
    T_found = result.cell.camera.T_table_camera
    assert np.linalg.norm(T_found[:3, 3] - T_true[:3, 3]) < 0.002
    assert rotation_angle_deg(T_found[:3, :3], T_true[:3, :3]) < 0.2
    assert result.rms_px < 1.0 and result.rms_mm < 1.0
    assert result.corners == 54  # every inner corner of the 10x7 board
    # the calibrated model puts the board's origin where it lies
    p_world = (cell.T_world_table @ board.T_table_board)[:3, 3]
    x, y = result.cell.camera_model().world_to_pixel(p_world)
    assert (x, y) == pytest.approx(camera.world_to_pixel(p_world), abs=1.0)


def test_estimates_intrinsics_from_several_views(renderer: TableRenderer) -> None:
    true = _camera((0.30, 0.15, 0.75), (0.56, -0.02), (1280, 960))
    board = replace(CHARUCO, origin_xy_m=(0.40, 0.12), yaw_deg=7.0)
    cell = _cell(board, true)
    pose_image = _render(renderer, cell, true)
    others = []
    for eye, target in [
        ((0.75, -0.20, 0.70), (0.60, -0.05)),
        ((0.45, 0.35, 0.65), (0.62, 0.0)),
        ((0.55, -0.05, 0.95), (0.62, -0.02)),
        ((0.90, 0.10, 0.60), (0.62, -0.06)),
    ]:
        others.append(
            _render(
                renderer,
                cell,
                replace(true, T_world_camera=_camera(eye, target, (1280, 960)).T_world_camera),
            )
        )
    wrong = cell.with_camera(fx=900.0, fy=900.0, cx=600.0, cy=500.0)
    result = calibrate(wrong, pose_image, intrinsics_images=others, estimate=True)
    cam = result.cell.camera
    assert cam.fx == pytest.approx(true.fx, rel=0.01) and cam.fy == pytest.approx(true.fy, rel=0.01)
    assert cam.cx == pytest.approx(true.cx, abs=8.0) and cam.cy == pytest.approx(true.cy, abs=8.0)
    assert result.intrinsics_rms_px is not None and result.intrinsics_rms_px < 1.0
    T_true = np.linalg.inv(cell.T_world_table) @ true.T_world_camera
    assert np.linalg.norm(cam.T_table_camera[:3, 3] - T_true[:3, 3]) < 0.01
    assert "intrinsics fx" in result.summary()


def test_no_board_in_view_says_what_to_check(renderer: TableRenderer) -> None:
    camera = _camera((0.30, 0.15, 0.75), (0.56, -0.02), (640, 480))
    board = replace(CHARUCO, origin_xy_m=(3.0, 3.0))  # off the table, out of view
    cell = _cell(board, camera)
    with pytest.raises(
        CalibrationError, match=r"charuco board \(10x7 squares of 50 mm\) was not found"
    ):
        detect_board(_render(renderer, cell, camera), board)


@pytest.mark.parametrize("board", [CHARUCO, CHESS], ids=["charuco", "chessboard"])
def test_straight_down_camera_maps_pixels_to_the_table_within_2mm(
    renderer: TableRenderer, board: BoardCell
) -> None:
    """Why not the pose itself: seen straight down, a small tilt of the camera and a shift of
    it change the image of a flat board almost alike (the pose is recovered to about 1 cm and
    0.7 degrees here), but what folding needs, the table point under each pixel, is not
    affected: it stays within 2 mm over the board."""
    board = replace(board, origin_xy_m=(0.32, 0.17), yaw_deg=0.0)
    camera = _camera((0.555, 0.0, 0.85), (0.555, 0.0), (1280, 960))
    cell = _cell(board, camera)
    result = calibrate(cell, _render(renderer, cell, camera))
    found = result.cell.camera_model()
    x0, y0 = board.origin_xy_m
    w, h = board_size_m(board)
    worst = 0.0
    for x in np.linspace(x0, x0 + w, 6):
        for y in np.linspace(y0, y0 - h, 5):
            p = (float(x), float(y), TABLE_Z)
            q = found.pixel_to_table(camera.world_to_pixel(p))
            worst = max(worst, float(np.hypot(q[0] - p[0], q[1] - p[1])))
    assert worst < 0.002
    assert result.max_mm < 2.0
