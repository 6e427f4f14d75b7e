"""Every lost action of the long-sleeve plan on generated garments, with its cause.

For each long-sleeved garment of the given extended seed roots (class given, segmented from
the image) and each action of ``plans/long_sleeve_top_3step.json`` that is not right, prints
which action, which end of it (pick / place) and which part fails, whether the skeleton has
any node on that part at all ("no node there") or has one the rule did not name ("wrong
node"), the named node's error along and across the garment's axis (garment sizes, + towards
the neck / the viewer's right), and the garment's pose (the sleeves' angle below the
horizontal, a sleeve end below the hem), its way up and its mask's area against the truth.
Ends with the counts per cause. Tune-set diagnosis only.

Run: ``.venv/bin/python benchmarks/long_sleeve_losses.py --seeds 1000 2000 [--garments 40]``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections import Counter
from pathlib import Path

sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from plans.plan import load_plan  # noqa: E402
from plans.proposal import propose  # noqa: E402
from plans.proposal_check import (  # noqa: E402
    DEFAULT_TOLERANCE_FRAC,
    action_is_correct,
    point_is_on_part,
    reference_part_of_node,
)
from plans.proposal_eval import heldout_garment_rng  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from skeleton.pipeline import extract_skeleton  # noqa: E402
from skeleton.synthetic import SyntheticGarment, generate_garment  # noqa: E402

PLAN = Path(__file__).resolve().parents[1] / "plans" / "long_sleeve_top_3step.json"
SHORT = {"neck": "neck", "left_sleeve_end": "sleeve", "right_sleeve_end": "sleeve"}
SHORT.update({"chest": "chest", "hem": "hem"})


def _pose(g: SyntheticGarment) -> tuple[float, bool]:
    """The sleeves' angle below the horizontal [deg] (from the chest to the sleeve end, in
    the garment's own frame) and whether a sleeve end lies below the hem."""
    p = g.shape.parts_m
    cx, cy = p["chest"]
    ex, ey = p["right_sleeve_end"]
    angle = math.degrees(math.atan2(cy - ey, abs(ex - cx)))
    below = min(p["left_sleeve_end"][1], ey) < p["hem"][1]
    return angle, below


def _pose_bin(angle: float) -> str:
    return "spread<45" if angle < 45 else ("down45-65" if angle < 65 else "along>=65")


def _axis_error(g: SyntheticGarment, part: str, xy: tuple[float, float], size: float) -> str:
    """The node's offset from the true part, along the true axis (+ towards the neck) and
    across it, in garment sizes."""
    neck = np.asarray(g.parts_xy["neck"], float)
    hem = np.asarray(g.parts_xy["hem"], float)
    a = (neck - hem) / float(np.linalg.norm(neck - hem))
    d = (np.asarray(xy, float) - np.asarray(g.parts_xy[part], float)) / size
    return f"{float(d @ a):+.2f}/{float(d @ np.array([-a[1], a[0]])):+.2f}"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1000])
    ap.add_argument("--garments", type=int, default=40)
    args = ap.parse_args(argv)
    plan = load_plan(PLAN)
    cls = GarmentClass.LONG_SLEEVE_TOP
    causes: Counter[str] = Counter()
    poses: Counter[str] = Counter()
    right = total = 0
    for seed in args.seeds:
        for k in range(args.garments):
            g = generate_garment(cls, heldout_garment_rng(cls, k, seed=seed), variety="extended")
            size = float(np.sqrt(np.count_nonzero(g.mask)))
            angle, below = _pose(g)
            pose = f"{_pose_bin(angle)}{' below-hem' if below else ''}"
            poses[pose] += 1
            tag = (
                f"{seed} #{k:02d} sleeves {angle:3.0f}deg{'*' if below else ' '} "
                f"rot{g.rotation_deg:+5.0f} {g.pattern[:7]:7} {g.background[:6]:6}"
            )
            total += len(plan.actions)
            try:
                sk = extract_skeleton(g.image_rgb, garment_class=cls)
            except FoldtreeError as exc:
                print(f"{tag} all 3 lost: no skeleton ({type(exc).__name__}: {str(exc)[:60]})")
                causes[f"no skeleton | {_pose_bin(angle)}"] += len(plan.actions)
                continue
            area = sk.mask_area_px / float(np.count_nonzero(g.mask))
            nk = sk.node_by_part("neck")
            flip = nk is not None and np.hypot(*np.subtract(nk.xy, g.parts_xy["hem"])) < np.hypot(
                *np.subtract(nk.xy, g.parts_xy["neck"])
            )
            tag += f" area{area:4.2f}{' UPSIDE-DOWN' if flip else ''}"
            pr = propose(plan, sk)
            if pr.representation != "matched":
                print(f"{tag} all 3 lost: {pr.representation} ({pr.reason[:150]})")
                causes[f"{pr.representation} | {_pose_bin(angle)}"] += len(plan.actions)
                continue
            for a in pr.actions:
                if action_is_correct(plan, a, g.parts_xy, size, frame=sk.frame):
                    right += 1
                    continue
                act = plan.actions[a.step]
                bad: list[str] = []
                ends: list[str] = []
                for end, node_id, xy in (
                    ("pick", act.pick_node, a.pick_xy),
                    ("place", act.place_node, a.place_xy),
                ):
                    part = reference_part_of_node(plan, node_id)
                    if point_is_on_part(xy, part, g.parts_xy, size):
                        continue
                    served = any(point_is_on_part(nd.xy, part, g.parts_xy, size) for nd in sk.nodes)
                    named = sk.node_by_part(part)
                    err = "-" if named is None else _axis_error(g, part, named.xy, size)
                    why = "wrong node" if served else "no node there"
                    if flip:
                        why = "upside down"
                    bad.append(f"{end} {part} {why} err {err}")
                    ends.append(f"{SHORT[part]}: {why}")
                print(f"{tag} step {a.step} lost: {'; '.join(bad)}")
                key = "upside down" if flip else " + ".join(sorted(set(ends)))
                causes[f"{key} | {_pose_bin(angle)}"] += 1
    print(f"right {right}/{total}; tolerance {DEFAULT_TOLERANCE_FRAC} size")
    print("poses (garments):", dict(sorted(poses.items())))
    print("causes (lost actions; the parts whose end fails):")
    for cause, n in causes.most_common():
        print(f"  {n:3d}  {cause}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
