"""``foldtree dataset info``: what a LeRobot v3 dataset written by the export holds."""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from skeleton.errors import InputError
from trees.episodes.dataset_files import EPISODES_PATH


@dataclass(frozen=True)
class ClassSummary:
    garment_class: str
    episodes: int
    steps: int
    corrected_steps: int
    representations_rejected: int


@dataclass(frozen=True)
class DatasetSummary:
    path: Path
    codebase_version: str
    episodes: int
    frames: int
    fps: float
    classes: tuple[ClassSummary, ...]

    @property
    def duration_s(self) -> float:
        return self.frames / self.fps if self.fps else 0.0

    def render(self) -> str:
        lines = [
            f"{self.path}: LeRobot {self.codebase_version}, {self.episodes} episode(s), "
            f"{self.frames} frames at {self.fps:g} fps ({self.duration_s:.1f} s)",
            "class | episodes | steps | corrected steps | representations rejected",
        ]
        for c in self.classes:
            lines.append(
                f"{c.garment_class} | {c.episodes} | {c.steps} | {c.corrected_steps} | "
                f"{c.representations_rejected}"
            )
        return "\n".join(lines)


def dataset_summary(path: Path) -> DatasetSummary:
    """Read ``meta/info.json`` and the episodes table of the dataset at ``path``."""
    info_path = path / "meta" / "info.json"
    try:
        info: dict[str, Any] = json.loads(info_path.read_text(encoding="utf-8"))
        episodes = pq.read_table(path / EPISODES_PATH).to_pylist()
    except (OSError, ValueError) as exc:
        raise InputError(
            f"{path} is not a dataset written by 'foldtree dataset export' ({exc})"
        ) from None
    per: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0, 0])
    for ep in episodes:
        counts = per[str(ep.get("garment_class", "?"))]
        counts[0] += 1
        counts[1] += len(ep.get("corrected") or [])
        counts[2] += sum(bool(c) for c in ep.get("corrected") or [])
        counts[3] += 0 if ep.get("representation_accepted", True) else 1
    classes = tuple(ClassSummary(k, *v) for k, v in sorted(per.items()))
    return DatasetSummary(
        path=path,
        codebase_version=str(info.get("codebase_version", "?")),
        episodes=int(info.get("total_episodes", len(episodes))),
        frames=int(info.get("total_frames", 0)),
        fps=float(info.get("fps", 0)),
        classes=classes,
    )
