"""``foldtree skeleton``: skeletons of garment photos as JSON lines and overlay images.

Output contract (other tools parse it): with ``--json``, one JSON object per image on its own
line, in the order given::

    {"path": "<as given>", "image": {"width": W, "height": H},
     "nodes": [{"id": 0, "xy": [x, y], "degree": d, "kind": ..., "part": ...}, ...],
     "edges": [[0, 1], ...], "mask_area_px": N, "garment_class": "...",
     "frame": {"origin_xy": [x, y], "angle_rad": a, "size_px": s}}

``xy`` are floats [px], x right, y down; ids are the canonical indices ``0..n-1``. Without
``--json`` a short human-readable summary per image is printed. Bad input (missing file, not an
image, no garment) prints ``foldtree skeleton: error: <path>: <problem>`` on stderr; the other
images are still processed and the exit code is 2.

``--overlay OUT``: with one image, OUT is the PNG to write; with several images OUT must be an
existing directory and each overlay is written there as ``<image stem>.overlay.png``.

Only the standard library is imported at module level, so ``foldtree --help`` stays instant.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_OK = 0
EXIT_BAD_INPUT = 2


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "skeleton",
        help="skeleton graphs of garment photos (JSON lines, overlays)",
        description="Extract the canonically indexed skeleton of the garment in each image.",
    )
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files (PNG, JPEG, ...)")
    p.add_argument("--json", action="store_true", help="one JSON object per image per line")
    p.add_argument(
        "--overlay",
        metavar="OUT",
        help="write an overlay PNG (one image) or overlays into the directory OUT (several)",
    )
    p.add_argument(
        "--class",
        dest="garment_class",
        metavar="CLASS",
        help="garment class (short_sleeve_top, long_sleeve_top, trousers, shorts, skirt); "
        "inferred when omitted",
    )
    p.add_argument(
        "--along-spacing",
        type=float,
        default=None,
        metavar="FRAC",
        help="add 'along' nodes this fraction of the garment size apart on long edges",
    )
    p.set_defaults(handler=run)


def _overlay_path(out: str, image: str, n_images: int) -> Path:
    from skeleton.errors import InputError

    target = Path(out)
    if n_images == 1 and not target.is_dir():
        return target
    if not target.is_dir():
        raise InputError(f"--overlay {out}: with several images OUT must be an existing directory")
    return target / f"{Path(image).stem}.overlay.png"


def run(args: argparse.Namespace) -> int:
    import numpy as np  # noqa: F401  (heavy imports only when the command runs)

    from skeleton.errors import FoldtreeError, InputError
    from skeleton.garment_classes import parse_garment_class
    from skeleton.overlay import draw_overlay, write_png
    from skeleton.pipeline import SkeletonOptions, extract_skeleton, load_image

    cls = parse_garment_class(args.garment_class) if args.garment_class else None
    # The outline model's residual is no field of the output: its fit is left out.
    options = SkeletonOptions(along_spacing_frac=args.along_spacing)
    if args.overlay and len(args.images) > 1 and not Path(args.overlay).is_dir():
        raise InputError(
            f"--overlay {args.overlay}: with several images OUT must be an existing directory"
        )
    code = EXIT_OK
    for path in args.images:
        try:
            image = load_image(path)
            sk = extract_skeleton(image, garment_class=cls, options=options)
        except FoldtreeError as exc:
            msg = str(exc)
            if not msg.startswith(str(path)):
                msg = f"{path}: {msg}"
            print(f"foldtree skeleton: error: {msg}", file=sys.stderr)
            code = EXIT_BAD_INPUT
            continue
        doc = sk.to_json_dict(include_paths=False)
        record = {
            "path": path,
            "image": doc["image"],
            "nodes": doc["nodes"],
            "edges": doc["edges"],
            "mask_area_px": doc["mask_area_px"],
            "garment_class": doc["garment_class"],
            "frame": doc["frame"],
        }
        if args.json:
            sys.stdout.write(json.dumps(record, separators=(",", ":")) + "\n")
        else:
            parts = ", ".join(f"{n.id}={n.part}" for n in sk.nodes if n.part)
            print(
                f"{path}: {sk.garment_class.value if sk.garment_class else '?'}, "
                f"{len(sk.nodes)} nodes, {len(sk.edges)} edges ({parts})"
            )
        if args.overlay:
            out = _overlay_path(args.overlay, path, len(args.images))
            write_png(out, draw_overlay(image, sk, show_parts=True))
    sys.stdout.flush()
    return code
