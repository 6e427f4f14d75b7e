"""The cell file: the example loads, a written cell loads back equal, and every kind of bad
field is refused naming the file, the field, the value and what to do."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from baxter.cell import (
    DEFAULT_SPEED_SCALE,
    Cell,
    CellError,
    cell_from_dict,
    cell_to_dict,
    load_cell,
    write_cell,
)
from baxter.cell_toml import dumps_toml
from baxter.sim_scene import SceneConfig

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "cells" / "example.toml"


def test_example_cell_loads_and_its_camera_is_the_simulated_workcells() -> None:
    cell = load_cell(EXAMPLE)
    assert cell.robot.speed_scale == DEFAULT_SPEED_SCALE == 0.5
    assert cell.path == EXAMPLE
    sim = SceneConfig().camera_model()
    ours = cell.camera_model()
    np.testing.assert_allclose(ours.T_world_camera, sim.T_world_camera, atol=1e-12)
    assert (ours.fx, ours.cx, ours.cy) == pytest.approx((sim.fx, sim.cx, sim.cy))
    assert ours.table_height_m == sim.table_height_m


def test_written_cell_loads_back_equal(tmp_path: Path) -> None:
    doc = cell_to_dict(load_cell(EXAMPLE))
    doc["robot"]["joint_names"] = {"left": [f"la{i}" for i in range(7)]}
    doc["robot"]["safe_start_q"] = {"right": [0.1, -0.2, 0.3, 1.0, 0.0, 0.5, 1e-17]}
    doc["camera"]["distortion"] = [0.1, -0.05, 1e-4, -2e-4, 0.01]
    cell = cell_from_dict(doc)
    path = write_cell(cell, tmp_path / "cell.toml", note="calibrated: 0.3 px RMS")
    text = path.read_text()
    assert text.startswith("# foldtree cell file") and "# calibrated: 0.3 px RMS" in text
    again = load_cell(path)
    assert cell_to_dict(again) == cell_to_dict(cell)
    assert again.robot.robot_joint_name("left_e0") == "la2"
    assert again.robot.robot_joint_name("right_e0") == "right_e0"
    assert not list(tmp_path.glob(".*.tmp"))  # the temporary file was renamed, not left


def test_dumper_quotes_keys_and_strings_that_need_it() -> None:
    doc = {"a b": 'say "hi"\n', "t": {"x": [1, 2.5, True], "u": {"v": "w"}}}
    assert tomllib.loads(dumps_toml(doc)) == doc


def test_dumper_writes_numpy_numbers_as_plain_toml_numbers() -> None:
    doc = {"fx": np.float64(1078.25), "n": np.int64(3), "ok": np.bool_(True)}
    text = dumps_toml(doc)
    assert "np." not in text
    assert tomllib.loads(text) == {"fx": 1078.25, "n": 3, "ok": True}


def _doc_with(section: str, key: str, value: object) -> dict[str, object]:
    doc = cell_to_dict(Cell())
    target = doc
    for part in section.split(".") if section else []:
        target = target.setdefault(part, {})  # type: ignore[assignment]
    target[key] = value  # type: ignore[index]
    return doc


@pytest.mark.parametrize(
    ("section", "key", "value", "expected"),
    [
        ("robot", "speed_scale", 1.5, "robot.speed_scale = 1.5: must be in (0.0, 1.0]"),
        ("robot", "speed_scale", 0, "robot.speed_scale = 0: must be in (0.0, 1.0]"),
        ("robot", "joint_state_topic", "robot/joint_states", "starts with '/'"),
        ("robot", "trajectory_topic", "/{side}_arm/traj", "may only contain the field {arm}"),
        ("robot", "arms", ["left", "middle"], "robot.arms = ['left', 'middle']"),
        ("robot", "table_height_m", "low", "robot.table_height_m = 'low': must be a finite"),
        ("robot.workspace", "x_m", [0.9, 0.2], "robot.workspace.x_m = [0.9, 0.2]: must be"),
        ("robot.workspace", "z_m", [0.0, 0.4], "must contain the table height -0.2 m"),
        ("robot.joint_names", "left", ["a", "b"], "must list the robot's 7 left arm joint"),
        ("robot", "spead_scale", 0.3, "unknown key 'robot.spead_scale' in [robot]"),
        ("camera", "source", "usb", "camera.source = 'usb': must be one of: ros, pybullet"),
        ("camera", "source", "folder", "needs camera.folder"),
        ("camera", "fx", -3, "camera.fx = -3: must be in [1.0, 100000.0]"),
        ("camera", "distortion", [0.1, 0.2], "must be a list of 4 or 5 or 8 finite numbers"),
        ("camera", "T_table_camera", [[1, 0, 0], [0, 1, 0]], "must be a 4x4 matrix"),
        (
            "camera",
            "T_table_camera",
            [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]],
            "is not a rigid transform",
        ),
        (
            "camera",
            "T_table_camera",
            [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -1], [0, 0, 0, 1]],
            "at or below the table",
        ),
        ("camera", "message", "Jpeg", "must be one of: Image, CompressedImage"),
        ("staging", "confirm", "never", "staging.confirm = 'never': must be one of"),
        ("board", "squares", [8, 6], "one even and one odd count"),
        ("board", "marker_m", 0.06, "board.marker_m = 0.06: must be smaller than square_m"),
        ("gripper", "closed_m", 0.03, "must be below open_m"),
        ("", "colour", "red", "unknown key 'colour' in the top level"),
    ],
)
def test_bad_field_is_refused_naming_it(
    section: str, key: str, value: object, expected: str
) -> None:
    doc = _doc_with(section, key, value)
    if (section, key, value) == ("board", "squares", [8, 6]):
        doc["board"]["kind"] = "chessboard"  # type: ignore[index]
    with pytest.raises(CellError) as info:
        cell_from_dict(doc, file="lab.toml")
    assert str(info.value).startswith("lab.toml: ")
    assert expected in str(info.value)


def test_missing_and_malformed_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(CellError, match=r"cannot read the cell file .*nope.toml.*example.toml"):
        load_cell(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nspeed_scale = 0.5\n")
    with pytest.raises(CellError, match=r"bad.toml: not a valid TOML file"):
        load_cell(bad)
    big = tmp_path / "big.toml"
    big.write_text("# x\n" * 70_000)
    with pytest.raises(CellError, match="too large"):
        load_cell(big)


def test_paths_in_the_file_are_relative_to_it(tmp_path: Path) -> None:
    doc = cell_to_dict(Cell())
    doc["camera"].update(source="folder", folder="photos")  # type: ignore[union-attr]
    (tmp_path / "c.toml").write_text(dumps_toml(doc))
    cell = load_cell(tmp_path / "c.toml")
    assert cell.resolve(cell.camera.folder) == tmp_path / "photos"
