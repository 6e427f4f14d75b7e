"""``foldtree sim fold``: end to end in a subprocess (JSON summary, before/after images), and
bad input exits with code 2 and a message listing the valid values."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from baxter.cli import parse_action
from skeleton.errors import InputError
from trees.cli import main

pytestmark = pytest.mark.sim


def _foldtree(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    return subprocess.run(
        [sys.executable, "-m", "trees.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )


def test_sim_fold_writes_images_and_a_json_summary(tmp_path: Path) -> None:
    import cv2

    out = tmp_path / "run"
    proc = _foldtree(
        "sim", "fold", "--garment", "short_sleeve_top", "--seed", "1", "--mesh-edge", "0.05",
        "--pattern", "stripes", "--out", str(out), "--json",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    for key in (
        "duration_s", "max_velocity_ratio", "max_acceleration_ratio", "gripper_path_deviation_m",
        "arm", "pick", "place", "wall_time_s", "sim_time_s",
    ):  # fmt: skip
        assert key in summary, key
    assert summary["completed"] is True
    assert summary["pick"]["part"] == "left_sleeve_end"
    assert summary["place"]["part"] == "chest"
    assert 0 < summary["max_velocity_ratio"] <= 1 + 1e-6
    assert 0 < summary["max_acceleration_ratio"] <= 1 + 1e-6
    assert summary["gripper_path_deviation_m"] <= 0.01 + 1e-9
    assert summary["sim_time_s"] >= summary["duration_s"]
    assert summary["grasped_vertices"] >= 1 and summary["pick_part_moved_m"] > 0.1
    assert summary["pick_part_to_place_m"] < 0.06
    # The sleeve lies folded on the body like the ideal fold (baxter.fold_fidelity), not
    # dragged beside it; the summary's picture shows before, after and the ideal.
    assert summary["fold_carried_vertices"] >= 3 and summary["fold_on_top_fraction"] >= 0.5
    assert summary["fold_iou"] >= 0.8
    assert cv2.imread(summary["silhouettes_png"]) is not None
    before = cv2.imread(str(out / "before.png"))
    after = cv2.imread(str(out / "after.png"))
    assert before is not None and after is not None
    assert before.shape == after.shape == (480, 640, 3)
    # The fold changed what the camera sees.
    assert (abs(before.astype(int) - after.astype(int)).max(axis=2) > 30).mean() > 0.005
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp files left


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--garment", "sock"], "valid classes: short_sleeve_top"),
        (["--garment", "skirt", "--action", "1"], "PICK:PLACE"),
        (["--garment", "skirt", "--action", "a:b"], "integers"),
        (["--garment", "skirt", "--action", "0:1:high"], "HEIGHT_M"),
        (["--garment", "skirt", "--mesh-edge", "1.5"], "--mesh-edge"),
        (["--garment", "skirt", "--pattern", "tartan"], "valid: plain, stripes"),
    ],
)
def test_bad_arguments_exit_with_code_2_before_simulating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    code = main(["sim", "fold", *args, "--out", str(tmp_path / "o")])
    assert code == 2
    assert message in capsys.readouterr().err


def test_node_id_not_in_the_skeleton_lists_the_valid_ids(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        ["sim", "fold", "--garment", "skirt", "--action", "0:99", "--mesh-edge", "0.06",
         "--out", str(tmp_path)]
    )  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "place node 99 is not in the skeleton" in err and "0 (waist)" in err


@pytest.mark.parametrize(
    ("text", "expected"),
    [("1:3", (1, 3, None)), ("0:2:0.15", (0, 2, 0.15)), (" 4:1:0.5 ", (4, 1, 0.5))],
)
def test_parse_action_reads_pick_place_and_height(
    text: str, expected: tuple[int, int, float | None]
) -> None:
    assert parse_action(text) == expected


@pytest.mark.parametrize("text", ["1:1", "1:2:-0.1", "1:2:0", "1:2:0.51", "1:2:nan", "1:2:3:4", ""])
def test_parse_action_rejects_malformed_actions(text: str) -> None:
    with pytest.raises(InputError, match="--action"):
        parse_action(text)


def test_unwritable_out_directory_is_a_bad_input_not_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # An output path under a regular file cannot be created: that is the user's input.
    blocker = tmp_path / "file"
    blocker.write_text("")
    code = main(["sim", "fold", "--garment", "skirt", "--out", str(blocker / "sub")])
    assert code == 2
    assert "cannot create the output directory" in capsys.readouterr().err
