"""``foldtree sim ...``: run Baxter on a simulated garment from the command line.

``foldtree sim fold --garment CLASS [--action PICK:PLACE[:HEIGHT_M]] [--seed N]
[--pattern P] --out DIR [--json]`` lays a garment of that class on the simulated table, runs
the skeleton pipeline on the overhead camera image, executes one fold between two skeleton
nodes (pixel -> table point through the camera model) and writes ``before.png``,
``after.png`` and ``silhouettes.png`` (before | after | the ideal fold, seen from above) to
``DIR``; the summary gives the fold's fidelity (IoU with the ideal fold, share of the flap on
top, residual stretch: :mod:`baxter.fold_fidelity`). Without ``--action`` the left sleeve end
(tops) or left leg end (trousers, shorts) goes onto the chest/crotch node, a skirt's hem onto
the garment frame's origin.

Only the standard library is imported at module level (``foldtree --help`` stays instant).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

#: Default lift: half the pick-place distance (a sleeve lifted as high as half its length
#: folds over without dragging), within these bounds [m].
_LIFT_MIN_M = 0.08
_LIFT_MAX_M = 0.30


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sim = subparsers.add_parser("sim", help="run Baxter on a simulated garment (PyBullet)")
    sim_sub = sim.add_subparsers(dest="sim_command", metavar="SIM_COMMAND", required=True)
    fold = sim_sub.add_parser(
        "fold",
        help="lay a garment, find its skeleton and execute one fold",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    fold.add_argument("--garment", required=True, metavar="CLASS", help="garment class")
    fold.add_argument(
        "--action",
        metavar="PICK:PLACE[:HEIGHT_M]",
        help="skeleton node ids to pick and place, optional lift height [m]",
    )
    fold.add_argument("--seed", type=int, default=0, help="garment shape/colour seed")
    fold.add_argument(
        "--pattern",
        default="plain",
        metavar="NAME",
        help="fabric pattern: plain, stripes, dots or print (default: plain)",
    )
    fold.add_argument(
        "--mesh-edge",
        type=float,
        default=None,
        metavar="M",
        help="cloth mesh edge length [m] (coarser is faster; default: the simulation's)",
    )
    fold.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory")
    fold.add_argument("--json", action="store_true", help="print a JSON summary")
    fold.set_defaults(handler=_cmd_fold)


def parse_action(text: str) -> tuple[int, int, float | None]:
    """Parse ``PICK:PLACE[:HEIGHT_M]`` (node ids, optional lift height [m])."""
    from skeleton.errors import InputError

    parts = text.strip().split(":")
    usage = "expected PICK:PLACE[:HEIGHT_M], e.g. 1:3 or 1:3:0.15"
    if len(parts) not in (2, 3):
        raise InputError(f"--action {text!r}: {usage}")
    try:
        pick, place = int(parts[0]), int(parts[1])
    except ValueError:
        raise InputError(f"--action {text!r}: node ids must be integers; {usage}") from None
    height: float | None = None
    if len(parts) == 3:
        try:
            height = float(parts[2])
        except ValueError:
            raise InputError(f"--action {text!r}: HEIGHT_M must be a number; {usage}") from None
        from baxter.backend import LIFT_HEIGHT_RANGE_TEXT, lift_height_in_range

        if not lift_height_in_range(height):
            raise InputError(
                f"--action {text!r}: HEIGHT_M must be in {LIFT_HEIGHT_RANGE_TEXT}, got {height}"
            )
    if pick == place:
        raise InputError(f"--action {text!r}: pick and place must be different nodes")
    return pick, place, height


def _write_png_atomic(path: Path, image_rgb: Any) -> None:
    import cv2

    ok, buf = cv2.imencode(".png", image_rgb[:, :, ::-1])
    if not ok:
        from skeleton.errors import FoldtreeError

        raise FoldtreeError(f"could not encode {path}")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(buf.tobytes())
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _default_action(skeleton: Any) -> tuple[int, tuple[float, float], str | None, str]:
    """(pick node id, place pixel, place part or None, place description)."""
    from skeleton.errors import InputError

    by_part = {n.part: n for n in skeleton.nodes if n.part}
    for pick_part, place_part in (
        ("left_sleeve_end", "chest"),
        ("left_leg_end", "crotch"),
        ("hem", None),
    ):
        if pick_part in by_part:
            pick = by_part[pick_part]
            if place_part is not None and place_part in by_part:
                node = by_part[place_part]
                return pick.id, node.xy, place_part, f"node {node.id}"
            origin = tuple(skeleton.frame.origin_xy)
            return pick.id, (float(origin[0]), float(origin[1])), None, "garment frame origin"
    raise InputError(
        "the skeleton has no left sleeve/leg end or hem to fold by default; "
        "give --action PICK:PLACE with node ids: "
        + ", ".join(f"{n.id} ({n.part or n.kind})" for n in skeleton.nodes)
    )


def _cmd_fold(args: argparse.Namespace) -> int:
    from skeleton.garment_classes import parse_garment_class

    garment_class = parse_garment_class(args.garment)
    action = parse_action(args.action) if args.action is not None else None
    from baxter.cloth_texture import parse_pattern
    from skeleton.errors import InputError

    parse_pattern(args.pattern)
    if args.mesh_edge is not None and not 0.01 <= args.mesh_edge <= 0.2:
        raise InputError(f"--mesh-edge must be in [0.01, 0.2] m, got {args.mesh_edge}")
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"--out {out}: cannot create the output directory ({exc.strerror}); "
            "pass a writable directory"
        ) from exc

    import numpy as np

    from baxter.backend import FoldRequest
    from baxter.sim_backend import PyBulletBackend, SimOptions
    from skeleton.pipeline import extract_skeleton

    wall0 = time.perf_counter()
    options = SimOptions() if args.mesh_edge is None else SimOptions(mesh_edge_m=args.mesh_edge)
    with PyBulletBackend(options) as backend:
        backend.reset_garment(garment_class, np.random.default_rng(args.seed), pattern=args.pattern)
        camera = backend.camera()
        before = backend.capture_image()
        _write_png_atomic(out / "before.png", before)
        skeleton = extract_skeleton(before, garment_class=garment_class)
        nodes = {n.id: n for n in skeleton.nodes}
        valid = ", ".join(f"{n.id} ({n.part or n.kind})" for n in skeleton.nodes)
        place_part: str | None
        if action is not None:
            pick_id, place_id, height = action
            for role, node_id in (("pick", pick_id), ("place", place_id)):
                if node_id not in nodes:
                    raise InputError(
                        f"--action {args.action!r}: {role} node {node_id} is not in the "
                        f"skeleton; valid node ids: {valid}"
                    )
            place_xy = nodes[place_id].xy
            place_part = nodes[place_id].part
            place_desc = f"node {place_id}"
        else:
            pick_id, place_xy, place_part, place_desc = _default_action(skeleton)
            height = None
        pick_node = nodes[pick_id]
        p_pick = camera.pixel_to_table(pick_node.xy)
        p_place = camera.pixel_to_table(place_xy)
        if height is None:
            dist = math.dist(p_pick[:2], p_place[:2])
            height = min(max(0.5 * dist, _LIFT_MIN_M), _LIFT_MAX_M)
        truth_before = backend.ground_truth_parts_world()
        result = backend.execute_fold(FoldRequest(p_pick, p_place, height))
        after = backend.capture_image()
        _write_png_atomic(out / "after.png", after)
        truth_after = backend.ground_truth_parts_world()
        fidelity = backend.last_fidelity
        stats = backend.stats
        grasped = backend.grasped_vertices
    wall = time.perf_counter() - wall0

    summary: dict[str, Any] = {
        "garment_class": garment_class.value,
        "seed": args.seed,
        "pattern": args.pattern,
        "completed": result.completed,
        "arm": result.arm,
        "duration_s": result.duration_s,
        "max_velocity_ratio": result.max_velocity_ratio,
        "max_acceleration_ratio": result.max_acceleration_ratio,
        "gripper_path_deviation_m": result.gripper_path_deviation_m,
        "lift_height_m": height,
        "pick": {
            "node": pick_id,
            "part": pick_node.part,
            "px": list(pick_node.xy),
            "world_m": list(p_pick),
        },
        "place": {
            "target": place_desc,
            "part": place_part,
            "px": [float(place_xy[0]), float(place_xy[1])],
            "world_m": list(p_place),
        },
        "grasped_vertices": grasped,
        "skeleton_nodes": len(skeleton.nodes),
        "wall_time_s": wall,
        "sim_time_s": stats.sim_time_s,
        "physics_wall_time_s": stats.wall_time_s,
        "realtime_factor": stats.realtime_factor,
        "before_png": str(out / "before.png"),
        "after_png": str(out / "after.png"),
    }
    if pick_node.part in truth_after:
        moved = np.asarray(truth_after[pick_node.part]) - np.asarray(truth_before[pick_node.part])
        summary["pick_part_moved_m"] = float(np.linalg.norm(moved[:2]))
        summary["pick_part_to_place_m"] = math.dist(truth_after[pick_node.part][:2], p_place[:2])
    if fidelity is not None:
        summary.update(fidelity.to_json_dict())
        if fidelity.silhouettes is not None:
            from baxter.fold_fidelity import silhouette_panels

            _write_png_atomic(out / "silhouettes.png", silhouette_panels(fidelity.silhouettes))
            summary["silhouettes_png"] = str(out / "silhouettes.png")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"{garment_class.value}: {result.arm} arm folded node {pick_id} onto {place_desc} in "
            f"{result.duration_s:.2f} s (max |v|/v_max {result.max_velocity_ratio:.2f}, "
            f"|a|/a_max {result.max_acceleration_ratio:.2f}); wall {wall:.1f} s; "
            f"images in {out}"
        )
        if fidelity is not None:
            on_top = fidelity.on_top_fraction
            print(
                f"fold fidelity: IoU {fidelity.iou:.3f} with the ideal fold, "
                f"{'n/a' if on_top is None else f'{on_top:.0%}'} of the flap on top, "
                f"residual stretch {fidelity.residual_stretch:.1%} "
                f"(95th percentile {fidelity.stretch_p95:.1%}); {out / 'silhouettes.png'}"
            )
    return 0
