"""``foldtree dataset export --format lerobot`` read back against LeRobot's documented v3
layout with pyarrow and PyAV (LeRobot itself needs PyTorch): frame counts, feature shapes,
decodable video frames, episode metadata; and ``foldtree dataset info``."""

from __future__ import annotations

import json
from pathlib import Path

import av
import numpy as np
import pyarrow.parquet as pq
import pytest

from trees.cli import main
from trees.episodes.reader import episode_files, load_episode

PLANS = Path(__file__).resolve().parents[2] / "plans"
PLAN2 = str(PLANS / "short_sleeve_top_2step.json")
SKIRT = str(PLANS / "skirt_1step.json")
VIDEO = "videos/observation.images.overhead/chunk-000/file-000.mp4"


def _record(out: Path, *argv: str) -> Path:
    assert main(["run", "--out", str(out), *argv]) == 0
    return out


def _export(tmp: Path, *runs: Path) -> Path:
    ds = tmp / "ds"
    assert (
        main(["dataset", "export", *map(str, runs), "--format", "lerobot", "--out", str(ds)]) == 0
    )
    return ds


def _check_dataset(ds: Path, runs: list[Path]) -> None:
    info = json.loads((ds / "meta" / "info.json").read_text())
    episodes = [load_episode(p) for run in runs for p in episode_files(run)]
    frames_per_episode = [len(ep.frames_jpeg) for ep in episodes]
    assert info["codebase_version"] == "v3.0"
    assert info["total_episodes"] == len(episodes)
    assert info["total_frames"] == sum(frames_per_episode)
    data = pq.read_table(ds / "data/chunk-000/file-000.parquet")
    assert data.num_rows == info["total_frames"]
    for key in ("observation.state", "action"):
        assert info["features"][key]["shape"] == [16]
        values = np.array(data.column(key).to_pylist())
        assert values.shape == (data.num_rows, 16) and np.all(np.isfinite(values))
        assert np.all((values[:, 14:] >= 0) & (values[:, 14:] <= 1))  # the grippers' closure
    assert data.column("index").to_pylist() == list(range(data.num_rows))
    ts = np.array(data.column("timestamp").to_pylist())
    fi = np.array(data.column("frame_index").to_pylist())
    assert np.allclose(ts, fi / info["fps"], atol=1e-4)
    eps = pq.read_table(ds / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [e["length"] for e in eps] == frames_per_episode
    for e in eps:
        assert e["dataset_to_index"] - e["dataset_from_index"] == e["length"]
        span = (
            e["videos/observation.images.overhead/to_timestamp"]
            - e["videos/observation.images.overhead/from_timestamp"]
        )
        assert span == pytest.approx(e["length"] / info["fps"])
        assert len(e["pick_px"]) == len(e["lift_height_m"]) == len(e["accepted"])
        assert all(len(p) == 3 for p in e["pick_table_m"])
        assert e["garment_class"] and e["plan"]
    tasks = pq.read_table(ds / "meta/tasks.parquet")
    assert tasks.column("task_index").to_pylist() == list(range(info["total_tasks"]))
    feature = info["features"]["observation.images.overhead"]
    h, w, _ = feature["shape"]
    with av.open(str(ds / VIDEO)) as container:
        decoded = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert len(decoded) == info["total_frames"]
    assert decoded[0].shape == (h, w, 3) and decoded[-1].std() > 5  # a picture, not a blank
    stats = json.loads((ds / "meta" / "stats.json").read_text())
    assert np.array(stats["observation.images.overhead"]["mean"]).shape == (3, 1, 1)
    assert len(stats["action"]["mean"]) == 16


def test_a_dry_run_exports_to_a_lerobot_v3_dataset(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = _record(
        tmp_path / "dry",
        "--class",
        "short_sleeve_top",
        "--plan",
        PLAN2,
        "--backend",
        "dry-run",
        "--garments",
        "2",
    )
    ds = _export(tmp_path, run)
    _check_dataset(ds, [run])
    eps = pq.read_table(ds / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [e["accepted"] for e in eps] == [[True, True], [True, True]]  # the oracle accepts
    capsys.readouterr()
    assert main(["dataset", "info", str(ds)]) == 0
    out = capsys.readouterr().out
    assert "2 episode(s)" in out and "short_sleeve_top | 2 | 4 | 0 | 0" in out


def test_the_action_leads_the_state_by_one_frame_while_the_arm_moves(tmp_path: Path) -> None:
    run = _record(
        tmp_path / "dry", "--class", "short_sleeve_top", "--plan", PLAN2, "--backend", "dry-run"
    )
    data = pq.read_table(_export(tmp_path, run) / "data/chunk-000/file-000.parquet")
    state = np.array(data.column("observation.state").to_pylist())
    action = np.array(data.column("action").to_pylist())
    moving = np.abs(np.diff(state[:, :14], axis=0)).max(axis=1) > 1e-3
    # during a motion the commanded target one frame on is (close to) the next frame's state
    err = np.abs(action[:-1][moving, :14] - state[1:][moving, :14]).max()
    assert moving.sum() > 50 and err < 0.02


def test_export_refuses_a_folder_without_episodes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "empty").mkdir()
    code = main(["dataset", "export", str(tmp_path / "empty"), "--out", str(tmp_path / "ds")])
    assert code == 2 and "has no episodes/ folder" in capsys.readouterr().err


@pytest.mark.sim
@pytest.mark.slow
def test_a_pybullet_run_exports_with_its_sim_frames(tmp_path: Path) -> None:
    run = _record(tmp_path / "sim", "--class", "skirt", "--plan", SKIRT)
    ds = _export(tmp_path, run)
    _check_dataset(ds, [run])
    info = json.loads((ds / "meta" / "info.json").read_text())
    assert info["features"]["observation.images.overhead"]["shape"] == [120, 160, 3]
