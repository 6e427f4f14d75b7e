"""Median ms per image of the skeleton pipeline (image -> indexed graph) vs the plain reference.

The reference, run in the same process on the same images: Otsu threshold of the grey image
(a simple mask), full-resolution scikit-image Lee thinning, and a straightforward networkx
graph of the skeleton pixels (every pixel a node, 8-neighbour edges) reduced to its endpoints
and junctions. Single-threaded: ``OMP_NUM_THREADS=1`` and ``cv2.setNumThreads(1)``.

Run: ``.venv/bin/python benchmarks/skeleton.py [--n 20]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
# This script is named like the package: keep its folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import cv2  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
from skimage.morphology import skeletonize  # noqa: E402

from skeleton.garment_classes import GarmentClass  # noqa: E402
from skeleton.pipeline import extract_skeleton  # noqa: E402
from skeleton.synthetic import generate_garment  # noqa: E402


def reference(image_rgb: np.ndarray) -> nx.Graph:
    grey = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2GRAY)
    _t, mask = cv2.threshold(grey, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    if mask.mean() > 0.5:
        mask = 1 - mask
    sk = skeletonize(mask > 0, method="lee") > 0
    ys, xs = np.nonzero(sk)
    pix = set(zip(ys.tolist(), xs.tolist(), strict=True))
    g = nx.Graph()
    for y, x in pix:
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if (dy or dx) and (y + dy, x + dx) in pix:
                    g.add_edge((y, x), (y + dy, x + dx))
    keep = {v for v in g if g.degree(v) != 2}
    return nx.Graph((a, b) for a in keep for b in g[a] if b in keep) if keep else g


def median_ms(fn, images) -> float:  # type: ignore[no-untyped-def]
    times = []
    for img in images:
        t0 = time.perf_counter()
        fn(img)
        times.append((time.perf_counter() - t0) * 1000)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=20, help="images per resolution")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    classes = list(GarmentClass)
    print(f"{'resolution':>11} {'pipeline ms':>12} {'reference ms':>13} {'speed-up':>9}")
    for size in [(640, 480), (1280, 720)]:
        rng = np.random.default_rng(0)
        images = [
            generate_garment(classes[i % len(classes)], rng, image_size=size).image_rgb
            for i in range(args.n)
        ]
        for img in images[:3]:  # warm-up (imports, caches)
            extract_skeleton(img)
        ours = median_ms(lambda im: extract_skeleton(im), images)
        ref = median_ms(reference, images)
        print(f"{size[0]:>5}x{size[1]:<5} {ours:12.2f} {ref:13.1f} {ref / ours:8.1f}x")


if __name__ == "__main__":
    main()
