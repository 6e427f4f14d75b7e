"""Speed of the PyBullet cloth simulation: simulated seconds per wall-clock second.

Measured in this process, each beside a baseline:

* ``settle``: laying a short-sleeve top and letting it come to rest, against stepping the same
  scene (Baxter, table) without a cloth for the same simulated time.
* ``fold``: one pick-lift-place fold (left sleeve end onto the chest, then parking the arm),
  against playing the same request with no garment on the table (robot kinematics only).
* mesh resolution: the fold at mesh edges 5, 4, 3.5 (default) and 3 cm, as ratios to the
  default, with the fold's quality (its IoU with the ideal fold, :mod:`baxter.fold_fidelity`).
* ``workflow``: one garment with a 2-step plan (both sleeves onto the chest) end to end - laying
  and settling, camera images, skeleton extraction, planning, two folds - in wall seconds; the
  workflow issue's goal is one minute on 2 cores.

Run: ``.venv/bin/python benchmarks/sim_speed.py [--repeat 1]``. Timings on a shared machine are
noisy; the ratios are what to compare.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

# benchmarks/ holds scripts named like packages: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from baxter.backend import FoldRequest  # noqa: E402
from baxter.sim_backend import PyBulletBackend, SimOptions  # noqa: E402


def _fold_request(backend: PyBulletBackend, side: str) -> FoldRequest:
    truth = backend.ground_truth_parts_world()
    return FoldRequest(truth[f"{side}_sleeve_end"], truth["chest"], 0.15)


def settle(edge_m: float) -> tuple[float, float]:
    """(rtf with cloth, rtf of the empty scene) for laying + settling one top."""
    with PyBulletBackend(SimOptions(mesh_edge_m=edge_m, settle_max_s=1.5)) as be:
        be.reset_garment("short_sleeve_top", np.random.default_rng(0))
        cloth_rtf = be.stats.realtime_factor
        sim_s = max(be.stats.sim_time_s, 0.5)
        assert be.cloth is not None
        be.cloth.remove()
        be.cloth = None
        n = round(sim_s / be.scene.dt_s)
        t0 = time.perf_counter()
        be.scene.step(n)
        empty_rtf = n * be.scene.dt_s / (time.perf_counter() - t0)
    return cloth_rtf, empty_rtf


def fold(edge_m: float) -> tuple[float, float, int, float]:
    """(rtf of one fold with cloth, rtf of the same fold without, cloth vertex count, the
    fold's IoU with its ideal fold: :mod:`baxter.fold_fidelity`)."""
    with PyBulletBackend(SimOptions(mesh_edge_m=edge_m)) as be:
        be.reset_garment("short_sleeve_top", np.random.default_rng(0))
        assert be.cloth is not None
        n_vertices = be.cloth.mesh.n_vertices
        request = _fold_request(be, "left")
        be.stats.sim_time_s = be.stats.wall_time_s = 0.0
        be.execute_fold(request)
        cloth_rtf = be.stats.realtime_factor
        fidelity = be.last_fidelity
        iou = fidelity.iou if fidelity is not None else float("nan")
        be.cloth.remove()
        be.cloth = None
        be.stats.sim_time_s = be.stats.wall_time_s = 0.0
        be.execute_fold(request)
        empty_rtf = be.stats.realtime_factor
    return cloth_rtf, empty_rtf, n_vertices, iou


def workflow() -> dict[str, float]:
    """Wall seconds of one garment with a 2-step plan, by stage."""
    from skeleton.garment_classes import GarmentClass
    from skeleton.pipeline import extract_skeleton

    times: dict[str, float] = {}
    t_all = time.perf_counter()
    t0 = time.perf_counter()
    be = PyBulletBackend()
    try:
        be.reset_garment("short_sleeve_top", np.random.default_rng(0))
        times["lay + settle"] = time.perf_counter() - t0
        for side in ("left", "right"):
            t0 = time.perf_counter()
            image = be.capture_image()
            skeleton = extract_skeleton(image, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
            times[f"image + skeleton ({side})"] = time.perf_counter() - t0
            nodes = {n.part: n for n in skeleton.nodes if n.part}
            cam = be.camera()
            request = FoldRequest(
                cam.pixel_to_table(nodes[f"{side}_sleeve_end"].xy),
                cam.pixel_to_table(nodes["chest"].xy),
                0.15,
            )
            t0 = time.perf_counter()
            result = be.execute_fold(request)
            times[f"fold {side} ({result.duration_s:.1f} s motion)"] = time.perf_counter() - t0
        be.capture_image()
        times["sim seconds"] = be.stats.sim_time_s
    finally:
        be.close()
    times["TOTAL wall"] = time.perf_counter() - t_all
    return times


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="repetitions (medians are printed)")
    args = ap.parse_args(argv)

    default_edge = SimOptions().mesh_edge_m
    dt = SimOptions().scene.physics_dt_s
    print(f"PyBullet cloth simulation speed (simulated s per wall s; physics dt 1/{1 / dt:.0f} s)")
    s = [settle(default_edge) for _ in range(args.repeat)]
    c, e = np.median([x[0] for x in s]), np.median([x[1] for x in s])
    print(f"  settle  cloth {c:6.2f}   empty scene {e:7.1f}   cloth/empty {c / e:6.3f}")
    results = {}
    for edge in sorted({0.05, 0.04, default_edge, 0.03}, reverse=True):
        runs = [fold(edge) for _ in range(args.repeat)]
        results[edge] = (
            float(np.median([r[0] for r in runs])),
            float(np.median([r[1] for r in runs])),
            runs[0][2],
            float(np.median([r[3] for r in runs])),
        )
    base = results[default_edge][0]
    for edge, (c, e, n, iou) in results.items():
        print(
            f"  fold    edge {edge * 100:.1f} cm ({n:3d} vertices)  cloth {c:6.2f}   "
            f"no cloth {e:7.1f}   cloth/no-cloth {c / e:6.3f}   vs default mesh {c / base:5.2f}   "
            f"fold IoU {iou:4.2f}"
        )
    print("  workflow: one short-sleeve top, 2-step plan (goal: < 60 s wall on 2 cores)")
    for stage, seconds in workflow().items():
        print(f"    {stage:32s} {seconds:6.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
