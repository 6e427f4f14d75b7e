"""Does watching slow the robot? The tick loop with the tree viewer served, with five browsers
connected versus none, in the same process; and browsers that stop reading.

Each configuration runs Algorithm 1 on dry-run garments (oracle operator, folds walked at
``--time-scale`` of real time so progress events stream while the tree ticks) with the web
server up and the tree log recorded, exactly as ``foldtree run --viewer`` does. The browsers
are event-stream readers in a child process (a browser is another process too): ``5 viewers``
read everything; ``5 viewers, 2 stalled`` has two that connect and never read (tiny receive
buffers), which the server must drop instead of waiting for them.

Measured per configuration: ticks, the mean and p99 time inside ``tree.tick()`` and the mean
tick-loop period (tick + the loop's 5 ms sleep) [ms]; events each reading viewer received;
streams the server dropped. The configurations alternate (none, 5, none, 5, ...) so that load
from other jobs on the machine falls on both; the verdict is the ratio of the mean periods.
Goal: 5 viewers within 5 % of none.

Run: ``.venv/bin/python benchmarks/viewer.py [--rounds 2] [--garments 2] [--time-scale 0.3]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

# Other scripts in benchmarks/ are named like our packages (skeleton.py): keep this directory
# off the import path so that `skeleton` is the package.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [e for e in sys.path if Path(e or ".").resolve() != _HERE]

import numpy as np  # noqa: E402
import py_trees  # noqa: E402
from py_trees.common import Status  # noqa: E402

from baxter.dry_run_backend import DryRunBackend  # noqa: E402
from behaviours.operator_channel import InProcessChannel  # noqa: E402
from plans.operators.oracle import OracleOperator  # noqa: E402
from plans.plan import load_plan  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from trees.algorithm1 import create_root  # noqa: E402
from trees.decision_recorder import RecordingChannel  # noqa: E402
from trees.garment_items import default_items, make_jobs  # noqa: E402
from trees.run_watch import RunWatch, WatchOptions  # noqa: E402
from trees.tree_monitor import TreeMonitor  # noqa: E402

PLAN = _HERE.parent / "plans" / "short_sleeve_top_2step.json"
TICK_PERIOD_S = 0.005

#: The child process: ``readers`` streams that read everything and ``stalled`` that never read;
#: prints the number of events each reader got when its stream ends.
_VIEWERS = textwrap.dedent(
    """
    import selectors, socket, sys
    port, readers, stalled = (int(a) for a in sys.argv[1:4])
    sel = selectors.DefaultSelector()
    keep = []
    def connect(i, small):
        s = socket.socket()
        if small:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
        s.connect(("127.0.0.1", port))
        s.sendall(f"GET /events?role=viewer&client=b{i} HTTP/1.1\\r\\nHost: x\\r\\n\\r\\n".encode())
        return s
    for i in range(readers):
        s = connect(i, False)
        sel.register(s, selectors.EVENT_READ, [0])
    for i in range(stalled):
        keep.append(connect(100 + i, True))
    print("ready", flush=True)
    counts = []
    while sel.get_map():
        for key, _ in sel.select():
            data = key.fileobj.recv(1 << 16)
            if not data:
                sel.unregister(key.fileobj)
                counts.append(key.data[0])
            else:
                key.data[0] += data.count(b"\\nevent: ") + data.startswith(b"event: ")
    print(" ".join(map(str, counts)), flush=True)
    """
)


def run_config(
    out_dir: Path, *, readers: int, stalled: int, garments: int, time_scale: float
) -> dict[str, Any]:
    py_trees.blackboard.Blackboard.clear()
    plan = load_plan(PLAN)
    backend = DryRunBackend(time_scale=time_scale)
    jobs = make_jobs(GarmentClass.SHORT_SLEEVE_TOP, default_items(garments), 1)
    child: list[subprocess.Popen[str]] = []

    def connect(app: Any) -> None:
        if readers + stalled == 0:
            return
        proc = subprocess.Popen(
            [sys.executable, "-c", _VIEWERS, str(app.server.port), str(readers), str(stalled)],
            stdout=subprocess.PIPE,
            text=True,
        )
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        child.append(proc)
        deadline = time.monotonic() + 10
        while app.server.stream_count < readers + stalled and time.monotonic() < deadline:
            time.sleep(0.01)

    watch = RunWatch(
        out_dir, WatchOptions(viewer=True, port=0, on_web_ready=connect), total_garments=len(jobs)
    )
    oracle = OracleOperator(plan)
    inner = InProcessChannel(on_update=oracle.on_update)
    oracle.attach(inner.submit)
    channel = RecordingChannel(inner, on_decision=watch.on_decision, on_update=watch.on_update)
    root = create_root(
        plan=plan,
        jobs=jobs,
        channel=channel,
        backend=backend,
        stage=backend,
        on_garment_done=watch.on_garment_done,
    )
    tree = py_trees.trees.BehaviourTree(root)
    TreeMonitor(tree, channel=channel)
    watch.attach(tree)
    tree.setup(timeout=15.0)
    inside: list[float] = []
    started = time.perf_counter()
    try:
        while root.status not in (Status.SUCCESS, Status.FAILURE):
            t0 = time.perf_counter()
            tree.tick()
            inside.append(time.perf_counter() - t0)
            time.sleep(TICK_PERIOD_S)
        wall = time.perf_counter() - started
        assert watch.app is not None
        dropped = watch.app.server.streams_dropped
    finally:
        tree.shutdown()
        watch.close("completed")
        backend.close()
    counts: list[int] = []
    for proc in child:
        out, _ = proc.communicate(timeout=20)
        counts = [int(c) for c in out.split()]
    a = np.asarray(inside) * 1e3
    return {
        "ticks": len(inside),
        "tick_mean_ms": float(a.mean()),
        "tick_p99_ms": float(np.percentile(a, 99)),
        "period_ms": wall / len(inside) * 1e3,
        "events": counts,
        "dropped": dropped,
        "status": root.status.value,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--garments", type=int, default=2)
    parser.add_argument("--time-scale", type=float, default=0.3)
    args = parser.parse_args()
    configs = {"none": (0, 0), "5 viewers": (5, 0), "5 viewers, 2 stalled": (3, 2)}
    results: dict[str, list[dict[str, Any]]] = {k: [] for k in configs}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for name, (readers, stalled) in configs.items():
                res = run_config(
                    Path(tmp) / f"{r}_{name.replace(' ', '_')}",
                    readers=readers,
                    stalled=stalled,
                    garments=args.garments,
                    time_scale=args.time_scale,
                )
                results[name].append(res)
                print(
                    f"round {r} {name:22s} ticks {res['ticks']:5d}  "
                    f"tick {res['tick_mean_ms']:.3f} ms "
                    f"(p99 {res['tick_p99_ms']:.2f})  period {res['period_ms']:.3f} ms  "
                    f"events/viewer {res['events']}  dropped {res['dropped']}  {res['status']}"
                )
    base = statistics.mean(x["period_ms"] for x in results["none"])
    for name, runs in results.items():
        period = statistics.mean(x["period_ms"] for x in runs)
        tick = statistics.mean(x["tick_mean_ms"] for x in runs)
        print(f"{name:22s} period {period:.3f} ms ({period / base:.3f} x none), tick {tick:.3f} ms")
    ratio = statistics.mean(x["period_ms"] for x in results["5 viewers"]) / base
    print(f"verdict: 5 viewers / none = {ratio:.3f} ({'within' if ratio <= 1.05 else 'OVER'} 5 %)")


if __name__ == "__main__":
    main()
