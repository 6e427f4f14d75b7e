"""Wall time of the main job on one garment with a 2-step plan: PyBullet vs the dry run.

Goal (issue 4): one garment with a 2-step plan finishes within a minute of wall time on the
2-core machines. The dry run (same tree, same planner, no cloth physics) is the baseline run in
the same process, so the ratio says what the cloth simulation costs.

    .venv/bin/python benchmarks/main_job_one_garment.py [--garments N]
"""

from __future__ import annotations

import argparse
import io
import sys
import tempfile
import time
from pathlib import Path

# benchmarks/skeleton.py would shadow the skeleton package when run as a script
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

from plans.plan import load_plan  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from trees.garment_items import default_items  # noqa: E402
from trees.run import run_main_job  # noqa: E402
from trees.run_options import RunOptions  # noqa: E402

PLAN = Path(__file__).resolve().parents[1] / "plans" / "short_sleeve_top_2step.json"


def one(backend: str, garments: int, seed: int) -> tuple[float, int, int]:
    with tempfile.TemporaryDirectory() as tmp:
        started = time.monotonic()
        summary = run_main_job(
            RunOptions(
                garment_class=GarmentClass.SHORT_SLEEVE_TOP,
                plan=load_plan(PLAN),
                out_dir=Path(tmp),
                items=default_items(garments, seed=seed),
                operator="oracle",
                seed=seed,
                backend=backend,
            ),
            err=io.StringIO(),
        )
        wall = time.monotonic() - started
    folds = [e for o in summary.outcomes for e in o.executed]
    return wall / max(1, len(summary.outcomes)), sum(e.completed for e in folds), len(folds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--garments", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    base, base_ok, base_n = one("dry-run", args.garments, args.seed)
    sim, sim_ok, sim_n = one("pybullet", args.garments, args.seed)
    print(f"dry run : {base:6.1f} s per garment ({base_ok}/{base_n} folds completed)")
    print(f"pybullet: {sim:6.1f} s per garment ({sim_ok}/{sim_n} folds completed)")
    print(f"ratio pybullet / dry run: {sim / base:.1f}x; goal: < 60 s per 2-step garment")


if __name__ == "__main__":
    main()
