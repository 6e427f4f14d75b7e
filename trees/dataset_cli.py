"""``foldtree dataset export`` and ``foldtree dataset info``: datasets from recorded runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    ds = subparsers.add_parser("dataset", help="datasets made from the episodes of runs")
    sub = ds.add_subparsers(dest="dataset_command", metavar="SUBCOMMAND", required=True)
    export = sub.add_parser(
        "export",
        help="write the episodes of runs as a dataset",
        description="Write the finished episodes (RUN_DIR/episodes/*.mcap) of one or more runs "
        "as one LeRobot v3 dataset (parquet data, mp4 video, meta/ documents).",
    )
    export.add_argument("run_dirs", nargs="+", type=Path, metavar="RUN_DIR")
    export.add_argument("--format", choices=("lerobot",), default="lerobot")
    export.add_argument("--out", required=True, type=Path, help="dataset folder")
    export.add_argument(
        "--fps", type=float, default=10.0, help="the runs' camera rate (default 10)"
    )
    export.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    export.set_defaults(handler=_export)
    info = sub.add_parser("info", help="summarise a dataset")
    info.add_argument("dataset", type=Path, metavar="DS")
    info.set_defaults(handler=_info)


def _export(args: argparse.Namespace) -> int:
    from skeleton.errors import InputError
    from trees.episodes.lerobot_export import export_lerobot

    if not args.fps > 0:
        raise InputError(f"--fps must be > 0, got {args.fps}")
    result = export_lerobot(args.run_dirs, args.out, fps=args.fps, overwrite=args.overwrite)
    for line in result.skipped:
        sys.stderr.write(f"skipped {line}\n")
    sys.stdout.write(f"{result.episodes} episode(s), {result.frames} frames: {result.out_dir}\n")
    return 0


def _info(args: argparse.Namespace) -> int:
    from trees.episodes.dataset_info import dataset_summary

    sys.stdout.write(dataset_summary(args.dataset).render() + "\n")
    return 0
