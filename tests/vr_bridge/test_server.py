"""The locked-down ROS-TCP server, driven over real loopback sockets."""

from __future__ import annotations

import concurrent.futures
import contextlib
import logging
import re
import socket
import struct
import time
from collections.abc import Callable, Iterator

import pytest
from std_msgs.msg import String, UInt64
from std_srvs.srv import Trigger

from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p
from vr_bridge.server import BridgeError, BridgeServer, ServerConfig, ServiceTimeoutError

WAIT_S = 3.0


class RawClient:
    """A Unity-like client at the byte level (null terminators on everything it sends)."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=WAIT_S)
        self.dec = p.FrameDecoder(max_frame_bytes=64 << 20)
        self.frames: list[p.Frame] = []
        self.closed = False

    def send(self, data: bytes) -> None:
        self.sock.sendall(data)

    def sys(self, command: str, params: dict[str, object] | None = None) -> None:
        self.send(p.encode_syscommand(command, params, null_terminate=True))

    def pub(self, topic: str, msg: object) -> None:
        self.send(p.encode_frame(topic, hi.serialize(msg), null_terminate=True))

    def register(self, topic: str) -> None:
        self.sys(p.PUBLISH, {"topic": topic, "message_name": hi.TOPICS_BY_NAME[topic].message_name})

    def subscribe(self, topic: str) -> None:
        self.sys(
            p.SUBSCRIBE, {"topic": topic, "message_name": hi.TOPICS_BY_NAME[topic].message_name}
        )

    def _recv(self, timeout_s: float) -> None:
        self.sock.settimeout(timeout_s)
        try:
            data = self.sock.recv(1 << 16)
        except TimeoutError:
            return
        except ConnectionError:
            data = b""
        if not data:
            self.closed = True
            return
        self.frames += self.dec.feed(data)

    def wait_for(self, pred: Callable[[p.Frame], bool], timeout_s: float = WAIT_S) -> p.Frame:
        deadline = time.monotonic() + timeout_s
        while True:
            for i, f in enumerate(self.frames):
                if pred(f):
                    del self.frames[: i + 1]
                    return f
            if self.closed or time.monotonic() > deadline:
                raise AssertionError(
                    f"no matching frame; got {[f.destination for f in self.frames]}"
                )
            self._recv(0.05)

    def wait_dest(self, destination: str) -> p.Frame:
        return self.wait_for(lambda f: f.destination == destination)

    def wait_closed(self, timeout_s: float = WAIT_S) -> None:
        deadline = time.monotonic() + timeout_s
        while not self.closed:
            if time.monotonic() > deadline:
                raise AssertionError("connection was not closed")
            self._recv(0.05)

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def received() -> list[tuple[int, str, bytes]]:
    return []


@pytest.fixture
def server(received: list[tuple[int, str, bytes]]) -> Iterator[BridgeServer]:
    srv = BridgeServer(
        ServerConfig(port=0, max_frame_bytes=4096, service_timeout_s=0.3),
        on_message=lambda cid, topic, payload: received.append((cid, topic, payload)),
    )
    srv.start()
    yield srv
    srv.close()


@pytest.fixture
def connect(server: BridgeServer) -> Iterator[Callable[[], RawClient]]:
    clients: list[RawClient] = []

    def make() -> RawClient:
        c = RawClient(server.port)
        clients.append(c)
        return c

    yield make
    for c in clients:
        c.close()


def wait_until(pred: Callable[[], bool], timeout_s: float = WAIT_S) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached")
        time.sleep(0.005)


def registered(server: BridgeServer, kind: str, name: str, n: int = 1) -> None:
    """Wait until ``n`` connections registered ``name`` (``kind``: "subscriptions", ...)."""
    wait_until(lambda: sum(name in r[kind] for r in server.registrations()) >= n)


@contextlib.contextmanager
def one_client(config: ServerConfig | None = None) -> Iterator[tuple[BridgeServer, RawClient]]:
    """A bridge with one raw client connected, both closed afterwards."""
    with BridgeServer(config or ServerConfig(port=0)) as srv:
        c = RawClient(srv.port)
        try:
            yield srv, c
        finally:
            c.close()


def stop_topic() -> str:
    from plans.dialogue import DecisionKind

    return hi.DECISION_TOPICS[DecisionKind.STOP]


def test_first_frame_is_the_handshake_without_terminators(connect: Callable[[], RawClient]) -> None:
    c = connect()
    c.sock.settimeout(WAIT_S)
    head = c.sock.recv(4)
    (n,) = struct.unpack("<I", head)
    assert c.sock.recv(n) == b"__handshake"


def test_registered_topic_message_reaches_the_handler_with_its_cdr_bytes(
    connect: Callable[[], RawClient], received: list[tuple[int, str, bytes]]
) -> None:
    c = connect()
    c.send(p.KEEPALIVE)
    c.register(stop_topic())
    c.pub(stop_topic(), UInt64(data=7))
    wait_until(lambda: len(received) == 1)
    assert received[0][1] == stop_topic()
    assert hi.deserialize(received[0][2], UInt64).data == 7


def test_robot_command_topic_is_refused_with_error_and_connection_stays_open(
    connect: Callable[[], RawClient], received: list[tuple[int, str, bytes]]
) -> None:
    c = connect()
    c.sys(p.PUBLISH, {"topic": "/robot/limb/left/joint_command", "message_name": "std_msgs/String"})
    err = c.wait_dest(p.ERROR)
    assert "not in the headset interface" in p.parse_syscommand_params(err)["text"]
    c.pub("/robot/limb/left/joint_command", String(data="go"))
    err = c.wait_dest(p.ERROR)
    assert "not registered to publish" in p.parse_syscommand_params(err)["text"]
    c.register(stop_topic())
    c.pub(stop_topic(), UInt64(data=1))
    wait_until(lambda: len(received) == 1)
    assert all(topic == stop_topic() for _, topic, _ in received)


def test_a_client_that_keeps_sending_refused_requests_is_closed_and_others_keep_working() -> None:
    """Each refusal costs a logged warning: without a cap a client answering every ``__error``
    with another robot command could flood the bridge's log at wire speed."""
    srv = BridgeServer(ServerConfig(port=0, max_refusals=5)).start()
    hostile, fine = RawClient(srv.port), RawClient(srv.port)
    try:
        hostile.send(  # in one write: nothing is sent after the bridge closed (an RST would
            b"".join(  # discard the __error still unread)
                p.encode_frame(
                    "/robot/limb/left/joint_command", hi.serialize(String(data=f"go {i}"))
                )
                for i in range(8)
            )
        )
        text = ""
        while "refused requests" not in text:
            text = str(p.parse_syscommand_params(hostile.wait_dest(p.ERROR))["text"])
        assert "more than 5 refused requests" in text
        hostile.wait_closed()
        fine.subscribe(hi.PROMPT_TOPIC)
        srv.publish(hi.PROMPT_TOPIC, hi.serialize(String(data="still here")))
        assert hi.deserialize(fine.wait_dest(hi.PROMPT_TOPIC).payload, String).data == "still here"
    finally:
        hostile.close()
        fine.close()
        srv.close()


