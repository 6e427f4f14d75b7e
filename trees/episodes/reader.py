"""Reading recorded episodes back, with the ``mcap_ros2`` decoder (as Foxglove would).

:func:`decoded_messages` yields every message of a file; :func:`load_episode` gathers what a
dataset needs (joint states, camera frames, trajectories, the episode's begin/end documents).
A ``*.mcap.partial`` (a run killed mid-garment) is read up to its last whole chunk.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from skeleton.errors import InputError
from trees.episodes import topics as T
from trees.episodes.recorder import EPISODES_DIR


@dataclass(frozen=True)
class Decoded:
    """One message: its topic, ROS type (``pkg/msg/Type``), log time [ns] and content."""

    topic: str
    type: str
    log_time_ns: int
    message: Any


def decoded_messages(path: Path) -> Iterator[Decoded]:
    """Every message of ``path`` in file order (raises :class:`InputError` for a file that is
    not an MCAP file; a cut-off file ends where its last whole record does)."""
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, message, ros in reader.iter_decoded_messages(log_time_order=False):
                yield Decoded(channel.topic, schema.name if schema else "", message.log_time, ros)
    except OSError as exc:
        raise InputError(f"cannot read the episode {path}: {exc.strerror}") from None
    except (McapError, EOFError) as exc:
        if not path.name.endswith(".partial"):
            raise InputError(f"{path} is not a readable MCAP file: {exc}") from None


@dataclass
class Trajectory:
    start_s: float
    joint_names: tuple[str, ...]
    times_s: np.ndarray
    positions: np.ndarray


@dataclass
class Episode:
    """What one episode file holds, for datasets and tests (times [s] on the run's clock)."""

    path: Path
    joint_names: tuple[str, ...] = ()
    joint_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    joint_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    frame_times_s: list[float] = field(default_factory=list)
    frames_jpeg: list[bytes] = field(default_factory=list)
    trajectories: list[Trajectory] = field(default_factory=list)
    begin: dict[str, Any] = field(default_factory=dict)
    end: dict[str, Any] = field(default_factory=dict)

    @property
    def garment_index(self) -> int:
        return int(self.begin.get("job", {}).get("index", -1))


def _stamp_s(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def load_episode(path: Path) -> Episode:
    """The joint states, frames, trajectories and begin/end documents of ``path``."""
    ep = Episode(path)
    times: list[float] = []
    rows: list[list[float]] = []
    for d in decoded_messages(path):
        m = d.message
        if d.topic == T.JOINT_STATES.name:
            if not ep.joint_names:
                ep.joint_names = tuple(m.name)
            times.append(_stamp_s(m.header))
            rows.append(list(m.position))
        elif d.topic == T.CAMERA_IMAGE.name:
            ep.frame_times_s.append(_stamp_s(m.header))
            ep.frames_jpeg.append(bytes(m.data))
        elif d.topic == T.TRAJECTORY.name:
            pts = m.points
            ep.trajectories.append(
                Trajectory(
                    start_s=_stamp_s(m.header),
                    joint_names=tuple(m.joint_names),
                    times_s=np.array(
                        [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in pts]
                    ),
                    positions=np.array([list(p.positions) for p in pts]),
                )
            )
        elif d.topic == T.EPISODE.name:
            doc = json.loads(m.data)
            if doc.get("event") == "begin":
                ep.begin = doc
            else:
                ep.end = doc
    ep.joint_times_s = np.array(times)
    ep.joint_positions = np.array(rows) if rows else np.zeros((0, len(ep.joint_names)))
    return ep


def episode_files(run_dir: Path, *, partial: bool = False) -> list[Path]:
    """The finished episode files of a run folder, in garment order (``partial``: the cut-off
    ``*.mcap.partial`` of a killed run too)."""
    folder = run_dir / EPISODES_DIR
    if not folder.is_dir():
        raise InputError(
            f"{run_dir} has no {EPISODES_DIR}/ folder; record a run there with 'foldtree run' "
            "(without --no-record)"
        )
    files = sorted(folder.glob("episode_*.mcap"))
    if partial:
        files += sorted(folder.glob("episode_*.mcap.partial"))
    return files
