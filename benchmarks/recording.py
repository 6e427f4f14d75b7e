"""What recording the episodes costs: a run's wall time with recording against without.

Goal (issue 14): with recording within 10 % of without. The same PyBullet run (one
garment, the 2-step plan, the oracle operator) is timed with and without recording, in
alternating order, in one process, so the ratio compares like with like; the bytes per episode are
printed too. Besides the wall time, the CPU time of this process and of its children (the
stream renderer, :mod:`baxter.stream_mirror`) is printed: on a loaded machine the wall time
says more about the other programs than about recording, and the CPU times show where the
work went (the renderer's runs on the other core of an idle machine).

    .venv/bin/python benchmarks/recording.py [--pairs N] [--backend pybullet|dry-run]
"""

from __future__ import annotations

import argparse
import io
import resource
import statistics
import sys
import tempfile
import threading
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


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _wait_for_helpers_reaped() -> None:
    """The run's helper processes (renderer, writer) exit after it returns and are reaped in
    the background (``baxter.child_process.reap_in_background``); only then does their CPU
    count among the children's."""
    for thread in threading.enumerate():
        if thread.name.startswith("reap "):
            thread.join(30.0)


def one(backend: str, *, record: bool, seed: int) -> tuple[float, list[int], float, float]:
    """Wall time [s], the episode sizes [bytes], this process's CPU time [s] and its
    children's [s] of one run."""
    with tempfile.TemporaryDirectory() as tmp:
        started = time.monotonic()
        cpu, children = time.process_time(), _children_cpu_s()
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
        _wait_for_helpers_reaped()
        cpu, children = time.process_time() - cpu, _children_cpu_s() - children
        if summary.status != "completed":
            raise SystemExit(f"run {summary.status}: {summary.message}")
        sizes = [p.stat().st_size for p in sorted((Path(tmp) / "episodes").glob("*.mcap"))]
        return wall, sizes, cpu, children


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=2)
    parser.add_argument("--backend", default="pybullet", choices=("pybullet", "dry-run"))
    args = parser.parse_args()
    one(args.backend, record=True, seed=99)  # warm-up: imports, kernels, first render
    ratios: list[tuple[float, float]] = []
    sizes: list[int] = []
    for i in range(args.pairs):
        # the order alternates, so that a machine getting busier or quieter during the
        # benchmark does not always favour the same side
        if i % 2 == 0:
            w_off, _, c_off, _ = one(args.backend, record=False, seed=i)
            w_on, s, c_on, c_child = one(args.backend, record=True, seed=i)
        else:
            w_on, s, c_on, c_child = one(args.backend, record=True, seed=i)
            w_off, _, c_off, _ = one(args.backend, record=False, seed=i)
        ratios.append((w_on / w_off, c_on / c_off))
        sizes += s
        print(
            f"pair {i}: wall without {w_off:.2f} s, with {w_on:.2f} s (ratio {w_on / w_off:.3f}); "
            f"CPU without {c_off:.2f} s, with {c_on:.2f} s (ratio {c_on / c_off:.3f}) "
            f"+ {c_child:.2f} s in the stream renderer"
        )
    wall_ratio = statistics.median(r[0] for r in ratios)
    cpu_ratio = statistics.median(r[1] for r in ratios)
    size_mb = statistics.median(sizes) / 1e6
    print(
        f"{args.backend}: recording/no-recording median ratio over {args.pairs} pairs: wall "
        f"{wall_ratio:.3f} (goal <= 1.10), this process's CPU {cpu_ratio:.3f}; episode size "
        f"median {size_mb:.2f} MB ({min(sizes)}-{max(sizes)} bytes)"
    )


if __name__ == "__main__":
    main()
