"""``foldtree cell check CELL`` and ``foldtree calibrate --cell CELL``: a real folding cell
from the command line (the cell file: :mod:`baxter.cell`; ``docs/real_robot.md``).

Only the standard library is imported at module level (``foldtree --help`` stays instant).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from trees.exit_codes import EXIT_FAILURE


def register(subparsers: Any) -> None:
    """Add ``cell check`` and ``calibrate`` to the ``foldtree`` dispatcher."""
    cell = subparsers.add_parser("cell", help="check a real folding cell (its cell file)")
    cell_sub = cell.add_subparsers(dest="cell_command", metavar="SUBCOMMAND", required=True)
    check = cell_sub.add_parser(
        "check",
        help="connect to what a cell file names and report what answers",
        description="Listen to the robot's joint states, the controllers' topics and the camera "
        "the cell file names; report each with a verdict (PASS/FAIL). Nothing moves. Exit 1 "
        "when a check fails, 2 for a bad cell file.",
    )
    check.add_argument("cell", type=Path, metavar="CELL", help="the cell file (TOML)")
    check.add_argument(
        "--listen", type=float, default=2.0, metavar="S", help="seconds to listen (default 2)"
    )
    check.set_defaults(handler=_check)
    cal = subparsers.add_parser(
        "calibrate",
        help="calibrate a cell's camera to the table from a printed board",
        description="Find the board of the cell file's [board] lying at its place on the table "
        "(ChArUco or chessboard), compute the camera-to-table transform (and with "
        "--intrinsics the camera's intrinsics and distortion from several views), write them "
        "into the cell file atomically and report the reprojection error in px and in mm on "
        "the table.",
    )
    cal.add_argument("--cell", type=Path, required=True, help="the cell file (TOML)")
    cal.add_argument(
        "--image",
        type=Path,
        default=None,
        help="an image of the board at its place (default: capture one from the cell's camera)",
    )
    cal.add_argument(
        "--intrinsics",
        nargs="*",
        type=Path,
        default=None,
        metavar="IMAGE",
        help="also estimate intrinsics and distortion, from the pose image and these views of "
        "the board (at least 3 in all, tilted and turned differently)",
    )
    cal.add_argument(
        "--dry-run", action="store_true", help="report the result without writing the cell file"
    )
    cal.set_defaults(handler=_calibrate)


def _check(args: argparse.Namespace) -> int:
    from baxter.cell import load_cell
    from baxter.cell_check import all_passed, check_cell
    from skeleton.errors import InputError

    if not 0 < args.listen <= 60:
        raise InputError(f"--listen must be in (0, 60] s, got {args.listen}")
    cell = load_cell(args.cell)
    results = check_cell(cell, listen_s=args.listen)
    for result in results:
        sys.stdout.write(result.line() + "\n")
    ok = all_passed(results)
    failed = sum(not r.passed for r in results)
    sys.stdout.write(f"cell {cell.name!r}: " + ("ready\n" if ok else f"{failed} check(s) failed\n"))
    return 0 if ok else EXIT_FAILURE


def _read_image(path: Path) -> Any:
    import cv2
    import numpy as np

    from skeleton.errors import InputError

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise InputError(f"cannot read the image {path} (a PNG or JPEG file)")
    return np.ascontiguousarray(bgr[:, :, ::-1])


def _calibrate(args: argparse.Namespace) -> int:
    from baxter.calibration import calibrate
    from baxter.camera_source import open_camera_source
    from baxter.cell import load_cell, write_cell

    cell = load_cell(args.cell)
    if args.image is not None:
        image = _read_image(args.image)
    else:
        source = open_camera_source(cell, undistort=False)
        try:
            image = source.capture()
        finally:
            source.close()
    others = [_read_image(p) for p in (args.intrinsics or [])]
    result = calibrate(cell, image, intrinsics_images=others, estimate=args.intrinsics is not None)
    sys.stdout.write(result.summary() + "\n")
    if not args.dry_run:
        write_cell(result.cell, args.cell, note=f"calibrated: {result.summary()}")
        sys.stdout.write(f"wrote {args.cell}\n")
    return 0
