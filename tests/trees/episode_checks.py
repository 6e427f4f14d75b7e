"""Shared checks of recorded episodes: read with the ``mcap_ros2`` decoder, as Foxglove does;
and the deadline-bound wait the recorder tests share."""

from __future__ import annotations

import json
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from baxter.joint_trajectory import JointTrajectory
from trees.episodes.reader import Decoded, decoded_messages
from trees.episodes.topics import ALL_TOPICS, ros_type

#: How long a recorder test waits for a state before it fails [s].
DEADLINE_S = 60.0


def wait_until(condition: Callable[[], bool], what: str) -> None:
    """Poll ``condition`` until it holds; fail naming ``what`` after :data:`DEADLINE_S`."""
    deadline = time.monotonic() + DEADLINE_S
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {DEADLINE_S:.0f} s: {what}")
        time.sleep(0.005)


def by_topic(path: Path) -> dict[str, list[Decoded]]:
    out: dict[str, list[Decoded]] = defaultdict(list)
    for d in decoded_messages(path):
        out[d.topic].append(d)
    return out


def stamp_s(msg: Any) -> float:
    return float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)


def check_types(messages: dict[str, list[Decoded]]) -> None:
    """Every recorded topic has the type the topic table gives it."""
    types = {t.name: ros_type(t.type) for t in ALL_TOPICS}
    for topic, items in messages.items():
        assert {d.type for d in items} == {types[topic]}, topic


def trajectories(messages: dict[str, list[Decoded]]) -> list[tuple[float, JointTrajectory]]:
    """(start [s], trajectory) of every recorded ``/joint_trajectory``."""
    out = []
    for d in messages["/joint_trajectory"]:
        m = d.message
        t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in m.points])
        out.append(
            (
                stamp_s(m),
                JointTrajectory(
                    joint_names=tuple(m.joint_names),
                    times_s=t,
                    positions=np.array([list(p.positions) for p in m.points]),
                    velocities=np.array([list(p.velocities) for p in m.points]),
                    accelerations=np.array([list(p.accelerations) for p in m.points]),
                ),
            )
        )
    return out


def max_deviation_from_trajectories(messages: dict[str, list[Decoded]]) -> tuple[int, float]:
    """How many joint states fall inside a recorded trajectory (strictly after its start, up
    to its end), and the largest |joint state - trajectory state at that time| [rad] of the
    moving arm's joints over them."""
    trajs = trajectories(messages)
    checked, worst = 0, 0.0
    for d in messages["/joint_states"]:
        m = d.message
        t = stamp_s(m)
        for start, traj in trajs:
            if start < t <= start + traj.duration_s:
                q_expected, _, _ = traj.state_at(t - start)
                names = list(m.name)
                q = np.array([m.position[names.index(n)] for n in traj.joint_names])
                worst = max(worst, float(np.max(np.abs(q - q_expected))))
                checked += 1
    return checked, worst


def json_docs(messages: dict[str, list[Decoded]], topic: str) -> list[dict[str, Any]]:
    return [json.loads(d.message.data) for d in messages[topic]]
