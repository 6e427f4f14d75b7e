"""``foldtree run``'s viewer, console and debugger flags and ``foldtree viewer``: bad input
exits 2 naming the problem; breakpoints and forced results from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.trees.web_run import PLAN2
from trees.cli import main


def _run(tmp: Path, *extra: str) -> int:
    argv = ["run", "--class", "short_sleeve_top", "--plan", PLAN2, "--out", str(tmp / "out")]
    return main([*argv, *extra])


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--backend", "dry-run", "--force-result", "Robot performs action"], "NAME=FAILURE"),
        (["--backend", "dry-run", "--force-result", "X=RUNNING"], "NAME=FAILURE"),
        (["--force-result", "Robot performs action=FAILURE"], "--backend dry-run only"),
        (
            ["--backend", "dry-run", "--viewer-port", "0", "--break-at", "Fold gament"],
            "no node named 'Fold gament'",
        ),
        (
            ["--backend", "dry-run", "--viewer-port", "0", "--break-at", "Operator inbox"],
            "must run on every tick",
        ),
        (
            ["--operator", "console", "--viewer-port", "1", "--console-port", "2"],
            "share one web server",
        ),
        (["--backend", "dry-run", "--console-port", "9000"], "--console-port needs"),
        (["--viewer", "--viewer-port", "70000"], "0..65535"),
        (["--headset", "--operator", "console"], "exclude each other"),
    ],
)
def test_bad_watch_flags_exit_2_with_a_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], fragment: str
) -> None:
    assert _run(tmp_path, *extra) == 2
    err = capsys.readouterr().err
    assert fragment in err, err


def test_a_result_forced_from_the_command_line_fails_the_run_there(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = _run(
        tmp_path,
        "--backend",
        "dry-run",
        "--viewer-port",
        "0",
        "--force-result",
        "Robot performs action=FAILURE",
    )
    assert code == 1
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    assert run["status"] == "failed"
    assert run["message"].startswith("Robot performs action: forced FAILURE by the debugger")
    assert "tree viewer: http://127.0.0.1:" in capsys.readouterr().err


def test_the_viewer_of_a_folder_without_a_tree_log_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["viewer", str(tmp_path), "--port", "0"]) == 2
    assert "holds no tree_log.jsonl" in capsys.readouterr().err
    assert main(["viewer", str(tmp_path / "missing"), "--port", "0"]) == 2
    assert "is not a folder" in capsys.readouterr().err
