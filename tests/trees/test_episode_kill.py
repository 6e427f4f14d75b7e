"""A run killed mid-garment (``kill -9`` of a real ``foldtree run`` process) leaves every
finished episode readable; SIGTERM acts as STOP and closes the open episode as stopped."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.trees.episode_checks import by_topic, check_types, json_docs

PLANS = Path(__file__).resolve().parents[2] / "plans"
SKIRT = str(PLANS / "skirt_1step.json")
FOLDTREE = str(Path(sys.executable).parent / "foldtree")


def _start(out: Path, garments: int) -> subprocess.Popen[bytes]:
    argv = [FOLDTREE, "run", "--class", "skirt", "--plan", SKIRT, "--out", str(out)]
    return subprocess.Popen(
        [*argv, "--garments", str(garments)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=dict(os.environ),
    )


def _wait_for(condition: Callable[[], bool], proc: subprocess.Popen[bytes], what: str) -> None:
    deadline = time.monotonic() + 240.0
    while not condition():
        if proc.poll() is not None:
            raise AssertionError(
                f"the run ended before {what}: {proc.stderr.read().decode()[-2000:]}"
            )  # type: ignore[union-attr]
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _joint_states_in(partial: Path) -> bool:
    return partial.exists() and partial.stat().st_size > 64 * 1024


@pytest.mark.sim
@pytest.mark.slow
def test_kill_9_mid_garment_leaves_the_finished_episodes_readable(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    episodes = out / "episodes"
    proc = _start(out, garments=2)
    try:
        second = episodes / "episode_0001.mcap.partial"
        _wait_for(lambda: _joint_states_in(second), proc, "the second garment's episode")
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()  # type: ignore[union-attr]
    assert sorted(p.name for p in episodes.glob("*.mcap")) == ["episode_0000.mcap"]
    messages = by_topic(episodes / "episode_0000.mcap")
    check_types(messages)
    end = json_docs(messages, "/foldtree/episode")[-1]
    assert end["event"] == "end" and not end["stopped"]
    assert end["outcome"]["executed"][0]["completed"]
    # the cut-off file of the garment being folded reads (up to its last whole chunk)
    check_types(by_topic(second))


@pytest.mark.sim
@pytest.mark.slow
def test_sigterm_stops_the_run_and_closes_the_open_episode_as_stopped(tmp_path: Path) -> None:
    out = tmp_path / "terminated"
    partial = out / "episodes" / "episode_0000.mcap.partial"
    proc = _start(out, garments=1)
    try:
        _wait_for(lambda: _joint_states_in(partial), proc, "the garment's episode")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=120) == 130  # interrupted, as a shell reports SIGINT
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()  # type: ignore[union-attr]
    assert not partial.exists()
    messages = by_topic(out / "episodes" / "episode_0000.mcap")
    end = json_docs(messages, "/foldtree/episode")[-1]
    assert end["event"] == "end" and end["stopped"]
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"
