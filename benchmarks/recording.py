"""What recording the episodes costs: a run's wall time with recording against without.

Goal (issue 14): with recording within 10 % of without. The same PyBullet run (one
garment, the 2-step plan, the oracle operator) is timed with and without recording,
alternating, in one process, so the ratio compares like with like; the bytes per episode and
the messages per second of the clock are printed too.

    .venv/bin/python benchmarks/recording.py [--pairs N] [--backend pybullet|dry-run]
"""

from __future__ import annotations

import argparse
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

# benchmarks/skeleton.py would shadow the skeleton package when run as a script
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

from plans.plan import load_plan  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from trees.episodes.options import RecordingOptions  # noqa: E402
from trees.garment_items import default_items  # noqa: E402
from trees.run import run_main_job  # noqa: E402
from trees.run_options import RunOptions  # noqa: E402

PLAN = Path(__file__).resolve().parents[1] / "plans" / "short_sleeve_top_2step.json"


def one(backend: str, *, record: bool, seed: int) -> tuple[float, list[int], float]:
    """Wall time [s], the episode sizes [bytes] and the recorded span [s] of one run."""
    with tempfile.TemporaryDirectory() as tmp:
        started = time.monotonic()
        summary = run_main_job(
            RunOptions(
                garment_class=GarmentClass.SHORT_SLEEVE_TOP,
                plan=load_plan(PLAN),
                out_dir=Path(tmp),
                items=default_items(1, seed=seed),
                operator="oracle",
                seed=seed,
                backend=backend,
                recording=RecordingOptions(record=record),
            ),
            err=io.StringIO(),
        )
        wall = time.monotonic() - started
        if summary.status != "completed":
            raise SystemExit(f"run {summary.status}: {summary.message}")
        sizes = [p.stat().st_size for p in sorted((Path(tmp) / "episodes").glob("*.mcap"))]
        return wall, sizes, summary.outcomes[0].duration_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=2)
    parser.add_argument("--backend", default="pybullet", choices=("pybullet", "dry-run"))
    args = parser.parse_args()
    one(args.backend, record=True, seed=99)  # warm-up: imports, kernels, first render
    on: list[float] = []
    off: list[float] = []
    sizes: list[int] = []
    for i in range(args.pairs):
        w_off, _, _ = one(args.backend, record=False, seed=i)
        w_on, s, _ = one(args.backend, record=True, seed=i)
        off.append(w_off)
        on.append(w_on)
        sizes += s
        print(f"pair {i}: without {w_off:.2f} s, with {w_on:.2f} s, ratio {w_on / w_off:.3f}")
    ratio = statistics.median(a / b for a, b in zip(on, off, strict=True))
    size_mb = statistics.median(sizes) / 1e6
    print(
        f"{args.backend}: recording/no-recording wall time median ratio {ratio:.3f} over "
        f"{args.pairs} pairs (goal <= 1.10); episode size median {size_mb:.2f} MB "
        f"({min(sizes)}-{max(sizes)} bytes)"
    )


if __name__ == "__main__":
    main()
