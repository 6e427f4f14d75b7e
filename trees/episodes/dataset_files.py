"""The files of a LeRobot v3 dataset: parquet tables (pyarrow), one mp4 per camera (PyAV),
and the JSON metadata, as LeRobot's ``LeRobotDataset`` reads them (``codebase_version``
``v3.0``).

Why without LeRobot itself: it needs PyTorch, which this project does not install; the layout
follows LeRobot's documented schema (``docs/data.md`` says what is checked how).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import av
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

CODEBASE_VERSION = "v3.0"
VIDEO_KEY = "observation.images.overhead"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
TASKS_PATH = "meta/tasks.parquet"
#: LeRobot's default codec is AV1 (SVT-AV1); H.264 where the FFmpeg of PyAV lacks it.
CODECS = ("libsvtav1", "libx264", "mpeg4")


@dataclass
class EpisodeRows:
    """One episode's frames: ``state``/``action`` (F, 16) float32, ``clock_s`` (F,) [s],
    ``frames`` (F, H, W, 3) uint8, and its metadata document."""

    meta: dict[str, Any]
    state: np.ndarray
    action: np.ndarray
    clock_s: np.ndarray
    frames: np.ndarray


def _codec() -> str:
    available = av.codecs_available
    return next(c for c in CODECS if c in available)


def encode_video(path: Path, frames: Sequence[np.ndarray], *, fps: float) -> str:
    """Write (H, W, 3) uint8 RGB ``frames`` to ``path`` (yuv420p); returns the codec name."""
    path.parent.mkdir(parents=True, exist_ok=True)
    codec = _codec()
    h, w = frames[0].shape[:2]
    # SVT-AV1 prints its configuration on stderr unless told to report errors only
    previous = os.environ.get("SVT_LOG")
    os.environ["SVT_LOG"] = "1"
    try:
        _encode(path, codec, frames, fps=fps, size_wh=(w, h))
    finally:
        if previous is None:
            os.environ.pop("SVT_LOG", None)
        else:
            os.environ["SVT_LOG"] = previous
    return "av1" if codec == "libsvtav1" else ("h264" if codec == "libx264" else codec)


def _encode(
    path: Path, codec: str, frames: Sequence[np.ndarray], *, fps: float, size_wh: tuple[int, int]
) -> None:
    from fractions import Fraction

    w, h = size_wh
    with av.open(str(path), "w") as container:
        stream: Any = container.add_stream(codec, rate=Fraction(fps).limit_denominator(1000))
        stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
        if codec == "libsvtav1":
            stream.options = {"preset": "10"}
        for i, image in enumerate(frames):
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
            frame.pts = i
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def _stats(values: np.ndarray) -> dict[str, list[float] | list[int]]:
    v = np.asarray(values, dtype=float).reshape(len(values), -1)
    return {
        "min": v.min(axis=0).tolist(),
        "max": v.max(axis=0).tolist(),
        "mean": v.mean(axis=0).tolist(),
        "std": v.std(axis=0).tolist(),
        "count": [len(v)],
    }


def _image_stats(frames: np.ndarray) -> dict[str, Any]:
    """Per-channel statistics of (F, H, W, 3) images in [0, 1], shaped (3, 1, 1) as LeRobot
    keeps them (from every 10th frame)."""
    x = frames[::10].astype(np.float64) / 255.0
    per = x.reshape(-1, 3)

    def shaped(a: np.ndarray) -> list[list[list[float]]]:
        return [[[float(c)]] for c in a]

    return {
        "min": shaped(per.min(axis=0)),
        "max": shaped(per.max(axis=0)),
        "mean": shaped(per.mean(axis=0)),
        "std": shaped(per.std(axis=0)),
        "count": [len(frames)],
    }


def _features(
    state_names: Sequence[str], size_wh: tuple[int, int], fps: float, codec: str
) -> dict[str, Any]:
    w, h = size_wh
    vector = {"dtype": "float32", "shape": [len(state_names)], "names": list(state_names)}
    scalar = {"shape": [1], "names": None}
    return {
        VIDEO_KEY: {
            "dtype": "video",
            "shape": [h, w, 3],
            "names": ["height", "width", "channels"],
            "info": {
                "video.height": h,
                "video.width": w,
                "video.codec": codec,
                "video.pix_fmt": "yuv420p",
                "video.is_depth_map": False,
                "video.fps": fps,
                "video.channels": 3,
                "has_audio": False,
            },
        },
        "observation.state": vector,
        "action": dict(vector),
        "observation.clock_s": {"dtype": "float64", **scalar},
        "timestamp": {"dtype": "float32", **scalar},
        "frame_index": {"dtype": "int64", **scalar},
        "episode_index": {"dtype": "int64", **scalar},
        "index": {"dtype": "int64", **scalar},
        "task_index": {"dtype": "int64", **scalar},
    }


def _tasks_table(tasks: Sequence[str]) -> pa.Table:
    """``tasks.parquet``: ``task_index`` indexed by the task text, as pandas writes it (LeRobot
    reads it with ``pandas.read_parquet`` and looks tasks up by the index)."""
    table = pa.table(
        {"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(list(tasks))}
    )
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": "task",
                "field_name": "task",
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.3",
    }
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})


def _episode_row(e: int, ep: EpisodeRows, task: str, start: int, fps: float) -> dict[str, Any]:
    """LeRobot's columns of one episode (its frames are ``start .. start + length``), its
    per-episode statistics, and our metadata."""
    n = len(ep.state)
    row: dict[str, Any] = {
        "episode_index": e,
        "tasks": [task],
        "length": n,
        "data/chunk_index": 0,
        "data/file_index": 0,
        "dataset_from_index": start,
        "dataset_to_index": start + n,
        f"videos/{VIDEO_KEY}/chunk_index": 0,
        f"videos/{VIDEO_KEY}/file_index": 0,
        f"videos/{VIDEO_KEY}/from_timestamp": start / fps,
        f"videos/{VIDEO_KEY}/to_timestamp": (start + n) / fps,
        "meta/episodes/chunk_index": 0,
        "meta/episodes/file_index": 0,
        **ep.meta,
    }
    for key, values in (("observation.state", ep.state), ("action", ep.action)):
        for stat, v in _stats(values).items():
            row[f"stats/{key}/{stat}"] = v
    return row


def _data_table(episodes: Sequence[EpisodeRows], task_index: Sequence[int], fps: float) -> pa.Table:
    """One row per frame of all ``episodes``, in order."""
    k = episodes[0].state.shape[1]
    n = [len(ep.state) for ep in episodes]
    vectors = pa.list_(pa.float32(), k)
    return pa.table(
        {
            "observation.state": pa.array(
                np.concatenate([ep.state for ep in episodes]).tolist(), vectors
            ),
            "action": pa.array(np.concatenate([ep.action for ep in episodes]).tolist(), vectors),
            "observation.clock_s": pa.array(
                np.concatenate([ep.clock_s for ep in episodes]), pa.float64()
            ),
            "timestamp": pa.array(np.concatenate([np.arange(m) / fps for m in n]), pa.float32()),
            "frame_index": pa.array(np.concatenate([np.arange(m) for m in n]), pa.int64()),
            "episode_index": pa.array(np.repeat(np.arange(len(n)), n), pa.int64()),
            "index": pa.array(np.arange(sum(n)), pa.int64()),
            "task_index": pa.array(np.repeat(np.asarray(task_index), n), pa.int64()),
        }
    )


def write_dataset(
    out_dir: Path,
    episodes: Sequence[EpisodeRows],
    *,
    fps: float,
    state_names: Sequence[str],
    task_of: Callable[[dict[str, Any]], str],
) -> None:
    """Write ``episodes`` as one dataset (one data, video and episodes file: well below
    LeRobot's 100/200 MB file sizes for our runs)."""
    tasks: list[str] = []
    for ep in episodes:
        if task_of(ep.meta) not in tasks:
            tasks.append(task_of(ep.meta))
    task_index = [tasks.index(task_of(ep.meta)) for ep in episodes]
    frames = [f for ep in episodes for f in ep.frames]
    size_wh = (frames[0].shape[1], frames[0].shape[0])
    video = out_dir / VIDEO_PATH.format(video_key=VIDEO_KEY, chunk_index=0, file_index=0)
    codec = encode_video(video, frames, fps=fps)
    starts = np.concatenate([[0], np.cumsum([len(ep.state) for ep in episodes])]).tolist()
    rows = [
        _episode_row(e, ep, tasks[task_index[e]], int(starts[e]), fps)
        for e, ep in enumerate(episodes)
    ]
    _write_parquet(
        out_dir / DATA_PATH.format(chunk_index=0, file_index=0),
        _data_table(episodes, task_index, fps),
    )
    _write_parquet(out_dir / EPISODES_PATH, pa.Table.from_pylist(rows))
    _write_parquet(out_dir / TASKS_PATH, _tasks_table(tasks))
    stats = {
        "observation.state": _stats(np.concatenate([ep.state for ep in episodes])),
        "action": _stats(np.concatenate([ep.action for ep in episodes])),
        "observation.clock_s": _stats(np.concatenate([ep.clock_s for ep in episodes])),
        VIDEO_KEY: _image_stats(np.stack(frames)),
    }
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": "baxter",
        "total_episodes": len(episodes),
        "total_frames": int(starts[-1]),
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": int(fps) if float(fps).is_integer() else fps,
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH,
        "features": _features(state_names, size_wh, fps, codec),
    }
    _write_json(out_dir / "meta" / "info.json", info)
    _write_json(out_dir / "meta" / "stats.json", stats)


def _write_parquet(path: Path, table: pa.Table) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    pq.write_table(table, tmp)
    tmp.replace(path)


def _write_json(path: Path, doc: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)
