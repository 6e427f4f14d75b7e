"""A fake cell on ROS 2 loopback for the tests of a real cell's run: the fake Baxter on the
cell file's topics (speaking its joint names) and a fake camera publishing a rendered garment,
plus ``foldtree`` run as the lab runs it, in a process of its own."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baxter.backend import GarmentLayout
from baxter.cell import Cell, load_cell
from baxter.cell_backend import ros_config_for_cell
from baxter.dry_run_backend import DryRunBackend
from baxter.ros_fake_robot import FakeBaxterRobot, FakeCamera
from baxter.sim_scene import park_q
from skeleton.garment_classes import GarmentClass

REPO = Path(__file__).resolve().parents[2]
LOOPBACK_CELL = REPO / "tests" / "cells" / "loopback.toml"
PLAN_2STEP = REPO / "plans" / "short_sleeve_top_2step.json"


def parked_q() -> dict[str, float]:
    joints = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
    return {
        f"{arm}_{j}": float(v)
        for arm in ("left", "right")
        for j, v in zip(joints, park_q(arm), strict=True)
    }


def garment_image(cell: Cell, *, seed: int = 0) -> np.ndarray:
    """A short-sleeve top as the cell's calibrated camera sees it lying on the table."""
    dry = DryRunBackend(camera=cell.camera_model())
    dry.lay_garment(
        GarmentLayout(
            garment_class=GarmentClass("short_sleeve_top"), seed=seed, colour_rgb=(120, 60, 150)
        )
    )
    return dry.capture_image()


@dataclass
class FakeCell:
    cell: Cell
    robot: FakeBaxterRobot
    camera: FakeCamera


@contextlib.contextmanager
def fake_cell(cell: Cell | None = None, *, camera: bool = True) -> Iterator[FakeCell]:
    """The fake robot (parked, fingers closing on 2 mm of cloth) and camera of ``cell``."""
    cell = cell or load_cell(LOOPBACK_CELL)
    with contextlib.ExitStack() as stack:
        robot = stack.enter_context(
            FakeBaxterRobot(
                config=ros_config_for_cell(cell), q_initial=parked_q(), closed_finger_m=0.002
            )
        )
        cam = stack.enter_context(
            FakeCamera(cell.camera.topic, message=cell.camera.message, rate_hz=15.0)
        )
        if camera:
            cam.show(garment_image(cell))
        yield FakeCell(cell, robot, cam)


def foldtree(*args: str | Path, out: Path) -> subprocess.Popen[str]:
    """``foldtree ARGS`` in a process of its own (this process's ROS domain), its output to
    ``out/stdout.txt`` and ``out/stderr.txt``."""
    out.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen(
        [sys.executable, "-m", "trees.cli", *map(str, args)],
        cwd=REPO,
        env=dict(os.environ),
        stdout=(out / "stdout.txt").open("w"),
        stderr=(out / "stderr.txt").open("w"),
        text=True,
    )


def output(out: Path) -> str:
    return (out / "stdout.txt").read_text() + (out / "stderr.txt").read_text()
