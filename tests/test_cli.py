"""The ``foldtree`` dispatcher: every package's commands are there, and a closed pipe is not a
crash."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

from skeleton.synthetic import generate_garment
from trees.cli import build_parser

REPO = Path(__file__).resolve().parents[1]


def test_every_documented_command_is_registered() -> None:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    commands = set(sub.choices)  # type: ignore[arg-type]
    expected = {
        "skeleton",
        "sim",
        "plan",
        "propose",
        "run",
        "experiment",
        "tree",
        "bridge",
        "headset-sim",
    }
    assert expected <= commands


def test_reader_closing_the_pipe_early_is_not_a_traceback(tmp_path: Path) -> None:
    # Regression: `foldtree skeleton *.png --json | head -n 1` ended in a BrokenPipeError
    # traceback on stderr.
    g = generate_garment("short_sleeve_top", np.random.default_rng(3))
    image = tmp_path / "shirt.png"
    cv2.imwrite(str(image), cv2.cvtColor(g.image_rgb, cv2.COLOR_RGB2BGR))
    proc = subprocess.Popen(
        [sys.executable, "-m", "trees.cli", "skeleton", *([str(image)] * 60), "--json"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()
    proc.stdout.close()  # the reader goes away
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert first.startswith(b'{"path"')
    assert "Traceback" not in err
