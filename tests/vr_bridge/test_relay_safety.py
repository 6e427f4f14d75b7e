"""Relay safety with real rclpy nodes over loopback (issue 10): no decision reaches a run it
was not made in, bursts the relay accepts are never lost, and every refusal is answered."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from plans.dialogue import Decision, DecisionKind, PromptUpdate, WaitingFor
from tests.vr_bridge.test_safety import Headset
from tests.vr_bridge.test_server import wait_until
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p
from vr_bridge.relay import BridgeRelay
from vr_bridge.ros_channel import RosOperatorChannel
from vr_bridge.server import ServerConfig

pytestmark = pytest.mark.ros
A = DecisionKind
WAIT_S = 8.0


@pytest.fixture
def relay() -> Iterator[BridgeRelay]:
    r = BridgeRelay(ServerConfig(port=0), node_name="safety_bridge")
    yield r
    r.close()


@pytest.fixture
def slow_refill_relay() -> Iterator[BridgeRelay]:
    """A relay whose decision bucket refills slowly (0.5/s instead of 20/s): how many of a
    burst it refuses then does not depend on how fast a loaded machine gets through it."""
    r = BridgeRelay(ServerConfig(port=0, decision_rate_hz=0.5), node_name="safety_bridge")
    yield r
    r.close()


def start_run(relay: BridgeRelay, name: str) -> tuple[RosOperatorChannel, int]:
    """A tree's channel whose session the relay has taken up, with a prompt shown."""
    channel = RosOperatorChannel(node_name=name)
    wait_until(lambda: relay.session_id == channel.session_id, timeout_s=WAIT_S)
    pid = channel.new_prompt_id()
    channel.publish(PromptUpdate(0, 0, WaitingFor.PROPOSAL_DECISION, prompt_id=pid))
    return channel, pid


def poll_n(channel: RosOperatorChannel, n: int) -> list[Decision]:
    got: list[Decision] = []

    def enough() -> bool:
        got.extend(iter(channel.poll, None))
        return len(got) >= n

    wait_until(enough, timeout_s=WAIT_S)
    return got


def send_burst(c: Headset, prompt_id: int, n: int) -> None:
    """``n`` decisions for ``prompt_id`` in one write."""
    c.send(
        b"".join(
            Headset.frame(Decision(A.MOVE_NODE, s, 1, (2.0, 3.0), prompt_id=prompt_id))
            for s in range(n)
        )
    )


def errors(c: Headset, n: int) -> list[str]:
    return [
        str(
            p.parse_syscommand_params(c.wait_for(lambda f: f.destination == p.ERROR, WAIT_S))[
                "text"
            ]
        )
        for _ in range(n)
    ]


def test_a_new_run_never_receives_the_previous_runs_decisions(relay: BridgeRelay) -> None:
    """Finding 1: the decision topics were transient-local depth 64, so a second run folded
    a garment on the first run's decisions."""
    first, pid = start_run(relay, "first_run")
    c = Headset(relay.port, client_id="quest")
    try:
        for seq in range(5):
            c.decide(A.SEND_ACTION_TO_ROBOT, seq, pid)
        assert [d.seq for d in poll_n(first, 5)] == [0, 1, 2, 3, 4]
        first.close()
        second, pid2 = start_run(relay, "second_run")
        try:
            c.decide(A.SEND_ACTION_TO_ROBOT, 5, pid2)
            (only,) = poll_n(second, 1)
            assert only.seq == 0 and only.prompt_id == pid2  # numbered in the new run
            c.decide(A.SEND_ACTION_TO_ROBOT, 6, pid)  # made for the first run's prompt
            (text,) = errors(c, 1)
            assert f"answers prompt {pid}" in text and "your seq 6" in text
            assert list(iter(second.poll, None)) == []
        finally:
            second.close()
    finally:
        c.close()


def test_the_relay_refuses_decisions_while_no_tree_runs_but_forwards_stop(
    relay: BridgeRelay,
) -> None:
    c = Headset(relay.port)
    try:
        c.decide(A.SEND_ACTION_TO_ROBOT, 0, 77)
        (text,) = errors(c, 1)
        assert "no tree is running" in text and relay.forwarded == 0
        c.decide(A.STOP, 1, None)
        c.wait_for(lambda f: f.destination == p.LOG and b"stop: received" in f.payload, WAIT_S)
        assert relay.forwarded == 1
    finally:
        c.close()


