"""VR bridge latency and camera throughput, beside a plain-socket baseline in the same process.

Measured:

* ``socket echo``: the baseline, a loopback TCP round trip of an 8-byte frame through a plain
  Python echo thread (what the OS and interpreter cost, nothing of ours).
* ``embedded decision``: a Unity-style frame (button press, ``std_msgs/UInt64``) sent by the
  headset client -> bridge server -> ``DecisionInbox`` -> the tree's ``poll()`` sees it.
* ``relay decision`` (``--relay``): headset -> relay -> ROS 2 (DDS, loopback) ->
  ``RosOperatorChannel.poll()``.
* ``camera``: 640x480 frames published by the tree at 30 fps (JPEG-encoded in the bridge's
  outbox thread), received by one headset; dropped = published - received. Then the same
  flat out, for the headroom.

Reference (paper setup, Unity's stock endpoint + DDS): topic round trip p50 1.5 ms, p99 8.9 ms;
service call p50 8.7 ms, p99 22 ms. Goal embedded: decisions p50 <= 0.5 ms, p99 <= 2 ms;
30 fps with no dropped frame for one headset.

* ``decision + camera``: decisions while a second connection receives the 30 fps camera
  stream (encoder thread, camera frames and decisions share the GIL and the loop thread).

Where the p99 tail comes from (measured on the shared 2-core box, load ~3.5): in the slow
samples the frame reaches ``data_received`` within ~0.08 ms and the bridge's handling takes
~0.07 ms; the rest is the polling thread waking late from its sleep (OS scheduling), not GC
(no slow sample overlapped a collection) and not Nagle (TCP_NODELAY on both ends). A tree
thread that computes without sleeping holds the GIL, and the bridge thread then waits for the
interpreter's 5 ms switch interval (``sys.getswitchinterval()``) per hand-off.

Measured for interface version 2 (2026-12, this repository's shared 2-core box at load ~8,
n=2000 per path, main before and this code after, run back to back): embedded decision p50
0.260 -> 0.184 ms, p99 8.0 -> 8.0 ms (the plain socket echo beside it: p99 2.4-3.4 ms, so the
tail is the machine's); relay decision p50 7.6 -> 4.4 ms, p99 44 -> 17 ms. Interface 2 decodes
decision records and writes ``next_seq`` without rclpy (``vr_bridge.record_cdr``): rclpy took
~45 us to deserialize a record, the hand-written reader ~10 us.

The bridge's decision rate limit (20/s per connection, bursts of 64) is raised here: the
benchmark measures the path of one decision, and sends thousands back to back. Every decision
names the prompt shown (as a headset does), so the prompt check runs on each.

Run: ``.venv/bin/python benchmarks/bridge.py [--n 2000] [--camera-s 5] [--relay]``.
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
import threading
import time
from pathlib import Path

# Other scripts in benchmarks/ are named like our packages (skeleton.py): keep this directory
# off the import path so that `skeleton` is the package.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [e for e in sys.path if Path(e or ".").resolve() != _HERE]

import numpy as np  # noqa: E402

from plans.dialogue import (  # noqa: E402
    CameraImageUpdate,
    Decision,
    DecisionKind,
    PromptUpdate,
    WaitingFor,
)
from vr_bridge import headset_interface as hi  # noqa: E402
from vr_bridge import protocol as p  # noqa: E402
from vr_bridge.embedded import HeadsetChannel  # noqa: E402
from vr_bridge.headset_sim import HeadsetClient  # noqa: E402
from vr_bridge.server import ServerConfig  # noqa: E402

#: No rate limit in the way of a latency measurement (see the module docstring).
UNLIMITED = {"decision_rate_hz": 1e9, "decision_burst": 10**9}


def open_channel() -> HeadsetChannel:
    return HeadsetChannel(ServerConfig(port=0, **UNLIMITED))  # type: ignore[arg-type]


def show_prompt(channel: object) -> int:
    """Publish a prompt on ``channel`` as a wait does; returns the id decisions must name."""
    pid = int(channel.new_prompt_id())  # type: ignore[attr-defined]
    channel.publish(PromptUpdate(0, 0, WaitingFor.PROPOSE_REQUEST, prompt_id=pid))  # type: ignore[attr-defined]
    return pid


def pct(samples_s: list[float]) -> tuple[float, float]:
    a = np.asarray(samples_s) * 1e3
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def socket_echo(n: int) -> list[float]:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def echo() -> None:
        conn, _ = srv.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        while data := conn.recv(64):
            conn.sendall(data)
        conn.close()

    t = threading.Thread(target=echo, daemon=True)
    t.start()
    c = socket.create_connection(srv.getsockname())
    c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        c.sendall(p.KEEPALIVE)
        got = 0
        while got < 8:
            got += len(c.recv(64))
        out.append(time.perf_counter() - t0)
    c.close()
    t.join(2)
    srv.close()
    return out


def decision_latency(
    channel: object,
    client: HeadsetClient,
    n: int,
    *,
    first_seq: int = 0,
    poll_period_s: float = 2e-5,
) -> list[float]:
    """The tree polls every ``poll_period_s`` (sleeping between polls releases the GIL, as a
    ticking tree does; a busy-polling loop would starve the bridge threads of the GIL)."""
    pid = show_prompt(channel)
    out = []
    poll = channel.poll  # type: ignore[attr-defined]
    for seq in range(first_seq, first_seq + n):
        topic, msg = hi.decision_to_message(
            Decision(DecisionKind.PROPOSE_ACTION, seq=seq, prompt_id=pid), t_s=0.0
        )
        frame = p.encode_frame(topic, hi.serialize(msg), null_terminate=True)
        t0 = time.perf_counter()
        client.send_raw(frame)
        while (d := poll()) is None:
            time.sleep(poll_period_s)
        out.append(time.perf_counter() - t0)
        if d.seq != seq:
            raise RuntimeError(f"expected seq {seq}, got {d.seq}")
        if seq % 64 == 0:
            client.read(0.0)  # drain acknowledgements so our receive buffer never fills
    return out


def service_latency(client: HeadsetClient, n: int) -> list[float]:
    """Round trips of ``/foldtree/resend_state`` (std_srvs/Trigger) called by the headset."""
    from std_srvs.srv import Trigger

    client.register_ros_service(hi.RESEND_STATE_SERVICE, "std_srvs/Trigger")
    request = hi.serialize(Trigger.Request())
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        client.call_service(hi.RESEND_STATE_SERVICE, request, timeout_s=5.0)
        out.append(time.perf_counter() - t0)
    return out


def headset_for(port: int, *, camera: bool = False) -> HeadsetClient:
    c = HeadsetClient("127.0.0.1", port)
    c.connect()
    for t in hi.DECISION_TOPICS.values():
        c.register_publisher(t, hi.TOPICS_BY_NAME[t].message_name)
    c.subscribe(hi.NEXT_SEQ_TOPIC, "std_msgs/UInt64")
    if camera:
        c.subscribe(hi.CAMERA_TOPIC, "sensor_msgs/CompressedImage")
    return c


def camera_image(rng: np.random.Generator) -> np.ndarray:
    """A 640x480 scene-like image (gradient, texture, noise) so the JPEG has a realistic size."""
    yy, xx = np.mgrid[0:480, 0:640]
    base = np.stack([xx / 640 * 200, yy / 480 * 200, (xx + yy) % 97 * 2], axis=-1)
    noise = rng.normal(0, 12, size=(480, 640, 3))
    return np.clip(base + noise, 0, 255).astype(np.uint8)


def camera_run(fps: float | None, duration_s: float) -> tuple[int, int, float, float, str]:
    """Returns (published, received, receive rate [fps], mean JPEG size [kB], where dropped)."""
    rng = np.random.default_rng(0)
    frames = [camera_image(rng) for _ in range(4)]
    with open_channel() as ch:
        client = headset_for(ch.port, camera=True)
        ch.wait_connected(5.0)
        time.sleep(0.2)
        received: list[tuple[float, int]] = []
        done = threading.Event()

        def reader() -> None:
            while not done.is_set() or time.perf_counter() < stop_at:
                for f in client.read(0.05):
                    if isinstance(f, p.Frame) and f.destination == hi.CAMERA_TOPIC:
                        received.append((time.perf_counter(), len(f.payload)))
                client.keepalive_if_idle()  # as the Unity connector does

        stop_at = time.perf_counter() + duration_s + 1.0
        t = threading.Thread(target=reader, daemon=True)
        t.start()
        published = 0
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < duration_s:
            ch.publish(CameraImageUpdate(image_rgb=frames[published % 4], stamp_s=float(published)))
            published += 1
            if fps is not None:
                next_t = t0 + published / fps
                while time.perf_counter() < next_t:
                    time.sleep(0.0005)
        ch.flush(5.0)
        time.sleep(0.3)
        done.set()
        stop_at = 0.0
        t.join(5.0)
        client.close()
        span = (received[-1][0] - received[0][0]) if len(received) > 1 else float("nan")
        rate = (len(received) - 1) / span if len(received) > 1 else 0.0
        size_kb = float(np.mean([s for _, s in received])) / 1e3 if received else 0.0
        coalesced = ch.server.stats().frames_coalesced.get(hi.CAMERA_TOPIC, 0)
        where = f"encoder {ch.updates_coalesced}, socket {coalesced}"
        return published, len(received), rate, size_kb, where


def decision_latency_with_camera(n: int) -> tuple[list[float], list[float], int, int]:
    """Decisions while the tree streams 640x480 JPEG at 30 fps to a second headset connection:
    the JPEG encoder thread, the camera frames and the decisions share the GIL and the loop
    thread, which is what a real run does. Returns (decision latencies, the interleaved socket
    echo baseline, camera frames published, received)."""
    rng = np.random.default_rng(1)
    frames = [camera_image(rng) for _ in range(4)]
    with open_channel() as ch:
        client = headset_for(ch.port)
        viewer = headset_for(ch.port, camera=True)
        ch.wait_connected(5.0)
        done = threading.Event()
        received = [0]

        def view() -> None:
            while not done.is_set():
                for f in viewer.read(0.05):
                    if isinstance(f, p.Frame) and f.destination == hi.CAMERA_TOPIC:
                        received[0] += 1
                viewer.keepalive_if_idle()

        published = [0]
        streaming = threading.Event()
        streaming.set()

        def stream() -> None:
            t0 = time.perf_counter()
            while streaming.is_set():
                ch.publish(CameraImageUpdate(image_rgb=frames[published[0] % 4], stamp_s=0.0))
                published[0] += 1
                next_t = t0 + published[0] / 30.0
                while time.perf_counter() < next_t and streaming.is_set():
                    time.sleep(0.0005)

        threads = [threading.Thread(target=fn, daemon=True) for fn in (view, stream)]
        for t in threads:
            t.start()
        decision_latency(ch, client, 100)  # warm-up
        emb: list[float] = []
        base: list[float] = []
        seq = 100
        for _ in range(5):
            base += socket_echo(max(20, n // 5))
            emb += decision_latency(ch, client, max(20, n // 5), first_seq=seq)
            seq += max(20, n // 5)
        streaming.clear()
        threads[1].join(5.0)
        ch.flush(5.0)
        time.sleep(0.3)
        done.set()
        threads[0].join(5.0)
        client.close()
        viewer.close()
        return emb, base, published[0], received[0]


def relay_latency(n: int) -> list[float]:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from vr_bridge.relay import BridgeRelay
    from vr_bridge.ros_channel import RosOperatorChannel

    with (
        RosOperatorChannel(node_name="bench_tree") as ch,
        BridgeRelay(ServerConfig(port=0, **UNLIMITED), node_name="bench_bridge") as relay,  # type: ignore[arg-type]
    ):
        client = headset_for(relay.port)
        ch.wait_connected(10.0)
        deadline = time.monotonic() + 10.0
        while relay.session_id != ch.session_id and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.5)
        decision_latency(ch, client, 100)  # warm-up
        out = decision_latency(ch, client, n, first_seq=100)
        client.close()
        return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2000, help="decisions per latency run")
    ap.add_argument("--camera-s", type=float, default=5.0, help="camera run length [s]")
    ap.add_argument("--relay", action="store_true", help="also measure relay mode (ROS 2)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved baseline/bridge rounds")
    args = ap.parse_args(argv)

    # Rounds interleave baseline and bridge so that load from other processes hits both alike;
    # the quietest round shows what the code costs, the pooled figures what the machine gave.
    rounds = max(1, args.rounds)
    per_round = max(50, args.n // rounds)
    base_all: list[float] = []
    emb_all: list[float] = []
    best: tuple[float, float, float] | None = None  # (emb p99, emb p50, base p99)
    with open_channel() as ch:
        client = headset_for(ch.port)
        ch.wait_connected(5.0)
        decision_latency(ch, client, 200)  # warm-up (imports, allocator)
        seq = 200
        for _ in range(rounds):
            base = socket_echo(per_round)
            emb = decision_latency(ch, client, per_round, first_seq=seq)
            seq += per_round
            base_all += base
            emb_all += emb
            e50r, e99r = pct(emb)
            if best is None or e99r < best[0]:
                best = (e99r, e50r, pct(base)[1])
        svc = service_latency(client, min(args.n, 1000))
        client.close()
    b50, b99 = pct(base_all)
    e50, e99 = pct(emb_all)
    print(f"{'path':<34} {'p50 [ms]':>9} {'p99 [ms]':>9} {'p50/base':>9}   goal")
    print(f"{'socket echo (baseline)':<34} {b50:9.3f} {b99:9.3f} {1.0:9.2f}")
    verdict = "OK" if e50 <= 0.5 and e99 <= 2.0 else "MISSED"
    print(
        f"{'embedded decision, all rounds':<34} {e50:9.3f} {e99:9.3f} {e50 / b50:9.2f}"
        f"   p50<=0.5 p99<=2: {verdict}"
    )
    assert best is not None
    verdict = "OK" if best[1] <= 0.5 and best[0] <= 2.0 else "MISSED"
    print(
        f"{'embedded decision, quietest round':<34} {best[1]:9.3f} {best[0]:9.3f} "
        f"{'':>9}   {verdict} (that round's echo p99 {best[2]:.3f} ms)"
    )
    s50, s99 = pct(svc)
    print(f"{'embedded service call (Trigger)':<34} {s50:9.3f} {s99:9.3f} {s50 / b50:9.2f}")
    cam_emb, cam_base, cam_pub, cam_got = decision_latency_with_camera(args.n)
    c50, c99 = pct(cam_emb)
    cb50, cb99 = pct(cam_base)
    print(
        f"{'embedded decision + camera 30 fps':<34} {c50:9.3f} {c99:9.3f} {c50 / cb50:9.2f}"
        f"   (echo beside it p50 {cb50:.3f} p99 {cb99:.3f}; camera {cam_got}/{cam_pub} frames)"
    )
    if args.relay:
        r50, r99 = pct(relay_latency(min(args.n, 1000)))
        print(f"{'relay decision (TCP + DDS)':<34} {r50:9.3f} {r99:9.3f} {r50 / b50:9.2f}")
    print(
        "reference, stock endpoint + DDS: topic round trip p50 1.5 ms, p99 8.9 ms; "
        "service call p50 8.7 ms, p99 22 ms"
    )

    pub, got, rate, kb, where = camera_run(30.0, args.camera_s)
    print(
        f"camera 640x480 JPEG @30 fps: published {pub}, received {got}, dropped {pub - got} "
        f"({where}), receive rate {rate:.1f} fps, {kb:.0f} kB/frame  "
        f"{'OK' if got == pub else 'MISSED'}"
    )
    pub, got, rate, kb, _ = camera_run(None, min(args.camera_s, 2.0))
    print(
        f"camera flat out: published {pub}, received {got} (newest kept, rest coalesced), "
        f"receive rate {rate:.1f} fps"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
