"""What recording the episodes costs: a run's wall time with recording against without.

Goal (issue 14): with recording within 10 % of without. The same PyBullet run (one
garment, the 2-step plan, the oracle operator) is timed with and without recording, in
alternating order, each in a fresh process that first warms up on a dry run, so that the
two runs fold the same cloth: PyBullet's cloth does not fold the same way twice in one
process (a fold leaves state inside PyBullet that changes the next one's contacts; the same
garment took 14-17.5 s of physics from run to run when the runs shared a process), while in
fresh processes with the same history the folded cloth is the same, bit for bit, with and
without recording. The bytes per episode are printed too. Besides the wall time, the CPU time
of the run's process and of its children (the stream renderer, :mod:`baxter.stream_mirror`,
and the episode writer) is printed: on a loaded machine the wall time says more about the
other programs than about recording, and the CPU times show where the work went.

    .venv/bin/python benchmarks/recording.py [--pairs N] [--backend pybullet|dry-run]
"""

from __future__ import annotations

import argparse
import io
import json
import random
import resource
import statistics
import subprocess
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


def _in_fresh_process(backend: str, *, record: bool, seed: int) -> dict[str, object]:
    """:func:`one` in a fresh interpreter (``--one``), after the same dry-run warm-up."""
    argv = [sys.executable, __file__, "--one", "--backend", backend, "--seed", str(seed)]
    done = subprocess.run(
        [*argv, "--record" if record else "--no-record"],
        check=True,
        capture_output=True,
        text=True,
    )
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def _one_here(args: argparse.Namespace) -> None:
    one("dry-run", record=True, seed=99)  # imports, kernels: the same in every process
    wall, sizes, cpu, children = one(args.backend, record=args.record, seed=args.seed)
    print(json.dumps({"wall": wall, "sizes": sizes, "cpu": cpu, "children": children}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--pairs", type=int, default=6, help="alternating pairs (a pair alone varies by +-15-30 %%)"
    )
    parser.add_argument("--backend", default="pybullet", choices=("pybullet", "dry-run"))
    parser.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--record", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.one:
        _one_here(args)
        return
    ratios: list[tuple[float, float]] = []
    sizes: list[int] = []
    for i in range(args.pairs):
        # the order alternates, so that a machine getting busier or quieter during the
        # benchmark does not always favour the same side
        order = (False, True) if i % 2 == 0 else (True, False)
        got = {rec: _in_fresh_process(args.backend, record=rec, seed=i) for rec in order}
        off, on = got[False], got[True]
        w_off, w_on = float(off["wall"]), float(on["wall"])  # type: ignore[arg-type]
        c_off, c_on = float(off["cpu"]), float(on["cpu"])  # type: ignore[arg-type]
        ratios.append((w_on / w_off, c_on / c_off))
        sizes += list(on["sizes"])  # type: ignore[call-overload]
        print(
            f"pair {i}: wall without {w_off:.2f} s, with {w_on:.2f} s (ratio {w_on / w_off:.3f}); "
            f"CPU without {c_off:.2f} s, with {c_on:.2f} s (ratio {c_on / c_off:.3f}) "
            f"+ {float(on['children']):.2f} s in the helper processes",  # type: ignore[arg-type]
            flush=True,
        )
    wall_ratio = statistics.median(r[0] for r in ratios)
    cpu_ratio = statistics.median(r[1] for r in ratios)
    low, high = _median_interval([r[0] for r in ratios])
    size_mb = statistics.median(sizes) / 1e6
    print(
        f"{args.backend}: recording/no-recording median ratio over {args.pairs} pairs: wall "
        f"{wall_ratio:.3f} (goal <= 1.10; 90 % bootstrap interval {low:.3f}-{high:.3f}), this "
        f"process's CPU {cpu_ratio:.3f}; episode size median {size_mb:.2f} MB "
        f"({min(sizes)}-{max(sizes)} bytes)"
    )


def _median_interval(values: list[float], *, resamples: int = 2000) -> tuple[float, float]:
    """A 90 % bootstrap interval of the median of ``values``: a pair varies by +-15-30 % on
    these machines (their speed moves), so the median of a few pairs is itself uncertain."""
    rng = random.Random(0)
    medians = sorted(
        statistics.median(rng.choices(values, k=len(values))) for _ in range(resamples)
    )
    return medians[int(0.05 * resamples)], medians[int(0.95 * resamples) - 1]


if __name__ == "__main__":
    main()