def test_wrong_message_type_for_a_headset_topic_is_refused(
    connect: Callable[[], RawClient],
) -> None:
    c = connect()
    c.sys(p.SUBSCRIBE, {"topic": hi.PROMPT_TOPIC, "message_name": "std_msgs/Int32"})
    text = p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
    assert "std_msgs/String" in text and "std_msgs/Int32" in text


def test_published_state_reaches_two_clients_and_is_latched_for_late_subscribers(
    server: BridgeServer, connect: Callable[[], RawClient]
) -> None:
    a, b = connect(), connect()
    for c in (a, b):
        c.subscribe(hi.PROMPT_TOPIC)
    registered(server, "subscriptions", hi.PROMPT_TOPIC, n=2)
    server.publish(hi.PROMPT_TOPIC, hi.serialize(String(data='{"x":1}')))
    for c in (a, b):
        f = c.wait_dest(hi.PROMPT_TOPIC)
        assert hi.deserialize(f.payload, String).data == '{"x":1}'
    late = connect()
    late.subscribe(hi.PROMPT_TOPIC)
    assert hi.deserialize(late.wait_dest(hi.PROMPT_TOPIC).payload, String).data == '{"x":1}'
    wait_until(lambda: server.stats().frames_sent.get(hi.PROMPT_TOPIC) == 3)  # the replay too
    server.publish(hi.PROMPT_TOPIC, hi.serialize(String(data='{"x":2}')))
    assert hi.deserialize(late.wait_dest(hi.PROMPT_TOPIC).payload, String).data == '{"x":2}'


def test_oversize_frame_closes_only_that_connection(
    server: BridgeServer, connect: Callable[[], RawClient]
) -> None:
    bad, good = connect(), connect()
    good.subscribe(hi.PROMPT_TOPIC)
    bad.send(struct.pack("<I", 2) + b"/a" + struct.pack("<I", 1_000_000))
    reason = bad.wait_dest(p.ERROR)
    assert "exceed the limit of 4096 bytes" in p.parse_syscommand_params(reason)["text"]
    bad.wait_closed()
    wait_until(lambda: server.client_count() == 1)
    server.publish(hi.PROMPT_TOPIC, hi.serialize(String(data="still here")))
    assert hi.deserialize(good.wait_dest(hi.PROMPT_TOPIC).payload, String).data == "still here"


@pytest.mark.parametrize(
    ("garbage", "reason"),
    [
        (p.encode_frame("__publish", b"{oops", null_terminate=True), "payload is not JSON"),
        (
            p.encode_frame("__publish", b'{"topic": 3, "message_name": "x"}'),
            "parameter 'topic' must be a string",
        ),
        (p.encode_frame("__request", b'{"srv_id": "one"}'), "'srv_id' must be an integer"),
        (struct.pack("<I", 4) + b"/a\x00b" + struct.pack("<I", 0), "contains a NUL byte"),
        (p.encode_frame("__publish", b'{"a": ' + b"7" * 5000 + b"}"), "not acceptable JSON"),
        (p.encode_frame("__publish", b"[" * 30_000 + b"]" * 30_000), "not acceptable JSON"),
        (p.encode_frame("__publish", b"[" * 100_000 + b"]" * 100_000), "exceed the limit"),
    ],
    ids=[
        "bad-json",
        "topic-not-string",
        "srv-id-not-int",
        "nul-in-destination",
        "5000-digit-int",
        "deep-json",
        "100k-deep-json",
    ],
)
def test_malformed_input_closes_the_connection_with_a_reason(garbage: bytes, reason: str) -> None:
    with BridgeServer(ServerConfig(port=0)) as srv:
        c = RawClient(srv.port)
        try:
            c.send(garbage)
            assert reason in p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
            c.wait_closed()
            assert srv.stats().closed_for_errors == 1  # closed for its error, not a crash
        finally:
            c.close()


