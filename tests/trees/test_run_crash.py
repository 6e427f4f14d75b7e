"""A run survives crashes: ``kill -9`` of a real ``foldtree run`` (dry-run backend) at several
points, each time resumed, ends with the same report, garment results and decisions as an
uninterrupted run with the same seed; SIGTERM ends a run like Ctrl-C (exit 130, files
written, resumable)."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

PLANS = Path(__file__).resolve().parents[2] / "plans"
GARMENTS = 4
#: how long any one condition may take to come true [s]: a fresh process imports numpy,
#: py_trees and the compiled kernels, then folds a garment in about a second
DEADLINE_S = 120.0
#: per garment and decision, what differs between two runs with the same seed by nature
TIMING = {"duration_s", "wall_time_s", "seq"}

pytestmark = pytest.mark.slow


def _argv(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "trees.cli",
        "run",
        "--class",
        "short_sleeve_top",
        "--plan",
        str(PLANS / "short_sleeve_top_2step.json"),
        "--garments",
        str(GARMENTS),
        "--backend",
        "dry-run",
        "--operator",
        "oracle",
        "--out",
        str(out),
        *extra,
    ]


def _run_to_end(out: Path, *extra: str) -> int:
    done = subprocess.run(
        _argv(out, *extra), capture_output=True, text=True, timeout=DEADLINE_S * 2
    )
    return done.returncode


def _decision_lines(out: Path) -> int:
    path = out / "decisions.jsonl"
    return path.read_text().count("\n") - 1 if path.is_file() else 0  # after the settings line


def _results(out: Path) -> int:
    return len(list((out / "garments").glob("*/result.json"))) if out.is_dir() else 0


def _start_and_kill(
    out: Path, until: Callable[[], bool], *extra: str, sig: int = signal.SIGKILL
) -> int:
    """Start a run, wait until ``until()`` holds, send ``sig``; the run's exit code."""
    proc = subprocess.Popen(
        _argv(out, *extra), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        deadline = time.monotonic() + DEADLINE_S
        while not until():
            assert proc.poll() is None, "the run ended before the point it was to be killed at"
            assert time.monotonic() < deadline, "the run never reached the point to kill it at"
            time.sleep(0.002)
        proc.send_signal(sig)
        return proc.wait(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _strip(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in TIMING}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _record(out: Path) -> dict[str, Any]:
    """What must not differ between a crashed-and-resumed run and an uninterrupted one."""
    with (out / "report.csv").open() as f:
        rows = list(csv.DictReader(f))
    results = {
        p.parent.name: _strip(json.loads(p.read_text()))
        for p in sorted((out / "garments").glob("*/result.json"))
    }
    lines = (out / "decisions.jsonl").read_text().splitlines()
    settings = json.loads(lines[0])["run_settings"]
    decisions = [_strip(json.loads(line)) for line in lines[1:]]
    run = json.loads((out / "run.json").read_text())
    counts = {k: run[k] for k in ("status", "garments", "garments_finished", "decisions_recorded")}
    return {
        "rows": rows,
        "results": results,
        "settings": settings,
        "decisions": decisions,
        "run": counts,
    }


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("uninterrupted") / "run"
    assert _run_to_end(out) == 0
    return _record(out)


def test_kill_9_at_several_points_and_resume_gives_the_uninterrupted_run(
    tmp_path: Path, uninterrupted: dict[str, Any]
) -> None:
    out = tmp_path / "run"
    # mid first garment: one decision recorded, nothing finished
    assert _start_and_kill(out, lambda: _decision_lines(out) >= 1) == -signal.SIGKILL
    assert json.loads((out / "run.json").read_text())["status"] == "running"
    # resumed, killed once the second garment's result is on disk
    assert _start_and_kill(out, lambda: _results(out) >= 2, "--resume") == -signal.SIGKILL
    # resumed, killed in the middle of the third garment (its third decision recorded)
    third = 2 * 5 + 3
    assert _start_and_kill(out, lambda: _decision_lines(out) >= third, "--resume") == (
        -signal.SIGKILL
    )
    assert _run_to_end(out, "--resume") == 0
    resumed = _record(out)
    assert resumed["run"] == uninterrupted["run"]
    assert resumed["rows"] == uninterrupted["rows"]
    assert resumed["results"] == uninterrupted["results"]
    assert resumed["settings"] == uninterrupted["settings"]
    assert resumed["decisions"] == uninterrupted["decisions"]  # each exactly once, in order
    assert (out / "decisions.discarded.jsonl").is_file()  # the interrupted garments' decisions


def test_sigterm_ends_the_run_like_ctrl_c_and_it_resumes(
    tmp_path: Path, uninterrupted: dict[str, Any]
) -> None:
    out = tmp_path / "run"
    code = _start_and_kill(out, lambda: _results(out) >= 1, sig=signal.SIGTERM)
    assert code == 130
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "interrupted"
    assert run["message"].startswith("interrupted (Ctrl-C or SIGTERM)")
    assert (out / "report.md").is_file()
    assert _run_to_end(out, "--resume") == 0
    resumed = _record(out)
    assert resumed["rows"] == uninterrupted["rows"]
    assert resumed["results"] == uninterrupted["results"]
    assert resumed["decisions"] == uninterrupted["decisions"]
