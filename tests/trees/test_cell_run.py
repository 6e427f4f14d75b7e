"""``foldtree run --backend ros --cell CELL`` end to end over ROS 2 loopback: the fake Baxter
and a fake camera publishing a rendered garment, a scripted operator, garments confirmed
placed automatically. The run completes a 2-step plan; what reaches the robot keeps the
cell's speed scale and workspace; SIGTERM (the operator's STOP) brakes the arm mid-fold."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from baxter.model import default_model
from tests.trees.cell_rig import (
    LOOPBACK_CELL,
    PLAN_2STEP,
    fake_cell,
    foldtree,
    output,
    parked_q,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow]

MODEL = default_model()


def _run_args(out: Path, *, record: bool = False) -> list[str | Path]:
    return [
        "run",
        "--backend",
        "ros",
        "--cell",
        LOOPBACK_CELL,
        "--class",
        "short_sleeve_top",
        "--plan",
        PLAN_2STEP,
        "--garments",
        "1",
        "--operator",
        "oracle",
        "--out",
        out / "run",
        *([] if record else ["--no-record"]),
    ]


def test_run_on_a_cell_completes_a_2_step_plan_within_its_limits(tmp_path: Path) -> None:
    with fake_cell() as cell:
        proc = foldtree(*_run_args(tmp_path, record=True), out=tmp_path)
        code = proc.wait(timeout=240)
        received = list(cell.robot.received)
        cell_end = cell.robot.joint_positions()
    text = output(tmp_path)
    assert code == 0, text
    result = json.loads((tmp_path / "run" / "run.json").read_text())
    assert result["status"] == "completed"
    report = (tmp_path / "run" / "report.md").read_text()
    assert "| 2/2 | 0 |" in report  # both folds executed, no execution failure
    assert (tmp_path / "run" / "episodes" / "episode_0000.mcap").stat().st_size > 0
    decisions = [json.loads(line) for line in (tmp_path / "run" / "decisions.jsonl").open()][1:]
    assert decisions[0]["kind"] == "garment_placed"  # the camera captured after the placement
    # each fold, then the arm's move back to its park pose (out of the camera's view)
    assert len(received) == 4
    folds, returns = received[0::2], received[1::2]
    park = parked_q()
    for rec in returns:
        names = rec.trajectory.joint_names
        np.testing.assert_allclose(
            np.asarray(rec.trajectory.positions)[-1], [park[n] for n in names], atol=1e-9
        )
    q_end = cell_end
    assert max(abs(q_end[n] - park[n]) for n in park) < 0.02
    box = cell.cell.robot.workspace
    scale = cell.cell.robot.speed_scale
    for rec in folds:
        traj = rec.trajectory
        arm = MODEL.arm(rec.arm)  # type: ignore[arg-type]
        v = np.abs(np.asarray(traj.velocities))
        assert np.all(v <= scale * arm.v_max + 1e-6), "a joint exceeds the cell's speed scale"
        a = np.abs(np.asarray(traj.accelerations))
        assert np.all(a <= scale**2 * arm.a_max + 1e-6)
        p = arm.fk_positions(np.asarray(traj.positions))
        first_in = int(
            np.argmax(
                np.all(
                    (p >= [box.x_m[0], box.y_m[0], box.z_m[0]])
                    & (p <= [box.x_m[1], box.y_m[1], box.z_m[1]]),
                    axis=1,
                )
            )
        )
        tail = p[first_in:]
        assert np.all(tail[:, 0] >= box.x_m[0]) and np.all(tail[:, 0] <= box.x_m[1])
        assert np.all(tail[:, 1] >= box.y_m[0]) and np.all(tail[:, 1] <= box.y_m[1])
        assert np.all(tail[:, 2] >= box.z_m[0]) and np.all(tail[:, 2] <= box.z_m[1])


def test_stop_mid_fold_brakes_the_arm_within_a_control_period(tmp_path: Path) -> None:
    with fake_cell() as cell:
        proc = foldtree(*_run_args(tmp_path), out=tmp_path)
        deadline = time.monotonic() + 180
        while not cell.robot.received and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
        assert cell.robot.received, output(tmp_path)
        fold = cell.robot.received[0]
        while time.monotonic() < fold.received_s + 1.0:  # one second into the fold
            time.sleep(0.005)
        sent_s = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        while len(cell.robot.received) < 2 and time.monotonic() < sent_s + 10:
            time.sleep(0.002)
        code = proc.wait(timeout=60)
        received = list(cell.robot.received)
    assert code == 130, output(tmp_path)
    assert len(received) == 2, "exactly one brake trajectory replaced the fold"
    brake = received[1]
    latency_s = brake.received_s - sent_s
    # one control period of the backend (20 ms) plus the tree's tick and the signal's
    # delivery; generous for a loaded test machine
    print(f"STOP->brake latency {latency_s * 1000:.1f} ms")
    assert latency_s < 0.25, f"the brake reached the robot {latency_s * 1000:.0f} ms after STOP"
    traj = brake.trajectory
    assert traj.duration_s < 2.0
    np.testing.assert_allclose(np.asarray(traj.velocities)[-1], 0.0, atol=1e-6)
    # the brake starts on the fold's path, where the arm was when STOP came (the backend
    # times the fold from its sending, the robot from its arrival: a few samples apart)
    path = np.asarray(fold.trajectory.positions)
    gaps = np.max(np.abs(path - np.asarray(traj.positions)[0]), axis=1)
    k = int(np.argmin(gaps))
    assert gaps[k] < 0.01
    t_arrival = brake.received_s - fold.received_s
    assert abs(float(fold.trajectory.times_s[k]) - t_arrival) < 0.25
