"""How often the example plans find a credible match on real garment photos.

The photos (CC0, ``../shared/data/real_garments``) have no part labels, so this measures the
*representation* rate only, like the first accuracy column of the paper's Table I: for each
photo of a class with an example plan, the skeleton is extracted with that class and the plan is
proposed with the matcher and with the paper's adjacency-only rule (same process, same
skeletons). A "mismatch" means no credible node for some part the plan needs (the reason is
printed with ``-v``), which on product photos is often a real difference (sleeves hanging down).

Run: ``.venv/bin/python benchmarks/proposal_real_photos.py [-v] [--photos DIR]``.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from pathlib import Path

# benchmarks/skeleton.py is named like the package: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

from plans.plan import load_plan  # noqa: E402
from plans.proposal import propose, propose_by_adjacency  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.pipeline import extract_skeleton, load_image  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PHOTOS = REPO.parent / "shared" / "data" / "real_garments"
#: Photo folder class -> example plan.
PLAN_OF_CLASS = {
    "tshirt": "short_sleeve_top_2step",
    "longsleeve": "long_sleeve_top_3step",
    "pants": "trousers_2step",
    "shorts": "shorts_2step",
    "skirt": "skirt_1step",
}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--photos", type=Path, default=PHOTOS, help="folder with manifest.csv")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every mismatch reason")
    args = ap.parse_args(argv)
    manifest = args.photos / "manifest.csv"
    if not manifest.is_file():
        print(f"no photos: {manifest} not found", file=sys.stderr)
        return 2
    plans = {c: load_plan(REPO / "plans" / f"{p}.json") for c, p in PLAN_OF_CLASS.items()}
    counts: dict[str, list[int]] = {c: [0, 0, 0, 0] for c in plans}
    with open(manifest, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["class"] in plans]
    for row in rows:
        plan, c = plans[row["class"]], counts[row["class"]]
        c[0] += 1
        try:
            sk = extract_skeleton(
                load_image(args.photos / row["file"]), garment_class=plan.garment_class
            )
        except FoldtreeError as exc:
            c[3] += 1
            if args.verbose:
                print(f"  {row['file']}: no skeleton: {exc}")
            continue
        ours = propose(plan, sk)
        c[1] += ours.representation == "matched"
        c[2] += propose_by_adjacency(plan, sk).representation == "matched"
        if args.verbose and ours.representation == "mismatch":
            print(f"  {row['file']}: {ours.reason}")
    print(
        f"{'photos':<11} {'plan':<24} {'n':>3} {'matched (ours)':>15} "
        f"{'adjacency only':>15} {'no skeleton':>12}"
    )
    for cls, (n, m, b, f) in counts.items():
        print(f"{cls:<11} {PLAN_OF_CLASS[cls]:<24} {n:>3} {m:>15} {b:>15} {f:>12}")
    n_all = sum(c[0] for c in counts.values())
    print(
        f"total: ours {sum(c[1] for c in counts.values())}/{n_all}, adjacency only "
        f"{sum(c[2] for c in counts.values())}/{n_all} (paper Table I: 25/30 representations)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
