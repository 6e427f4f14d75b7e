"""Garment segmentation: speed and accuracy of ``skeleton.segmentation`` vs simple baselines.

Speed: median ms per image at 640x480 and 1280x720 (generated garments), single-threaded
(``OMP_NUM_THREADS=1``, ``cv2.setNumThreads(1)``), for

- ours, full-resolution mask (:func:`segment_garment`) and working-resolution mask at 128 px
  (:func:`segment_garment_lowres`, what the skeleton pipeline uses);
- baseline "otsu": full-resolution Otsu threshold of the grey image (flipped when more than
  half is foreground), 5x5 opening and closing, holes filled, largest component kept;
- baseline "kmeans": full-resolution k-means (k=2, OpenCV, 3 iterations) in RGB, the cluster
  covering less of the image border is the garment, same clean-up.

Accuracy: IoU against the generator's ground truth over seeds x backgrounds x patterns, and
the share of the real photos in ``../shared/data/real_garments`` whose mask passes
:func:`skeleton.segmentation.assess_mask` (one component, 3-90% of the image, touching at most
two sides heavily, solidity >= 0.45), for ours and the Otsu baseline. A contact sheet of our
masks on the photos goes to ``benchmarks/out/segmentation_photos.png``.

Run: ``.venv/bin/python benchmarks/segmentation.py [--n 30]``
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from skeleton.errors import SegmentationError  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from skeleton.segmentation import (  # noqa: E402
    assess_mask,
    segment_garment,
    segment_garment_lowres,
)
from skeleton.synthetic import BACKGROUNDS, PATTERNS, generate_garment  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PHOTOS = REPO.parent / "shared" / "data" / "real_garments"
OUT = REPO / "benchmarks" / "out"


def _cleanup(fg: np.ndarray) -> np.ndarray:
    k = np.ones((5, 5), np.uint8)
    m = cv2.morphologyEx(fg.astype(np.uint8), cv2.MORPH_OPEN, k)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, k)
    h, w = m.shape
    flood = m.copy()
    cv2.floodFill(flood, np.zeros((h + 2, w + 2), np.uint8), (0, 0), 2)
    m = (flood != 2).astype(np.uint8) if m[0, 0] == 0 else m
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1:
        return np.zeros((h, w), bool)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def baseline_otsu(image_rgb: np.ndarray) -> np.ndarray:
    grey = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2GRAY)
    _t, fg = cv2.threshold(grey, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    if fg.mean() > 0.5:
        fg = 1 - fg
    return _cleanup(fg)


def baseline_kmeans(image_rgb: np.ndarray) -> np.ndarray:
    h, w = image_rgb.shape[:2]
    x = image_rgb.reshape(-1, 3).astype(np.float32)
    crit = (cv2.TERM_CRITERIA_MAX_ITER, 3, 0.0)
    cv2.setRNGSeed(0)
    _c, labels, _centres = cv2.kmeans(x, 2, None, crit, 1, cv2.KMEANS_PP_CENTERS)
    lab = labels.reshape(h, w)
    border = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
    garment = 0 if (border == 0).mean() < 0.5 else 1
    return _cleanup(lab == garment)


def ours_full(image_rgb: np.ndarray) -> np.ndarray:
    return segment_garment(image_rgb)


def ours_lowres(image_rgb: np.ndarray) -> np.ndarray:
    return segment_garment_lowres(image_rgb, max_side_px=128)[0]


def _safe(fn: Callable[[np.ndarray], np.ndarray], img: np.ndarray) -> np.ndarray:
    try:
        return fn(img)
    except SegmentationError:
        return np.zeros(img.shape[:2], bool)


def median_ms(
    fns: dict[str, Callable[[np.ndarray], np.ndarray]], images: list[np.ndarray], repeats: int = 3
) -> dict[str, float]:
    """Median over images of the best of ``repeats`` runs, methods interleaved per image so
    that load from other processes hits all of them alike."""
    best: dict[str, list[float]] = {k: [] for k in fns}
    for img in images:
        for k, fn in fns.items():
            ts = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                _safe(fn, img)
                ts.append((time.perf_counter() - t0) * 1000)
            best[k].append(min(ts))
    return {k: statistics.median(v) for k, v in best.items()}


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def photo_rates(fns: dict[str, Callable[[np.ndarray], np.ndarray]]) -> dict[str, float]:
    with open(PHOTOS / "manifest.csv", newline="") as f:
        files = [row["file"] for row in csv.DictReader(f)]
    ok = dict.fromkeys(fns, 0)
    tiles = []
    for name in files:
        img = cv2.cvtColor(cv2.imread(str(PHOTOS / name)), cv2.COLOR_BGR2RGB)
        for key, fn in fns.items():
            m = _safe(fn, img)
            good = m.any() and assess_mask(m).plausible
            ok[key] += good
            if key == "ours":
                tiles.append(_overlay(img, m, good))
    OUT.mkdir(parents=True, exist_ok=True)
    while len(tiles) % 9:
        tiles.append(np.full_like(tiles[0], 255))
    sheet = np.vstack([np.hstack(tiles[i : i + 9]) for i in range(0, len(tiles), 9)])
    cv2.imwrite(str(OUT / "segmentation_photos.png"), sheet)
    return {k: v / len(files) for k, v in ok.items()}


def _overlay(img: np.ndarray, m: np.ndarray, good: bool) -> np.ndarray:
    bgr = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    tint = bgr.copy()
    tint[m] = (0.5 * tint[m] + np.array([0, 120, 0])).astype(np.uint8)
    contours, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(tint, contours, -1, (0, 255, 255) if good else (0, 0, 255), 3)
    h, w = tint.shape[:2]
    s = 200 / max(h, w)
    small = cv2.resize(tint, (round(w * s), round(h * s)))
    tile = np.full((204, 204, 3), 255, np.uint8)
    tile[: small.shape[0], : small.shape[1]] = small
    return tile


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30, help="images per resolution for timing")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    classes = list(GarmentClass)

    print("speed (median ms per image, single thread)")
    for size in ((640, 480), (1280, 720)):
        rng = np.random.default_rng(1)
        images = [
            generate_garment(classes[i % 5], rng, image_size=size).image_rgb for i in range(args.n)
        ]
        for fn in (ours_full, ours_lowres):
            _safe(fn, images[0])  # warm caches
        t = median_ms(
            {
                "ours (full-res mask)": ours_full,
                "ours (128 px mask)": ours_lowres,
                "baseline otsu": baseline_otsu,
            },
            images,
        )
        t.update(median_ms({"baseline kmeans": baseline_kmeans}, images[:3], repeats=1))
        base = t["baseline otsu"]
        print(f"  {size[0]}x{size[1]}:")
        for k, v in t.items():
            print(f"    {k:22s} {v:7.2f} ms   otsu/this = {base / v:5.2f}")

    print("accuracy on generated garments (IoU vs ground truth, 640x480)")
    rng = np.random.default_rng(7)
    ious: dict[str, list[float]] = {"ours": [], "otsu": []}
    per_bg: dict[str, list[float]] = {b: [] for b in BACKGROUNDS}
    per_pat: dict[str, list[float]] = {p: [] for p in PATTERNS}
    for i in range(200):
        bg, pat = BACKGROUNDS[i % 5], PATTERNS[(i // 5) % 4]
        g = generate_garment(classes[(i // 20) % 5], rng, background=bg, pattern=pat)  # type: ignore[arg-type]
        v = iou(_safe(ours_full, g.image_rgb), g.mask)
        ious["ours"].append(v)
        per_bg[bg].append(v)
        per_pat[pat].append(v)
        ious["otsu"].append(iou(_safe(baseline_otsu, g.image_rgb), g.mask))
    for k, v in ious.items():
        a = np.array(v)
        print(
            f"  {k:5s} mean IoU {a.mean():.3f}  median {np.median(a):.3f}  "
            f"IoU>=0.9: {100 * (a >= 0.9).mean():.0f}%  min {a.min():.2f}"
        )
    print("  ours by background: " + ", ".join(f"{k} {np.mean(v):.3f}" for k, v in per_bg.items()))
    print("  ours by pattern:    " + ", ".join(f"{k} {np.mean(v):.3f}" for k, v in per_pat.items()))

    if (PHOTOS / "manifest.csv").is_file():
        rates = photo_rates({"ours": ours_full, "otsu": baseline_otsu})
        print("real photos with one plausible garment mask (assess_mask):")
        for k, v in rates.items():
            print(f"  {k:5s} {100 * v:.1f}%")
        print(f"  contact sheet: {OUT / 'segmentation_photos.png'}")
    else:
        print(f"real photos not found at {PHOTOS}; skipped")


if __name__ == "__main__":
    main()
