"""The command line's output on a fixed corpus, to check that a speed change kept it.

``foldtree skeleton --json`` (class inferred) over the 60 generated 640x480 PNG files that
``benchmarks/skeleton.py`` times (the same generator and seed) and over the real photos, written
to one file; with ``--compare`` the new output is checked byte for byte against an earlier one
and the first differing line is printed.

Run it with the code to compare on ``sys.path`` first, e.g. from outside the checkout::

    cd /tmp && PYTHONPATH=/path/to/main-checkout .venv/bin/python benchmarks/cli_outputs.py \
        --out main.jsonl
    cd /tmp && PYTHONPATH=/path/to/branch .venv/bin/python benchmarks/cli_outputs.py \
        --out branch.jsonl --compare main.jsonl

Exit code 0 when identical (or nothing to compare), 1 when not.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import tempfile
from pathlib import Path

# benchmarks/skeleton.py is named like the package: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import cv2  # noqa: E402
import numpy as np  # noqa: E402

PHOTOS = Path("/work/shared/data/real_garments")


def generated_files(folder: Path, n: int) -> list[str]:
    """Write the benchmark's ``n`` generated garments as PNG files into ``folder``."""
    from skeleton.garment_classes import GarmentClass
    from skeleton.synthetic import generate_garment

    classes = list(GarmentClass)
    rng = np.random.default_rng(0)
    paths = []
    for i in range(n):
        gm = generate_garment(classes[i % len(classes)], rng)
        paths.append(str(folder / f"garment_{i:03d}.png"))
        cv2.imwrite(paths[-1], cv2.cvtColor(gm.image_rgb, cv2.COLOR_RGB2BGR))
    return paths


def photo_files(root: Path) -> list[str]:
    """Every photo under ``root`` (JPEG or PNG), sorted."""
    exts = {".jpg", ".jpeg", ".png"}
    return sorted(str(p) for p in root.rglob("*") if p.suffix.lower() in exts)


def cli_output(files: list[str]) -> str:
    """What ``foldtree skeleton --json FILES`` writes on stdout."""
    from trees.cli import main as foldtree

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        foldtree(["skeleton", "--json", *files])
    return buf.getvalue()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="file to write the output to")
    parser.add_argument("--compare", help="an earlier output to compare with")
    parser.add_argument("--n", type=int, default=60, help="generated PNG files")
    parser.add_argument("--photos", default=str(PHOTOS), help="folder of real photos")
    args = parser.parse_args()
    import skeleton

    print(f"code from {Path(skeleton.__file__).parent.parent}", file=sys.stderr)
    with tempfile.TemporaryDirectory() as tmp:
        gen = generated_files(Path(tmp), args.n)
        text = cli_output(gen).replace(tmp, "GEN")
    photos = photo_files(Path(args.photos))
    text += cli_output(photos)
    Path(args.out).write_text(text)
    lines = text.splitlines()
    print(f"{len(lines)} records ({len(gen)} generated, {len(photos)} photos)", file=sys.stderr)
    if not args.compare:
        return 0
    old = Path(args.compare).read_text().splitlines()
    for i, (a, b) in enumerate(zip(old, lines, strict=False)):
        if a != b:
            print(f"DIFFERENT at record {i}:\n  old {a[:300]}\n  new {b[:300]}", file=sys.stderr)
            return 1
    if len(old) != len(lines):
        print(f"DIFFERENT: {len(old)} records before, {len(lines)} now", file=sys.stderr)
        return 1
    print("IDENTICAL", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
