"""``foldtree dataset export``: the episodes of runs as a LeRobot v3 dataset.

Layout (LeRobot's ``v3.0``: episodes concatenated into files, located by metadata)::

    DS/meta/info.json                                   schema, fps, path templates, totals
    DS/meta/stats.json                                  min/max/mean/std/count per feature
    DS/meta/tasks.parquet                               task_index, indexed by the task text
    DS/meta/episodes/chunk-000/file-000.parquet         one row per episode
    DS/data/chunk-000/file-000.parquet                  one row per frame
    DS/videos/observation.images.overhead/chunk-000/file-000.mp4

Frames: one per recorded camera image of the episode, in order (the before capture, the
frames taken at the camera rate during the folds, the after capture), so ``fps`` is the
recording's camera rate and ``timestamp`` is ``frame_index / fps``; ``observation.clock_s`` is
each frame's time on the run's clock. ``observation.state`` is the 14 arm joints [rad] (left
s0..w2, right s0..w2) and the 2 grippers' closure (0 open, 1 closed) at the frame;
``action`` the same 16 values commanded one frame period later: the planned trajectory's
joint targets where a trajectory runs, the state otherwise, and the grippers' commanded
closure. Per episode (``meta/episodes``): the garment class, item, plan, and for every
executed step its pick and place [px] and on the table [m], the lift height, and whether the
operator accepted the proposal unchanged or corrected it.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from baxter.backend import ARM_JOINT_ORDER
from baxter.link_frames import default_link_frames
from skeleton.errors import InputError
from trees.episodes.dataset_files import (
    VIDEO_KEY,
    EpisodeRows,
    write_dataset,
)
from trees.episodes.reader import Episode, episode_files, load_episode

STATE_NAMES: tuple[str, ...] = (*ARM_JOINT_ORDER, "left_gripper", "right_gripper")


@dataclass
class ExportResult:
    out_dir: Path
    episodes: int
    frames: int
    skipped: list[str]


def _closure(ep: Episode) -> np.ndarray:
    """(N, 2) gripper closure (left, right) from the finger joints of the joint states."""
    frames = default_link_frames()
    out = np.zeros((len(ep.joint_times_s), 2))
    for col, prefix in enumerate(("l", "r")):
        name = f"{prefix}_gripper_l_finger_joint"
        if name not in ep.joint_names:
            continue
        joint = next(j for j in frames.moving if j.name == name)
        pos = ep.joint_positions[:, ep.joint_names.index(name)]
        span = joint.upper - joint.lower
        out[:, col] = np.clip((joint.upper - pos) / span, 0.0, 1.0) if span else 0.0
    return out


def _states(ep: Episode) -> np.ndarray:
    """(N, 16) arm joints and gripper closures of every joint state."""
    cols = [ep.joint_names.index(n) for n in ARM_JOINT_ORDER]
    return np.concatenate([ep.joint_positions[:, cols], _closure(ep)], axis=1)


def _at(times: np.ndarray, t: float) -> int:
    """The last sample at or before ``t`` (the first when ``t`` precedes them all)."""
    return max(0, int(np.searchsorted(times, t + 1e-9, side="right")) - 1)


def _commanded(ep: Episode, states: np.ndarray, t: float) -> np.ndarray:
    """The 16 commanded values at ``t``: trajectory targets where one runs (see module)."""
    target = states[_at(ep.joint_times_s, t)].copy()
    for traj in ep.trajectories:
        local = t - traj.start_s
        if not 0.0 <= local <= float(traj.times_s[-1]):
            continue
        for k, name in enumerate(traj.joint_names):
            if name in ARM_JOINT_ORDER:
                target[ARM_JOINT_ORDER.index(name)] = np.interp(
                    local, traj.times_s, traj.positions[:, k]
                )
    return target


def _frames(ep: Episode, size_wh: tuple[int, int]) -> np.ndarray:
    """(F, H, W, 3) uint8 RGB: every camera frame, decoded and resized to ``size_wh``."""
    out = []
    for data in ep.frames_jpeg:
        bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        if bgr is None:
            raise InputError(f"{ep.path}: a camera frame is not a decodable JPEG")
        if (bgr.shape[1], bgr.shape[0]) != size_wh:
            bgr = cv2.resize(bgr, size_wh, interpolation=cv2.INTER_AREA)
        out.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    return np.stack(out)


def _frame_size(episodes: Sequence[Episode]) -> tuple[int, int]:
    """The smallest frame (the stream frames' size) over all episodes, (W, H), even."""
    sizes = []
    for ep in episodes:
        for data in ep.frames_jpeg[:: max(1, len(ep.frames_jpeg) // 4)]:
            img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_REDUCED_COLOR_2)
            if img is not None:
                sizes.append((img.shape[1] * 2, img.shape[0] * 2))
    if not sizes:
        raise InputError("the episodes hold no camera frames")
    w, h = min(sizes, key=lambda s: s[0] * s[1])
    return (w - w % 2, h - h % 2)


def steps_doc(ep: Episode) -> dict[str, Any]:
    """The per-episode metadata: garment, plan, and every executed step's figures."""
    job = ep.begin.get("job", {})
    outcome = ep.end.get("outcome") or {}
    executed = outcome.get("executed", [])
    accepted = bool(outcome.get("representation_accepted", False))
    return {
        "garment_class": str(job.get("garment_class", "")),
        "item": str(job.get("item", "")),
        "repeat": int(job.get("repeat", 0)),
        "garment_index": int(job.get("index", -1)),
        "plan": str(ep.begin.get("plan", {}).get("name", "")),
        "plan_json": json.dumps(ep.begin.get("plan", {})),
        "representation_accepted": accepted,
        "stopped": bool(ep.end.get("stopped", True)),
        "pick_px": [list(map(float, a["pick"]["xy"])) for a in executed],
        "place_px": [list(map(float, a["place"]["xy"])) for a in executed],
        "pick_table_m": [list(map(float, a["pick"].get("world", []))) for a in executed],
        "place_table_m": [list(map(float, a["place"].get("world", []))) for a in executed],
        "lift_height_m": [float(a["lift_height_m"]) for a in executed],
        "accepted": [a.get("source") == "proposal" for a in executed],
        "corrected": [a.get("source") != "proposal" for a in executed],
        "completed": [bool(a.get("completed")) for a in executed],
    }


def task_text(doc: dict[str, Any]) -> str:
    return f"fold the {doc['garment_class'].replace('_', ' ')} with plan {doc['plan']}"


def _episode_rows(ep: Episode, fps: float, size_wh: tuple[int, int]) -> EpisodeRows:
    states = _states(ep)
    times = np.asarray(ep.frame_times_s)
    state = np.stack([states[_at(ep.joint_times_s, t)] for t in times]).astype(np.float32)
    action = np.stack([_commanded(ep, states, t + 1.0 / fps) for t in times]).astype(np.float32)
    return EpisodeRows(
        meta=steps_doc(ep),
        state=state,
        action=action,
        clock_s=times,
        frames=_frames(ep, size_wh),
    )


def export_lerobot(
    run_dirs: Sequence[Path], out_dir: Path, *, fps: float = 10.0, overwrite: bool = False
) -> ExportResult:
    """Write the finished episodes of ``run_dirs`` to ``out_dir`` (see the module docstring).

    Raises
    ------
    InputError
        A run folder without episodes, no usable episode at all, or ``out_dir`` exists (and
        not ``overwrite``).
    """
    if out_dir.exists() and any(out_dir.iterdir()):
        if not overwrite:
            raise InputError(f"{out_dir} exists and is not empty; give a new --out or --overwrite")
        shutil.rmtree(out_dir)
    episodes: list[Episode] = []
    skipped: list[str] = []
    for run_dir in run_dirs:
        for path in episode_files(run_dir):
            ep = load_episode(path)
            if not ep.frames_jpeg or not len(ep.joint_times_s) or not ep.begin:
                skipped.append(f"{path}: no camera frames or joint states")
                continue
            episodes.append(ep)
    if not episodes:
        raise InputError(
            "no episode with camera frames and joint states in " + ", ".join(map(str, run_dirs))
        )
    size_wh = _frame_size(episodes)
    rows = [_episode_rows(ep, fps, size_wh) for ep in episodes]
    write_dataset(out_dir, rows, fps=fps, state_names=STATE_NAMES, task_of=lambda m: task_text(m))
    return ExportResult(out_dir, len(rows), sum(len(r.state) for r in rows), skipped)


__all__ = ["STATE_NAMES", "VIDEO_KEY", "ExportResult", "export_lerobot", "steps_doc"]