def test_malformed_cdr_on_a_decision_topic_closes_the_connection(
    connect: Callable[[], RawClient],
) -> None:
    from vr_bridge.embedded import open_headset_channel

    with open_headset_channel(port=0) as ch:
        c = RawClient(ch.port)
        try:
            c.register(stop_topic())
            c.send(p.encode_frame(stop_topic(), b"\x00\x01\x00\x00\x01", null_terminate=True))
            text = p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
            assert "CDR field at byte 4 needs 4 bytes" in text
            c.wait_closed()
        finally:
            c.close()


def test_remove_subscriber_stops_delivery_and_remove_publisher_revokes_publishing(
    server: BridgeServer, connect: Callable[[], RawClient], received: list[tuple[int, str, bytes]]
) -> None:
    c = connect()
    c.subscribe(hi.PROMPT_TOPIC)
    c.subscribe(hi.PROGRESS_TOPIC)
    c.register(stop_topic())
    c.sys(p.REMOVE_SUBSCRIBER, {"topic": hi.PROMPT_TOPIC})
    c.sys(p.REMOVE_PUBLISHER, {"topic": stop_topic()})
    c.sys(p.REMOVE_ROS_SERVICE, {"topic": hi.RESEND_STATE_SERVICE})
    assert "was not registered" in p.parse_syscommand_params(c.wait_dest(p.WARN))["text"]
    server.publish(hi.PROMPT_TOPIC, hi.serialize(String(data="p")))
    server.publish(hi.PROGRESS_TOPIC, hi.serialize(String(data="g")))
    c.wait_dest(hi.PROGRESS_TOPIC)
    assert not any(f.destination == hi.PROMPT_TOPIC for f in c.frames)
    c.pub(stop_topic(), UInt64(data=1))
    assert "not registered" in p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
    assert received == []


def test_topic_list_answers_with_the_interface_topics_and_types(
    connect: Callable[[], RawClient],
) -> None:
    c = connect()
    c.send(p.encode_frame("__topic_list", b"", null_terminate=True))
    doc = p.parse_syscommand_params(c.wait_dest(p.TOPIC_LIST))
    table = dict(zip(doc["topics"], doc["types"], strict=True))
    assert table[hi.CAMERA_TOPIC] == "sensor_msgs/CompressedImage"
    assert table[hi.SKELETON_MARKERS_TOPIC] == "visualization_msgs/MarkerArray"


def test_unknown_syscommand_is_refused_but_not_fatal(connect: Callable[[], RawClient]) -> None:
    c = connect()
    c.sys("__launch_missiles", {})
    assert "unknown system command" in p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
    c.send(p.encode_frame("__topic_list", b"", null_terminate=True))
    c.wait_dest(p.TOPIC_LIST)


def test_headset_service_call_resend_state_is_answered_with_its_srv_id(
    server: BridgeServer, connect: Callable[[], RawClient]
) -> None:
    c = connect()
    c.subscribe(hi.PROMPT_TOPIC)
    c.sys(p.ROS_SERVICE, {"topic": hi.RESEND_STATE_SERVICE, "message_name": "std_srvs/Trigger"})
    server.publish(hi.PROMPT_TOPIC, hi.serialize(String(data="state")))
    c.wait_dest(hi.PROMPT_TOPIC)
    c.sys(p.REQUEST, {"srv_id": 101})
    c.send(
        p.encode_frame(
            hi.RESEND_STATE_SERVICE, hi.serialize(Trigger.Request()), null_terminate=True
        )
    )
    assert p.parse_syscommand_params(c.wait_dest(p.RESPONSE)) == {"srv_id": 101}
    body = c.frames.pop(0)
    assert body.destination == hi.RESEND_STATE_SERVICE
    resp = hi.deserialize(body.payload, Trigger.Response)
    assert resp.success and resp.message == "re-sent 1 topics"
    c.wait_dest(hi.PROMPT_TOPIC)


def test_service_request_for_an_unregistered_service_is_refused(
    connect: Callable[[], RawClient],
) -> None:
    c = connect()
    c.sys(p.REQUEST, {"srv_id": 101})
    c.send(p.encode_frame("/robot/enable", b"\x00\x01\x00\x00\x00", null_terminate=True))
    assert "did not register" in p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]


def test_headset_service_call_times_out_with_error_and_a_failure_response() -> None:
    never: concurrent.futures.Future[bytes] = concurrent.futures.Future()
    srv = BridgeServer(
        ServerConfig(port=0, service_timeout_s=0.2),
        service_handlers={hi.RESEND_STATE_SERVICE: lambda cid, req: never},
    ).start()
    c = RawClient(srv.port)
    try:
        c.sys(p.ROS_SERVICE, {"topic": hi.RESEND_STATE_SERVICE, "message_name": "std_srvs/Trigger"})
        c.sys(p.REQUEST, {"srv_id": 101})
        c.send(p.encode_frame(hi.RESEND_STATE_SERVICE, hi.serialize(Trigger.Request())))
        text = p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
        assert "request 101 timed out after 0.2 s" in text
        assert p.parse_syscommand_params(c.wait_dest(p.RESPONSE)) == {"srv_id": 101}
        resp = hi.deserialize(c.frames.pop(0).payload, Trigger.Response)
        assert not resp.success and "timed out" in resp.message
    finally:
        c.close()
        srv.close()


