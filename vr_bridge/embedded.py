"""Embedded mode: the bridge runs inside the engine's process and is the tree's operator channel.

Why embedded: the decision travels headset -> TCP -> this process -> ``DecisionInbox`` with no
ROS hop, so the operator's button press reaches the waiting behaviour's ``poll()`` in well under
a millisecond on loopback.

Exactly-once: each connection numbers its decisions (``seq``) from 0, or, after declaring a
stable client id on ``/foldtree/operator/client``, continues that client's numbering across
reconnects. The inbox drops a seq that sender already sent, and after every decision (and in
answer to the client id) the bridge sends that connection ``/foldtree/operator/next_seq``, so
a headset can re-send every decision it holds no acknowledgement for without duplicating one.
A decision for a prompt that is not the current one is refused with ``__error``; STOP is always
accepted and acknowledged. While no headset is attached :meth:`HeadsetChannel.is_connected` is
false (waiting behaviours pause); a headset that (re)connects and subscribes gets the latest
message of every topic.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Hashable
from dataclasses import replace

from behaviours.operator_channel import RESEND_REFUSAL, BufferedChannel
from plans.dialogue import Decision, DecisionKind, OperatorUpdate
from skeleton.errors import InputError
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p
from vr_bridge.outbox import CAMERA_DEPTH, CoalescingOutbox
from vr_bridge.record_cdr import uint64_payload
from vr_bridge.server import BridgeError, BridgeServer, ServerConfig

log = logging.getLogger(__name__)

#: Environment variable holding the shared secret (also read by ``foldtree bridge``).
SECRET_ENV = "FOLDTREE_HEADSET_SECRET"
#: Longest client id a headset may declare.
MAX_CLIENT_ID_CHARS = 64


def client_key(client_id: int, declared: dict[int, str]) -> Hashable:
    """The sender whose seq space a connection's decisions use: its declared client id, or
    the connection itself."""
    name = declared.get(client_id)
    return ("client", name) if name is not None else ("connection", client_id)


#: Connections whose declared client id is remembered (the oldest is forgotten first).
MAX_DECLARED = 256


def declare_client(declared: dict[int, str], client_id: int, payload: bytes) -> None:
    """Record the client id connection ``client_id`` declares (bounded, oldest dropped)."""
    declared.pop(client_id, None)
    declared[client_id] = parse_client_id(payload)
    while len(declared) > MAX_DECLARED:
        del declared[next(iter(declared))]


def parse_client_id(payload: bytes) -> str:
    """The client id a ``/foldtree/operator/client`` frame declares (1-64 printable chars)."""
    from std_msgs.msg import String

    name = str(hi.deserialize(payload, String).data)
    if not 0 < len(name) <= MAX_CLIENT_ID_CHARS or not name.isprintable():
        raise InputError(
            f"{hi.CLIENT_TOPIC}: a client id is 1-{MAX_CLIENT_ID_CHARS} printable characters, "
            f"got {name[:80]!r}"
        )
    return name


class HeadsetChannel(BufferedChannel):
    """An :class:`OperatorChannel` whose operator is a headset connected over TCP.

    Create it with :func:`open_headset_channel`; :meth:`close` stops the server.
    """

    def __init__(self, config: ServerConfig, *, jpeg_quality: int = 85) -> None:
        if not 1 <= jpeg_quality <= 100:
            raise InputError(f"jpeg_quality must be in 1..100, got {jpeg_quality}")
        super().__init__()
        self._jpeg_quality = jpeg_quality
        self.duplicates_dropped = 0
        self.refused = 0
        self._declared: dict[int, str] = {}  # connection -> declared client id
        self._server = BridgeServer(
            config,
            on_message=self._on_headset_message,
            on_clients_changed=self._on_clients_changed,
        )
        self._outbox = CoalescingOutbox(
            self._send_update, depth=CAMERA_DEPTH, name="headset-outbox"
        )
        try:
            self._server.start()
        except BridgeError:
            self._outbox.close()
            raise

    # -- tree side -------------------------------------------------------------------------
    def publish(self, update: OperatorUpdate) -> None:
        self._record(update)
        self._outbox.put(update)

    def refuse(self, decision: Decision, reason: str) -> None:
        """Tell the headset connection that sent ``decision`` why the tree refused it."""
        self.refused += 1
        log.info("refused %s (seq %d): %s", decision.kind.value, decision.seq, reason)
        if decision.source is not None:
            self._server.tell(decision.source, p.ERROR, reason)

    # -- extras ----------------------------------------------------------------------------
    @property
    def port(self) -> int:
        return self._server.port

    @property
    def server(self) -> BridgeServer:
        return self._server

    @property
    def updates_coalesced(self) -> int:
        """Updates replaced by a newer one before the encoder got to them."""
        return self._outbox.coalesced

    def wait_connected(self, timeout_s: float) -> bool:
        """Block until a headset is attached (for CLIs and tests, never in a tick)."""
        return self._connected.wait(timeout_s)

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until every published update has been encoded and handed to the server."""
        return self._outbox.flush(timeout_s)

    def ping_headset(self, *, timeout_s: float = 2.0) -> str:
        """Call the headset's ``/foldtree/headset/ping``; returns its message (blocking).

        Raises :class:`~vr_bridge.server.BridgeError` (or its subclass
        :class:`~vr_bridge.server.ServiceTimeoutError`) when no headset answers in time.
        """
        from std_srvs.srv import Trigger

        fut = self._server.call_unity_service(
            hi.PING_SERVICE, hi.serialize(Trigger.Request()), timeout_s=timeout_s
        )
        data = fut.result(timeout=timeout_s + 1.0)
        resp = hi.deserialize(data, Trigger.Response)
        if not resp.success:
            raise BridgeError(f"the headset answered the ping with failure: {resp.message!r}")
        return str(resp.message)

    def close(self) -> None:
        self._outbox.close()
        self._server.close()
        self._connected.clear()

    def __enter__(self) -> HeadsetChannel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- server side (loop thread) ---------------------------------------------------------
    def _on_headset_message(self, client_id: int, topic: str, payload: bytes) -> None:
        if topic == hi.CLIENT_TOPIC:
            declare_client(self._declared, client_id, payload)
            self._send_next_seq(client_id)
            return
        decision = replace(hi.decision_from_frame(topic, payload), source=client_id)
        sender = client_key(client_id, self._declared)
        reason = self.accept(decision, sender)
        self._send_next_seq(client_id)
        if reason is not None:
            if reason.endswith(RESEND_REFUSAL):
                self.duplicates_dropped += 1
            raise InputError(reason)
        log.debug("decision %s seq %d from client %d", decision.kind, decision.seq, client_id)
        if decision.kind is DecisionKind.STOP:
            self._server.tell(client_id, p.LOG, f"stop: received (seq {decision.seq})")

    def _on_clients_changed(self, count: int) -> None:
        if count > 0:
            self._connected.set()
        else:
            self._connected.clear()
            log.info("headset disconnected: waiting behaviours pause")

    def _send_next_seq(self, client_id: int) -> None:
        next_seq = self._inbox.next_seq(client_key(client_id, self._declared))
        self._server.send_to(client_id, hi.NEXT_SEQ_TOPIC, uint64_payload(next_seq))

    def _send_update(self, update: OperatorUpdate) -> None:
        for topic, msg in hi.update_to_messages(update, jpeg_quality=self._jpeg_quality):
            self._server.publish(topic, hi.serialize(msg))


def open_headset_channel(
    *,
    host: str = "127.0.0.1",
    port: int = 10000,
    secret: str | None = None,
    max_frame_bytes: int = p.DEFAULT_MAX_FRAME_BYTES,
    service_timeout_s: float = 2.0,
    jpeg_quality: int = 85,
) -> HeadsetChannel:
    """Start the embedded bridge on ``host:port`` and return the tree's channel.

    ``port=0`` picks a free port (read it back from :attr:`HeadsetChannel.port`). Without a
    ``secret`` the environment variable ``FOLDTREE_HEADSET_SECRET`` is used if set (so that
    ``foldtree run --headset`` can require one); an empty value means no authentication.
    Raises :class:`~vr_bridge.server.BridgeError` when the port cannot be bound.
    """
    if secret is None:
        secret = os.environ.get(SECRET_ENV) or None
    config = ServerConfig(
        host=host,
        port=port,
        secret=secret,
        max_frame_bytes=max_frame_bytes,
        service_timeout_s=service_timeout_s,
    )
    return HeadsetChannel(config, jpeg_quality=jpeg_quality)
