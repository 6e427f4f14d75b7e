"""``foldtree run``, ``foldtree experiment table1`` and ``foldtree tree render``.

Only the standard library is imported at module level (``foldtree --help`` stays instant).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from trees.episodes.options import add_recording_arguments, recording_options
from trees.exit_codes import EXIT_BY_STATUS

FORMATS = ("ascii", "dot", "svg")
WEB_PORT = 8765


def register(subparsers: Any) -> None:
    """Add ``run``, ``experiment table1`` and ``tree render`` to the ``foldtree`` dispatcher."""
    _register_run(subparsers)
    _register_experiment(subparsers)
    _register_viewer(subparsers)
    _register_tree(subparsers)


def _register_run(subparsers: Any) -> None:
    run = subparsers.add_parser(
        "run",
        help="run Algorithm 1 (the main job) on generated garments and write a Table-I report",
        description=(
            "Run the paper's Algorithm 1 as a behaviour tree on N generated garments of a class "
            "(differing in size, colour, pattern and pose), each folded R times, with a "
            "simulated operator or the VR headset; writes DIR/report.md, DIR/report.csv, "
            "per-garment results and before/after images, and DIR/decisions.jsonl."
        ),
    )
    run.add_argument("--class", dest="garment_class", required=True, help="garment class")
    run.add_argument("--plan", required=True, type=Path, help="folding plan JSON")
    run.add_argument("--garments", type=int, default=1, help="number of items (default 1)")
    run.add_argument("--repeats", type=int, default=1, help="repetitions per item (default 1)")
    run.add_argument(
        "--operator",
        default=None,
        help="oracle | noisy[:mistake=P,delay=A-B,disconnect=RATE,disconnect_s=A-B] | "
        "replay:FILE | console (a person in the browser; default oracle; not with --headset)",
    )
    run.add_argument(
        "--console-host", default="127.0.0.1", help="operator console address (default loopback)"
    )
    run.add_argument(
        "--console-port", type=int, default=None, help=f"operator console port (default {WEB_PORT})"
    )
    run.add_argument(
        "--viewer", action="store_true", help="serve the live tree viewer (URL printed at start)"
    )
    run.add_argument(
        "--viewer-port",
        type=int,
        default=None,
        help=f"tree viewer port (default {WEB_PORT}; the console's when both are served)",
    )
    run.add_argument(
        "--break-at",
        action="append",
        default=[],
        metavar="NAME",
        help="pause before the node NAME starts (repeatable; continue from the viewer page)",
    )
    run.add_argument(
        "--force-result",
        action="append",
        default=[],
        metavar="NAME=STATUS",
        help="dry run only: the next time NAME is about to run it ends with STATUS (FAILURE or "
        "SUCCESS) instead, to test the tree's other branches (repeatable)",
    )
    run.add_argument("--out", required=True, type=Path, help="output folder")
    run.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out (after a STOP, a failure, Ctrl-C, SIGTERM or a crash): "
        "keep the garments it finished and their decisions, fold the rest; give the same "
        "--class/--plan/--garments/--repeats/--seed/--backend/--operator",
    )
    run.add_argument(
        "--replay-anyway",
        action="store_true",
        help="with --operator replay:FILE, replay decisions recorded by a run with other "
        "settings (other garments: stale pixel coordinates) instead of refusing",
    )
    run.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    run.add_argument(
        "--backend",
        choices=("pybullet", "dry-run", "ros"),
        default="pybullet",
        help="executor: the PyBullet simulation (default), the dry run, or a real robot over "
        "ROS 2 (ros, with --cell)",
    )
    run.add_argument(
        "--cell",
        type=Path,
        default=None,
        help="a real cell's file (cells/example.toml): with --backend ros the robot it names, "
        "with --backend dry-run a rehearsal behind its camera; a person lays the garments",
    )
    run.add_argument(
        "--garment-placed",
        choices=("operator", "enter", "auto"),
        default=None,
        help="with --cell: who confirms a garment was laid: the operator (headset), Enter on "
        "this terminal, or auto (at once: a fake camera); default: the cell's staging.confirm",
    )
    run.add_argument(
        "--show-tree",
        nargs="?",
        const="full",
        choices=("full", "compact"),
        default=None,
        help="print the tree when it changes: the whole tree (default), or --show-tree=compact: "
        "the tip and its ancestors, one line per change",
    )
    run.add_argument("--headset", action="store_true", help="operator = VR headset bridge")
    run.add_argument(
        "--headset-relay",
        action="store_true",
        help="operator = VR headset reached over ROS 2 through 'foldtree bridge' (relay mode: "
        "headset, tree and robot may run on different machines)",
    )
    run.add_argument("--host", default="127.0.0.1", help="headset bridge address")
    run.add_argument("--port", type=int, default=10000, help="headset bridge port")
    run.add_argument(
        "--wait-timeout",
        type=float,
        default=None,
        metavar="S",
        help="seconds of connected time each operator wait allows (default: 60 s, 120 s for "
        "defining an action, 300 s for a new plan; with a scripted operator 60 s, and at "
        "most 3 prompts per wait before the run fails)",
    )
    run.add_argument(
        "--on-timeout",
        choices=("retry_prompt", "fail"),
        default="retry_prompt",
        help="what a wait does on timeout: prompt again (default) or fail the run",
    )
    add_recording_arguments(run)
    run.set_defaults(handler=_run)


def _register_experiment(subparsers: Any) -> None:
    exp = subparsers.add_parser("experiment", help="reproduce the paper's experiments")
    exp_sub = exp.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)
    t1 = exp_sub.add_parser(
        "table1", help="Table I (automatic folding execution) in simulation, beside the paper"
    )
    t1.add_argument("--out", required=True, type=Path, help="output folder")
    t1.add_argument("--repeats", type=int, default=3, help="repetitions per item (default 3)")
    t1.add_argument("--operator", default="oracle", help="operator spec (default oracle)")
    t1.add_argument(
        "--backend", choices=("pybullet", "dry-run"), default=None, help="default pybullet"
    )
    t1.add_argument("--seed", type=int, default=0)
    t1.add_argument("--plans-dir", type=Path, default=None, help="folder of the plan files")
    t1.add_argument(
        "--photos",
        type=Path,
        default=None,
        metavar="DIR",
        help="run on the labelled photos of DIR instead (manifest.csv, keypoints.csv, "
        "boxes.csv, a folder per class): the dry-run robot, a plan defined on one reference "
        "photo per class, the oracle judging by the labels; each photo once",
    )
    add_recording_arguments(t1)
    t1.set_defaults(handler=_table1)


def _register_viewer(subparsers: Any) -> None:
    viewer = subparsers.add_parser(
        "viewer",
        help="serve the tree viewer on a finished run's tree log",
        description="Serve the tree viewer page on the tree log of a run folder "
        "(DIR/tree_log.jsonl): scrub, step and play the run's timeline.",
    )
    viewer.add_argument(
        "run_dir", type=Path, metavar="RUN_DIR", help="a 'foldtree run --out' folder"
    )
    viewer.add_argument("--host", default="127.0.0.1", help="address (default loopback)")
    viewer.add_argument("--port", type=int, default=WEB_PORT, help=f"port (default {WEB_PORT})")
    viewer.set_defaults(handler=_viewer)


def _register_tree(subparsers: Any) -> None:
    tree = subparsers.add_parser("tree", help="inspect the behaviour tree")
    tree_sub = tree.add_subparsers(dest="tree_command", metavar="SUBCOMMAND", required=True)
    render = tree_sub.add_parser("render", help="render the Algorithm 1 tree")
    render.add_argument("--format", choices=FORMATS, default="ascii", help="default ascii")
    render.add_argument("--out", type=Path, default=None, help="file (default stdout)")
    render.set_defaults(handler=_render)


def _run(args: argparse.Namespace) -> int:
    from plans.plan import load_plan
    from skeleton.errors import InputError
    from skeleton.garment_classes import parse_garment_class
    from trees.garment_items import default_items, laid_items
    from trees.run import run_main_job
    from trees.run_options import RunOptions

    watch = _watch_options(args)
    if (args.headset or args.headset_relay) and args.operator:
        raise InputError("--operator and --headset exclude each other (the headset operates)")
    if args.headset and args.headset_relay:
        raise InputError("--headset (embedded bridge) and --headset-relay exclude each other")
    garment_class = parse_garment_class(args.garment_class)
    if args.garments < 1:
        raise InputError(f"--garments must be >= 1, got {args.garments}")
    if not 0 <= args.port <= 65535:
        raise InputError(f"--port must be in 0..65535, got {args.port}")
    plan = load_plan(args.plan)
    cell = None
    if args.cell is not None:
        from baxter.cell import load_cell

        cell = load_cell(args.cell)
    elif args.garment_placed is not None:
        raise InputError("--garment-placed needs --cell (garments are laid by a person there)")
    timeouts = None
    if args.wait_timeout is not None or args.on_timeout != "retry_prompt":
        from behaviours.operator_waits import TimeoutPolicy
        from trees.algorithm1 import WaitTimeouts

        if args.wait_timeout is not None and not args.wait_timeout > 0:
            raise InputError(f"--wait-timeout must be > 0 s, got {args.wait_timeout}")
        timeouts = WaitTimeouts.uniform(
            TimeoutPolicy(args.wait_timeout or 60.0, on_timeout=args.on_timeout)
        )
    summary = run_main_job(
        RunOptions(
            garment_class=garment_class,
            plan=plan,
            out_dir=args.out,
            items=laid_items(args.garments)
            if cell is not None
            else default_items(args.garments, seed=args.seed),
            repeats=args.repeats,
            operator=None
            if args.headset or args.headset_relay or watch.console
            else (args.operator or "oracle"),
            seed=args.seed,
            backend=args.backend,
            show_tree=args.show_tree or False,
            headset=args.headset,
            headset_relay=args.headset_relay,
            host=args.host,
            port=args.port,
            timeouts=timeouts,
            resume=args.resume,
            watch=watch,
            recording=recording_options(args),
            replay_anyway=args.replay_anyway,
            cell=cell,
            garment_placed=args.garment_placed,
        )
    )
    sys.stdout.write(
        f"{summary.status}: {summary.message}; {len(summary.outcomes)} garment(s) in "
        f"{summary.wall_time_s:.1f} s; report: {summary.out_dir / 'report.md'}\n"
    )
    return EXIT_BY_STATUS[summary.status]


def _watch_options(args: argparse.Namespace) -> Any:
    """The viewer, console and debugger flags of ``foldtree run``, checked."""
    from skeleton.errors import InputError
    from trees.run_watch import WatchOptions

    console = args.operator == "console"
    ports = {p for p in (args.viewer_port, args.console_port if console else None) if p is not None}
    if len(ports) > 1:
        raise InputError(
            "the tree viewer and the operator console share one web server: give one port "
            f"(--viewer-port {args.viewer_port} and --console-port {args.console_port} differ)"
        )
    port = ports.pop() if ports else WEB_PORT
    if not 0 <= port <= 65535:
        raise InputError(f"the web port must be in 0..65535, got {port}")
    if args.console_port is not None and not console:
        raise InputError("--console-port needs --operator console")
    force = []
    for spec in args.force_result:
        name, sep, status = spec.rpartition("=")
        if not sep or not name or status.upper() not in ("FAILURE", "SUCCESS"):
            raise InputError(
                f"--force-result {spec!r}: give NAME=FAILURE or NAME=SUCCESS (NAME as in "
                "'foldtree tree render')"
            )
        force.append((name, status.upper()))
    return WatchOptions(
        viewer=args.viewer,
        host=args.console_host if console else "127.0.0.1",
        port=port,
        console=console,
        break_at=tuple(args.break_at),
        force=tuple(force),
        allow_forcing=args.backend == "dry-run",
    )


def _viewer(args: argparse.Namespace) -> int:
    import time

    from trees.recorded_viewer import serve_recording

    app = serve_recording(args.run_dir, host=args.host, port=args.port)
    sys.stdout.write(f"tree viewer of {args.run_dir}: {app.url('/viewer')} (Ctrl-C to stop)\n")
    sys.stdout.flush()
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        return 0
    finally:
        app.close()


def _table1(args: argparse.Namespace) -> int:
    from skeleton.errors import InputError
    from trees.experiment import PLANS_DIR, run_table1

    if args.repeats < 1:
        raise InputError(f"--repeats must be >= 1, got {args.repeats}")
    if args.photos is not None:
        return _table1_photos(args)
    result = run_table1(
        args.out,
        repeats=args.repeats,
        operator=args.operator,
        backend_name=args.backend or "pybullet",
        seed=args.seed,
        plans_dir=args.plans_dir or PLANS_DIR,
        recording=recording_options(args),
    )
    return _print_table1(result.table, result.wall_time_s, result.status, result.message, args.out)


def _print_table1(table: str, wall_time_s: float, status: str, message: str, out: Path) -> int:
    """A Table I experiment's table, wall time and end on stdout; its exit code."""
    sys.stdout.write(table + "\n")
    sys.stdout.write(f"wall time {wall_time_s / 60:.1f} min; report: {out / 'report.md'}\n")
    if status != "completed":
        sys.stdout.write(f"{status}: {message}\n")
    return EXIT_BY_STATUS[status]