def test_a_burst_the_relay_accepts_arrives_whole_and_in_order(relay: BridgeRelay) -> None:
    """Finding 6: a burst of 200 decisions lost 84 on the way to ROS 2."""
    channel, pid = start_run(relay, "burst_run")
    c = Headset(relay.port)
    try:
        burst = relay.config.decision_burst
        send_burst(c, pid, burst)
        got = poll_n(channel, burst)
        assert [d.seq for d in got] == list(range(burst))
        assert channel.gaps_skipped == 0
    finally:
        c.close()
        channel.close()


def test_a_burst_beyond_the_limit_is_refused_never_lost_silently(
    slow_refill_relay: BridgeRelay,
) -> None:
    relay = slow_refill_relay
    channel, pid = start_run(relay, "flood_run")
    c = Headset(relay.port)
    try:
        burst = relay.config.decision_burst
        send_burst(c, pid, 200)
        got = poll_n(channel, burst)
        texts = errors(c, 65)  # 64 refusals answered, then closed with a reason
        assert all("rate limit" in t for t in texts[:64])
        assert "more than 64 refused requests" in texts[64]
        c.wait_closed(WAIT_S)
        # everything the relay accepted (the burst, plus what the bucket refilled meanwhile)
        # reached the tree; the rest was answered
        wait_until(lambda: (got.extend(iter(channel.poll, None)), len(got))[1] >= relay.forwarded)
        assert len(got) == relay.forwarded >= burst
    finally:
        c.close()
        channel.close()


def test_a_record_with_trailing_bytes_is_forwarded_cleanly(relay: BridgeRelay) -> None:
    """Finding 6: a frame with 100 trailing bytes passed validation, then failed to publish
    and the connection was dropped without a word."""
    channel, pid = start_run(relay, "trailing_run")
    c = Headset(relay.port)
    try:
        topic, msg = hi.decision_to_message(Decision(A.SEND_ACTION_TO_ROBOT, 0, prompt_id=pid))
        c.send(p.encode_frame(topic, hi.serialize(msg) + bytes(100), null_terminate=True))
        c.decide(A.STOP, 1, None)
        assert [d.kind for d in poll_n(channel, 2)] == [A.SEND_ACTION_TO_ROBOT, A.STOP]
        assert not c.closed
    finally:
        c.close()
        channel.close()


def test_the_relay_answers_a_client_id_with_its_next_seq_across_reconnects(
    relay: BridgeRelay,
) -> None:
    from std_msgs.msg import UInt64

    channel, pid = start_run(relay, "reconnect_run")
    try:
        first = Headset(relay.port, client_id="quest-7")
        first.decide(A.MOVE_NODE, 0, pid, node_id=1, xy=(1.0, 1.0))
        poll_n(channel, 1)
        first.close()
        again = Headset(relay.port, client_id="quest-7")
        try:
            ack = hi.deserialize(again.wait_dest(hi.NEXT_SEQ_TOPIC).payload, UInt64)
            assert ack.data == 1  # the client's seq space survived the reconnect
            again.decide(A.MOVE_NODE, 0, pid, node_id=1, xy=(1.0, 1.0))  # a re-send
            assert "dropped as a re-send" in errors(again, 1)[0]
            again.decide(A.MOVE_NODE, 1, pid, node_id=1, xy=(2.0, 1.0))
            assert poll_n(channel, 1)[0].xy == (2.0, 1.0)
        finally:
            again.close()
    finally:
        channel.close()


def test_a_relay_restarted_during_a_run_starts_its_own_sequence_and_nothing_is_dropped() -> None:
    """The tree orders each relay's decisions by that relay's seq: a new relay numbering from
    0 again must not have its decisions dropped as re-sends of the old one's."""
    first = BridgeRelay(ServerConfig(port=0), node_name="first_relay")
    channel, pid = start_run(first, "restart_run")
    try:
        c = Headset(first.port)
        for seq in range(3):
            c.decide(A.MOVE_NODE, seq, pid, node_id=1, xy=(1.0, float(seq)))
        assert [d.seq for d in poll_n(channel, 3)] == [0, 1, 2]
        c.close()
        first.close()
        second = BridgeRelay(ServerConfig(port=0), node_name="second_relay")
        try:
            wait_until(lambda: second.session_id == channel.session_id, timeout_s=WAIT_S)
            again = Headset(second.port)
            again.decide(A.SEND_ACTION_TO_ROBOT, 0, pid)
            (got,) = poll_n(channel, 1)
            assert got.kind is A.SEND_ACTION_TO_ROBOT and channel.duplicates_dropped == 0
            again.close()
        finally:
            second.close()
    finally:
        channel.close()
