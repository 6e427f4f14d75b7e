"""``foldtree bridge`` (relay a headset to ROS 2) and ``foldtree headset-sim`` (a simulated
headset driving an operator model over TCP). Only the standard library is imported here."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import threading
from typing import Any

log = logging.getLogger(__name__)


def _add_address(parser: argparse.ArgumentParser, *, host_help: str) -> None:
    parser.add_argument("--host", default="127.0.0.1", help=host_help)
    parser.add_argument("--port", type=int, default=10000, help="TCP port (default 10000)")
    parser.add_argument(
        "--secret",
        default=os.environ.get("FOLDTREE_HEADSET_SECRET"),
        help="shared secret (default: $FOLDTREE_HEADSET_SECRET; none = no authentication)",
    )


def _stop_on_signals() -> threading.Event:
    stop = threading.Event()

    def handler(signum: int, frame: Any) -> None:
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, handler)
    return stop


def _run_bridge(args: argparse.Namespace) -> int:
    from vr_bridge.relay import BridgeRelay
    from vr_bridge.server import ServerConfig

    config = ServerConfig(host=args.host, port=args.port, secret=args.secret)
    stop = _stop_on_signals()
    with BridgeRelay(config) as relay:
        log.warning("foldtree bridge: headset relay on %s:%d", args.host, relay.port)
        stop.wait()
    return 0


def _run_headset_sim(args: argparse.Namespace) -> int:
    from plans.operators.factory import make_operator
    from skeleton.errors import InputError
    from vr_bridge.headset_sim import HeadsetConnectionError, HeadsetSimulator

    name = args.operator.strip().split(":", 1)[0].lower()
    if name in ("oracle", "noisy") and args.plan is None:
        raise InputError(
            f"--operator {args.operator} judges the robot's proposals against the exemplary "
            "plan: give --plan PLAN.json (the plan `foldtree run` uses)"
        )
    model = make_operator(args.operator, rng_seed=args.seed, plan=args.plan)
    sim = HeadsetSimulator(
        model,
        host=args.host,
        port=args.port,
        secret=args.secret,
        subscribe_camera=not args.no_camera,
    )
    stop = _stop_on_signals()
    give_up = None if args.give_up_after < 0 else args.give_up_after
    reached = sim.run(stop=stop, give_up_after_s=give_up)
    if not reached and sim.connects == 0:
        # Never connected: a wrong --port/--host, not the normal end of a run (the bridge
        # going away after the experiment), so say so and fail.
        raise HeadsetConnectionError(
            f"no bridge reachable at {args.host}:{args.port} for {give_up} s; start "
            "`foldtree run --headset` or `foldtree bridge` first, or check --host/--port"
        )
    log.warning(
        "foldtree headset-sim: %d decisions sent (%d of them re-sent after a reconnect) over "
        "%d connection(s)",
        sim.decisions_sent,
        sim.decisions_resent,
        sim.connects,
    )
    return 0


def register(subparsers: Any) -> None:
    bridge = subparsers.add_parser(
        "bridge",
        help="relay a VR headset (Unity ROS-TCP-Connector) to ROS 2 topics",
        description="A ROS 2 node that joins the headset to the foldtree ROS 2 topics, so that "
        "headset, tree and robot can run on different machines.",
    )
    _add_address(bridge, host_help="address to listen on (default 127.0.0.1, loopback only)")
    bridge.set_defaults(handler=_run_bridge)

    sim = subparsers.add_parser(
        "headset-sim",
        help="a simulated headset: an operator model connected over the headset protocol",
        description="Connects to `foldtree run --headset` (or `foldtree bridge`) like the Unity "
        "app does and lets an operator model press the buttons; reconnects when the bridge "
        "goes away.",
    )
    _add_address(sim, host_help="bridge address (default 127.0.0.1)")
    sim.add_argument(
        "--operator",
        required=True,
        help="oracle | noisy[:OPTIONS] | replay:FILE",
    )
    sim.add_argument("--plan", default=None, help="exemplary plan JSON (oracle and noisy)")
    sim.add_argument("--seed", type=int, default=0, help="seed of the noisy operator")
    sim.add_argument("--no-camera", action="store_true", help="do not subscribe to the camera")
    sim.add_argument(
        "--give-up-after",
        type=float,
        default=10.0,
        help="exit when the bridge stays unreachable this long [s] (negative: never)",
    )
    sim.set_defaults(handler=_run_headset_sim)
