"""The TCP server the headset connects to: the ROS-TCP-Endpoint 0.7 protocol, locked down.

Why not the stock endpoint: it lets any client publish anything (robot commands included),
trusts every length it reads, crashes on ``__remove_*`` and lets service calls hang. This server
speaks the same bytes but

* accepts only the topics and services of :mod:`vr_bridge.headset_interface` (anything else is
  refused with ``__error`` and logged),
* optionally requires a shared secret (``__auth {"secret"}`` or a ``std_msgs/String`` on
  ``/foldtree/auth``) before any data flows,
* closes a connection whose frame is oversize or malformed, with a logged reason, and keeps
  serving the others,
* never blocks its caller: :meth:`BridgeServer.publish` hands bytes to the event loop thread;
  each client has a bounded queue of system frames and one pending slot per topic, so a slow
  client gets the newest camera frame instead of a backlog, and a stalled one is disconnected,
* times out service calls in both directions with an ``__error``.

Threading: one asyncio event loop in a daemon thread owns all sockets and client state. The
``on_message`` callback runs in that thread and must return quickly.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import hmac
import itertools
import logging
import socket
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from skeleton.errors import FoldtreeError, InputError
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p

log = logging.getLogger(__name__)

#: ``on_message(client_id, topic, cdr_payload)``; raise :class:`protocol.ProtocolError` to close
#: the connection, :class:`InputError` to answer ``__error`` and keep it.
MessageHandler = Callable[[int, str, bytes], None]
#: ``handler(client_id, request_cdr)`` returns the response CDR, or a future of it.
ServiceHandler = Callable[[int, bytes], "bytes | concurrent.futures.Future[bytes]"]


class BridgeError(FoldtreeError):
    """The bridge could not do what was asked (bind, reach a headset, get an answer)."""


class ServiceTimeoutError(BridgeError):
    """A service call got no answer within its timeout."""


@dataclass(frozen=True)
class ServerConfig:
    """Limits and addresses of the server; all times in seconds."""

    host: str = "127.0.0.1"
    port: int = 10000
    secret: str | None = None
    max_frame_bytes: int = p.DEFAULT_MAX_FRAME_BYTES
    max_queued_frames: int = 256
    service_timeout_s: float = 2.0
    auth_timeout_s: float = 5.0
    idle_timeout_s: float = 10.0
    keepalive_interval_s: float = 1.0
    stall_timeout_s: float = 5.0
    write_buffer_bytes: int = 256 * 1024
    max_clients: int = 8
    #: refusals (``__error`` answers) one connection may earn before it is closed: a client
    #: that keeps sending what the interface refuses is broken or hostile, and each refusal
    #: costs a logged warning.
    max_refusals: int = 64

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise InputError(f"port {self.port} is not in 0..65535")
        if self.secret is not None and not self.secret:
            raise InputError("the shared secret must not be empty (omit it to disable auth)")
        for name in (
            "service_timeout_s",
            "auth_timeout_s",
            "idle_timeout_s",
            "keepalive_interval_s",
            "stall_timeout_s",
        ):
            if getattr(self, name) <= 0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.max_frame_bytes < 64:
            raise InputError(f"max_frame_bytes must be >= 64, got {self.max_frame_bytes}")
        if self.max_clients < 1:
            raise InputError(f"max_clients must be >= 1, got {self.max_clients}")
        if self.max_refusals < 1:
            raise InputError(f"max_refusals must be >= 1, got {self.max_refusals}")
        if self.max_queued_frames < 4:
            raise InputError(f"max_queued_frames must be >= 4, got {self.max_queued_frames}")


@dataclass
class _Client:
    id: int
    peer: str
    transport: asyncio.Transport
    authenticated: bool
    connected_at: float
    last_rx: float
    last_tx: float
    publishes: dict[str, str] = field(default_factory=dict)
    subscriptions: set[str] = field(default_factory=set)
    ros_services: set[str] = field(default_factory=set)
    unity_services: set[str] = field(default_factory=set)
    pending_srv: tuple[bool, int] | None = None
    calls: dict[int, concurrent.futures.Future[bytes]] = field(default_factory=dict)
    fifo: deque[bytes] = field(default_factory=deque)
    latest: OrderedDict[str, bytes] = field(default_factory=OrderedDict)
    paused_since: float | None = None  # the transport's buffer is full (flow control)
    closing: bool = False
    refusals: int = 0


@dataclass
class ServerStats:
    """Counters for benchmarks and logs (read with :meth:`BridgeServer.stats`)."""

    frames_sent: dict[str, int] = field(default_factory=dict)
    frames_coalesced: dict[str, int] = field(default_factory=dict)
    connections: int = 0
    refused: int = 0
    closed_for_errors: int = 0


def _normalise_type(name: str, kind: str) -> str:
    parts = name.split("/")
    if len(parts) == 3 and parts[1] == kind:
        return f"{parts[0]}/{parts[2]}"
    return name


class BridgeServer:
    """A ROS-TCP-Endpoint compatible server for the headset interface."""

    def __init__(
        self,
        config: ServerConfig | None = None,
        *,
        on_message: MessageHandler | None = None,
        service_handlers: Mapping[str, ServiceHandler] | None = None,
        on_clients_changed: Callable[[int], None] | None = None,
        on_client_ready: Callable[[int], None] | None = None,
    ) -> None:
        self.config = config or ServerConfig()
        self._on_message = on_message
        self._service_handlers: dict[str, ServiceHandler] = dict(service_handlers or {})
        self._on_clients_changed = on_clients_changed
        self._on_client_ready = on_client_ready
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._server: asyncio.AbstractServer | None = None
        self._clients: dict[int, _Client] = {}
        self._latched: OrderedDict[str, bytes] = OrderedDict()  # in latest-publish order
        self._ids = itertools.count(1)
        self._srv_ids = itertools.count(p.FIRST_SERVER_SRV_ID)
        self._ready_count = 0
        self._count_lock = threading.Lock()
        self._stats = ServerStats()
        self._port = self.config.port
        self._started = threading.Event()
        self._start_error: BaseException | None = None
        self._stopped = False

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> BridgeServer:
        """Bind and serve in a daemon thread; raises :class:`BridgeError` if binding fails."""
        if self._thread is not None:
            raise BridgeError("the bridge server is already started")
        self._thread = threading.Thread(target=self._run, name="vr-bridge-server", daemon=True)
        self._thread.start()
        self._started.wait()
        if self._start_error is not None:
            self._thread.join()
            raise BridgeError(
                f"cannot listen on {self.config.host}:{self.config.port}: {self._start_error} "
                "(is another bridge running? choose another --port)"
            ) from self._start_error
        log.info("headset bridge listening on %s:%d", self.config.host, self._port)
        if self.config.secret is None and self.config.host not in ("127.0.0.1", "localhost", "::1"):
            log.warning(
                "the headset bridge listens on %s without a shared secret: anyone on the "
                "network can press the operator's buttons (set --secret)",
                self.config.host,
            )
        return self

    @property
    def port(self) -> int:
        """The bound port (useful with ``port=0``)."""
        return self._port

    def close(self) -> None:
        """Close every connection and stop the loop thread (idempotent)."""
        loop = self._loop
        if loop is None or self._stopped:
            return
        self._stopped = True
        fut = asyncio.run_coroutine_threadsafe(self._shutdown(), loop)
        try:
            fut.result(timeout=5.0)
        except (concurrent.futures.TimeoutError, RuntimeError):
            log.warning("bridge server did not shut down cleanly within 5 s")
        loop.call_soon_threadsafe(loop.stop)
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def __enter__(self) -> BridgeServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        asyncio.set_event_loop(loop)
        try:
            self._server = loop.run_until_complete(
                loop.create_server(
                    lambda: _ClientProtocol(self), self.config.host, self.config.port
                )
            )
            self._port = int(self._server.sockets[0].getsockname()[1])
        except OSError as exc:
            self._start_error = exc
            self._started.set()
            loop.close()
            return
        housekeeping = loop.create_task(self._housekeeping())
        self._started.set()
        try:
            loop.run_forever()
        finally:
            housekeeping.cancel()
            pending = [t for t in asyncio.all_tasks(loop) if not t.done()]
            for t in pending:
                t.cancel()
            if pending:
                loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
            loop.close()

    async def _shutdown(self) -> None:
        if self._server is not None:
            self._server.close()
        for client in list(self._clients.values()):
            self._close_client(client, "server shutting down", error=False)
        await asyncio.sleep(0)

    # -- thread-safe API -----------------------------------------------------------------
    def publish(self, topic: str, payload: bytes) -> None:
        """Send a CDR message on a bridge->headset topic to every subscriber; never blocks."""
        spec = hi.TOPICS_BY_NAME.get(topic)
        if spec is None or spec.direction is not hi.Direction.BRIDGE_TO_HEADSET:
            raise InputError(f"{topic!r} is not a bridge->headset topic of the headset interface")
        loop = self._loop
        if loop is None or self._stopped:
            return
        frame = p.encode_frame(topic, payload)
        with contextlib.suppress(RuntimeError):  # the loop closed while we were called
            loop.call_soon_threadsafe(self._publish_in_loop, spec, frame)

    def client_count(self) -> int:
        """Authenticated connections (the headset counts as attached)."""
        with self._count_lock:
            return self._ready_count

    def stats(self) -> ServerStats:
        with self._count_lock:
            return ServerStats(
                frames_sent=dict(self._stats.frames_sent),
                frames_coalesced=dict(self._stats.frames_coalesced),
                connections=self._stats.connections,
                refused=self._stats.refused,
                closed_for_errors=self._stats.closed_for_errors,
            )

    def call_unity_service(
        self, service: str, request: bytes, *, timeout_s: float | None = None
    ) -> concurrent.futures.Future[bytes]:
        """Call a service the headset implements (``__unity_service``).

        The future fails with :class:`BridgeError` when no connected headset registered
        ``service``, and with :class:`ServiceTimeoutError` after ``timeout_s`` (the headset
        also gets an ``__error`` saying its answer will be ignored).
        """
        spec = hi.SERVICES_BY_NAME.get(service)
        if spec is None or spec.direction is not hi.ServiceDirection.BRIDGE_CALLS:
            raise InputError(f"{service!r} is not a headset-implemented service")
        fut: concurrent.futures.Future[bytes] = concurrent.futures.Future()
        loop = self._loop
        if loop is None or self._stopped:
            fut.set_exception(BridgeError("the bridge server is not running"))
            return fut
        timeout = self.config.service_timeout_s if timeout_s is None else timeout_s
        loop.call_soon_threadsafe(self._call_unity_in_loop, service, request, timeout, fut)
        return fut

    # -- loop thread ---------------------------------------------------------------------
    def _count(self, key: str, stat: dict[str, int]) -> None:
        with self._count_lock:
            stat[key] = stat.get(key, 0) + 1

    def _publish_in_loop(self, spec: hi.TopicSpec, frame: bytes) -> None:
        if spec.latched:
            self._latched[spec.name] = frame
            self._latched.move_to_end(spec.name)
        for client in self._clients.values():
            if client.authenticated and spec.name in client.subscriptions:
                self._queue_topic(client, spec.name, frame)

    def _queue_topic(self, client: _Client, topic: str, frame: bytes) -> None:
        if topic in client.latest:
            self._count(topic, self._stats.frames_coalesced)
        client.latest[topic] = frame
        client.latest.move_to_end(topic)
        self._flush(client)

    def _queue(self, client: _Client, data: bytes) -> None:
        if client.closing:
            return
        if len(client.fifo) >= self.config.max_queued_frames:
            self._close_client(
                client,
                f"stalled: {len(client.fifo)} system frames queued (limit "
                f"{self.config.max_queued_frames})",
            )
            return
        client.fifo.append(data)
        self._flush(client)

    def _send_log(self, client: _Client, command: str, text: str) -> None:
        self._queue(client, p.encode_syscommand(command, {"text": text}))

    def _refuse(self, client: _Client, text: str) -> None:
        with self._count_lock:
            self._stats.refused += 1
        client.refusals += 1
        if client.refusals > self.config.max_refusals:
            self._close_client(
                client,
                f"more than {self.config.max_refusals} refused requests on this connection "
                f"(last: {text[:200]})",
            )
            return
        log.warning("client %d (%s): refused: %s", client.id, client.peer, text)
        self._send_log(client, p.ERROR, text)

    def _set_ready(self, client: _Client) -> None:
        client.authenticated = True
        with self._count_lock:
            self._ready_count += 1
            count = self._ready_count
        self._replay_latched(client)
        if self._on_clients_changed is not None:
            self._on_clients_changed(count)
        if self._on_client_ready is not None:
            self._on_client_ready(client.id)

    def _replay_latched(self, client: _Client) -> int:
        """Queue the latest message of every subscribed topic, in the order they were last
        published (a skeleton before the prompt that refers to it)."""
        n = 0
        for topic, frame in self._latched.items():
            if topic in client.subscriptions:
                self._queue_topic(client, topic, frame)
                n += 1
        return n

    def _close_client(self, client: _Client, reason: str, *, error: bool = True) -> None:
        if client.closing:
            return
        client.closing = True
        if error:
            with self._count_lock:
                self._stats.closed_for_errors += 1
            log.warning("closing connection %d (%s): %s", client.id, client.peer, reason)
            with contextlib.suppress(ConnectionError, RuntimeError):  # best effort
                client.transport.write(p.encode_syscommand(p.ERROR, {"text": reason}))
        else:
            log.info("closing connection %d (%s): %s", client.id, client.peer, reason)
        if client.paused_since is not None:
            client.transport.abort()  # its buffer would never drain: do not wait for it
        else:
            client.transport.close()
        for fut in client.calls.values():
            if not fut.done():
                fut.set_exception(BridgeError(f"headset disconnected ({reason})"))
        client.calls.clear()
        if self._clients.pop(client.id, None) is not None and client.authenticated:
            with self._count_lock:
                self._ready_count -= 1
                count = self._ready_count
            if self._on_clients_changed is not None:
                self._on_clients_changed(count)

    async def _housekeeping(self) -> None:
        cfg = self.config
        period = min(cfg.keepalive_interval_s, cfg.auth_timeout_s, cfg.idle_timeout_s) / 4
        while True:
            await asyncio.sleep(period)
            now = time.monotonic()
            for client in list(self._clients.values()):
                if not client.authenticated and now - client.connected_at > cfg.auth_timeout_s:
                    self._close_client(client, f"not authenticated within {cfg.auth_timeout_s} s")
                elif now - client.last_rx > cfg.idle_timeout_s:
                    self._close_client(
                        client, f"nothing received for {cfg.idle_timeout_s} s (no keepalive)"
                    )
                elif (
                    client.paused_since is not None
                    and now - client.paused_since > cfg.stall_timeout_s
                ):
                    self._close_client(client, f"stalled: not reading for {cfg.stall_timeout_s} s")
                elif now - client.last_tx > cfg.keepalive_interval_s and not client.fifo:
                    self._queue(client, p.KEEPALIVE)

    def _flush(self, client: _Client) -> None:
        """Write queued frames until the transport asks us to pause (its buffer is full);
        what stays queued coalesces per topic until ``resume_writing`` flushes again."""
        transport = client.transport
        while (client.fifo or client.latest) and client.paused_since is None:
            if client.closing:
                return
            if client.fifo:
                transport.write(client.fifo.popleft())
            else:
                topic, data = client.latest.popitem(last=False)
                transport.write(data)
                self._count(topic, self._stats.frames_sent)
            client.last_tx = time.monotonic()

    def _connection_made(self, transport: asyncio.Transport) -> _Client:
        peername = transport.get_extra_info("peername")
        peer = f"{peername[0]}:{peername[1]}" if peername else "?"
        now = time.monotonic()
        client = _Client(
            id=next(self._ids),
            peer=peer,
            transport=transport,
            authenticated=False,
            connected_at=now,
            last_rx=now,
            last_tx=now,
        )
        transport.set_write_buffer_limits(high=self.config.write_buffer_bytes)
        sock = transport.get_extra_info("socket")
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._clients[client.id] = client
        with self._count_lock:
            self._stats.connections += 1
        log.info("headset connection %d from %s", client.id, peer)
        transport.write(p.encode_handshake())
        if len(self._clients) > self.config.max_clients:
            self._close_client(
                client, f"too many connections (limit {self.config.max_clients}); try later"
            )
            return client
        if self.config.secret is None:
            self._set_ready(client)
        return client

    def _data_received(self, client: _Client, decoder: p.FrameDecoder, data: bytes) -> None:
        if client.closing:
            return
        client.last_rx = time.monotonic()
        try:
            for frame in decoder.feed(data):
                self._handle_frame(client, frame)
                if client.closing:
                    return
        except p.ProtocolError as exc:
            self._close_client(client, f"protocol error: {exc}")

    # -- frames ----------------------------------------------------------------------------
    def _handle_frame(self, client: _Client, frame: p.Frame) -> None:
        if client.pending_srv is not None:
            if frame.is_keepalive:
                return
            is_request, srv_id = client.pending_srv
            client.pending_srv = None
            if is_request:
                self._handle_service_request(client, srv_id, frame)
            else:
                self._handle_service_response(client, srv_id, frame)
            return
        if frame.is_keepalive:
            return
        if frame.is_syscommand:
            self._handle_syscommand(client, frame)
            return
        self._handle_topic_message(client, frame)

    def _handle_topic_message(self, client: _Client, frame: p.Frame) -> None:
        topic = frame.destination
        if topic not in client.publishes:
            self._refuse(
                client,
                f"not registered to publish topic {topic!r} (send __publish first); "
                f"publishable topics: {sorted(client.publishes) or 'none registered'}",
            )
            return
        if topic == hi.AUTH_TOPIC:
            msg = self._deserialize(frame.payload, hi.topic_message_class(topic), where=topic)
            self._authenticate(client, str(msg.data))
            return
        if not client.authenticated:
            self._close_client(client, f"message on {topic!r} before authentication")
            return
        if self._on_message is None:
            return
        try:
            self._on_message(client.id, topic, frame.payload)
        except p.ProtocolError as exc:
            self._close_client(client, f"malformed message on {topic!r}: {exc}")
        except InputError as exc:
            self._refuse(client, f"{topic}: {exc}")

    @staticmethod
    def _deserialize(payload: bytes, cls: Any, *, where: str) -> Any:
        try:
            return hi.deserialize(payload, cls)
        except InputError as exc:
            raise p.ProtocolError(f"{where}: {exc}") from None

    def _authenticate(self, client: _Client, secret: str) -> None:
        expected = self.config.secret
        if expected is None:
            self._send_log(client, p.LOG, "this bridge needs no secret")
            return
        if not hmac.compare_digest(secret.encode("utf-8"), expected.encode("utf-8")):
            self._close_client(client, "wrong shared secret")
            return
        if not client.authenticated:
            self._send_log(client, p.LOG, "authenticated")
            self._set_ready(client)

    @staticmethod
    def _str_param(params: dict[str, Any], name: str, command: str) -> str:
        value = params.get(name)
        if not isinstance(value, str):
            raise p.ProtocolError(f"{command}: parameter {name!r} must be a string, got {value!r}")
        return value

    def _handle_syscommand(self, client: _Client, frame: p.Frame) -> None:
        command = frame.destination
        params = p.parse_syscommand_params(frame)
        # What Unity's connector sends on its own right after connecting, before the app can
        # publish the secret: registrations and ``__topic_list`` (``RefreshTopicsList`` in
        # ``OnConnectionStartedCallback``). Refusing those would close every stock-connector
        # connection of a bridge with a secret. The topic list reveals only the public table.
        pre_auth = {
            p.AUTH,
            p.TOPIC_LIST,
            p.LOG,
            p.WARN,
            p.ERROR,
            p.PUBLISH,
            p.SUBSCRIBE,
            p.ROS_SERVICE,
            p.UNITY_SERVICE,
            p.REMOVE_PUBLISHER,
            p.REMOVE_SUBSCRIBER,
            p.REMOVE_ROS_SERVICE,
            p.REMOVE_UNITY_SERVICE,
            p.HANDSHAKE,
        }
        if not client.authenticated and command not in pre_auth:
            self._close_client(client, f"{command} before authentication")
            return
        if command == p.AUTH:
            self._authenticate(client, self._str_param(params, "secret", command))
        elif command in (p.PUBLISH, p.SUBSCRIBE):
            self._register_topic(client, command, params)
        elif command in (p.ROS_SERVICE, p.UNITY_SERVICE):
            self._register_service(client, command, params)
        elif command in (p.REQUEST, p.RESPONSE):
            srv_id = params.get("srv_id")
            if isinstance(srv_id, bool) or not isinstance(srv_id, int):
                raise p.ProtocolError(f"{command}: 'srv_id' must be an integer, got {srv_id!r}")
            client.pending_srv = (command == p.REQUEST, srv_id)
        elif command == p.TOPIC_LIST:
            self._queue(
                client,
                p.encode_syscommand(
                    p.TOPIC_LIST,
                    {
                        "topics": [t.name for t in hi.TOPICS],
                        "types": [t.message_name for t in hi.TOPICS],
                    },
                ),
            )
        elif command in (
            p.REMOVE_PUBLISHER,
            p.REMOVE_SUBSCRIBER,
            p.REMOVE_ROS_SERVICE,
            p.REMOVE_UNITY_SERVICE,
        ):
            self._remove_registration(client, command, self._str_param(params, "topic", command))
        elif command == p.HANDSHAKE:
            log.debug("client %d sent a handshake; ignored", client.id)
        elif command in (p.LOG, p.WARN, p.ERROR):
            log.info("client %d says (%s): %s", client.id, command, params.get("text"))
        else:
            self._refuse(client, f"unknown system command {command!r}")

    def _register_topic(self, client: _Client, command: str, params: dict[str, Any]) -> None:
        topic = self._str_param(params, "topic", command)
        msg_name = _normalise_type(self._str_param(params, "message_name", command), "msg")
        want = (
            hi.Direction.HEADSET_TO_BRIDGE
            if command == p.PUBLISH
            else hi.Direction.BRIDGE_TO_HEADSET
        )
        spec = hi.TOPICS_BY_NAME.get(topic)
        if spec is None or spec.direction is not want:
            valid = sorted(t.name for t in hi.TOPICS if t.direction is want)
            self._refuse(
                client,
                f"{command}: topic {topic!r} is not in the headset interface; valid: {valid}",
            )
            return
        if spec.message_name != msg_name:
            self._refuse(
                client,
                f"{command}: topic {topic!r} has type {spec.message_name!r}, not {msg_name!r}",
            )
            return
        if command == p.PUBLISH:
            client.publishes[topic] = msg_name
        else:
            client.subscriptions.add(topic)
            if client.authenticated and topic in self._latched:
                self._queue_topic(client, topic, self._latched[topic])
        log.info("client %d: %s %s (%s) OK", client.id, command, topic, msg_name)

    def _register_service(self, client: _Client, command: str, params: dict[str, Any]) -> None:
        name = self._str_param(params, "topic", command)
        srv_name = _normalise_type(self._str_param(params, "message_name", command), "srv")
        want = (
            hi.ServiceDirection.HEADSET_CALLS
            if command == p.ROS_SERVICE
            else hi.ServiceDirection.BRIDGE_CALLS
        )
        spec = hi.SERVICES_BY_NAME.get(name)
        if spec is None or spec.direction is not want:
            valid = sorted(s.name for s in hi.SERVICES if s.direction is want)
            self._refuse(
                client,
                f"{command}: service {name!r} is not in the headset interface; valid: {valid}",
            )
            return
        if spec.srv_name != srv_name:
            self._refuse(
                client, f"{command}: service {name!r} has type {spec.srv_name!r}, not {srv_name!r}"
            )
            return
        (client.ros_services if command == p.ROS_SERVICE else client.unity_services).add(name)
        log.info("client %d: %s %s (%s) OK", client.id, command, name, srv_name)

    def _remove_registration(self, client: _Client, command: str, topic: str) -> None:
        table: Any = {
            p.REMOVE_PUBLISHER: client.publishes,
            p.REMOVE_SUBSCRIBER: client.subscriptions,
            p.REMOVE_ROS_SERVICE: client.ros_services,
            p.REMOVE_UNITY_SERVICE: client.unity_services,
        }[command]
        if topic not in table:
            self._send_log(client, p.WARN, f"{command}: {topic!r} was not registered")
            return
        if isinstance(table, dict):
            del table[topic]
        else:
            table.discard(topic)
        if command == p.REMOVE_SUBSCRIBER:
            client.latest.pop(topic, None)
        log.info("client %d: %s %s OK", client.id, command, topic)

    # -- services ------------------------------------------------------------------------
    def _timeout_response(self, service: str, text: str) -> bytes | None:
        spec = hi.SERVICES_BY_NAME[service]
        cls = hi.message_class(spec.srv_name, kind="srv")
        resp = cls.Response()
        if hasattr(resp, "success"):
            resp.success = False
        if hasattr(resp, "message"):
            resp.message = text
        return hi.serialize(resp)

    def _builtin_resend_state(self, client_id: int, request: bytes) -> bytes:
        from std_srvs.srv import Trigger

        client = self._clients.get(client_id)
        n = 0
        if client is not None:
            n = sum(topic in client.subscriptions for topic in self._latched)
            # after the response has been queued: the app sees the answer, then the state
            asyncio.get_running_loop().call_soon(self._replay_latched, client)
        return hi.serialize(Trigger.Response(success=True, message=f"re-sent {n} topics"))

    def _handle_service_request(self, client: _Client, srv_id: int, frame: p.Frame) -> None:
        service = frame.destination
        if service not in client.ros_services:
            self._refuse(
                client,
                f"service request {srv_id} for {service!r}, which this connection did not "
                "register with __ros_service",
            )
            return
        handler = self._service_handlers.get(service)
        if handler is None and service == hi.RESEND_STATE_SERVICE:
            handler = self._builtin_resend_state
        if handler is None:
            self._refuse(client, f"service {service!r} has no provider on this bridge")
            return
        try:
            result = handler(client.id, frame.payload)
        except InputError as exc:
            self._refuse(client, f"service {service!r} request {srv_id}: {exc}")
            return
        if isinstance(result, bytes):
            self._send_response(client, srv_id, service, result)
            return
        asyncio.get_running_loop().create_task(self._await_service(client, srv_id, service, result))

    async def _await_service(
        self,
        client: _Client,
        srv_id: int,
        service: str,
        fut: concurrent.futures.Future[bytes],
    ) -> None:
        timeout = self.config.service_timeout_s
        try:
            data = await asyncio.wait_for(asyncio.wrap_future(fut), timeout)
        except TimeoutError:
            text = f"service {service!r} request {srv_id} timed out after {timeout} s"
            log.warning("client %d: %s", client.id, text)
            self._send_log(client, p.ERROR, text)
            fallback = self._timeout_response(service, text)
            if fallback is not None:
                self._send_response(client, srv_id, service, fallback)
            return
        except FoldtreeError as exc:
            text = f"service {service!r} request {srv_id} failed: {exc}"
            self._send_log(client, p.ERROR, text)
            fallback = self._timeout_response(service, text)
            if fallback is not None:
                self._send_response(client, srv_id, service, fallback)
            return
        self._send_response(client, srv_id, service, data)

    def _send_response(self, client: _Client, srv_id: int, service: str, data: bytes) -> None:
        self._queue(
            client,
            p.encode_syscommand(p.RESPONSE, {"srv_id": srv_id}) + p.encode_frame(service, data),
        )

    def _handle_service_response(self, client: _Client, srv_id: int, frame: p.Frame) -> None:
        fut = client.calls.pop(srv_id, None)
        if fut is None:
            self._send_log(
                client, p.WARN, f"response {srv_id} answers no open request (expired?); ignored"
            )
            return
        if not fut.done():
            fut.set_result(frame.payload)

    def _call_unity_in_loop(
        self,
        service: str,
        request: bytes,
        timeout_s: float,
        fut: concurrent.futures.Future[bytes],
    ) -> None:
        providers = [
            c for c in self._clients.values() if c.authenticated and service in c.unity_services
        ]
        if not providers:
            fut.set_exception(BridgeError(f"no connected headset implements {service!r}"))
            return
        client = providers[-1]
        srv_id = next(self._srv_ids)
        client.calls[srv_id] = fut
        self._queue(
            client,
            p.encode_syscommand(p.REQUEST, {"srv_id": srv_id}) + p.encode_frame(service, request),
        )

        def expire() -> None:
            pending = client.calls.pop(srv_id, None)
            if pending is not None and not pending.done():
                text = f"service {service!r} request {srv_id} timed out after {timeout_s} s"
                log.warning("client %d: %s", client.id, text)
                self._send_log(client, p.ERROR, text)
                pending.set_exception(ServiceTimeoutError(text))

        asyncio.get_running_loop().call_later(timeout_s, expire)


class _ClientProtocol(asyncio.Protocol):
    """Glue between one asyncio transport and the server; all logic stays in the server.

    Why a protocol rather than streams: frames are handled inside ``data_received``, without a
    task switch per read, which keeps an operator decision's path through the bridge short.
    """

    def __init__(self, server: BridgeServer) -> None:
        self._server = server
        self._decoder = p.FrameDecoder(max_frame_bytes=server.config.max_frame_bytes)
        self._client: _Client | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self._client = self._server._connection_made(transport)

    def data_received(self, data: bytes) -> None:
        if self._client is not None:
            self._server._data_received(self._client, self._decoder, data)

    def eof_received(self) -> bool | None:
        if self._client is not None:
            self._server._close_client(self._client, "peer closed the connection", error=False)
        return None

    def connection_lost(self, exc: Exception | None) -> None:
        if self._client is not None:
            reason = f"connection lost: {exc}" if exc else "connection closed"
            self._server._close_client(self._client, reason, error=False)

    def pause_writing(self) -> None:
        if self._client is not None and self._client.paused_since is None:
            self._client.paused_since = time.monotonic()

    def resume_writing(self) -> None:
        if self._client is not None:
            self._client.paused_since = None
            self._server._flush(self._client)
