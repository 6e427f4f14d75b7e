"""Bounded fuzzing: random and mutated frames against the embedded bridge and the relay for a
couple of seconds each, while a well-behaved headset stays connected. Afterwards that headset
is still served, and no fuzzing connection made the robot do anything (only a STOP, which
halts it, may get through)."""

from __future__ import annotations

import json
import random
import socket
import struct
import threading
import time
from collections.abc import Callable

import pytest

from behaviours.operator_channel import BufferedChannel
from plans.dialogue import Decision, DecisionKind, PromptUpdate, WaitingFor
from tests.vr_bridge.test_safety import Headset
from tests.vr_bridge.test_server import wait_until
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p
from vr_bridge.embedded import HeadsetChannel
from vr_bridge.server import ServerConfig

A = DecisionKind
FUZZ_S = 2.0
STALE_PROMPT = 4194305  # no prompt of this run has it


def _valid_frames() -> list[bytes]:
    """Frames a headset could send: registrations, system commands, decisions (for a prompt
    that is not shown), STOP, the client id."""
    frames = [
        p.encode_syscommand(p.PUBLISH, {"topic": t, "message_name": "sensor_msgs/JointState"})
        for t in hi.DECISION_TOPICS.values()
    ]
    frames += [
        p.encode_syscommand(
            p.SUBSCRIBE, {"topic": hi.PROMPT_TOPIC, "message_name": "std_msgs/String"}
        ),
        p.encode_syscommand(p.TOPIC_LIST, {}),
        p.encode_syscommand(p.REQUEST, {"srv_id": 101}),
        p.KEEPALIVE,
    ]
    for kind in A:
        fields: dict[str, object] = {}
        if kind is A.MOVE_NODE:
            fields = {"node_id": 1, "xy": (5.0, 6.0)}
        elif kind is A.DEFINE_ACTION:
            fields = {"pick_node": 0, "place_xy": (9.0, 9.0), "lift_height_m": 0.1}
        elif kind is A.SET_LIFT_HEIGHT:
            fields = {"lift_height_m": 0.2}
        frames.append(Headset.frame(Decision(kind, seq=3, prompt_id=STALE_PROMPT, **fields)))  # type: ignore[arg-type]
    return frames


def _mutate(rng: random.Random, frame: bytes) -> bytes:
    data = bytearray(frame)
    choice = rng.randrange(6)
    if choice == 0 and data:  # flip bytes
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(len(data))] = rng.randrange(256)
    elif choice == 1:  # truncate
        data = data[: rng.randrange(len(data) + 1)]
    elif choice == 2:  # a lying length field
        data[:4] = struct.pack("<I", rng.choice([0, 1, 255, 256, 2**31, 2**32 - 1]))
    elif choice == 3:  # trailing garbage inside the payload
        data += bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
        dest_len = struct.unpack_from("<I", data)[0]
        if 8 + dest_len <= len(data):
            struct.pack_into("<I", data, 4 + dest_len, len(data) - 8 - dest_len)
    elif choice == 4:  # hostile JSON in a system command
        body = rng.choice(
            [
                b"[" * 5000,
                b'{"topic": ' + b"9" * 5000 + b"}",
                json.dumps({"srv_id": 1e308}).encode(),
            ]
        )
        data = bytearray(p.encode_frame(rng.choice([p.PUBLISH, p.REQUEST, p.AUTH]), body))
    # choice 5: the frame as it is
    return bytes(data)


def _fuzz(port: int, stop: threading.Event, seed: int) -> int:
    """Connect, send a few random or mutated frames, disconnect; until ``stop``. Returns the
    number of frames sent."""
    rng = random.Random(seed)
    valid = _valid_frames()
    sent = 0
    while not stop.is_set():
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1.0) as s:
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                for _ in range(rng.randint(1, 12)):
                    if rng.random() < 0.2:
                        frame = bytes(rng.randrange(256) for _ in range(rng.randint(0, 300)))
                    else:
                        frame = _mutate(rng, rng.choice(valid))
                    s.sendall(frame)
                    sent += 1
        except OSError:
            continue  # refused or reset by the bridge: that is its right
    return sent


def _keep_alive_while(c: Headset, busy: Callable[[], bool]) -> None:
    while busy():
        c.send(p.KEEPALIVE)
        c._recv(0.1)


def _fuzz_against(port: int, good: Headset, channel: BufferedChannel) -> list[Decision]:
    """Fuzz for FUZZ_S with three connections; returns every decision the tree got."""
    stop = threading.Event()
    counts: list[int] = []
    threads = [
        threading.Thread(target=lambda s=seed: counts.append(_fuzz(port, stop, s)), daemon=True)
        for seed in range(3)
    ]
    for t in threads:
        t.start()
    t_end = time.monotonic() + FUZZ_S
    _keep_alive_while(good, lambda: time.monotonic() < t_end)
    stop.set()
    for t in threads:
        t.join(5.0)
    assert sum(counts) > 100, f"the fuzzers sent only {counts} frames"
    return list(iter(channel.poll, None))


def _still_served(good: Headset, channel: BufferedChannel, tag: str) -> None:
    pid = channel.new_prompt_id()
    channel.publish(PromptUpdate(0, 0, WaitingFor.PROPOSE_REQUEST, tag, prompt_id=pid))
    good.wait_for(lambda f: f.destination == hi.PROMPT_TOPIC and tag.encode() in f.payload, 8.0)
    good.decide(A.PROPOSE_ACTION, 0, pid)
    got: list[Decision] = []
    wait_until(lambda: (got.extend(iter(channel.poll, None)), bool(got))[1], timeout_s=8.0)
    assert [d.kind for d in got] == [A.PROPOSE_ACTION] and got[0].prompt_id == pid


def _fuzz_and_check(port: int, channel: BufferedChannel, caplog: pytest.LogCaptureFixture) -> None:
    """A well-behaved headset on ``port`` through the fuzzing; then the checks."""
    good = Headset(port)
    good.subscribe(hi.PROMPT_TOPIC)
    try:
        channel.publish(
            PromptUpdate(0, 0, WaitingFor.PROPOSAL_DECISION, prompt_id=channel.new_prompt_id())
        )
        got = _fuzz_against(port, good, channel)
        assert {d.kind for d in got} <= {A.STOP}
        assert not good.closed
        _still_served(good, channel, "after the fuzz")
        assert not [r for r in caplog.records if r.name == "asyncio"]  # no "Fatal error"
    finally:
        good.close()


def test_fuzzed_frames_against_the_embedded_bridge_move_nothing_and_it_keeps_serving(
    caplog: pytest.LogCaptureFixture,
) -> None:
    with HeadsetChannel(ServerConfig(port=0)) as channel:
        _fuzz_and_check(channel.port, channel, caplog)


@pytest.mark.ros
def test_fuzzed_frames_against_the_relay_move_nothing_and_it_keeps_serving(
    caplog: pytest.LogCaptureFixture,
) -> None:
    from vr_bridge.relay import BridgeRelay
    from vr_bridge.ros_channel import RosOperatorChannel

    with (
        RosOperatorChannel(node_name="fuzz_tree") as channel,
        BridgeRelay(ServerConfig(port=0), node_name="fuzz_bridge") as relay,
    ):
        wait_until(lambda: relay.session_id == channel.session_id, timeout_s=8.0)
        _fuzz_and_check(relay.port, channel, caplog)
