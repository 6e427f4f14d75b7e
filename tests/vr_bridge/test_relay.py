"""Relay mode with real rclpy nodes over loopback: headset (TCP) <-> relay <-> DDS <-> tree."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator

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
    for topic in hi.DECISION_TOPICS.values():
        c.register_publisher(topic, hi.TOPICS_BY_NAME[topic].message_name)
    c.register_ros_service(hi.RESEND_STATE_SERVICE, "std_srvs/Trigger")
    c.register_unity_service(hi.PING_SERVICE, "std_srvs/Trigger")
    c.subscribe(hi.NEXT_SEQ_TOPIC, "std_msgs/UInt64")
    c.subscribe(hi.PROMPT_TOPIC, "std_msgs/String")
    return c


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
    channel.publish(PromptUpdate(0, 0, WaitingFor.REPRESENTATION, "check the skeleton"))
    c = headset(relay)
    assert channel.wait_connected(WAIT_S)
    msg = read_topic(c, hi.PROMPT_TOPIC)
    assert isinstance(msg, String)
    assert hi.update_from_message(hi.PROMPT_TOPIC, msg) == PromptUpdate(
        0, 0, WaitingFor.REPRESENTATION, "check the skeleton"
    )
    moved = Decision(DecisionKind.MOVE_NODE, seq=0, node_id=1, xy=(3.0, 4.0))
    c.publish(*hi.decision_to_message(moved))
    c.publish(*hi.decision_to_message(moved))  # a re-send is deduplicated by the tree
    c.publish(*hi.decision_to_message(Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=1)))
    assert poll_one(channel) == moved
    assert poll_one(channel).kind is DecisionKind.ACCEPT_REPRESENTATION
    wait_until(lambda: channel.duplicates_dropped == 1)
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
    time.sleep(0.05)  # the service registration follows the connect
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
    bad = JointState(name=["seq", "node_id"], position=[0.0, 1.0])  # no x_px, y_px
    c.publish(hi.DECISION_TOPICS[DecisionKind.MOVE_NODE], bad)
    deadline = time.monotonic() + WAIT_S
    errors: list[p.Frame] = []
    while not errors and time.monotonic() < deadline:
        errors = [f for f in c.read(0.02) if isinstance(f, p.Frame) and f.destination == p.ERROR]
    assert "missing field 'x_px'" in p.parse_syscommand_params(errors[0])["text"]
    c.publish(*hi.decision_to_message(Decision(DecisionKind.STOP, seq=0)))
    assert poll_one(channel).kind is DecisionKind.STOP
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


@pytest.fixture
def ros_publisher() -> Iterator[Callable[[Decision], None]]:
    from vr_bridge.ros_node import RosNodeThread, qos_for

    ros = RosNodeThread("test_decision_source")
    pubs = {
        t: ros.node.create_publisher(hi.topic_message_class(t), t, qos_for(t))
        for t in hi.DECISION_TOPICS.values()
    }

    def send(decision: Decision) -> None:
        topic, msg = hi.decision_to_message(decision)
        pubs[topic].publish(msg)

    yield send
    ros.close()


def test_decisions_arriving_out_of_order_on_different_topics_are_released_in_seq_order(
    ros_publisher: Callable[[Decision], None],
) -> None:
    now = [0.0]
    with RosOperatorChannel(node_name="reorder_tree", clock=lambda: now[0]) as channel:
        ros_publisher(Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=1))
        wait_until(lambda: bool(channel._early))  # seq 1 waits for seq 0
        assert channel.poll() is None
        ros_publisher(Decision(DecisionKind.MOVE_NODE, seq=0, node_id=2, xy=(1.0, 2.0)))
        assert poll_one(channel).seq == 0
        assert poll_one(channel).seq == 1
        ros_publisher(Decision(DecisionKind.STOP, seq=5))  # 2..4 never come
        wait_until(lambda: bool(channel._early))
        channel.release_overdue()
        assert channel.poll() is None  # not overdue yet on the injected clock
        now[0] += 1.0
        channel.release_overdue()
        assert poll_one(channel).seq == 5 and channel.gaps_skipped == 1


def test_cli_bridge_serves_a_headset_and_stops_cleanly_on_sigint() -> None:
    import signal
    import socket
    import subprocess
    import sys
    from pathlib import Path

    with socket.socket() as s:  # a free port for the child
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "trees.cli", "bridge", "--port", str(port)],
        cwd=Path(__file__).resolve().parents[2],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        c = HeadsetClient("127.0.0.1", port)
        deadline = time.monotonic() + WAIT_S
        while True:
            try:
                c.connect()
                break
            except Exception:
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise
                time.sleep(0.05)
        assert c.handshake == {"version": "v0.7.0", "metadata": '{"protocol": "ROS2"}'}
        c.close()
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err


def test_a_relay_that_dies_without_a_word_disconnects_the_tree_after_its_lease() -> None:
    import signal
    import socket
    import subprocess
    import sys
    from pathlib import Path

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with RosOperatorChannel(node_name="tree_watching_relay") as channel:
        proc = subprocess.Popen(
            [sys.executable, "-m", "trees.cli", "bridge", "--port", str(port)],
            cwd=Path(__file__).resolve().parents[2],
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            c = HeadsetClient("127.0.0.1", port)
            deadline = time.monotonic() + WAIT_S
            while True:
                try:
                    c.connect()
                    break
                except Exception:
                    if time.monotonic() > deadline or proc.poll() is not None:
                        raise
                    time.sleep(0.05)
            assert channel.wait_connected(WAIT_S)
            proc.send_signal(signal.SIGKILL)  # no "disconnected" message can be sent
            proc.communicate(timeout=10)
            wait_until(lambda: not channel.is_connected())
            c.close()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate(timeout=10)