def test_bridge_calls_the_headset_service_and_gets_its_answer(
    server: BridgeServer, connect: Callable[[], RawClient]
) -> None:
    c = connect()
    c.sys(p.UNITY_SERVICE, {"topic": hi.PING_SERVICE, "message_name": "std_srvs/Trigger"})
    registered(server, "unity_services", hi.PING_SERVICE)
    fut = server.call_unity_service(hi.PING_SERVICE, hi.serialize(Trigger.Request()))
    req = p.parse_syscommand_params(c.wait_dest(p.REQUEST))
    assert req["srv_id"] >= p.FIRST_SERVER_SRV_ID
    assert c.frames.pop(0).destination == hi.PING_SERVICE
    c.sys(p.RESPONSE, {"srv_id": req["srv_id"]})
    c.send(
        p.encode_frame(
            hi.PING_SERVICE,
            hi.serialize(Trigger.Response(success=True, message="quest2")),
            null_terminate=True,
        )
    )
    assert hi.deserialize(fut.result(WAIT_S), Trigger.Response).message == "quest2"


def test_bridge_call_to_a_silent_headset_times_out_and_tells_the_headset(
    server: BridgeServer, connect: Callable[[], RawClient]
) -> None:
    c = connect()
    c.sys(p.UNITY_SERVICE, {"topic": hi.PING_SERVICE, "message_name": "std_srvs/Trigger"})
    registered(server, "unity_services", hi.PING_SERVICE)
    fut = server.call_unity_service(hi.PING_SERVICE, b"\x00\x01\x00\x00\x00", timeout_s=0.2)
    with pytest.raises(ServiceTimeoutError, match=r"timed out after 0\.2 s"):
        fut.result(WAIT_S)
    assert "timed out" in p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]


def test_call_with_no_headset_implementing_the_service_fails_at_once(server: BridgeServer) -> None:

    with pytest.raises(BridgeError, match="no connected headset implements"):
        server.call_unity_service(hi.PING_SERVICE, b"").result(WAIT_S)


def test_stalled_client_does_not_block_publish_and_fast_client_gets_the_newest_frame(
    server: BridgeServer, connect: Callable[[], RawClient]
) -> None:
    stalled, fast = connect(), connect()
    stalled.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    for c in (stalled, fast):
        c.subscribe(hi.CAMERA_TOPIC)
    registered(server, "subscriptions", hi.CAMERA_TOPIC, n=2)
    frame = bytes(200_000)
    for i in range(60):
        server.publish(hi.CAMERA_TOPIC, frame[:-4] + struct.pack("<I", i))
    last = None
    while last != 59:
        f = fast.wait_dest(hi.CAMERA_TOPIC)
        last = struct.unpack("<I", f.payload[-4:])[0]
    stats = server.stats()
    assert stats.frames_coalesced.get(hi.CAMERA_TOPIC, 0) > 0  # the stalled client's backlog


def test_secret_required_before_data_and_wrong_secret_closes() -> None:
    srv = BridgeServer(ServerConfig(port=0, secret="s3cret")).start()
    try:
        wrong = RawClient(srv.port)
        wrong.sys(p.AUTH, {"secret": "guess"})
        assert p.parse_syscommand_params(wrong.wait_dest(p.ERROR))["text"] == "wrong shared secret"
        wrong.wait_closed()
        early = RawClient(srv.port)
        early.register(stop_topic())
        early.pub(stop_topic(), UInt64(data=1))
        assert (
            "before authentication" in p.parse_syscommand_params(early.wait_dest(p.ERROR))["text"]
        )
        early.wait_closed()
        srv.publish(hi.PROMPT_TOPIC, hi.serialize(String(data="hello")))
        ok = RawClient(srv.port)
        ok.subscribe(hi.PROMPT_TOPIC)  # registration before auth is kept
        ok.sys(p.AUTH, {"secret": "s3cret"})
        assert hi.deserialize(ok.wait_dest(hi.PROMPT_TOPIC).payload, String).data == "hello"
        assert srv.client_count() == 1
        for c in (wrong, early, ok):
            c.close()
    finally:
        srv.close()


def test_secret_on_the_auth_topic_works_for_the_stock_unity_connector() -> None:
    srv = BridgeServer(ServerConfig(port=0, secret="s3cret")).start()
    c = RawClient(srv.port)
    try:
        c.register(hi.AUTH_TOPIC)
        c.pub(hi.AUTH_TOPIC, String(data="s3cret"))
        assert p.parse_syscommand_params(c.wait_dest(p.LOG))["text"] == "authenticated"
        wait_until(lambda: srv.client_count() == 1)
    finally:
        c.close()
        srv.close()


