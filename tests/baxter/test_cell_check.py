"""``foldtree cell check`` against a fake cell on ROS 2 loopback: every check passes on a
ready cell, and each kind of fault fails its own check with a message naming what it
listened to (a wrong topic names the topic)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from baxter.cell import Cell, cell_from_dict, cell_to_dict, load_cell, write_cell
from baxter.cell_check import CheckResult, check_cell
from tests.trees.cell_rig import LOOPBACK_CELL, REPO, fake_cell, parked_q

pytestmark = pytest.mark.ros


def _cell(tag: str, **robot: object) -> Cell:
    """The loopback cell on topics of the test's own (``/tag/...``)."""
    doc = cell_to_dict(load_cell(LOOPBACK_CELL))
    for key in ("joint_state_topic", "trajectory_topic", "gripper_topic"):
        doc["robot"][key] = f"/{tag}" + doc["robot"][key]
    doc["camera"]["topic"] = f"/{tag}" + doc["camera"]["topic"]
    doc["robot"].update(robot)
    return cell_from_dict(doc)


def _by_name(results: list[CheckResult]) -> dict[str, CheckResult]:
    return {r.name: r for r in results}


def test_a_ready_cell_passes_every_check() -> None:
    cell = _cell("ready")
    with fake_cell(cell):
        results = _by_name(check_cell(cell, listen_s=5.0))
    assert set(results) == {
        "joint states",
        "arm joints",
        "safe start",
        "controllers",
        "camera",
        "calibration",
    }
    assert all(r.passed for r in results.values()), [r.line() for r in results.values()]
    assert "Hz" in results["joint states"].detail and "640x480" in results["camera"].detail


def test_a_wrong_joint_state_topic_is_named() -> None:
    cell = _cell("wrongtopic")
    with fake_cell(cell):
        wrong = _cell("wrongtopic", joint_state_topic="/wrongtopic/robot/joint_state")
        results = _by_name(check_cell(wrong, listen_s=1.5))
    failed = results["joint states"]
    assert failed.verdict == "FAIL"
    assert "'/wrongtopic/robot/joint_state'" in failed.detail
    assert "robot.joint_state_topic" in failed.detail
    assert results["camera"].passed and results["controllers"].passed


def test_joints_under_other_names_and_an_arm_away_from_its_start_fail_their_checks() -> None:
    cell = _cell("names")
    doc = cell_to_dict(cell)
    del doc["robot"]["joint_names"]  # the robot speaks baxter/left_*, the file says nothing
    with fake_cell(cell):
        results = _by_name(check_cell(cell_from_dict(doc), listen_s=1.5))
    assert results["arm joints"].verdict == "FAIL"
    assert (
        "left_s0" in results["arm joints"].detail
        and "[robot.joint_names]" in results["arm joints"].detail
    )
    cell = _cell("away")
    with fake_cell(cell) as fake:
        q = parked_q()
        q["right_e1"] += 0.4
        fake.robot.set_joints(q)  # the arm stands elsewhere
        results = _by_name(check_cell(cell, listen_s=1.5))
    assert results["safe start"].verdict == "FAIL"
    assert "right_e1 is 0.400 rad from the park pose" in results["safe start"].detail


def test_a_silent_camera_and_missing_controllers_fail() -> None:
    cell = _cell("silent")
    with fake_cell(cell, camera=False):
        no_robot = _cell("silent", trajectory_topic="/silent/{arm}_nothing/joint_trajectory")
        results = _by_name(check_cell(no_robot, listen_s=1.5))
    assert results["camera"].verdict == "FAIL"
    assert "'/silent/cell_test/table_camera/image'" in results["camera"].detail
    assert results["controllers"].verdict == "FAIL"
    assert "'/silent/left_nothing/joint_trajectory'" in results["controllers"].detail


def test_cli_exits_1_naming_the_wrong_topic_and_2_for_a_bad_file(tmp_path: Path) -> None:
    cell = _cell("cli")
    wrong = _cell("cli", joint_state_topic="/cli/nobody/joint_states")
    path = write_cell(wrong, tmp_path / "cell.toml")
    with fake_cell(cell):
        done = subprocess.run(
            [sys.executable, "-m", "trees.cli", "cell", "check", str(path), "--listen", "1.5"],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert done.returncode == 1, done.stdout + done.stderr
    assert (
        "FAIL joint states: no sensor_msgs/JointState on '/cli/nobody/joint_states'" in done.stdout
    )
    assert "check(s) failed" in done.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nspeed_scale = 2.0\n")
    done = subprocess.run(
        [sys.executable, "-m", "trees.cli", "cell", "check", str(bad)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert "robot.speed_scale = 2.0: must be in (0.0, 1.0]" in done.stderr
