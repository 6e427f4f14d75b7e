"""Proposal accuracy on synthetic held-out garments, beside the paper's adjacency-only rule.

For every example plan in ``plans/`` (or the plans given), N new garments of its class are
generated (new seeds; rotated within ±30°, rescaled, recoloured, patterned, on varied
backgrounds), skeletonised from the image, and every proposed action is checked against the
ground-truth parts (:func:`plans.proposal_check.action_is_correct`). Both methods run in the
same process on the same skeletons: ``matching`` (:func:`plans.proposal.propose`) and
``adjacency_only`` (the paper's rule, :func:`plans.proposal.propose_by_adjacency`).

Run: ``.venv/bin/python benchmarks/proposal_accuracy.py [--garments N] [PLAN.json ...]``.
Goal: >= 95 % of actions right with ``matching``. The paper's Table I: 25/30 representations,
69/84 proposals (82 %).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# benchmarks/skeleton.py is named like the package: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from plans.plan import load_plan  # noqa: E402
from plans.proposal import REVIEW_BELOW_CONFIDENCE  # noqa: E402
from plans.proposal_eval import HELDOUT_SEED, auroc, evaluate_plans, totals  # noqa: E402
from skeleton.garment_shapes import VARIETIES  # noqa: E402

PLANS_DIR = Path(__file__).resolve().parents[1] / "plans"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("plans", nargs="*", help="plan files (default: plans/*.json)")
    ap.add_argument("--garments", type=int, default=40, help="held-out garments per class")
    ap.add_argument("--seed", type=int, default=HELDOUT_SEED, help="held-out seed root")
    ap.add_argument(
        "--variety",
        choices=VARIETIES,
        default="standard",
        help="the generator's shapes and scenes (extended: wide shorts, flared and pleated "
        "skirts, sleeves along the body, +-180 deg, low contrast, gingham and florals)",
    )
    ap.add_argument(
        "--outline-fit",
        action="store_true",
        help="settle class, way up and class check with the outline models "
        "(SkeletonOptions(outline_fit=True))",
    )
    ap.add_argument(
        "--infer-class",
        action="store_true",
        help="extract the skeletons without their class (the command line's default path)",
    )
    args = ap.parse_args(argv)
    paths = [Path(p) for p in args.plans] or sorted(PLANS_DIR.glob("*.json"))
    plans = [load_plan(p) for p in paths]
    t0 = time.perf_counter()
    scores = evaluate_plans(
        plans,
        garments_per_class=args.garments,
        seed=args.seed,
        variety=args.variety,
        outline_fit=args.outline_fit,
        infer_class=args.infer_class,
    )
    print(
        f"variety {args.variety}, seed root {args.seed}, {args.garments} garments per class, "
        f"outline_fit={args.outline_fit}, infer_class={args.infer_class}"
    )
    wall = time.perf_counter() - t0

    head = (
        f"{'plan':<26} {'steps':>5} {'garm':>5} {'skel fail':>9} | "
        f"{'repr ok (ours/paper)':>21} | {'actions ok (ours / paper rule)':>34} | "
        f"{'skeleton allows':>15} {'ours there':>10}"
    )
    print(head)
    print("-" * len(head))
    for s in scores:
        m, b = s.methods["matching"], s.methods["adjacency_only"]
        print(
            f"{s.plan_name:<26} {s.n_steps:>5} {m.garments:>5} {s.extraction_failures:>9} | "
            f"{m.representations_ok:>9}/{b.representations_ok:<11} | "
            f"{m.actions_ok:>4}/{m.actions:<4} {100 * m.accuracy:5.1f}%  /  "
            f"{b.actions_ok:>4}/{b.actions:<4} {100 * b.accuracy:5.1f}% | "
            f"{100 * m.achievable / max(m.actions, 1):14.1f}% "
            f"{100 * m.accuracy_when_achievable:9.1f}%"
        )
    ok, n = totals(scores, "matching")
    bok, bn = totals(scores, "adjacency_only")
    print("-" * len(head))
    print(f"matching (ours):        {ok}/{n} actions right = {100 * ok / max(n, 1):.1f}%")
    print(f"adjacency only (paper): {bok}/{bn} actions right = {100 * bok / max(bn, 1):.1f}%")
    aok, an = totals(scores, "matching", achievable_only=True)
    print(
        f"skeleton has a node on every needed part for {an}/{n} actions "
        f"({100 * an / max(n, 1):.1f}%); matching gets {aok}/{an} of those right "
        f"({100 * aok / max(an, 1):.1f}%)"
    )
    print("paper Table I (real garments, real robot): 69/84 proposals = 82.1%")
    conf_ok = [c for s in scores for c in s.methods["matching"].confidence_ok]
    conf_bad = [c for s in scores for c in s.methods["matching"].confidence_wrong]
    if conf_ok:
        print(
            f"confidence of right actions: median {np.median(conf_ok):.2f}, "
            f"10th pct {np.percentile(conf_ok, 10):.2f}"
        )
    if conf_bad:
        print(f"confidence of wrong actions: median {np.median(conf_bad):.2f} (n={len(conf_bad)})")
    if conf_ok and conf_bad:
        print(f"confidence AUROC (right vs wrong matched actions): {auroc(conf_ok, conf_bad):.3f}")
        for threshold in (0.5, 0.6, REVIEW_BELOW_CONFIDENCE):
            flagged_bad = sum(c < threshold for c in conf_bad)
            flagged_ok = sum(c < threshold for c in conf_ok)
            print(
                f"  confidence < {threshold}: flags {flagged_bad}/{len(conf_bad)} wrong and "
                f"{flagged_ok}/{len(conf_ok)} right actions"
            )
    t_m = sum(s.methods["matching"].seconds for s in scores)
    t_b = sum(s.methods["adjacency_only"].seconds for s in scores)
    n_calls = sum(s.methods["matching"].garments for s in scores)
    print(
        f"time per proposal: matching {1e3 * t_m / max(n_calls, 1):.2f} ms, adjacency only "
        f"{1e3 * t_b / max(n_calls, 1):.3f} ms (ratio {t_m / max(t_b, 1e-9):.0f}x); "
        f"whole run {wall:.1f} s incl. generation and skeleton extraction"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
