"""The two-way service broker: the headset calls the bridge's services (``__ros_service``) and the
bridge calls the headset's (``__unity_service``), each with a timeout.

Why timeouts in both directions: the stock endpoint lets a call hang forever; here a call the
bridge cannot answer in time gets an ``__error`` and a failure response (so the app's
``SendServiceMessage`` returns), and a headset that does not answer the bridge fails the
caller's future with :class:`ServiceTimeoutError`.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import itertools
import logging
from collections.abc import Callable, Iterable, Mapping
from typing import Protocol

from skeleton.errors import FoldtreeError, InputError
from vr_bridge import cdr
from vr_bridge import interface_table as table
from vr_bridge import protocol as p
from vr_bridge.connection import Connection
from vr_bridge.server_config import BridgeError, ServiceTimeoutError

log = logging.getLogger(__name__)

#: ``handler(client_id, request_cdr)`` returns the response CDR, or a future of it.
ServiceHandler = Callable[[int, bytes], "bytes | concurrent.futures.Future[bytes]"]


class BrokerHost(Protocol):
    """What the broker needs from the server (all called in the event-loop thread)."""

    def queue(self, conn: Connection, data: bytes) -> None: ...
    def send_log(self, conn: Connection, command: str, text: str) -> None: ...
    def refuse(self, conn: Connection, text: str) -> None: ...
    def connection(self, client_id: int) -> Connection | None: ...
    def connections(self) -> Iterable[Connection]: ...
    def latched_topics(self) -> Iterable[str]: ...
    def replay_latched(self, conn: Connection) -> int: ...


def failure_response(service: str, text: str) -> bytes:
    """A response of ``service``'s type saying it failed (``success = false``, ``message``)."""
    spec = table.SERVICES_BY_NAME[service]
    resp = cdr.message_class(spec.srv_name, kind="srv").Response()
    if hasattr(resp, "success"):
        resp.success = False
    if hasattr(resp, "message"):
        resp.message = text
    return cdr.serialize(resp)


class ServiceBroker:
    """Service calls in both directions for one server."""

    def __init__(
        self,
        host: BrokerHost,
        handlers: Mapping[str, ServiceHandler],
        *,
        timeout_s: float,
    ) -> None:
        self._host = host
        self._handlers = dict(handlers)
        self._timeout_s = timeout_s
        self._srv_ids = itertools.count(p.FIRST_SERVER_SRV_ID)

    # -- the headset calls ---------------------------------------------------------------
    def handle_request(self, conn: Connection, srv_id: int, frame: p.Frame) -> None:
        service = frame.destination
        if service not in conn.ros_services:
            self._host.refuse(
                conn,
                f"service request {srv_id} for {service!r}, which this connection did not "
                "register with __ros_service",
            )
            return
        handler = self._handlers.get(service)
        if handler is None and service == table.RESEND_STATE_SERVICE:
            handler = self._resend_state
        if handler is None:
            self._host.refuse(conn, f"service {service!r} has no provider on this bridge")
            return
        try:
            result = handler(conn.id, frame.payload)
        except InputError as exc:
            self._host.refuse(conn, f"service {service!r} request {srv_id}: {exc}")
            return
        if isinstance(result, bytes):
            self._send_response(conn, srv_id, service, result)
            return
        asyncio.get_running_loop().create_task(self._await(conn, srv_id, service, result))

    def _resend_state(self, client_id: int, request: bytes) -> bytes:
        from std_srvs.srv import Trigger

        conn = self._host.connection(client_id)
        n = 0
        if conn is not None:
            n = sum(topic in conn.subscriptions for topic in self._host.latched_topics())
            # after the response has been queued: the app sees the answer, then the state
            asyncio.get_running_loop().call_soon(self._host.replay_latched, conn)
        return cdr.serialize(Trigger.Response(success=True, message=f"re-sent {n} topics"))

    async def _await(
        self,
        conn: Connection,
        srv_id: int,
        service: str,
        fut: concurrent.futures.Future[bytes],
    ) -> None:
        timeout = self._timeout_s
        try:
            data = await asyncio.wait_for(asyncio.wrap_future(fut), timeout)
        except TimeoutError:
            text = f"service {service!r} request {srv_id} timed out after {timeout} s"
            log.warning("client %d: %s", conn.id, text)
        except FoldtreeError as exc:
            text = f"service {service!r} request {srv_id} failed: {exc}"
        else:
            self._send_response(conn, srv_id, service, data)
            return
        self._host.send_log(conn, p.ERROR, text)
        self._send_response(conn, srv_id, service, failure_response(service, text))

    def _send_response(self, conn: Connection, srv_id: int, service: str, data: bytes) -> None:
        self._host.queue(
            conn,
            p.encode_syscommand(p.RESPONSE, {"srv_id": srv_id}) + p.encode_frame(service, data),
        )

    # -- the bridge calls ----------------------------------------------------------------
    def handle_response(self, conn: Connection, srv_id: int, frame: p.Frame) -> None:
        fut = conn.calls.pop(srv_id, None)
        if fut is None:
            self._host.send_log(
                conn, p.WARN, f"response {srv_id} answers no open request (expired?); ignored"
            )
            return
        if not fut.done():
            fut.set_result(frame.payload)

    def call_headset(
        self,
        service: str,
        request: bytes,
        timeout_s: float,
        fut: concurrent.futures.Future[bytes],
    ) -> None:
        """Send the request to the newest headset implementing ``service``; ``fut`` gets the
        answer, or fails with :class:`BridgeError` / :class:`ServiceTimeoutError`."""
        providers = [
            c for c in self._host.connections() if c.authenticated and service in c.unity_services
        ]
        if not providers:
            fut.set_exception(BridgeError(f"no connected headset implements {service!r}"))
            return
        conn = providers[-1]
        srv_id = next(self._srv_ids)
        conn.calls[srv_id] = fut
        self._host.queue(
            conn,
            p.encode_syscommand(p.REQUEST, {"srv_id": srv_id}) + p.encode_frame(service, request),
        )
        asyncio.get_running_loop().call_later(
            timeout_s, self._expire, conn, service, srv_id, timeout_s
        )

    def _expire(self, conn: Connection, service: str, srv_id: int, timeout_s: float) -> None:
        pending = conn.calls.pop(srv_id, None)
        if pending is not None and not pending.done():
            text = f"service {service!r} request {srv_id} timed out after {timeout_s} s"
            log.warning("client %d: %s", conn.id, text)
            self._host.send_log(conn, p.ERROR, text)
            pending.set_exception(ServiceTimeoutError(text))


def fail_calls(conn: Connection, reason: str) -> None:
    """Fail every call still waiting for ``conn``'s answer (it is going away)."""
    for fut in conn.calls.values():
        if not fut.done():
            fut.set_exception(BridgeError(f"headset disconnected ({reason})"))
    conn.calls.clear()


__all__ = ["BrokerHost", "ServiceBroker", "ServiceHandler", "fail_calls", "failure_response"]
