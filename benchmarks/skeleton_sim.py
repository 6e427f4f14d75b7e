"""How well the skeleton pipeline sees garments in the PyBullet simulation's camera.

The workflow runs on rendered cloth, not on the synthetic generator's images, so this measures
what the main job depends on: for garments laid by the simulation (classes, colours, patterns,
yaws as ``foldtree run`` lays them), the fraction whose skeleton has a node within 10% of the
garment size of every ground-truth part (read from the cloth's own vertices), beside the
fraction whose canonical node of each part is that close (indices right, not only coverage).

Usage: ``.venv/bin/python benchmarks/skeleton_sim.py [--n 8]``
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
here = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]

import numpy as np  # noqa: E402

from baxter.sim_backend import PyBulletBackend  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from skeleton.pipeline import extract_skeleton  # noqa: E402

PATTERNS = ("plain", "stripes", "dots", "print")
COLOURS = ((235, 235, 230), (50, 80, 170), (190, 40, 45), (60, 140, 70), (120, 60, 150))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8, help="garments per class")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    backend = PyBulletBackend()
    t0 = time.perf_counter()
    try:
        for cls in GarmentClass:
            covered = indexed = failed = 0
            for i in range(args.n):
                rng = np.random.default_rng(args.seed * 1000 + i)
                r, g, b = (c / 255 for c in COLOURS[i % len(COLOURS)])
                backend.reset_garment(
                    cls.value,
                    rng,
                    yaw_rad=math.radians(float(rng.uniform(-15, 15))),
                    rgba=(r, g, b, 1.0),
                    pattern=PATTERNS[i % len(PATTERNS)],
                )
                image = backend.capture_image()
                truth = backend.ground_truth_parts_px()
                try:
                    sk = extract_skeleton(image, garment_class=cls)
                except FoldtreeError:
                    failed += 1
                    continue
                tol = 0.1 * math.sqrt(sk.mask_area_px)
                xy = np.array([n.xy for n in sk.nodes])
                covered += all(
                    np.hypot(*(xy - np.asarray(p)).T).min() <= tol for p in truth.values()
                )
                indexed += all(
                    (node := sk.node_by_part(part)) is not None and math.dist(node.xy, p) <= tol
                    for part, p in truth.items()
                )
            print(
                f"{cls.value:18s} covered {covered}/{args.n}  canonical {indexed}/{args.n}"
                f"  no skeleton {failed}"
            )
    finally:
        backend.close()
    print(f"wall time {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
