"""The TCP server the headset connects to: the ROS-TCP-Endpoint 0.7 protocol, locked down.

Why not the stock endpoint: it lets any client publish anything (robot commands included),
trusts every length it reads, crashes on ``__remove_*`` and lets service calls hang. This server
speaks the same bytes but

* accepts only the topics and services of the headset interface (:mod:`vr_bridge.registry`;
  anything else is refused with ``__error`` and logged),
* optionally requires a shared secret before any data flows (:mod:`vr_bridge.auth`),
* closes a connection whose frame is oversize or malformed, with a logged reason, and keeps
  serving the others,
* never blocks its caller: :meth:`BridgeServer.publish` hands bytes to the event loop thread,
  where each connection's queues coalesce what a slow client cannot take
  (:mod:`vr_bridge.connection`),
* times out service calls in both directions with an ``__error``
  (:mod:`vr_bridge.service_broker`).

Threading: one asyncio event loop in a daemon thread owns all sockets and connection state. The
``on_message`` callback runs in that thread and must return quickly.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import itertools
import logging
import socket
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from skeleton.errors import InputError
from vr_bridge import auth, cdr, registry
from vr_bridge import interface_table as table
from vr_bridge import protocol as p
from vr_bridge.connection import Connection
from vr_bridge.server_config import BridgeError, ServerConfig, ServerStats, ServiceTimeoutError
from vr_bridge.service_broker import ServiceBroker, ServiceHandler, fail_calls

log = logging.getLogger(__name__)

#: ``on_message(client_id, topic, cdr_payload)``; raise :class:`protocol.ProtocolError` to close
#: the connection, :class:`InputError` to answer ``__error`` and keep it.
MessageHandler = Callable[[int, str, bytes], None]

__all__ = [
    "BridgeError",
    "BridgeServer",
    "MessageHandler",
    "ServerConfig",
    "ServerStats",
    "ServiceHandler",
    "ServiceTimeoutError",
]

_LOOPBACK = ("127.0.0.1", "localhost", "::1")
#: Refusals per connection logged as warnings; later ones go to debug (a flood must not
#: flood the console).
_LOGGED_REFUSALS = 8
_STOP_TOPIC = table.DECISION_TOPICS[table.DecisionKind.STOP]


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
        self._on_clients_changed = on_clients_changed
        self._on_client_ready = on_client_ready
        self._broker = ServiceBroker(
            self, service_handlers or {}, timeout_s=self.config.service_timeout_s
        )
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._server: asyncio.AbstractServer | None = None
        self._clients: dict[int, Connection] = {}
        self._latched: OrderedDict[str, bytes] = OrderedDict()  # in latest-publish order
        self._ids = itertools.count(1)
        self._ready_count = 0
        self._count_lock = threading.Lock()
        self._stats = ServerStats()
        self._port = self.config.port
        self._started = threading.Event()
        self._start_error: BaseException | None = None
        self._stopped = False
        self._loop_thread_id = -1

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
        if self.config.secret is None and self.config.host not in _LOOPBACK:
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
        self._loop_thread_id = threading.get_ident()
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
        for conn in list(self._clients.values()):
            self.close_connection(conn, "server shutting down", error=False)
        await asyncio.sleep(0)

    # -- thread-safe API -----------------------------------------------------------------
    def publish(self, topic: str, payload: bytes) -> None:
        """Send a CDR message on a bridge->headset topic to every subscriber; never blocks."""
        spec = table.TOPICS_BY_NAME.get(topic)
        if spec is None or spec.direction is not table.Direction.BRIDGE_TO_HEADSET:
            raise InputError(f"{topic!r} is not a bridge->headset topic of the headset interface")
        loop = self._loop
        if loop is None or self._stopped:
            return
        frame = p.encode_frame(topic, payload)
        with contextlib.suppress(RuntimeError):  # the loop closed while we were called
            loop.call_soon_threadsafe(self._publish_in_loop, spec, frame)

    def send_to(self, client_id: int, topic: str, payload: bytes) -> None:
        """Send a message on a bridge->headset topic to one connection only (thread safe;
        immediate when called from the loop thread, e.g. from ``on_message``)."""
        self._in_loop(self._send_to_in_loop, client_id, p.encode_frame(topic, payload), topic)

    def tell(self, client_id: int, command: str, text: str) -> None:
        """Send ``__log`` / ``__warn`` / ``__error`` ``text`` to one connection (thread safe)."""
        self._in_loop(self._tell_in_loop, client_id, command, text)

    def _in_loop(self, fn: Callable[..., None], *args: Any) -> None:
        loop = self._loop
        if loop is None or self._stopped:
            return
        if threading.get_ident() == self._loop_thread_id:
            fn(*args)
            return
        with contextlib.suppress(RuntimeError):  # the loop closed while we were called
            loop.call_soon_threadsafe(fn, *args)

    def _send_to_in_loop(self, client_id: int, frame: bytes, topic: str) -> None:
        conn = self._clients.get(client_id)
        if conn is not None and conn.authenticated:
            conn.queue_topic(topic, frame, self._count_frame)

    def _tell_in_loop(self, client_id: int, command: str, text: str) -> None:
        conn = self._clients.get(client_id)
        if conn is not None:
            if command == p.ERROR:
                log.info("client %d: %s", client_id, text)
            self.send_log(conn, command, text)

    def registrations(self, timeout_s: float = 2.0) -> list[dict[str, list[str]]]:
        """What every connection has registered, read in the loop thread (for tools and tests
        that must know a registration landed before relying on it)."""

        def snapshot() -> list[dict[str, list[str]]]:
            return [
                {
                    "publishes": sorted(c.publishes),
                    "subscriptions": sorted(c.subscriptions),
                    "ros_services": sorted(c.ros_services),
                    "unity_services": sorted(c.unity_services),
                }
                for c in self._clients.values()
            ]

        loop = self._loop
        if loop is None or self._stopped:
            return []
        fut: concurrent.futures.Future[list[dict[str, list[str]]]] = concurrent.futures.Future()
        loop.call_soon_threadsafe(lambda: fut.set_result(snapshot()))
        return fut.result(timeout=timeout_s)

    def client_count(self) -> int:
        """Authenticated connections (the headset counts as attached)."""
        with self._count_lock:
            return self._ready_count

    def stats(self) -> ServerStats:
        with self._count_lock:
            return self._stats.copy()

    def call_unity_service(
        self, service: str, request: bytes, *, timeout_s: float | None = None
    ) -> concurrent.futures.Future[bytes]:
        """Call a service the headset implements (``__unity_service``).

        The future fails with :class:`BridgeError` when no connected headset registered
        ``service``, and with :class:`ServiceTimeoutError` after ``timeout_s`` (the headset
        also gets an ``__error`` saying its answer will be ignored).
        """
        spec = table.SERVICES_BY_NAME.get(service)
        if spec is None or spec.direction is not table.ServiceDirection.BRIDGE_CALLS:
            raise InputError(f"{service!r} is not a headset-implemented service")
        fut: concurrent.futures.Future[bytes] = concurrent.futures.Future()
        loop = self._loop
        if loop is None or self._stopped:
            fut.set_exception(BridgeError("the bridge server is not running"))
            return fut
        timeout = self.config.service_timeout_s if timeout_s is None else timeout_s
        loop.call_soon_threadsafe(self._broker.call_headset, service, request, timeout, fut)
        return fut

    # -- the broker's host (loop thread) -------------------------------------------------
    def connection(self, client_id: int) -> Connection | None:
        return self._clients.get(client_id)

    def connections(self) -> Iterable[Connection]:
        return list(self._clients.values())

    def latched_topics(self) -> Iterable[str]:
        return list(self._latched)

    def queue(self, conn: Connection, data: bytes) -> None:
        """Queue a system frame; a client with too many waiting has stalled and is closed."""
        limit = self.config.max_queued_frames
        if not conn.queue_system(data, limit=limit, count=self._count_frame):
            self.close_connection(
                conn, f"stalled: {len(conn.fifo)} system frames queued (limit {limit})"
            )

    def send_log(self, conn: Connection, command: str, text: str) -> None:
        self.queue(conn, p.encode_syscommand(command, {"text": text}))

    def refuse(self, conn: Connection, text: str) -> None:
        """Answer ``__error``; a connection with too many refusals is closed as broken."""
        with self._count_lock:
            self._stats.refused += 1
        conn.refusals += 1
        if conn.refusals > self.config.max_refusals:
            self.close_connection(
                conn,
                f"more than {self.config.max_refusals} refused requests on this connection "
                f"(last: {text[:200]})",
            )
            return
        level = logging.WARNING if conn.refusals <= _LOGGED_REFUSALS else logging.DEBUG
        log.log(level, "client %d (%s): refused: %s", conn.id, conn.peer, text)
        self.send_log(conn, p.ERROR, text)

    def replay_latched(self, conn: Connection) -> int:
        """Queue the latest message of every subscribed topic, in the order they were last
        published (a skeleton before the prompt that refers to it)."""
        n = 0
        for topic, frame in self._latched.items():
            if topic in conn.subscriptions:
                conn.queue_topic(topic, frame, self._count_frame)
                n += 1
        return n

    # -- connections (loop thread) -------------------------------------------------------
    def _count_frame(self, topic: str, sent: bool) -> None:
        stat = self._stats.frames_sent if sent else self._stats.frames_coalesced
        with self._count_lock:
            stat[topic] = stat.get(topic, 0) + 1

    def _publish_in_loop(self, spec: table.TopicSpec, frame: bytes) -> None:
        if spec.latched:
            self._latched[spec.name] = frame
            self._latched.move_to_end(spec.name)
        for conn in self._clients.values():
            if conn.authenticated and spec.name in conn.subscriptions:
                conn.queue_topic(spec.name, frame, self._count_frame)

    def _set_ready(self, conn: Connection) -> None:
        conn.authenticated = True
        with self._count_lock:
            self._ready_count += 1
            count = self._ready_count
        self.replay_latched(conn)
        if self._on_clients_changed is not None:
            self._on_clients_changed(count)
        if self._on_client_ready is not None:
            self._on_client_ready(conn.id)

    def close_connection(self, conn: Connection, reason: str, *, error: bool = True) -> None:
        """Close ``conn`` (idempotent); with ``error`` the client first gets ``__error``."""
        if conn.closing:
            return
        conn.closing = True
        if error:
            with self._count_lock:
                self._stats.closed_for_errors += 1
            log.warning("closing connection %d (%s): %s", conn.id, conn.peer, reason)
            with contextlib.suppress(ConnectionError, RuntimeError):  # best effort
                conn.transport.write(p.encode_syscommand(p.ERROR, {"text": reason}))
        else:
            log.info("closing connection %d (%s): %s", conn.id, conn.peer, reason)
        if conn.paused_since is not None:
            conn.transport.abort()  # its buffer would never drain: do not wait for it
        else:
            conn.transport.close()
        fail_calls(conn, reason)
        if self._clients.pop(conn.id, None) is not None and conn.authenticated:
            with self._count_lock:
                self._ready_count -= 1
                count = self._ready_count
            if self._on_clients_changed is not None:
                self._on_clients_changed(count)

    async def _housekeeping(self) -> None:
        cfg = self.config
        period = (
            min(
                cfg.keepalive_interval_s,
                cfg.auth_timeout_s,
                cfg.idle_timeout_s,
                cfg.handshake_timeout_s,
                cfg.frame_timeout_s,
            )
            / 4
        )
        while True:
            await asyncio.sleep(period)
            now = time.monotonic()
            for conn in list(self._clients.values()):
                self._check_deadlines(conn, now)

    def _check_deadlines(self, conn: Connection, now: float) -> None:
        cfg = self.config
        if conn.first_frame_at is None and now - conn.connected_at > cfg.handshake_timeout_s:
            self.close_connection(
                conn, f"no complete frame within {cfg.handshake_timeout_s} s of connecting"
            )
        elif conn.partial_since is not None and now - conn.partial_since > cfg.frame_timeout_s:
            self.close_connection(
                conn,
                f"a frame took more than {cfg.frame_timeout_s} s to arrive (too slow: the "
                "bridge closes connections that trickle)",
            )
        elif not conn.authenticated and now - conn.connected_at > cfg.auth_timeout_s:
            self.close_connection(conn, f"not authenticated within {cfg.auth_timeout_s} s")
        elif now - conn.last_rx > cfg.idle_timeout_s:
            self.close_connection(
                conn, f"nothing received for {cfg.idle_timeout_s} s (no keepalive)"
            )
        elif conn.paused_since is not None and now - conn.paused_since > cfg.stall_timeout_s:
            self.close_connection(conn, f"stalled: not reading for {cfg.stall_timeout_s} s")
        elif now - conn.last_tx > cfg.keepalive_interval_s and not conn.fifo:
            self.queue(conn, p.KEEPALIVE)

    def _connection_made(self, transport: asyncio.Transport) -> Connection:
        peername = transport.get_extra_info("peername")
        now = time.monotonic()
        conn = Connection(
            id=next(self._ids),
            peer=f"{peername[0]}:{peername[1]}" if peername else "?",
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
        self._clients[conn.id] = conn
        with self._count_lock:
            self._stats.connections += 1
        log.info("headset connection %d from %s", conn.id, conn.peer)
        transport.write(p.encode_handshake(table.INTERFACE_VERSION))
        self._make_room(conn)
        if self.config.secret is None and not conn.closing:
            self._set_ready(conn)
        return conn

    def _make_room(self, newcomer: Connection) -> None:
        """Enforce the slots: without a secret every connection is a headset, and one over
        ``max_clients`` is refused; with a secret a newcomer waits to authenticate in one of
        ``max_pending`` slots, displacing the oldest waiting connection when they are full, so
        clients that never authenticate cannot lock the headset out."""
        cfg = self.config
        others = [c for c in self._clients.values() if c is not newcomer]
        if cfg.secret is None:
            if len(others) >= cfg.max_clients:
                self.close_connection(
                    newcomer, f"too many connections (limit {cfg.max_clients}); try later"
                )
            return
        waiting = [c for c in others if not c.authenticated]
        if len(waiting) >= cfg.max_pending:
            oldest = min(waiting, key=lambda c: c.connected_at)
            self.close_connection(
                oldest,
                f"displaced: all {cfg.max_pending} slots for connections that have not "
                "authenticated are taken and a newer connection arrived",
            )

    def _data_received(self, conn: Connection, decoder: p.FrameDecoder, data: bytes) -> None:
        if conn.closing:
            return
        try:
            frames = decoder.feed(data)
            conn.frames_arrived(
                time.monotonic(), complete=len(frames), buffered=decoder.buffered_bytes
            )
            for frame in frames:
                self._handle_frame(conn, frame)
                if conn.closing:
                    return
        except p.ProtocolError as exc:
            self.close_connection(conn, f"protocol error: {exc}")
        except Exception as exc:  # never let asyncio drop the connection without a word
            log.exception("client %d: handling a frame failed", conn.id)
            self.close_connection(
                conn, f"the bridge failed to handle a frame ({type(exc).__name__}: {exc})"
            )

    # -- frames (loop thread) ------------------------------------------------------------
    def _handle_frame(self, conn: Connection, frame: p.Frame) -> None:
        if frame.is_keepalive:
            return
        if conn.pending_srv is not None:
            is_request, srv_id = conn.pending_srv
            conn.pending_srv = None
            if is_request:
                self._broker.handle_request(conn, srv_id, frame)
            else:
                self._broker.handle_response(conn, srv_id, frame)
        elif frame.is_syscommand:
            self._handle_syscommand(conn, frame)
        else:
            self._handle_topic_message(conn, frame)

    def _handle_topic_message(self, conn: Connection, frame: p.Frame) -> None:
        topic = frame.destination
        if topic not in conn.publishes:
            self.refuse(
                conn,
                f"not registered to publish topic {topic!r} (send __publish first); "
                f"publishable topics: {sorted(conn.publishes) or 'none registered'}",
            )
            return
        if topic == table.AUTH_TOPIC:
            msg = self._deserialize(frame.payload, cdr.topic_message_class(topic), where=topic)
            self._authenticate(conn, str(msg.data))
            return
        if not conn.authenticated:
            self.close_connection(conn, f"message on {topic!r} before authentication")
            return
        if self._on_message is None:
            return
        if table.is_decision_topic(topic) and topic != _STOP_TOPIC:
            cfg = self.config
            now = time.monotonic()
            if not conn.take_token(now, rate_hz=cfg.decision_rate_hz, burst=cfg.decision_burst):
                self.refuse(
                    conn,
                    f"{topic}: rate limit: at most {cfg.decision_rate_hz:g} decisions/s "
                    f"(bursts of {cfg.decision_burst}) per connection; dropped, not acknowledged",
                )
                return
        try:
            self._on_message(conn.id, topic, frame.payload)
        except p.ProtocolError as exc:
            self.close_connection(conn, f"malformed message on {topic!r}: {exc}")
        except InputError as exc:
            self.refuse(conn, f"{topic}: {exc}")

    @staticmethod
    def _deserialize(payload: bytes, cls: Any, *, where: str) -> Any:
        try:
            return cdr.deserialize(payload, cls)
        except InputError as exc:
            raise p.ProtocolError(f"{where}: {exc}") from None

    def _authenticate(self, conn: Connection, secret: str) -> None:
        expected = self.config.secret
        if expected is None:
            self.send_log(conn, p.LOG, "this bridge needs no secret")
            return
        if not auth.secret_matches(secret, expected):
            self.close_connection(conn, "wrong shared secret")
            return
        if conn.authenticated:
            return
        if self._ready_count >= self.config.max_clients:
            self.close_connection(
                conn, f"too many headsets (limit {self.config.max_clients}); try later"
            )
            return
        self.send_log(conn, p.LOG, "authenticated")
        self._set_ready(conn)

    def _handle_syscommand(self, conn: Connection, frame: p.Frame) -> None:
        command = frame.destination
        params = p.parse_syscommand_params(frame)
        if not conn.authenticated and not auth.allowed_before_auth(command):
            self.close_connection(conn, f"{command} before authentication")
            return
        if command == p.AUTH:
            self._authenticate(conn, registry.str_param(params, "secret", command))
        elif command in (p.PUBLISH, p.SUBSCRIBE, p.ROS_SERVICE, p.UNITY_SERVICE):
            self._register(conn, command, params)
        elif command in (p.REQUEST, p.RESPONSE):
            srv_id = params.get("srv_id")
            if isinstance(srv_id, bool) or not isinstance(srv_id, int):
                raise p.ProtocolError(f"{command}: 'srv_id' must be an integer, got {srv_id!r}")
            conn.pending_srv = (command == p.REQUEST, srv_id)
        elif command == p.TOPIC_LIST:
            self.queue(conn, registry.topic_list_frame())
        elif command in registry.REMOVALS:
            topic = registry.str_param(params, "topic", command)
            if registry.remove_registration(conn, command, topic):
                log.info("client %d: %s %s OK", conn.id, command, topic)
            else:
                self.send_log(conn, p.WARN, f"{command}: {topic!r} was not registered")
        elif command == p.HANDSHAKE:
            log.debug("client %d sent a handshake; ignored", conn.id)
        elif command in (p.LOG, p.WARN, p.ERROR):
            log.info("client %d says (%s): %s", conn.id, command, params.get("text"))
        else:
            self.refuse(conn, f"unknown system command {command!r}")

    def _register(self, conn: Connection, command: str, params: dict[str, Any]) -> None:
        if command in (p.PUBLISH, p.SUBSCRIBE):
            refusal = registry.register_topic(conn, command, params)
        else:
            refusal = registry.register_service(conn, command, params)
        if refusal is not None:
            self.refuse(conn, refusal)
            return
        name = params["topic"]
        log.info("client %d: %s %s (%s) OK", conn.id, command, name, params["message_name"])
        if command == p.SUBSCRIBE and conn.authenticated and name in self._latched:
            conn.queue_topic(name, self._latched[name], self._count_frame)


class _ClientProtocol(asyncio.Protocol):
    """Glue between one asyncio transport and the server; all logic stays in the server.

    Why a protocol rather than streams: frames are handled inside ``data_received``, without a
    task switch per read, which keeps an operator decision's path through the bridge short.
    """

    def __init__(self, server: BridgeServer) -> None:
        self._server = server
        self._decoder = p.FrameDecoder(max_frame_bytes=server.config.max_frame_bytes)
        self._conn: Connection | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self._conn = self._server._connection_made(transport)

    def data_received(self, data: bytes) -> None:
        if self._conn is not None:
            self._server._data_received(self._conn, self._decoder, data)

    def eof_received(self) -> bool | None:
        if self._conn is not None:
            self._server.close_connection(self._conn, "peer closed the connection", error=False)
        return None

    def connection_lost(self, exc: Exception | None) -> None:
        if self._conn is not None:
            reason = f"connection lost: {exc}" if exc else "connection closed"
            self._server.close_connection(self._conn, reason, error=False)

    def pause_writing(self) -> None:
        if self._conn is not None and self._conn.paused_since is None:
            self._conn.paused_since = time.monotonic()

    def resume_writing(self) -> None:
        if self._conn is not None:
            self._conn.paused_since = None
            self._conn.flush(self._server._count_frame)
