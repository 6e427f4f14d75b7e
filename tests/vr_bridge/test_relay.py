"""Relay mode with real rclpy nodes over loopback: headset (TCP) <-> relay <-> DDS <-> tree."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

import pytest
from std_msgs.msg import String

from plans.dialogue import Decision, DecisionKind, PromptUpdate, WaitingFor
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p
from vr_bridge.headset_sim import HeadsetClient, IncomingRequest
from vr_bridge.relay import BridgeRelay
from vr_bridge.ros_channel import RosOperatorChannel
from vr_bridge.server import ServerConfig

pytestmark = pytest.mark.ros
WAIT_S = 8.0


def wait_until(pred: Callable[[], bool], timeout_s: float = WAIT_S) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached")
        time.sleep(0.002)


@pytest.fixture
def tree_and_relay() -> Iterator[tuple[RosOperatorChannel, BridgeRelay]]:
    channel = RosOperatorChannel(node_name="test_tree_channel")
    relay = BridgeRelay(ServerConfig(port=0, service_timeout_s=1.0), node_name="test_bridge")
    yield channel, relay
    relay.close()
    channel.close()


def headset(relay: BridgeRelay) -> HeadsetClient:
    c = HeadsetClient("127.0.0.1", relay.port)
    c.connect()
    for topic in (*hi.DECISION_TOPICS.values(), hi.CLIENT_TOPIC):
        c.register_publisher(topic, hi.TOPICS_BY_NAME[topic].message_name)
    c.register_ros_service(hi.RESEND_STATE_SERVICE, "std_srvs/Trigger")
    c.register_unity_service(hi.PING_SERVICE, "std_srvs/Trigger")
    c.subscribe(hi.NEXT_SEQ_TOPIC, "std_msgs/UInt64")
    c.subscribe(hi.PROMPT_TOPIC, "std_msgs/String")
    return c


def show_prompt(channel: RosOperatorChannel, waiting_for: WaitingFor, message: str = "") -> int:
    """Publish a prompt as a wait does; returns its id."""
    pid = channel.new_prompt_id()
    channel.publish(PromptUpdate(0, 0, waiting_for, message, prompt_id=pid))
    return pid


def errors_of(c: HeadsetClient) -> list[str]:
    """The texts of the ``__error`` frames that arrive within WAIT_S (at least one)."""
    deadline = time.monotonic() + WAIT_S
    errors: list[str] = []
    while not errors and time.monotonic() < deadline:
        errors = [
            str(p.parse_syscommand_params(f)["text"])
            for f in c.read(0.02)
            if isinstance(f, p.Frame) and f.destination == p.ERROR
        ]
    assert errors, "no __error arrived"
    return errors


def read_topic(c: HeadsetClient, topic: str) -> object:
    frame = c.read_topic(topic, WAIT_S)
    return hi.deserialize(frame.payload, hi.topic_message_class(topic))


def poll_one(ch: RosOperatorChannel) -> Decision:
    got: list[Decision] = []

    def ready() -> bool:
        d = ch.poll()
        if d is not None:
            got.append(d)
        return bool(got)

    wait_until(ready)
    return got[0]


def test_prompt_reaches_the_headset_and_decisions_reach_the_tree_over_ros(
    tree_and_relay: tuple[RosOperatorChannel, BridgeRelay],
) -> None:
    channel, relay = tree_and_relay
    assert not channel.is_connected()
    pid = show_prompt(channel, WaitingFor.REPRESENTATION, "check the skeleton")
    c = headset(relay)
    assert channel.wait_connected(WAIT_S)
    msg = read_topic(c, hi.PROMPT_TOPIC)
    assert isinstance(msg, String)
    assert hi.update_from_message(hi.PROMPT_TOPIC, msg) == PromptUpdate(
        0, 0, WaitingFor.REPRESENTATION, "check the skeleton", prompt_id=pid
    )
    wait_until(lambda: relay.session_id == channel.session_id)
    moved = Decision(DecisionKind.MOVE_NODE, seq=0, node_id=1, xy=(3.0, 4.0), prompt_id=pid)
    c.publish(*hi.decision_to_message(moved))
    c.publish(*hi.decision_to_message(moved))  # a re-send: dropped by the relay, with a reason
    accept = Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=1, prompt_id=pid)
    c.publish(*hi.decision_to_message(accept))
    assert poll_one(channel) == moved
    assert poll_one(channel).kind is DecisionKind.ACCEPT_REPRESENTATION
    assert "dropped as a re-send" in errors_of(c)[0]
    assert relay.forwarded == 2
    c.close()
    wait_until(lambda: not channel.is_connected())


def test_reconnect_through_the_relay_gets_the_latest_state_again(
    tree_and_relay: tuple[RosOperatorChannel, BridgeRelay],
) -> None:
    channel, relay = tree_and_relay
    first = headset(relay)
    assert channel.wait_connected(WAIT_S)
    channel.publish(PromptUpdate(0, 1, WaitingFor.PROPOSE_REQUEST))
    read_topic(first, hi.PROMPT_TOPIC)
    first.close()
    wait_until(lambda: not channel.is_connected())
    channel.publish(PromptUpdate(0, 1, WaitingFor.PROPOSAL_DECISION))
    second = headset(relay)
    assert channel.wait_connected(WAIT_S)
    deadline = time.monotonic() + WAIT_S
    seen = None
    while seen != WaitingFor.PROPOSAL_DECISION and time.monotonic() < deadline:
        update = hi.update_from_message(hi.PROMPT_TOPIC, read_topic(second, hi.PROMPT_TOPIC))
        seen = getattr(update, "waiting_for", None)
    assert seen == WaitingFor.PROPOSAL_DECISION
    second.close()


def test_resend_state_service_is_forwarded_to_the_tree(
    tree_and_relay: tuple[RosOperatorChannel, BridgeRelay],
) -> None:
    from std_srvs.srv import Trigger

    channel, relay = tree_and_relay
    c = headset(relay)
    assert channel.wait_connected(WAIT_S)
    channel.publish(PromptUpdate(2, 0, WaitingFor.REPRESENTATION))
    read_topic(c, hi.PROMPT_TOPIC)
    wait_until(lambda: relay._resend_client.service_is_ready())
    resp = hi.deserialize(
        c.call_service(hi.RESEND_STATE_SERVICE, Trigger.Request(), timeout_s=WAIT_S),
        Trigger.Response,
    )
    assert resp.success and resp.message.startswith("re-sent")
    assert hi.update_from_message(hi.PROMPT_TOPIC, read_topic(c, hi.PROMPT_TOPIC)) == PromptUpdate(
        2, 0, WaitingFor.REPRESENTATION
    )
    c.close()


def test_tree_pings_the_headset_through_the_relay(
    tree_and_relay: tuple[RosOperatorChannel, BridgeRelay],
) -> None:
    from std_srvs.srv import Trigger

    channel, relay = tree_and_relay
    c = headset(relay)
    assert channel.wait_connected(WAIT_S)
    wait_until(
        lambda: any(hi.PING_SERVICE in r["unity_services"] for r in relay.server.registrations())
    )
    answer: list[str] = []
    t = threading.Thread(target=lambda: answer.append(channel.ping_headset(timeout_s=3.0)))
    t.start()
    deadline = time.monotonic() + WAIT_S
    while t.is_alive() and time.monotonic() < deadline:
        for item in c.read(0.02):
            if isinstance(item, IncomingRequest) and item.service == hi.PING_SERVICE:
                c.respond(item, Trigger.Response(success=True, message="quest2"))
    t.join(WAIT_S)
    assert answer == ["quest2"]
    c.close()


def test_invalid_decision_is_refused_by_the_relay_and_never_reaches_ros(
    tree_and_relay: tuple[RosOperatorChannel, BridgeRelay],
) -> None:
    from sensor_msgs.msg import JointState

    channel, relay = tree_and_relay
    c = headset(relay)
    assert channel.wait_connected(WAIT_S)
    bad = JointState(name=["seq", "prompt_id", "node_id"], position=[0.0, 1.0, 1.0])  # no xy
    c.publish(hi.DECISION_TOPICS[DecisionKind.MOVE_NODE], bad)
    assert "missing field 'x_px'" in errors_of(c)[0]
    c.publish(*hi.decision_to_message(Decision(DecisionKind.STOP, seq=0)))
    assert poll_one(channel).kind is DecisionKind.STOP
    assert relay.forwarded == 1
    c.close()


def test_resend_state_without_a_tree_answers_with_error_instead_of_hanging() -> None:
    from std_srvs.srv import Trigger

    with BridgeRelay(ServerConfig(port=0, service_timeout_s=0.5), node_name="lonely") as relay:
        c = headset(relay)
        srv_id = c.request_service(hi.RESEND_STATE_SERVICE, Trigger.Request())
        deadline = time.monotonic() + WAIT_S
        errors: list[p.Frame] = []
        while not errors and time.monotonic() < deadline:
            errors = [
                f for f in c.read(0.02) if isinstance(f, p.Frame) and f.destination == p.ERROR
            ]
        assert f"request {srv_id}" in p.parse_syscommand_params(errors[0])["text"]
        resp = hi.deserialize(
            c.call_service(hi.RESEND_STATE_SERVICE, Trigger.Request()), Trigger.Response
        )
        assert not resp.success
        c.close()


RosSend = Callable[[Decision, "int | None"], None]


@pytest.fixture
def ros_publisher() -> Iterator[RosSend]:
    """Publishes decisions on ROS 2 as a relay does (``session_id`` stamped)."""
    from vr_bridge.ros_node import RosNodeThread, qos_for

    ros = RosNodeThread("test_decision_source")
    pubs = {
        t: ros.node.create_publisher(hi.topic_message_class(t), t, qos_for(t))
        for t in hi.DECISION_TOPICS.values()
    }

    def send(decision: Decision, session_id: int | None) -> None:
        topic, msg = hi.decision_to_message(decision, session_id=session_id)  # one relay
        # decisions are volatile: one published before the tree's subscription matched is
        # gone (the relay checks the same before it acknowledges a decision)
        wait_until(lambda: pubs[topic].get_subscription_count() > 0)
        pubs[topic].publish(msg)

    yield send
    ros.close()


def test_decisions_arriving_out_of_order_on_different_topics_are_released_in_seq_order(
    ros_publisher: RosSend,
) -> None:
    now = [0.0]
    with RosOperatorChannel(node_name="reorder_tree", clock=lambda: now[0]) as channel:
        pid = show_prompt(channel, WaitingFor.REPRESENTATION)

        def send(decision: Decision) -> None:
            ros_publisher(replace(decision, prompt_id=pid), channel.session_id)

        send(Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=1))
        wait_until(lambda: bool(channel._early))  # seq 1 waits for seq 0
        assert channel.poll() is None
        send(Decision(DecisionKind.MOVE_NODE, seq=0, node_id=2, xy=(1.0, 2.0)))
        assert poll_one(channel).seq == 0
        assert poll_one(channel).seq == 1
        send(Decision(DecisionKind.PROPOSE_ACTION, seq=5))  # 2..4 never come
        wait_until(lambda: bool(channel._early))
        channel.release_overdue()
        assert channel.poll() is None  # not overdue yet on the injected clock
        now[0] += 1.0
        channel.release_overdue()
        assert poll_one(channel).seq == 5 and channel.gaps_skipped == 1


def start_cli_bridge() -> tuple[subprocess.Popen[str], int]:
    """``foldtree bridge --port 0`` in a child; returns it and the port it reports binding
    (the OS picks a free port and the bridge keeps it: no port is probed and reused)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "trees.cli", "bridge", "--port", "0"],
        cwd=Path(__file__).resolve().parents[2],
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:  # ends when the child exits
        seen.append(line)
        m = re.search(r"headset relay on [\d.]+:(\d+)", line)
        if m:
            return proc, int(m.group(1))
    raise AssertionError(f"foldtree bridge reported no port: {''.join(seen)}")


def test_cli_bridge_serves_a_headset_and_stops_cleanly_on_sigint() -> None:
    proc, port = start_cli_bridge()
    try:
        c = HeadsetClient("127.0.0.1", port)
        c.connect()
        assert c.handshake == {
            "version": "v0.7.0",
            "metadata": json.dumps({"protocol": "ROS2", "interface": hi.INTERFACE_VERSION}),
        }
        c.close()
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err


def test_a_relay_that_dies_without_a_word_disconnects_the_tree_after_its_lease() -> None:
    with RosOperatorChannel(node_name="tree_watching_relay") as channel:
        proc, port = start_cli_bridge()
        try:
            c = HeadsetClient("127.0.0.1", port)
            c.connect()
            assert channel.wait_connected(WAIT_S)
            proc.send_signal(signal.SIGKILL)  # no "disconnected" message can be sent
            proc.communicate(timeout=10)
            wait_until(lambda: not channel.is_connected())
            c.close()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate(timeout=10)
