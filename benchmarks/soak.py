"""Soak: long unattended runs with the noisy operator finish, in memory that does not grow.

A data-generation run drives hundreds of garments with a scripted operator and nobody
watching: it must end (every prompt answered, a wait left unanswered ends the run as failed
after its prompt budget) and must not grow in memory with the garments it has done.

For each seed, a real ``foldtree run --operator noisy --backend dry-run`` subprocess (the
4-step plan, which also exercises resets while defining actions) is sampled every
``--every`` seconds: its resident memory (``/proc/PID/status``: VmRSS, and VmHWM, the peak)
beside the garments it has finished (``run.json``, which the run journals after every
garment). Reported per seed: exit code and status, wall time, garments finished per minute, peak
memory, memory after the first 10 % and at the end of the garments, and the growth per 100
garments (least squares over the samples after the first 10 %, past the start-up), and the
disk the run's ``--out`` takes at the end (episodes, garment records, logs).

Linux only (``/proc``). Run:

    .venv/bin/python benchmarks/soak.py [--garments 500] [--seeds 0 1 2] [--out DIR] \
        [-- RUN_ARGS, e.g. --no-record]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PLAN = ROOT / "plans" / "short_sleeve_top_4step.json"


@dataclass
class Soak:
    seed: int
    garments: int
    code: int | None = None
    status: str = ""
    message: str = ""
    wall_s: float = 0.0
    peak_mb: float = 0.0
    disk_mb: float = 0.0
    #: (garments finished, resident memory [MB]) samples
    samples: list[tuple[int, float]] = field(default_factory=list)

    def rss_at(self, fraction: float) -> float:
        """The first sample at or past ``fraction`` of the garments [MB]."""
        mark = fraction * self.garments
        return next((mb for n, mb in self.samples if n >= mark), self.samples[-1][1])

    def growth_mb_per_100(self) -> float:
        """Least-squares slope of memory over garments, after the first 10 % [MB/100]."""
        tail = [(n, mb) for n, mb in self.samples if n >= 0.1 * self.garments]
        if len({n for n, _ in tail}) < 2:
            return float("nan")
        n, mb = np.array(tail, dtype=float).T
        return float(np.polyfit(n, mb, 1)[0] * 100.0)


def _status_mb(pid: int) -> tuple[float, float] | None:
    """(VmRSS, VmHWM) of ``pid`` [MB], ``None`` once it is gone."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    kb = {
        line.split(":")[0]: float(line.split()[1])
        for line in text.splitlines()
        if line.startswith(("VmRSS:", "VmHWM:"))
    }
    if "VmRSS" not in kb:
        return None
    return kb["VmRSS"] / 1024.0, kb.get("VmHWM", kb["VmRSS"]) / 1024.0


def _disk_mb(out: Path) -> float:
    """What the files under ``out`` take [MB]."""
    return sum(f.stat().st_size for f in out.rglob("*") if f.is_file()) / 1e6


def _finished(out: Path) -> int:
    try:
        return int(json.loads((out / "run.json").read_text())["garments_finished"])
    except (OSError, ValueError, KeyError):
        return 0


def soak(
    seed: int, garments: int, out: Path, *, every_s: float, extra: list[str] | None = None
) -> Soak:
    argv = [sys.executable, "-m", "trees.cli", "run", "--class", "short_sleeve_top"]
    argv += ["--plan", str(PLAN), "--garments", str(garments), "--repeats", "1"]
    argv += ["--operator", "noisy", "--backend", "dry-run", "--seed", str(seed)]
    argv += ["--out", str(out), *(extra or [])]
    result = Soak(seed, garments)
    started = time.monotonic()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    while proc.poll() is None:
        mb = _status_mb(proc.pid)
        if mb is not None:
            result.samples.append((_finished(out), mb[0]))
            result.peak_mb = max(result.peak_mb, mb[1])
        time.sleep(every_s)
    result.wall_s = time.monotonic() - started
    result.code = proc.returncode
    run = json.loads((out / "run.json").read_text())
    result.status, result.message = run["status"], run["message"]
    result.samples.append((int(run["garments_finished"]), result.samples[-1][1]))
    result.disk_mb = _disk_mb(out)
    return result


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--garments", type=int, default=500)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--every", type=float, default=0.5, help="sampling period [s]")
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here")
    ap.add_argument(
        "run_args", nargs="*", help="more `foldtree run` arguments after --, e.g. -- --no-record"
    )
    args = ap.parse_args(argv)
    root = args.out or Path(tempfile.mkdtemp(prefix="foldtree_soak_"))
    print(
        f"soak: {args.garments} garments per seed, noisy operator, dry run, {PLAN.name} "
        f"{' '.join(args.run_args)}"
    )
    head = (
        f"{'seed':>4} {'exit':>4} {'status':<10} {'wall [s]':>9} {'garm/min':>8} "
        f"{'peak [MB]':>9} {'@10% [MB]':>9} {'end [MB]':>9} {'MB/100 garm':>11} {'disk [MB]':>9}"
    )
    print(head)
    results = []
    for seed in args.seeds:
        r = soak(seed, args.garments, root / f"seed{seed}", every_s=args.every, extra=args.run_args)
        results.append(r)
        print(
            f"{r.seed:>4} {r.code!s:>4} {r.status:<10} {r.wall_s:>9.0f} "
            f"{60.0 * r.samples[-1][0] / r.wall_s:>8.1f} {r.peak_mb:>9.0f} {r.rss_at(0.1):>9.0f} "
            f"{r.rss_at(1.0):>9.0f} {r.growth_mb_per_100():>11.2f} {r.disk_mb:>9.0f}",
            flush=True,
        )
        if r.status != "completed":
            print(f"     {r.message}")
    print(f"runs in {root}")
    return 0 if all(r.code == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