def _table1_photos(args: argparse.Namespace) -> int:
    from skeleton.errors import InputError
    from trees.photo_experiment import run_table1_photos

    if args.backend not in (None, "dry-run"):
        raise InputError(
            f"--photos runs on the dry-run robot (a photo cannot be folded), not --backend "
            f"{args.backend}; leave --backend out"
        )
    if args.plans_dir is not None:
        raise InputError("--photos defines its plans on the photos; leave --plans-dir out")
    if not args.photos.is_dir():
        raise InputError(f"--photos {str(args.photos)!r} is not a folder of labelled photos")
    result = run_table1_photos(
        args.photos, args.out, operator=args.operator, recording=recording_options(args)
    )
    return _print_table1(result.table, result.wall_time_s, result.status, result.message, args.out)


def _render(args: argparse.Namespace) -> int:
    from trees.tree_render import render_tree

    text = render_tree(args.format)
    if args.out is None:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    else:
        from skeleton.errors import InputError
        from trees.report import write_atomic

        if args.out.is_dir():
            raise InputError(f"--out {str(args.out)!r} is a directory; give a file name")
        try:
            write_atomic(args.out, text)
        except OSError as exc:
            # an unwritable --out is bad input, named with its reason
            raise InputError(
                f"--out {str(args.out)!r}: cannot write: {exc.strerror or exc}"
            ) from None
        sys.stdout.write(f"wrote {args.out}\n")
    return 0