def test_regression_topic_list_before_auth_does_not_close_a_stock_connector() -> None:
    """ROS-TCP-Connector 0.7 sends, on its own, keepalive -> registrations -> ``__topic_list``
    (``OnConnectionStartedCallback`` -> ``RefreshTopicsList``) before the app can publish the
    secret; closing the connection on that ``__topic_list`` would lock the stock app out."""
    srv = BridgeServer(ServerConfig(port=0, secret="s3cret")).start()
    c = RawClient(srv.port)
    try:
        c.wait_dest(p.HANDSHAKE)
        c.send(p.KEEPALIVE)
        c.subscribe(hi.PROMPT_TOPIC)
        c.register(hi.AUTH_TOPIC)
        c.sys(p.TOPIC_LIST, {})  # JsonUtility.ToJson(new SysCommand_TopicsRequest()) == "{}"
        c.sys(p.WARN, {"text": "the app may log before authenticating"})
        listing = p.parse_syscommand_params(c.wait_dest(p.TOPIC_LIST))
        assert hi.PROMPT_TOPIC in listing["topics"]
        c.pub(hi.AUTH_TOPIC, String(data="s3cret"))
        assert p.parse_syscommand_params(c.wait_dest(p.LOG))["text"] == "authenticated"
        wait_until(lambda: srv.client_count() == 1)
        assert not c.closed
    finally:
        c.close()
        srv.close()


def test_client_without_keepalives_is_dropped_after_the_idle_timeout() -> None:
    srv = BridgeServer(ServerConfig(port=0, idle_timeout_s=0.3, keepalive_interval_s=0.1)).start()
    c = RawClient(srv.port)
    try:
        c.wait_dest(p.HANDSHAKE)
        assert c.wait_for(lambda f: f.is_keepalive or f.destination == p.ERROR).is_keepalive
        reason = p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"]
        assert reason == "nothing received for 0.3 s (no keepalive)"
        c.wait_closed(timeout_s=2.0)
        wait_until(lambda: srv.client_count() == 0)
    finally:
        c.close()
        srv.close()


def test_publish_on_a_headset_to_bridge_topic_is_a_programming_error(
    server: BridgeServer,
) -> None:
    from skeleton.errors import InputError

    with pytest.raises(InputError, match="not a bridge->headset topic"):
        server.publish(stop_topic(), b"")


def test_connections_beyond_the_limit_are_refused_and_the_others_keep_working() -> None:
    srv = BridgeServer(ServerConfig(port=0, max_clients=1)).start()
    first, second = RawClient(srv.port), RawClient(srv.port)
    try:
        assert (
            "too many connections" in p.parse_syscommand_params(second.wait_dest(p.ERROR))["text"]
        )
        second.wait_closed()
        first.subscribe(hi.PROMPT_TOPIC)
        srv.publish(hi.PROMPT_TOPIC, hi.serialize(String(data="ok")))
        assert hi.deserialize(first.wait_dest(hi.PROMPT_TOPIC).payload, String).data == "ok"
    finally:
        first.close()
        second.close()
        srv.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"port": 70000}, "port 70000"),
        ({"secret": ""}, "secret must not be empty"),
        ({"max_refusals": 0}, "max_refusals must be >= 1"),
        ({"service_timeout_s": 0}, "service_timeout_s must be > 0"),
        ({"max_frame_bytes": 10}, "max_frame_bytes must be >= 64"),
    ],
)
def test_bad_server_configuration_is_rejected_naming_the_option(
    kwargs: dict[str, object], message: str
) -> None:
    from skeleton.errors import InputError

    with pytest.raises(InputError, match=message):
        ServerConfig(**kwargs)  # type: ignore[arg-type]


def test_second_server_on_a_taken_port_fails_with_a_clear_error(server: BridgeServer) -> None:

    with pytest.raises(BridgeError, match=rf"cannot listen on 127\.0\.0\.1:{server.port}"):
        BridgeServer(ServerConfig(port=server.port)).start()


def test_a_client_that_stops_reading_is_disconnected_after_the_stall_timeout() -> None:
    srv = BridgeServer(
        ServerConfig(port=0, stall_timeout_s=0.3, write_buffer_bytes=64 * 1024)
    ).start()
    stalled = RawClient(srv.port)
    stalled.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    try:
        stalled.subscribe(hi.CAMERA_TOPIC)
        registered(srv, "subscriptions", hi.CAMERA_TOPIC)
        deadline = time.monotonic() + WAIT_S
        while srv.client_count() == 1:  # keep the headset's buffers full until it is dropped
            srv.publish(hi.CAMERA_TOPIC, bytes(300_000))
            with contextlib.suppress(AssertionError):  # dropped within 20 ms: done
                wait_until(lambda: srv.client_count() == 0, timeout_s=0.02)
            assert time.monotonic() < deadline, "the stalled client was never disconnected"
        assert srv.stats().closed_for_errors == 1
    finally:
        stalled.close()
        srv.close()


