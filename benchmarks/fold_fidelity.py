"""Fold fidelity of the PyBullet cloth: every fold of the example plans against its ideal fold.

For each seed and episode a garment is laid as the main job lays it (yaw within +-15 deg,
centre within +-3 cm, size 0.9-1.1, from the seed), the skeleton is extracted from the
overhead camera image once, and the episode's folds run one after the other on the same
garment, each from that skeleton's nodes (plus the plan's offsets), as the main job does. Each
fold is measured against the ideal geometric fold of its pick and place
(:mod:`baxter.fold_fidelity`): silhouette IoU, share of the flap on top, residual stretch.

Episodes: the example plans (``plans/*.json``; the 2-step short-sleeve plan is the start of the
4-step one) and the single folds of issue 18 on a flat garment (a short-sleeve top's hem onto
its neck, a trousers leg onto its crotch and onto its waist).

Acceptance (issue 18), per fold kind over the seeds: median IoU >= 0.9, worst >= 0.8, on-top
share >= 0.8 and residual stretch (95th percentile of the mesh edges) <= 5 % for every fold,
no divergence or other failure.

Process history: a fold's result depends on what the process simulated before it (the same
skirt fold, seed 2, scored IoU 0.94, on top 0.51, stretch 0.01 after seeds 0 and 1 in the same
process, and 0.91, 0.69, 0.10 as the first fold of a process, reproduced exactly: Bullet
shuffles its self-collision impulses with a process-wide generator, ``docs/simulation.md``).
With ``--fresh`` every episode of every seed runs in a process of its own, so a fold's result
depends only on its episode and settings, and two settings compare fold for fold.

Run: ``.venv/bin/python benchmarks/fold_fidelity.py --seeds 10-19 [--out results.jsonl]
[--images DIR] [--only SUBSTRING] [--set NAME=VALUE ...] [--fresh] [--watch SECONDS]``;
``--report results.jsonl`` prints the table of a file.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# benchmarks/ holds scripts named like packages: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from baxter.backend import FoldRequest  # noqa: E402
from baxter.cloth import ClothSimulationError  # noqa: E402
from baxter.errors import BackendError  # noqa: E402
from baxter.sim_backend import PyBulletBackend, SimOptions  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.garment_classes import PARTS, GarmentClass  # noqa: E402

PLANS_DIR = Path(__file__).resolve().parents[1] / "plans"

#: Thresholds of issue 18.
MEDIAN_IOU, WORST_IOU, MIN_ON_TOP, MAX_STRETCH = 0.9, 0.8, 0.8, 0.05


@dataclass(frozen=True)
class Step:
    """One fold of an episode: parts to pick and place, lift [m], offsets (garment uv)."""

    pick: str
    place: str
    lift_height_m: float
    pick_offset_uv: tuple[float, float] = (0.0, 0.0)
    place_offset_uv: tuple[float, float] = (0.0, 0.0)

    def kind(self, garment_class: GarmentClass, earlier: int) -> str:
        """E.g. ``short_sleeve_top: hem(+0.00,+0.36) -> neck(+0.00,-0.02) [after 3 folds]``."""

        def at(part: str, uv: tuple[float, float]) -> str:
            return part if not any(uv) else f"{part}({uv[0]:+.2f},{uv[1]:+.2f})"

        after = f" [after {earlier} fold{'s' if earlier > 1 else ''}]" if earlier else ""
        pick, place = at(self.pick, self.pick_offset_uv), at(self.place, self.place_offset_uv)
        return f"{garment_class.value}: {pick} -> {place}{after}"


@dataclass(frozen=True)
class Episode:
    name: str
    garment_class: GarmentClass
    steps: tuple[Step, ...]


def plan_episode(path: Path) -> Episode:
    """The folds of an example plan, its node ids read as canonical parts."""
    doc = json.loads(path.read_text())
    cls = GarmentClass(doc["garment_class"])
    parts = PARTS[cls]
    steps = tuple(
        Step(
            parts[a["pick_node"]],
            parts[a["place_node"]],
            float(a["lift_height_m"]),
            tuple(a["pick_offset_uv"]),  # type: ignore[arg-type]
            tuple(a["place_offset_uv"]),  # type: ignore[arg-type]
        )
        for a in doc["actions"]
    )
    return Episode(doc["name"], cls, steps)


def episodes() -> list[Episode]:
    plans = sorted(PLANS_DIR.glob("*.json"))
    out = [plan_episode(p) for p in plans if p.stem != "short_sleeve_top_2step"]
    sst, tr = GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.TROUSERS
    out += [
        Episode("short_sleeve_top hem->neck", sst, (Step("hem", "neck", 0.15),)),
        Episode("trousers leg->crotch", tr, (Step("left_leg_end", "crotch", 0.12),)),
        Episode("trousers leg->waist", tr, (Step("left_leg_end", "waist", 0.15),)),
    ]
    return out


def lay_like_the_main_job(backend: PyBulletBackend, cls: GarmentClass, seed: int) -> None:
    """Pose, size and shape from ``seed`` as :class:`trees.run.SimulationStage` draws them."""
    rng = np.random.default_rng(seed)
    yaw = math.radians(float(rng.uniform(-15, 15)))
    cx, cy = backend.options.scene.garment_centre_m
    dx, dy = rng.uniform(-0.03, 0.03, size=2)
    size = float(rng.uniform(0.9, 1.1))
    backend.reset_garment(cls.value, rng, yaw_rad=yaw, centre_m=(cx + dx, cy + dy), size_scale=size)


def _pick_place_px(skeleton: Any, step: Step) -> tuple[tuple[float, float], tuple[float, float]]:
    by_part = {n.part: n for n in skeleton.nodes if n.part}
    missing = [p for p in (step.pick, step.place) if p not in by_part]
    if missing:
        raise FoldtreeError(f"the skeleton has no node for {', '.join(missing)}")
    out = []
    for part, uv in ((step.pick, step.pick_offset_uv), (step.place, step.place_offset_uv)):
        xy = by_part[part].xy
        d = skeleton.frame.offset_to_image(uv)
        out.append((float(xy[0] + d[0]), float(xy[1] + d[1])))
    return out[0], out[1]


def _watcher(backend: PyBulletBackend, request: FoldRequest, every_s: float) -> Any:
    """A progress callback that logs the fold's figures (IoU, on top, stretch p95) against its
    ideal every ``every_s`` of simulated time, from the grasp on: when a flap goes into the
    layer below (while carried, at the release, or lying still afterwards)."""
    cloth = backend.cloth
    before = None if cloth is None else cloth.positions_world()
    next_s = [0.0]

    def watch(phase: str, fraction: float) -> None:
        if cloth is None or before is None or backend.scene.sim_time_s < next_s[0]:
            return
        next_s[0] = backend.scene.sim_time_s + every_s
        if backend.grasped_vertices == 0:
            return
        fid = backend.fidelity_now(request, before)
        top = "-" if fid.on_top_fraction is None else f"{fid.on_top_fraction:.2f}"
        print(
            f"t {backend.scene.sim_time_s:6.2f} s {phase:8s} {fraction:4.2f}: IoU {fid.iou:.2f}, "
            f"on top {top}, stretch p95 {fid.stretch_p95:.3f}, held {cloth.is_grasped}",
            file=sys.stderr,
            flush=True,
        )

    return watch


def run_episode(
    backend: PyBulletBackend,
    episode: Episode,
    seed: int,
    *,
    images: Path | None = None,
    watch_s: float | None = None,
) -> list[dict[str, Any]]:
    """Lay the garment, extract its skeleton and run the episode's folds; one row per fold.
    With ``watch_s`` each fold's figures are also logged every ``watch_s`` simulated seconds
    (:func:`_watcher`)."""
    from skeleton.pipeline import extract_skeleton

    lay_like_the_main_job(backend, episode.garment_class, seed)
    camera = backend.camera()
    first = backend.capture_image()
    skeleton = extract_skeleton(first, garment_class=episode.garment_class)
    rows: list[dict[str, Any]] = []
    failed = ""
    for k, step in enumerate(episode.steps):
        row: dict[str, Any] = {
            "episode": episode.name,
            "kind": step.kind(episode.garment_class, k),
            "seed": seed,
            "step": k,
        }
        rows.append(row)
        if failed:
            row["error"] = f"not run: {failed}"
            continue
        t0 = time.perf_counter()
        try:
            pick_px, place_px = _pick_place_px(skeleton, step)
            before = backend.capture_image() if images is not None else None
            request = FoldRequest(
                camera.pixel_to_table(pick_px), camera.pixel_to_table(place_px), step.lift_height_m
            )
            if watch_s is None:
                result = backend.execute_fold(request)
            else:
                result = backend.execute_fold(request, progress=_watcher(backend, request, watch_s))
        except ClothSimulationError as exc:
            row["diverged"] = True
            failed = row["error"] = f"{type(exc).__name__}: {exc}"
            continue
        except (BackendError, FoldtreeError) as exc:
            failed = row["error"] = f"{type(exc).__name__}: {exc}"
            continue
        row["wall_s"] = time.perf_counter() - t0
        row["grasped_vertices"] = result.grasped_vertices
        z = backend.p_world_grasped[:, 2]
        row["grasp_z_span_m"] = float(np.ptp(z)) if z.size else None  # >= ~1 cm: two layers
        if result.failure:
            row["failure"] = result.failure
        fid = backend.last_fidelity
        if fid is not None:
            row.update(fid.to_json_dict())
        if images is not None and before is not None:
            _save_images(backend, images, episode, seed, k, before)
    return rows


def _save_images(
    backend: PyBulletBackend, out: Path, episode: Episode, seed: int, k: int, before: Any
) -> None:
    """``<episode>_s<seed>_<step>.png``: the camera before | after (cropped to the garment)
    above the silhouettes before | after | ideal (:func:`~baxter.fold_fidelity.silhouette_panels`).
    """
    import cv2

    from baxter.fold_fidelity import silhouette_panels

    fid = backend.last_fidelity
    if fid is None or fid.silhouettes is None or backend.cloth is None:
        return
    out.mkdir(parents=True, exist_ok=True)
    camera = backend.camera()
    pos = backend.cloth.positions_world()
    px = np.array([camera.world_to_pixel(p) for p in pos])
    (x0, y0), (x1, y1) = px.min(axis=0) - 60, px.max(axis=0) + 60
    x0, y0 = max(0, int(x0)), max(0, int(y0))
    x1, y1 = min(camera.width, int(x1)), min(camera.height, int(y1))
    after = backend.capture_image()
    photos = np.concatenate([before[y0:y1, x0:x1], after[y0:y1, x0:x1]], axis=1)
    panels = silhouette_panels(fid.silhouettes)
    width = 480
    photos = cv2.resize(photos, (width, round(photos.shape[0] * width / photos.shape[1])))
    panels = cv2.resize(
        panels, (width, round(panels.shape[0] * width / panels.shape[1])), cv2.INTER_NEAREST
    )
    picture = np.concatenate([photos, np.full((6, width, 3), 255, np.uint8), panels])
    stem = f"{episode.name.replace(' ', '_').replace('->', '-')}_s{seed}_{k}"
    cv2.imwrite(str(out / f"{stem}.png"), picture[:, :, ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9])


def _parse_seeds(text: str) -> list[int]:
    seeds: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        seeds.extend(range(int(a), int(b or a) + 1))
    return seeds


def report(rows: list[dict[str, Any]]) -> str:
    """A table per fold kind: IoU median and worst, on-top share median and worst, the worst
    stretch (95th percentile of the edges; the single worst edge beside it), failed folds
    (not run, diverged, an execution failure of the backend: nothing grasped, cloth dropped,
    far from the ideal fold)."""
    kinds: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        kinds.setdefault(r["kind"], []).append(r)
    lines = [
        "| fold kind | n | IoU median | IoU worst | on top median | on top worst | "
        "stretch p95 worst | worst edge | failed | within |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    all_ok = True
    for kind, rs in kinds.items():
        done = [r for r in rs if "fold_iou" in r]
        ious = [r["fold_iou"] for r in done]
        tops = [r["fold_on_top_fraction"] for r in done if r["fold_on_top_fraction"] is not None]
        p95 = [r["fold_stretch_p95"] for r in done]
        worst_edge = [r["fold_residual_stretch"] for r in done]
        failed = sum("fold_iou" not in r or bool(r.get("failure")) for r in rs)
        ok = (
            failed == 0
            and bool(ious)
            and float(np.median(ious)) >= MEDIAN_IOU
            and min(ious) >= WORST_IOU
            and (not tops or min(tops) >= MIN_ON_TOP)
            and max(p95) <= MAX_STRETCH
        )
        all_ok &= ok

        def f(v: list[float], agg: Any) -> str:
            return f"{agg(v):.2f}" if v else "-"

        lines.append(
            f"| {kind} | {len(rs)} | {f(ious, np.median)} | {f(ious, min)} | "
            f"{f(tops, np.median)} | {f(tops, min)} | {f(p95, max)} | {f(worst_edge, max)} | "
            f"{failed} | {'yes' if ok else 'no'} |"
        )
    verdict = "yes" if all_ok else "no"
    lines.append(f"\nevery fold kind within issue 18's thresholds: {verdict}")
    return "\n".join(lines)


def options_from(settings: list[str]) -> SimOptions:
    """:class:`SimOptions` with ``NAME=VALUE`` overrides: ``mesh_edge_m=0.03``,
    ``cloth.collision_margin_m=0.006``, ``scene.physics_dt_s=0.00833``, a class's own cloth
    setting ``skirt.damping_stiffness=0.3`` (``SimOptions.class_cloth``; numbers only). A
    ``cloth.`` setting is every class's unless the class has its own."""
    from dataclasses import replace

    options = SimOptions()
    classes = {c.value for c in GarmentClass}
    for setting in settings:
        name, _, value = setting.partition("=")
        group, _, field = name.rpartition(".")
        if group in classes:
            kept = [e for e in options.class_cloth if e[:2] != (group, field)]
            options = replace(options, class_cloth=(*kept, (group, field, float(value))))
        elif group in ("cloth", "scene"):
            old = getattr(getattr(options, group), field)
            typed: float | int = int(value) if isinstance(old, int) else float(value)
            sub = replace(getattr(options, group), **{field: typed})
            options = replace(options, **{group: sub})
        else:
            options = replace(options, **{name: float(value)})
    return options


