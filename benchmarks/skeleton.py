"""Median ms per image of the skeleton pipeline (image -> indexed graph) vs the plain reference.

The reference, run in the same process on the same images: Otsu threshold of the grey image
(a simple mask), full-resolution scikit-image Lee thinning, and a straightforward networkx
graph of the skeleton pixels (every pixel a node, 8-neighbour edges) reduced to its endpoints
and junctions. Single-threaded: ``OMP_NUM_THREADS=1`` and ``cv2.setNumThreads(1)``. Times
are CPU time of this process (``time.process_time``), which the other processes on a shared
machine do not inflate the way they inflate wall-clock time, the fastest of ``--repeat`` runs
per image.

Then the median ms of each stage (``skeleton.pipeline.extract_skeleton_timed``), once with
segmentation and once with the generator's mask given (the caller-mask path), so that the
segmentation's share is visible.

Then the command line's default path, what users meet first: ``foldtree skeleton --json``
(class inferred) driven in this process over ``--cli-n`` generated 640x480 PNG files (every
class), after a warm-up, so that the figure is the steady state without the start-up (imports,
numba's cache): CPU ms per image, file decoding and JSON output included, beside the plain
reference on the same files (OpenCV's decoder + the reference above): the median and the
spread of ``max(--repeat, 3)`` passes (two of the slow reference), with the load average when
the passes ran (the machines are shared: compare within a run).

``--sheets`` also writes contact sheets of overlays (parts named) to ``benchmarks/out/``:
``skeleton_generated.png`` (the benchmark's garments) and ``skeleton_photos.png`` (the real
photos of ``../shared/data/real_garments``, class given, when present), for people to look at.

Run: ``.venv/bin/python benchmarks/skeleton.py [--n 20] [--repeat 3] [--cli-n 60] [--sheets]``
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

from skeleton.errors import InputError  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from skeleton.pipeline import STAGES, extract_skeleton, extract_skeleton_timed  # noqa: E402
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


def median_ms(fn, images, repeat: int) -> float:  # type: ignore[no-untyped-def]
    """Median over the images of the fastest of ``repeat`` runs [ms]: the minimum drops the
    runs that another process preempted (the machine is shared), the median the image mix."""
    times = []
    for img in images:
        best = np.inf
        for _ in range(repeat):
            t0 = time.process_time()
            fn(img)
            best = min(best, (time.process_time() - t0) * 1000)
        times.append(best)
    return statistics.median(times)


def stage_medians(images, masks, repeat: int) -> tuple[dict[str, float], float]:  # type: ignore[no-untyped-def]
    """Median ms per stage and of the total, each image's fastest of ``repeat`` runs."""
    per: dict[str, list[float]] = {k: [] for k in STAGES}
    totals = []
    for img, m in zip(images, masks, strict=True):
        runs = [
            extract_skeleton_timed(img, mask=m, clock=time.process_time)[1] for _ in range(repeat)
        ]
        best = min(runs, key=lambda t: sum(t.values()))
        for k in STAGES:
            per[k].append(min(t[k] for t in runs))
        totals.append(sum(best.values()))
    return {k: statistics.median(v) for k, v in per.items()}, statistics.median(totals)


def lee_at_working_resolution(n: int, repeat: int) -> tuple[float, float]:
    """Median ms of Lee thinning of garment masks at the working resolution: scikit-image's
    (the reference) and the compiled port the pipeline uses (identical output)."""
    from skeleton.lee import thin_lee_compiled
    from skeleton.thinning import crop_and_downscale

    rng = np.random.default_rng(1)
    masks = []
    for i in range(n):
        gm = generate_garment(list(GarmentClass)[i % 5], rng)
        coverage, _, _ = crop_and_downscale(gm.mask, max_side_px=112)
        masks.append(coverage >= 128)
    thin_lee_compiled(masks[0])  # compile / load the cache
    ref = median_ms(lambda m: skeletonize(m, method="lee"), masks, repeat)
    ours = median_ms(thin_lee_compiled, masks, repeat)
    return ref, ours


def command_line_ms(n: int, repeat: int) -> tuple[list[float], list[float]]:
    """CPU ms per image of ``foldtree skeleton --json`` over ``n`` generated PNG files, one
    figure per pass (``repeat`` passes, after a warm-up over a few of the files), and of the
    plain reference on the same files (OpenCV's decoder, then :func:`reference`; 2 passes)."""
    import contextlib
    import io
    import tempfile
    from pathlib import Path

    from trees.cli import main as foldtree

    classes = list(GarmentClass)
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for i in range(n):
            gm = generate_garment(classes[i % len(classes)], rng)
            paths.append(str(Path(tmp) / f"garment_{i:03d}.png"))
            cv2.imwrite(paths[-1], cv2.cvtColor(gm.image_rgb, cv2.COLOR_RGB2BGR))

        def run(files: list[str]) -> None:
            with contextlib.redirect_stdout(io.StringIO()):
                if foldtree(["skeleton", "--json", *files]) != 0:
                    raise RuntimeError("foldtree skeleton failed on a generated image")

        def plain(files: list[str]) -> None:
            for path in files:
                reference(cv2.cvtColor(cv2.imread(path), cv2.COLOR_BGR2RGB))

        run(paths[:5])
        return pass_ms(run, paths, repeat), pass_ms(plain, paths, 2)


