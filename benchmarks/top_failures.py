"""Where the top plans fail on generated garments: one line per garment, per part errors.

For each short- and long-sleeved garment of the given seed roots (class given, segmented
from the image), prints the plan outcomes, the rule's parts' distance from the ground truth
and the outline model's reading's distance (garment sizes), and the failure mode: no
skeleton, a class-check or node mismatch, or a part off. Tune-set diagnosis only.

Run: ``.venv/bin/python benchmarks/top_failures.py --seeds 1000 2000 [--garments 40]``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections import Counter
from pathlib import Path

sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from plans.plan import load_plan  # noqa: E402
from plans.proposal import propose  # noqa: E402
from plans.proposal_check import action_is_correct  # noqa: E402
from plans.proposal_eval import heldout_garment_rng  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from skeleton.pipeline import extract_skeleton  # noqa: E402
from skeleton.synthetic import generate_garment  # noqa: E402

PLANS_DIR = Path(__file__).resolve().parents[1] / "plans"
PLAN_FILES = {
    GarmentClass.LONG_SLEEVE_TOP: ["long_sleeve_top_3step.json"],
    GarmentClass.SHORT_SLEEVE_TOP: ["short_sleeve_top_2step.json", "short_sleeve_top_4step.json"],
}
SHORT_NAMES = {
    "neck": "nk",
    "left_sleeve_end": "ls",
    "right_sleeve_end": "rs",
    "chest": "ch",
    "hem": "hm",
}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1000])
    ap.add_argument("--garments", type=int, default=40)
    ap.add_argument("--cls", choices=["long", "short", "both"], default="both")
    args = ap.parse_args(argv)
    classes = [c for c in PLAN_FILES if args.cls == "both" or c.value.startswith(args.cls)]
    modes: Counter[str] = Counter()
    totals: Counter[str] = Counter()
    for seed in args.seeds:
        for cls in classes:
            plans = [load_plan(PLANS_DIR / f) for f in PLAN_FILES[cls]]
            for k in range(args.garments):
                g = generate_garment(
                    cls, heldout_garment_rng(cls, k, seed=seed), variety="extended"
                )
                size = float(np.sqrt(np.count_nonzero(g.mask)))
                tag = f"{seed} {cls.value[:5]} #{k:02d} rot{g.rotation_deg:+5.0f} {g.pattern[:6]:6}"
                try:
                    sk = extract_skeleton(g.image_rgb, garment_class=cls)
                except FoldtreeError as exc:
                    print(f"{tag} NOSKEL {exc}")
                    modes[f"{cls.value[:5]} noskel"] += sum(len(p.actions) for p in plans)
                    for p in plans:
                        totals[p.name] += 0
                    continue
                errs = []
                for part, gt in g.parts_xy.items():
                    nd = sk.node_by_part(part)
                    e = np.nan if nd is None else np.hypot(*np.subtract(nd.xy, gt)) / size
                    m = sk.outline_parts_xy.get(part)
                    em = np.nan if m is None else np.hypot(*np.subtract(m, gt)) / size
                    errs.append(f"{SHORT_NAMES[part]} {e:.2f}/{em:.2f}")
                outs = []
                for p in plans:
                    pr = propose(p, sk)
                    if pr.representation != "matched":
                        outs.append(f"{p.name[-5:]} MISMATCH({pr.reason[:60]})")
                        modes[f"{cls.value[:5]} mismatch"] += len(p.actions)
                        continue
                    ok = [
                        action_is_correct(p, a, g.parts_xy, size, frame=sk.frame)
                        for a in pr.actions
                    ]
                    totals[p.name] += sum(ok)
                    marks = " ".join(
                        f"{'+' if o else 'x'}{a.confidence:.2f}"
                        for o, a in zip(ok, pr.actions, strict=True)
                    )
                    outs.append(f"{p.name[-5:]} {sum(ok)}/{len(ok)} [{marks}]")
                    if not all(ok):
                        modes[f"{cls.value[:5]} wrong action"] += len(ok) - sum(ok)
                print(
                    f"{tag} shape={sk.shape_class.value if sk.shape_class else None} "
                    f"{' '.join(outs)} | {' '.join(errs)}"
                )
    print(dict(totals))
    print(dict(modes))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
