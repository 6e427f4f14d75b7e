"""Headset safety over real loopback TCP: what a hostile or unlucky headset must not achieve
(issue 10). Each test names the finding it keeps fixed."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from typing import NamedTuple

import pytest
from std_msgs.msg import String

from plans.dialogue import Decision, DecisionKind, PromptUpdate, WaitingFor
from skeleton.errors import InputError
from tests.vr_bridge.test_server import RawClient, wait_until
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p
from vr_bridge.embedded import HeadsetChannel
from vr_bridge.server import BridgeServer, ServerConfig

A = DecisionKind


class Headset(RawClient):
    """A raw client that registers every decision topic and sends decision records."""

    def __init__(self, port: int, *, client_id: str | None = None) -> None:
        super().__init__(port)
        for topic in (*hi.DECISION_TOPICS.values(), hi.CLIENT_TOPIC):
            self.register(topic)
        self.subscribe(hi.NEXT_SEQ_TOPIC)
        if client_id is not None:
            self.pub(hi.CLIENT_TOPIC, String(data=client_id))

    def decide(self, kind: DecisionKind, seq: int, prompt_id: int | None, **fields: object) -> None:
        decision = Decision(kind, seq=seq, prompt_id=prompt_id, **fields)  # type: ignore[arg-type]
        self.send(self.frame(decision))

    @staticmethod
    def frame(decision: Decision) -> bytes:
        topic, msg = hi.decision_to_message(decision, t_s=0.0)
        return p.encode_frame(topic, hi.serialize(msg), null_terminate=True)

    def error(self) -> str:
        return str(p.parse_syscommand_params(self.wait_dest(p.ERROR))["text"])


@pytest.fixture
def make_channel() -> Iterator[Callable[..., HeadsetChannel]]:
    made: list[HeadsetChannel] = []

    def make(**config: object) -> HeadsetChannel:
        ch = HeadsetChannel(ServerConfig(port=0, **config))  # type: ignore[arg-type]
        made.append(ch)
        return ch

    yield make
    for ch in made:
        ch.close()


@pytest.fixture
def connect() -> Iterator[Callable[..., Headset]]:
    """Headsets that are closed after the test, whatever it asserted."""
    made: list[Headset] = []

    def make(port: int, **kwargs: str) -> Headset:
        made.append(Headset(port, **kwargs))
        return made[-1]

    yield make
    for c in made:
        c.close()


class Link(NamedTuple):
    """A bridge, a headset connected to it, and the id of the prompt it shows."""

    channel: HeadsetChannel
    headset: Headset
    prompt_id: int


@pytest.fixture
def link(make_channel: Callable[..., HeadsetChannel], connect: Callable[..., Headset]) -> Link:
    ch = make_channel()
    c = connect(ch.port)
    return Link(ch, c, show(ch))


def show(ch: HeadsetChannel, waiting_for: WaitingFor = WaitingFor.PROPOSAL_DECISION) -> int:
    pid = ch.new_prompt_id()
    ch.publish(PromptUpdate(0, 1, waiting_for, prompt_id=pid))
    return pid


def drain(ch: HeadsetChannel) -> list[Decision]:
    return list(iter(ch.poll, None))


def poll_n(ch: HeadsetChannel, n: int) -> list[Decision]:
    got: list[Decision] = []

    def enough() -> bool:
        got.extend(drain(ch))
        return len(got) >= n

    wait_until(enough)
    return got


# -- finding 2: STOP silently dropped; one connection poisons the others -----------------------
def test_stop_gets_through_whatever_another_connection_sent_and_is_acknowledged(
    make_channel: Callable[..., HeadsetChannel],
) -> None:
    ch = make_channel()
    operator, hostile = Headset(ch.port), Headset(ch.port)
    try:
        pid = show(ch)
        hostile.decide(A.RESET_ACTION, 1000, pid)
        hostile.decide(A.PROPOSE_ACTION, 2**53 - 1, pid)
        assert [d.seq for d in poll_n(ch, 2)] == [1000, 2**53 - 1]
        operator.decide(A.SEND_ACTION_TO_ROBOT, 2, pid)  # its own seq space: accepted
        operator.decide(A.STOP, 3, None)
        got = poll_n(ch, 2)
        assert [d.kind for d in got] == [A.SEND_ACTION_TO_ROBOT, A.STOP]
        assert "stop: received (seq 3)" in str(
            p.parse_syscommand_params(operator.wait_dest(p.LOG))["text"]
        )
        operator.decide(A.STOP, 1, None)  # below this connection's highest: still a STOP
        hostile.decide(A.STOP, 0, 12345)  # any connection, any seq, any prompt
        assert [d.kind for d in poll_n(ch, 2)] == [A.STOP, A.STOP]
    finally:
        operator.close()
        hostile.close()


def test_a_dropped_re_send_is_answered_with_error_naming_why(link: Link) -> None:
    ch, c, pid = link
    c.decide(A.SEND_ACTION_TO_ROBOT, 4, pid)
    c.decide(A.SEND_ACTION_TO_ROBOT, 4, pid)
    assert "seq 4 was already received" in c.error()
    assert len(poll_n(ch, 1)) == 1 and drain(ch) == []


# -- finding 3: a decision for a prompt nobody saw -------------------------------------------
def test_a_decision_for_a_prompt_that_is_not_shown_is_refused_and_nothing_moves(
    make_channel: Callable[..., HeadsetChannel],
    connect: Callable[..., Headset],
) -> None:
    ch = make_channel()
    c = connect(ch.port)
    propose = show(ch, WaitingFor.PROPOSE_REQUEST)
    c.decide(A.PROPOSE_ACTION, 0, propose)
    assert poll_n(ch, 1)[0].prompt_id == propose
    decide = show(ch)  # the next step's proposal is shown
    c.decide(A.SEND_ACTION_TO_ROBOT, 1, propose)  # a lagging re-send of the double tap
    text = c.error()
    assert f"answers prompt {propose}" in text and f"shown now is {decide}" in text
    assert drain(ch) == []
    c.decide(A.SEND_ACTION_TO_ROBOT, 2, decide)
    assert poll_n(ch, 1)[0].prompt_id == decide


def test_a_new_run_accepts_no_decision_made_for_the_previous_one(
    make_channel: Callable[..., HeadsetChannel],
    connect: Callable[..., Headset],
) -> None:
    first = make_channel()
    old = show(first)
    second = make_channel()
    show(second)
    c = connect(second.port)
    c.decide(A.SEND_ACTION_TO_ROBOT, 0, old)
    assert "refused, nothing was done" in c.error()
    assert drain(second) == []


# -- finding 4 (the edge): points far off any image ------------------------------------------
def test_a_point_far_off_the_image_is_refused_at_the_bridge(
    make_channel: Callable[..., HeadsetChannel],
    connect: Callable[..., Headset],
) -> None:
    ch = make_channel()
    c = connect(ch.port)
    pid = show(ch, WaitingFor.OPERATOR_ACTION)
    c.decide(A.DEFINE_ACTION, 0, pid, pick_node=1, place_xy=(1e12, 10.0))
    assert "far outside any image" in c.error()
    assert drain(ch) == []


# -- finding 5: the connection slots can be squatted -----------------------------------------
def test_a_connection_that_sends_no_frame_is_closed_after_the_handshake_deadline() -> None:
    with BridgeServer(ServerConfig(port=0, handshake_timeout_s=0.3)) as srv:
        c = RawClient(srv.port)
        try:
            c.wait_dest(p.HANDSHAKE)
            assert "no complete frame within 0.3 s" in str(
                p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
            )
            c.wait_closed()
        finally:
            c.close()


def test_a_client_trickling_bytes_is_closed_for_its_receive_rate() -> None:
    with BridgeServer(ServerConfig(port=0, frame_timeout_s=0.3)) as srv:
        c = RawClient(srv.port)
        try:
            c.send(p.KEEPALIVE)
            frame = p.encode_syscommand(p.TOPIC_LIST, {})
            for byte in frame:  # one byte per 50 ms: the old idle check never fired
                if c.closed or any(f.destination == p.ERROR for f in c.frames):
                    break
                c.send(bytes([byte]))
                c._recv(0.05)
            text = str(p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"])
            assert text == (
                "a frame took more than 0.3 s to arrive (too slow: the bridge closes "
                "connections that trickle)"
            )
        finally:
            c.close()


def test_a_client_that_never_authenticates_is_closed_after_the_auth_timeout() -> None:
    with BridgeServer(ServerConfig(port=0, secret="pw", auth_timeout_s=0.3)) as srv:
        c = RawClient(srv.port)
        try:
            c.send(p.KEEPALIVE)
            c.subscribe(hi.PROMPT_TOPIC)
            text = ""
            deadline = time.monotonic() + 5.0
            while not text:  # keep the link busy: only the missing secret may close it
                assert time.monotonic() < deadline, "never closed for the missing secret"
                c.send(p.KEEPALIVE)
                c._recv(0.05)
                errors = [f for f in c.frames if f.destination == p.ERROR]
                text = str(p.parse_syscommand_params(errors[0])["text"]) if errors else ""
                assert not c.closed or text
            assert "not authenticated within 0.3 s" in text
        finally:
            c.close()


def test_nothing_an_unauthenticated_client_publishes_reaches_the_handler() -> None:
    received: list[str] = []
    with BridgeServer(
        ServerConfig(port=0, secret="pw"), on_message=lambda cid, t, b: received.append(t)
    ) as srv:
        c = RawClient(srv.port)
        try:
            stop = hi.DECISION_TOPICS[A.STOP]
            c.register(stop)
            c.send(Headset.frame(Decision(A.STOP, seq=0)))
            assert "before authentication" in str(
                p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
            )
            c.wait_closed()
            assert received == []
        finally:
            c.close()


def test_an_authenticating_headset_displaces_clients_squatting_every_slot() -> None:
    with BridgeServer(ServerConfig(port=0, secret="pw", max_pending=3)) as srv:
        squatters = [RawClient(srv.port) for _ in range(3)]
        headset = RawClient(srv.port)
        try:
            for s in squatters:
                s.send(p.KEEPALIVE)
            headset.sys(p.AUTH, {"secret": "pw"})
            assert p.parse_syscommand_params(headset.wait_dest(p.LOG))["text"] == "authenticated"
            wait_until(lambda: srv.client_count() == 1)
            text = str(p.parse_syscommand_params(squatters[0].wait_dest(p.ERROR))["text"])
            assert "displaced" in text
            squatters[0].wait_closed()
            # and squatters reconnecting again and again never push the headset out
            for _ in range(10):
                RawClient(srv.port).send(p.KEEPALIVE)
            headset.subscribe(hi.PROMPT_TOPIC)
            srv.publish(hi.PROMPT_TOPIC, hi.serialize(String(data="still served")))
            msg = hi.deserialize(headset.wait_dest(hi.PROMPT_TOPIC).payload, String)
            assert msg.data == "still served" and srv.client_count() == 1
        finally:
            for c in (*squatters, headset):
                c.close()


# -- finding 6: floods -------------------------------------------------------------------------
def test_decisions_beyond_the_rate_limit_are_refused_and_stop_still_passes(
    make_channel: Callable[..., HeadsetChannel],
    connect: Callable[..., Headset],
    caplog: pytest.LogCaptureFixture,
) -> None:
    ch = make_channel(decision_rate_hz=1.0, decision_burst=10, max_refusals=100)
    c = connect(ch.port)
    pid = show(ch)
    with caplog.at_level(logging.WARNING, logger="vr_bridge.server"):
        c.send(
            b"".join(
                Headset.frame(Decision(A.MOVE_NODE, s, 0, (1.0, 1.0), prompt_id=pid))
                for s in range(40)
            )
        )
        c.decide(A.STOP, 40, None)
        got = poll_n(ch, 11)
        texts = [c.error() for _ in range(30)]
    assert [d.kind for d in got].count(A.MOVE_NODE) == 10 and got[-1].kind is A.STOP
    assert all("rate limit" in t for t in texts)
    refusal_logs = [r for r in caplog.records if "refused" in r.getMessage()]
    assert len(refusal_logs) <= 8  # a flood does not flood the console


def test_an_exception_while_handling_a_frame_closes_only_that_connection_with_a_reason(
    caplog: pytest.LogCaptureFixture,
) -> None:
    def broken(cid: int, topic: str, payload: bytes) -> None:
        raise RuntimeError("handler bug")

    with BridgeServer(ServerConfig(port=0), on_message=broken) as srv:
        bad, good = RawClient(srv.port), RawClient(srv.port)
        try:
            bad.register(hi.DECISION_TOPICS[A.STOP])
            bad.send(Headset.frame(Decision(A.STOP, seq=0)))
            text = str(p.parse_syscommand_params(bad.wait_dest(p.ERROR))["text"])
            assert "failed to handle a frame (RuntimeError: handler bug)" in text
            bad.wait_closed()
            good.send(p.encode_syscommand(p.TOPIC_LIST, {}))
            good.wait_dest(p.TOPIC_LIST)
            assert "Fatal error" not in caplog.text
        finally:
            bad.close()
            good.close()


def test_a_record_with_trailing_bytes_is_taken_and_the_link_survives(link: Link) -> None:
    ch, c, pid = link
    topic, msg = hi.decision_to_message(Decision(A.PROPOSE_ACTION, 0, prompt_id=pid))
    c.send(p.encode_frame(topic, hi.serialize(msg) + bytes(100), null_terminate=True))
    c.decide(A.STOP, 1, None)
    assert [d.kind for d in poll_n(ch, 2)] == [A.PROPOSE_ACTION, A.STOP]


def test_declared_client_ids_are_remembered_for_a_bounded_number_of_connections() -> None:
    from vr_bridge.embedded import MAX_DECLARED, declare_client

    declared: dict[int, str] = {}
    for cid in range(MAX_DECLARED + 50):
        declare_client(declared, cid, hi.serialize(String(data=f"quest-{cid}")))
    assert len(declared) == MAX_DECLARED and min(declared) == 50
    with pytest.raises(InputError, match="1-64 printable characters"):
        declare_client(declared, 1, hi.serialize(String(data="x" * 65)))
