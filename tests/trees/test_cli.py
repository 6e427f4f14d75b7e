"""The ``foldtree`` dispatcher: every package's commands are there, and a closed pipe is not a
crash."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from skeleton.synthetic import generate_garment
from trees.cli import build_parser

REPO = Path(__file__).resolve().parents[2]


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
    # `foldtree skeleton *.png --json | head -n 1` closes the pipe early: a quiet exit, not a
    # BrokenPipeError traceback on stderr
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


def test_the_first_run_of_a_checkout_compiles_the_kernels_up_front_and_says_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import skeleton
    import skeleton.warmup
    from trees import cli

    compiled: list[bool] = []
    monkeypatch.setattr(skeleton.warmup, "compile_kernels", lambda: compiled.append(True) or 0.0)
    fake = tmp_path / "skeleton"
    fake.mkdir()
    monkeypatch.setattr(skeleton, "__file__", str(fake / "__init__.py"))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert not cli._kernels_cached()
    missing = str(tmp_path / "missing.png")
    assert cli.main(["skeleton", missing, "--json"]) == 2
    assert "compiling the skeleton's kernels once" in capsys.readouterr().err
    assert compiled == [True]
    # commands without skeletons do not wait for it
    assert cli.main(["tree", "render", "--format", "ascii"]) == 0
    assert "compiling" not in capsys.readouterr().err and compiled == [True]
    (fake / "__pycache__").mkdir()
    (fake / "__pycache__" / "lee._lee_loop-1.py311.nbi").write_bytes(b"")
    assert cli._kernels_cached()
    assert cli.main(["skeleton", missing, "--json"]) == 2
    assert "compiling" not in capsys.readouterr().err and compiled == [True]
    # a cache elsewhere counts too
    other = tmp_path / "cache" / "x"
    other.mkdir(parents=True)
    (other / "k.nbi").write_bytes(b"")
    (fake / "__pycache__" / "lee._lee_loop-1.py311.nbi").unlink()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert cli._kernels_cached()


_COUNT_COMPILED = """
import importlib, pkgutil, skeleton
from numba.core.registry import CPUDispatcher
from skeleton.warmup import compile_kernels
compile_kernels()
kernels = [
    v
    for m in pkgutil.iter_modules(skeleton.__path__)
    for v in vars(importlib.import_module("skeleton." + m.name)).values()
    if isinstance(v, CPUDispatcher) and v.__module__ == "skeleton." + m.name
]
print(sum(bool(k.signatures) for k in kernels), len(kernels))
"""


def test_the_warm_up_reaches_most_kernels_in_a_fresh_process() -> None:
    # Kernels called only from other kernels are compiled inside their callers and keep no
    # signature of their own; the ones Python calls must all be ready after the warm-up.
    done = subprocess.run(
        [sys.executable, "-c", _COUNT_COMPILED], capture_output=True, text=True, check=True
    )
    ready, total = map(int, done.stdout.split())
    assert total >= 60 and ready >= 0.65 * total