def pass_ms(fn, files: list[str], repeat: int) -> list[float]:  # type: ignore[no-untyped-def]
    """CPU ms per file of each of ``repeat`` passes of ``fn`` over ``files``."""
    out = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn(files)
        out.append((time.process_time() - t0) * 1000 / len(files))
    return out


def _spread(ms: list[float]) -> str:
    """The passes' figures, fastest first."""
    return ", ".join(f"{t:.2f}" for t in sorted(ms))


def write_sheets() -> None:
    """Contact sheets of overlays of generated garments and of the real photos."""
    import csv
    from pathlib import Path

    from skeleton.garment_classes import parse_garment_class
    from skeleton.overlay import contact_sheet, draw_overlay, write_png
    from skeleton.pipeline import load_image

    out = Path(__file__).resolve().parent / "out"
    out.mkdir(exist_ok=True)
    rng = np.random.default_rng(0)
    tiles = []
    for i in range(20):
        gm = generate_garment(list(GarmentClass)[i % 5], rng)
        tiles.append(draw_overlay(gm.image_rgb, extract_skeleton(gm.image_rgb), show_parts=True))
    write_png(out / "skeleton_generated.png", contact_sheet(tiles, tile_px=320, columns=5))
    root = Path(__file__).resolve().parents[2] / "shared" / "data" / "real_garments"
    names = {"tshirt": "short_sleeve_top", "longsleeve": "long_sleeve_top", "pants": "trousers"}
    if (root / "manifest.csv").exists():
        tiles = []
        with open(root / "manifest.csv", newline="") as f:
            for row in csv.DictReader(f):
                try:
                    cls = parse_garment_class(names.get(row["class"], row["class"]))
                except InputError:  # a class we do not handle (dress)
                    continue
                img = load_image(root / row["file"])
                sk = extract_skeleton(img, garment_class=cls)
                tiles.append(draw_overlay(img, sk, show_parts=True))
        write_png(out / "skeleton_photos.png", contact_sheet(tiles, tile_px=320, columns=8))
    print(f"contact sheets in {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=20, help="images per resolution")
    ap.add_argument("--repeat", type=int, default=3, help="runs per image (the fastest counts)")
    ap.add_argument(
        "--cli-n", type=int, default=60, help="PNG files for the command line's path (0: skip)"
    )
    ap.add_argument("--sheets", action="store_true", help="write overlay contact sheets")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    classes = list(GarmentClass)
    print(f"{'resolution':>11} {'pipeline ms':>12} {'reference ms':>13} {'speed-up':>9}")
    stage_rows = []
    for size in [(640, 480), (1280, 720)]:
        rng = np.random.default_rng(0)
        garments = [
            generate_garment(classes[i % len(classes)], rng, image_size=size) for i in range(args.n)
        ]
        images = [gm.image_rgb for gm in garments]
        for img in images[:3]:  # warm-up (imports, caches)
            extract_skeleton(img)
        ours = median_ms(lambda im: extract_skeleton(im), images, args.repeat)
        ref = median_ms(reference, images, args.repeat)
        print(f"{size[0]:>5}x{size[1]:<5} {ours:12.2f} {ref:13.1f} {ref / ours:8.1f}x")
        for label, masks in (
            ("segmented", [None] * len(images)),
            ("mask given", [gm.mask for gm in garments]),
        ):
            med, total = stage_medians(images, masks, args.repeat)
            stage_rows.append((f"{size[0]}x{size[1]} {label}", med, total))
    if args.cli_n > 0:
        cli_ms, cli_ref = command_line_ms(args.cli_n, max(args.repeat, 3))
        cli_med, ref_med = statistics.median(cli_ms), statistics.median(cli_ref)
        print(
            f"foldtree skeleton --json (class inferred), {args.cli_n} PNG files 640x480: "
            f"median {cli_med:.2f} ms CPU per image (passes {_spread(cli_ms)}); plain "
            f"reference (OpenCV decoding + the above) {ref_med:.1f} ms (passes "
            f"{_spread(cli_ref)}; {ref_med / cli_med:.1f}x); load average "
            f"{os.getloadavg()[0]:.1f}"
        )
    if args.sheets:
        write_sheets()
    lee_ref, lee_ours = lee_at_working_resolution(args.n, args.repeat)
    print(
        f"Lee thinning at the working resolution: scikit-image {lee_ref:.3f} ms, compiled "
        f"{lee_ours:.3f} ms ({lee_ref / lee_ours:.1f}x)"
    )
    print(f"load average (1, 5, 15 min): {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print()
    print("median ms per stage (each stage's fastest run per image; total = fastest run)")
    for label, med, total in stage_rows:
        cells = " ".join(f"{k}={med[k]:.2f}" for k in STAGES)
        print(f"  {label:<22} {cells}  total={total:.2f}")


if __name__ == "__main__":
    main()