def _fresh_rows(seed: int, episode: Episode, args: argparse.Namespace) -> list[dict[str, Any]]:
    """The rows of one episode run in a new interpreter (``--fresh``, module docstring)."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory(prefix="fold_fidelity_") as tmp:
        out = Path(tmp) / "rows.jsonl"
        cmd = [sys.executable, __file__, "--seeds", str(seed), "--episode", episode.name]
        cmd += ["--out", str(out)] + [f"--set={s}" for s in args.set]
        if args.images is not None:
            cmd += ["--images", str(args.images)]
        if args.watch is not None:
            cmd += ["--watch", str(args.watch)]
        done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if args.watch is not None:
            watched = [line for line in done.stderr.splitlines() if line.startswith("t ")]
            print("\n".join(watched), file=sys.stderr, flush=True)
        if done.returncode != 0:
            tail = done.stderr.strip().splitlines()[-1:] or ["no message"]
            raise FoldtreeError(f"episode {episode.name!r}, seed {seed}: {tail[0]}")
        return [json.loads(line) for line in out.read_text().splitlines() if line]


def _rows(args: argparse.Namespace, chosen: list[Episode]) -> tuple[list[dict[str, Any]], str]:
    """Every fold's row, in this process or one process per episode (``--fresh``); the
    physics' real-time factor when it ran here."""
    rows: list[dict[str, Any]] = []

    def keep(row: dict[str, Any]) -> None:
        rows.append(row)
        if args.out is not None:
            with args.out.open("a") as f:
                f.write(json.dumps(row) + "\n")
        print(json.dumps(row), file=sys.stderr, flush=True)

    if args.fresh:
        for seed in _parse_seeds(args.seeds):
            for episode in chosen:
                for row in _fresh_rows(seed, episode, args):
                    keep(row)
        return rows, "physics in one process per episode"
    with PyBulletBackend(options_from(args.set)) as backend:
        for seed in _parse_seeds(args.seeds):
            for episode in chosen:
                for row in run_episode(
                    backend, episode, seed, images=args.images, watch_s=args.watch
                ):
                    keep(row)
        return rows, f"physics {backend.stats.realtime_factor:.2f}x real time"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="10-19", help="seeds, e.g. 0-4 or 10-19 or 1,3")
    ap.add_argument(
        "--only",
        default="",
        help="run only episodes whose name contains one of these (comma-separated)",
    )
    ap.add_argument("--episode", help="run only the episode of exactly this name")
    ap.add_argument(
        "--fresh",
        action="store_true",
        help="run every episode of every seed in a new process (module docstring)",
    )
    ap.add_argument(
        "--watch",
        type=float,
        metavar="SECONDS",
        help="log each fold's IoU, on-top share and stretch every SECONDS of simulated time",
    )
    ap.add_argument("--out", type=Path, help="append one JSON line per fold to this file")
    ap.add_argument(
        "--images", type=Path, help="write a before/after/ideal picture of every fold here"
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a SimOptions setting, e.g. scene.physics_dt_s=0.00833 (repeatable)",
    )
    ap.add_argument("--report", type=Path, help="print the table of a results file and exit")
    args = ap.parse_args(argv)
    if args.report is not None:
        rows = [json.loads(line) for line in args.report.read_text().splitlines() if line]
        print(report(rows))
        return 0
    if args.episode is not None:
        chosen = [e for e in episodes() if e.name == args.episode]
        if not chosen:
            names = ", ".join(repr(e.name) for e in episodes())
            print(f"no episode {args.episode!r}; the episodes: {names}", file=sys.stderr)
            return 2
    else:
        chosen = [e for e in episodes() if any(o in e.name for o in args.only.split(","))]
    t0 = time.perf_counter()
    rows, physics = _rows(args, chosen)
    print(report(rows))
    print(f"wall {time.perf_counter() - t0:.0f} s; {physics}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
