"""``foldtree calibrate --cell CELL --image FILE``: the board image rendered by the PyBullet
camera at a known pose gives the cell its camera pose, written into the cell file atomically,
with the reprojection error in px and mm; a board that is not there fails naming it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from baxter.calibration import T_board_image_origin, board_image, board_size_m, rotation_angle_deg
from baxter.camera_render import TableRenderer
from baxter.cell import BoardCell, Cell, load_cell, write_cell
from skeleton.camera import CameraModel, look_at
from trees.cli import main

pytestmark = pytest.mark.sim

REPO = Path(__file__).resolve().parents[2]


def _scene(tmp_path: Path) -> tuple[Path, Path, np.ndarray]:
    w, h = 1280, 960
    f = 0.5 * h / np.tan(np.radians(24.0))
    T_world_camera = look_at((0.30, 0.15, 0.75), (0.56, -0.02, -0.2), (1.0, 0.0, 0.0))
    camera = CameraModel(w, h, f, f, (w - 1) / 2, (h - 1) / 2, T_world_camera, table_height_m=-0.2)
    board = BoardCell(origin_xy_m=(0.40, 0.12), yaw_deg=7.0)
    cell = replace(Cell(name="lab"), board=board).with_camera(
        width=w, height=h, fx=f, fy=f, cx=camera.cx, cy=camera.cy
    )
    with TableRenderer(table_height_m=-0.2) as renderer:
        renderer.lay(
            board_image(board, px_per_square=120),
            T_world_texture=cell.T_world_table @ board.T_table_board @ T_board_image_origin(board),
            size_m=board_size_m(board),
        )
        image = renderer.render(camera)
    cell_path = write_cell(cell, tmp_path / "lab.toml")
    image_path = tmp_path / "board.png"
    cv2.imwrite(str(image_path), image[:, :, ::-1])
    return cell_path, image_path, np.linalg.inv(cell.T_world_table) @ T_world_camera


def test_calibrate_writes_the_camera_pose_into_the_cell(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cell_path, image_path, T_true = _scene(tmp_path)
    before = cell_path.read_text()
    assert (
        main(["calibrate", "--cell", str(cell_path), "--image", str(image_path), "--dry-run"]) == 0
    )
    assert cell_path.read_text() == before  # --dry-run writes nothing
    assert main(["calibrate", "--cell", str(cell_path), "--image", str(image_path)]) == 0
    out = capsys.readouterr().out
    assert "px RMS" in out and "mm RMS on the table" in out and f"wrote {cell_path}" in out
    T = load_cell(cell_path).camera.T_table_camera
    assert np.linalg.norm(T[:3, 3] - T_true[:3, 3]) < 0.002
    assert rotation_angle_deg(T[:3, :3], T_true[:3, :3]) < 0.2
    assert "# calibrated: board: 54 corners" in cell_path.read_text()


def test_calibrate_without_the_board_fails_and_keeps_the_cell(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cell_path, _, _ = _scene(tmp_path)
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((960, 1280, 3), 200, np.uint8))
    before = cell_path.read_text()
    assert main(["calibrate", "--cell", str(cell_path), "--image", str(blank)]) == 1
    assert "charuco board (10x7 squares of 50 mm) was not found" in capsys.readouterr().err
    assert cell_path.read_text() == before
    assert main(["calibrate", "--cell", str(tmp_path / "none.toml"), "--image", str(blank)]) == 2


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--backend", "ros"], "--backend ros needs --cell CELL"),
        (
            ["--cell", "cells/example.toml"],
            "--cell describes a real cell: use it with --backend ros",
        ),
        (["--garment-placed", "enter"], "--garment-placed needs --cell"),
        (["--backend", "ros", "--cell", "nope.toml"], "cannot read the cell file nope.toml"),
    ],
)
def test_run_refuses_a_cell_it_cannot_use_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    plan = REPO / "plans" / "short_sleeve_top_2step.json"
    args = ["run", "--class", "short_sleeve_top", "--plan", str(plan)]
    assert main([*args, "--out", str(tmp_path / "run"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_the_documented_rehearsal_runs_a_photo_folder_with_the_dry_run_robot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """docs/real_robot.md step 5: ``--backend dry-run --cell`` with ``camera.source =
    "folder"``, garments confirmed at once, a scripted operator."""
    from baxter.backend import GarmentLayout
    from baxter.dry_run_backend import DryRunBackend
    from skeleton.garment_classes import GarmentClass

    photos = tmp_path / "photos"
    photos.mkdir()
    dry = DryRunBackend()
    for i in range(2):  # before and after
        dry.lay_garment(GarmentLayout(garment_class=GarmentClass.SHORT_SLEEVE_TOP, seed=i))
        cv2.imwrite(str(photos / f"{i:02d}.png"), dry.capture_image()[:, :, ::-1])
    text = (REPO / "cells" / "example.toml").read_text()
    text = text.replace('source = "ros"', 'source = "folder"\nfolder = "photos"', 1)
    (tmp_path / "rehearse.toml").write_text(text)
    out = tmp_path / "out"
    args = ["run", "--backend", "dry-run", "--cell", str(tmp_path / "rehearse.toml")]
    args += [
        "--class",
        "short_sleeve_top",
        "--plan",
        str(REPO / "plans" / "short_sleeve_top_2step.json"),
    ]
    args += ["--garments", "1", "--operator", "oracle", "--garment-placed", "auto"]
    assert main([*args, "--out", str(out), "--no-record"]) == 0, capsys.readouterr().err
    report = (out / "report.md").read_text()
    assert "| garment1 | 1/1 | 2/2 | 2/2 | 0 |" in report
