"""Relay mode end to end: headset-sim --TCP--> ``foldtree bridge`` --ROS 2--> ``foldtree run
--headset-relay``. Three processes, real sockets on loopback and real DDS (LOCALHOST only)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from plans.operators.replay import read_decisions

REPO = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.ros
@pytest.mark.slow
def test_foldtree_run_reaches_a_relayed_headset_over_ros2(tmp_path: Path) -> None:
    plan = REPO / "plans" / "short_sleeve_top_2step.json"
    port = _free_port()
    env = dict(os.environ)
    # A domain of its own: the three processes use the fixed /foldtree names, so they must not
    # meet this process's nodes nor another engineer's run. Shifting the caller's id (as this
    # test once did) lands on someone else's ROS_DOMAIN_ID; 200..229 is used by nobody here.
    env["ROS_DOMAIN_ID"] = str(200 + os.getpid() % 30)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    cli = [sys.executable, "-m", "trees.cli"]
    out = tmp_path / "run"
    procs: list[subprocess.Popen[str]] = []

    def start(*args: str) -> subprocess.Popen[str]:
        proc = subprocess.Popen(
            [*cli, *args],
            cwd=REPO,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(proc)
        return proc

    try:
        start("bridge", "--port", str(port))
        run = start(
            "run",
            "--class",
            "short_sleeve_top",
            "--plan",
            str(plan),
            "--headset-relay",
            "--backend",
            "dry-run",
            "--garments",
            "1",
            "--out",
            str(out),
        )
        start(
            "headset-sim",
            "--port",
            str(port),
            "--operator",
            "oracle",
            "--plan",
            str(plan),
            "--no-camera",
            "--give-up-after",
            "60",
        )
        stdout, stderr = run.communicate(timeout=120)
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in procs:
            try:
                proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
    assert run.returncode == 0, stderr
    assert "all garments folded" in stdout + stderr
    recorded = [d.to_json_dict() for d in read_decisions(out / "decisions.jsonl")]
    seqs = [d["seq"] for d in recorded]
    assert len(seqs) >= 5 and seqs == sorted(set(seqs))  # each decision exactly once, in order
    kinds = [d["kind"] for d in recorded]
    assert kinds[0] in ("accept_representation", "reject_representation")
    report = (out / "report.csv").read_text()
    assert "short" in report