def test_a_malformed_secret_on_the_auth_topic_closes_naming_the_topic_and_the_fault() -> None:
    with one_client(ServerConfig(port=0, secret="s3cret")) as (srv, c):
        c.register(hi.AUTH_TOPIC)
        c.send(p.encode_frame(hi.AUTH_TOPIC, b"\x00\x01\x00\x00\x01", null_terminate=True))
        text = str(p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"])
        assert text.startswith(f"protocol error: {hi.AUTH_TOPIC}: ")
        assert "is not a valid String CDR message" in text
        c.wait_closed()
        assert srv.client_count() == 0


def test_a_client_that_reads_again_gets_every_topic_left_pending_and_every_frame_is_counted() -> (
    None
):
    """What waited while the headset's buffer was full goes out when it drains, without a new
    publish to push it (keepalives are far off here), and the statistics account for every
    published frame: sent, or replaced by a newer one before it could be."""
    srv = BridgeServer(
        ServerConfig(
            port=0,
            write_buffer_bytes=64 * 1024,
            keepalive_interval_s=60.0,
            idle_timeout_s=60.0,
            stall_timeout_s=60.0,
        )
    ).start()
    slow = RawClient(srv.port)  # reads nothing until the bridge has to hold frames back
    try:
        for topic in (hi.CAMERA_TOPIC, hi.PROMPT_TOPIC):
            slow.subscribe(topic)
        registered(srv, "subscriptions", hi.PROMPT_TOPIC)
        published = 0
        deadline = time.monotonic() + 30.0
        while not srv.stats().frames_coalesced.get(hi.CAMERA_TOPIC):  # its buffer is full
            assert time.monotonic() < deadline, "the client's buffer never filled"
            srv.publish(hi.CAMERA_TOPIC, bytes(300_000))
            published += 1
            with contextlib.suppress(AssertionError):
                wait_until(lambda: bool(srv.stats().frames_coalesced), timeout_s=0.02)
        srv.publish(hi.CAMERA_TOPIC, bytes(299_996) + struct.pack("<I", 7))
        srv.publish(hi.PROMPT_TOPIC, hi.serialize(String(data="after the backlog")))
        published += 1
        prompt = slow.wait_for(lambda f: f.destination == hi.PROMPT_TOPIC, timeout_s=10.0)
        assert hi.deserialize(prompt.payload, String).data == "after the backlog"
        cameras = [f for f in slow.frames if f.destination == hi.CAMERA_TOPIC]
        assert cameras == [] or struct.unpack("<I", cameras[-1].payload[-4:])[0] == 7

        def accounted() -> bool:
            stats = srv.stats()
            sent = stats.frames_sent.get(hi.CAMERA_TOPIC, 0)
            return sent + stats.frames_coalesced.get(hi.CAMERA_TOPIC, 0) == published

        wait_until(accounted)
        assert srv.stats().frames_sent.get(hi.PROMPT_TOPIC) == 1
    finally:
        slow.close()
        srv.close()


def test_a_secret_sent_to_a_bridge_that_needs_none_is_answered_and_the_headset_stays(
    server: BridgeServer, connect: Callable[[], RawClient], received: list[tuple[int, str, bytes]]
) -> None:
    c = connect()
    c.sys(p.AUTH, {"secret": "s3cret"})
    assert p.parse_syscommand_params(c.wait_dest(p.LOG))["text"] == "this bridge needs no secret"
    c.register(stop_topic())
    c.pub(stop_topic(), UInt64(data=3))
    wait_until(lambda: len(received) == 1)
    assert server.client_count() == 1 and server.stats().closed_for_errors == 0


def test_a_headset_beyond_the_limit_is_refused_when_it_authenticates() -> None:
    """With a secret, connecting is free (slots for the unauthenticated) but only
    ``max_clients`` headsets may be attached: the one over the limit is told and closed."""
    with BridgeServer(ServerConfig(port=0, secret="s3cret", max_clients=1)) as srv:
        first, second = RawClient(srv.port), RawClient(srv.port)
        try:
            first.sys(p.AUTH, {"secret": "s3cret"})
            assert p.parse_syscommand_params(first.wait_dest(p.LOG))["text"] == "authenticated"
            second.sys(p.AUTH, {"secret": "s3cret"})
            assert p.parse_syscommand_params(second.wait_dest(p.ERROR))["text"] == (
                "too many headsets (limit 1); try later"
            )
            second.wait_closed()
            assert srv.client_count() == 1
        finally:
            first.close()
            second.close()


def test_before_start_or_after_close_nothing_is_sent_and_a_headset_call_fails_at_once() -> None:
    srv = BridgeServer(ServerConfig(port=0))
    for when in ("before start", "after close"):
        if when == "after close":
            srv.start().close()
        srv.send_to(1, hi.PROGRESS_TOPIC, b"")  # none of these raises: there is nobody to tell
        srv.tell(1, p.ERROR, "nobody listens")
        srv.publish(hi.PROGRESS_TOPIC, b"")
        fut = srv.call_unity_service(hi.PING_SERVICE, b"")
        with pytest.raises(BridgeError, match=r"^the bridge server is not running$"):
            fut.result(timeout=0)


def test_calling_a_service_the_headset_does_not_implement_is_a_programming_error(
    server: BridgeServer,
) -> None:
    from skeleton.errors import InputError

    with pytest.raises(InputError, match="is not a headset-implemented service"):
        server.call_unity_service(hi.RESEND_STATE_SERVICE, b"")


def test_registrations_name_what_each_connection_registered_and_are_empty_when_not_serving(
    server: BridgeServer, connect: Callable[[], RawClient]
) -> None:
    c = connect()
    c.register(stop_topic())
    c.subscribe(hi.PROMPT_TOPIC)
    registered(server, "subscriptions", hi.PROMPT_TOPIC)
    (mine,) = server.registrations()
    assert mine == {
        "publishes": [stop_topic()],
        "subscriptions": [hi.PROMPT_TOPIC],
        "ros_services": [],
        "unity_services": [],
    }
    idle = BridgeServer(ServerConfig(port=0))
    assert idle.registrations() == []  # not started
    idle.start().close()
    assert idle.registrations() == []  # closed


def test_send_to_reaches_only_the_connection_named_once_it_is_authenticated() -> None:
    ready: list[int] = []
    with BridgeServer(ServerConfig(port=0, secret="s3cret"), on_client_ready=ready.append) as srv:
        srv.send_to(1, hi.PROGRESS_TOPIC, b"")  # nobody is connected yet: nothing happens
        a, b, waiting = RawClient(srv.port), RawClient(srv.port), RawClient(srv.port)
        try:
            for c in (a, b, waiting):
                c.subscribe(hi.PROGRESS_TOPIC)
            for c in (a, b):
                c.sys(p.AUTH, {"secret": "s3cret"})
                c.wait_dest(p.LOG)
            registered(srv, "subscriptions", hi.PROGRESS_TOPIC, n=3)
            wait_until(lambda: len(ready) == 2)
            for cid in (*ready, 3):  # 3: the connection that never authenticated
                srv.send_to(cid, hi.PROGRESS_TOPIC, hi.serialize(String(data=f"to {cid}")))
            for c, cid in zip((a, b), ready, strict=True):
                f = c.wait_dest(hi.PROGRESS_TOPIC)
                assert hi.deserialize(f.payload, String).data == f"to {cid}"
            wait_until(lambda: srv.stats().frames_sent.get(hi.PROGRESS_TOPIC) == 2)
            with pytest.raises(AssertionError, match="no matching frame"):
                waiting.wait_for(lambda f: f.destination == hi.PROGRESS_TOPIC, timeout_s=0.3)
        finally:
            for c in (a, b, waiting):
                c.close()


def test_refusals_are_logged_as_warnings_up_to_a_bound_then_quietly(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.DEBUG, logger="vr_bridge.server")
    with one_client() as (_, c):
        c.pub(stop_topic(), UInt64(data=1))  # not registered: refused
        text = str(p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"])
        assert text.endswith("publishable topics: none registered")
        c.register(stop_topic())
        for _ in range(9):
            c.pub(hi.AUTH_TOPIC, String(data="x"))
        for _ in range(9):
            text = str(p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"])
        assert text.endswith(f"publishable topics: [{stop_topic()!r}]")
    refusals = [r for r in caplog.records if "refused" in r.getMessage()]
    assert [r.levelno for r in refusals] == [logging.WARNING] * 8 + [logging.DEBUG] * 2
    assert re.fullmatch(
        rf"client 1 \(127\.0\.0\.1:\d+\): refused: {re.escape(text)}", refusals[-1].getMessage()
    )


def test_an_error_told_to_a_headset_is_logged_and_other_notices_are_not(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.INFO, logger="vr_bridge.server")
    ready: list[int] = []
    with BridgeServer(ServerConfig(port=0), on_client_ready=ready.append) as srv:
        c = RawClient(srv.port)
        try:
            wait_until(lambda: len(ready) == 1)
            srv.tell(ready[0], p.LOG, "just so you know")
            srv.tell(ready[0], p.ERROR, "that was refused")
            assert p.parse_syscommand_params(c.wait_dest(p.LOG))["text"] == "just so you know"
            assert p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"] == "that was refused"
        finally:
            c.close()
    told = [r.getMessage() for r in caplog.records if r.getMessage().startswith("client ")]
    assert f"client {ready[0]}: that was refused" in told
    assert not any("just so you know" in m for m in told)


def test_with_a_secret_nothing_published_reaches_a_subscriber_before_it_authenticates() -> None:
    with BridgeServer(ServerConfig(port=0, secret="s3cret")) as srv:
        ok, outsider = RawClient(srv.port), RawClient(srv.port)
        try:
            for c in (ok, outsider):
                c.subscribe(hi.PROGRESS_TOPIC)
            ok.sys(p.AUTH, {"secret": "s3cret"})
            ok.wait_dest(p.LOG)
            registered(srv, "subscriptions", hi.PROGRESS_TOPIC, n=2)
            srv.publish(hi.PROGRESS_TOPIC, hi.serialize(String(data="for headsets only")))
            ok.wait_dest(hi.PROGRESS_TOPIC)  # published after both subscribed
            wait_until(lambda: srv.stats().frames_sent.get(hi.PROGRESS_TOPIC) == 1)
            assert not any(f.destination == hi.PROGRESS_TOPIC for f in outsider.frames)
            with pytest.raises(AssertionError, match="no matching frame"):
                outsider.wait_for(lambda f: f.destination == hi.PROGRESS_TOPIC, timeout_s=0.3)
        finally:
            ok.close()
            outsider.close()


def _keepalives(c: RawClient, n: int) -> float:
    """Wait for ``n`` keepalives from the bridge; the time they took [s]."""
    started = time.monotonic()
    for _ in range(n):
        c.wait_for(lambda f: f.is_keepalive)
    return time.monotonic() - started


def test_deadlines_close_only_what_they_are_for() -> None:
    """The bridge's housekeeping runs every few milliseconds here (keepalives every 50 ms):
    an authenticated headset outlives the authentication deadline, a half-sent frame lives
    until its own deadline, and a newcomer gets its full time to authenticate."""
    cfg = ServerConfig(
        port=0,
        secret="s3cret",
        auth_timeout_s=0.6,
        keepalive_interval_s=0.05,
        idle_timeout_s=30.0,
        frame_timeout_s=30.0,
    )
    with BridgeServer(cfg) as srv:
        headset = RawClient(srv.port)
        try:
            headset.sys(p.AUTH, {"secret": "s3cret"})
            headset.wait_dest(p.LOG)
            headset.send(struct.pack("<I", 2) + b"/a")  # the start of a frame
            newcomer = RawClient(srv.port)
            connected = time.monotonic()
            _keepalives(newcomer, 3)  # it was not closed at once
            assert _keepalives(headset, 20) >= 0.6  # past the authentication deadline
            reason = p.parse_syscommand_params(newcomer.wait_dest(p.ERROR))["text"]
            assert reason == "not authenticated within 0.6 s"
            assert time.monotonic() - connected >= 0.6
            assert not headset.closed and srv.client_count() == 1
        finally:
            headset.close()
            newcomer.close()


def test_a_headset_that_hangs_up_is_closed_as_a_normal_end_not_an_error(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.INFO, logger="vr_bridge.server")
    with one_client() as (srv, c):
        c.subscribe(hi.PROGRESS_TOPIC)
        registered(srv, "subscriptions", hi.PROGRESS_TOPIC)
        c.sock.shutdown(socket.SHUT_WR)
        c.wait_closed()
        wait_until(lambda: srv.client_count() == 0)
        assert srv.stats().closed_for_errors == 0
        assert not any(f.destination == p.ERROR for f in c.frames)
    closing = [r.getMessage() for r in caplog.records if r.getMessage().startswith("closing")]
    assert len(closing) == 1 and closing[0].endswith(": peer closed the connection")
    assert any(
        r.getMessage().endswith(f"{p.SUBSCRIBE} {hi.PROGRESS_TOPIC} (std_msgs/String) OK")
        for r in caplog.records
    )


def test_a_client_that_keeps_sending_keepalives_is_never_dropped_as_idle() -> None:
    cfg = ServerConfig(port=0, idle_timeout_s=0.3, handshake_timeout_s=0.3)
    with one_client(cfg) as (srv, c):
        started = time.monotonic()
        while time.monotonic() - started < 1.0:  # more than three idle and handshake timeouts
            c.send(p.KEEPALIVE)
            c._recv(0.05)
            assert not c.closed, f"closed: {[f.destination for f in c.frames]}"
        assert srv.client_count() == 1
        assert not any(f.destination == p.ERROR for f in c.frames)


def test_commands_before_authentication_close_naming_the_command_or_the_bad_secret() -> None:
    with one_client(ServerConfig(port=0, secret="s3cret")) as (_, c):
        c.sys(p.REQUEST, {"srv_id": 1})
        assert p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"] == (
            f"{p.REQUEST} before authentication"
        )
    with one_client(ServerConfig(port=0, secret="s3cret")) as (_, c):
        c.sys(p.AUTH, {"secret": 3})
        assert p.parse_syscommand_params(c.wait_dest(p.ERROR))["text"] == (
            f"protocol error: {p.AUTH}: parameter 'secret' must be a string, got 3"
        )


def test_a_headset_whose_connection_is_reset_frees_its_slot(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """A Wi-Fi drop resets the connection rather than closing it: the slot must come back, or
    with ``max_clients=1`` the headset could never attach again."""
    caplog.set_level(logging.INFO, logger="vr_bridge.server")
    with BridgeServer(ServerConfig(port=0, max_clients=1)) as srv:
        lost = RawClient(srv.port)
        lost.subscribe(hi.PROGRESS_TOPIC)
        registered(srv, "subscriptions", hi.PROGRESS_TOPIC)
        lost.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        lost.close()  # with a zero linger: a reset, not an end of stream
        wait_until(lambda: srv.client_count() == 0)
        assert srv.stats().closed_for_errors == 0
        again = RawClient(srv.port)
        try:
            again.subscribe(hi.PROGRESS_TOPIC)
            registered(srv, "subscriptions", hi.PROGRESS_TOPIC)
            srv.publish(hi.PROGRESS_TOPIC, hi.serialize(String(data="back")))
            assert hi.deserialize(again.wait_dest(hi.PROGRESS_TOPIC).payload, String).data == "back"
        finally:
            again.close()
    lost_logs = [r.getMessage() for r in caplog.records if "connection lost: " in r.getMessage()]
    assert len(lost_logs) == 1 and lost_logs[0].startswith("closing connection 1 ")


@pytest.mark.parametrize(("secret", "warned"), [(None, True), ("s3cret", False)])
def test_a_bridge_on_another_address_without_a_secret_warns_that_anyone_can_press_buttons(
    caplog: pytest.LogCaptureFixture, secret: str | None, warned: bool
) -> None:
    """127.0.0.2 is still this machine (all of 127/8 is loopback on Linux) but not one of the
    names the bridge knows as loopback, so it stands for any other address here."""
    caplog.set_level(logging.WARNING, logger="vr_bridge.server")
    with BridgeServer(ServerConfig(host="127.0.0.1", port=0)):
        pass
    assert not caplog.records  # loopback: no warning
    with BridgeServer(ServerConfig(host="127.0.0.2", port=0, secret=secret)):
        pass
    expected = (
        "the headset bridge listens on 127.0.0.2 without a shared secret: anyone on the "
        "network can press the operator's buttons (set --secret)"
    )
    assert [r.getMessage() for r in caplog.records] == ([expected] if warned else [])
