"""A small HTTP/1.1 server with Server-Sent Events, for the tree viewer and operator console.

Why our own (standard library only): the pages need static files, a few JSON endpoints and a
push stream from server to browser. Server-Sent Events (``text/event-stream``) give the push
with nothing but HTTP: the browser's ``EventSource`` reconnects by itself, and there is no
framing to implement. Browser-to-server messages are ordinary ``POST`` requests.

Threading: one asyncio event loop in a daemon thread owns every socket. Route handlers run in
that thread and must return quickly. :meth:`EventStreams.broadcast` and :meth:`send_to` may be
called from any thread (the tick loop): they only schedule the fan-out on the loop, so a
slow or vanished browser never delays the caller. Each stream has a bounded queue; a browser
that falls that far behind, or whose socket does not drain within ``drain_timeout_s``, is
dropped (it reconnects and gets the latched state again).

Access: bound to loopback the server is open to this machine's users; bound elsewhere it
requires a token (printed with the URL) on every request, as ``?token=``, the header
``X-Foldtree-Token`` or the cookie the first authenticated page load sets.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import ipaddress
import itertools
import json
import logging
import mimetypes
import secrets
import socket
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

from skeleton.errors import FoldtreeError, InputError

log = logging.getLogger(__name__)

MAX_HEADER_BYTES = 16 * 1024
MAX_BODY_BYTES = 1024 * 1024
STREAM_SNDBUF_BYTES = 16 * 1024
TOKEN_COOKIE = "foldtree_token"
TOKEN_HEADER = "x-foldtree-token"


class WebServerError(FoldtreeError):
    """The web server could not start (address in use, bad host)."""


def is_loopback(host: str) -> bool:
    """Whether ``host`` only accepts connections from this machine (127.0.0.0/8, ::1,
    ``localhost``). ``0.0.0.0``, ``::`` and any other address are not."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class Request:
    method: str
    path: str
    query: dict[str, str]
    headers: dict[str, str]
    body: bytes

    def json(self) -> dict[str, Any]:
        """The body as a JSON object; :class:`InputError` (answered 400) otherwise."""
        try:
            doc = json.loads(self.body.decode("utf-8") or "{}")
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"request body is not JSON: {exc}") from None
        if not isinstance(doc, dict):
            raise InputError("request body must be a JSON object")
        return doc


@dataclass
class Response:
    status: int = 200
    body: bytes = b""
    content_type: str = "application/json"
    headers: dict[str, str] = field(default_factory=dict)

    @staticmethod
    def json(doc: Any, status: int = 200) -> Response:
        return Response(status, json.dumps(doc, separators=(",", ":")).encode("utf-8"))

    @staticmethod
    def error(status: int, message: str) -> Response:
        return Response.json({"ok": False, "error": message}, status)


Handler = Callable[[Request], Response]
#: Called on the loop thread when a stream opens: ``(stream_id, request)`` -> the events to
#: send first (the latched state). Raising :class:`PermissionError` refuses the stream.
StreamOpened = Callable[[int, Request], Iterable[str]]
StreamClosed = Callable[[int], None]

_REASONS = {
    200: "OK",
    204: "No Content",
    400: "Bad Request",
    403: "Forbidden",
    404: "Not Found",
    405: "Method Not Allowed",
    409: "Conflict",
    413: "Payload Too Large",
    500: "Internal Server Error",
}


class _Stream:
    """One open event stream: a bounded queue of encoded events and its writer."""

    def __init__(self, stream_id: int, writer: asyncio.StreamWriter, depth: int) -> None:
        self.id = stream_id
        self.writer = writer
        self.queue: asyncio.Queue[str | None] = asyncio.Queue(maxsize=depth)


def sse_event(kind: str, doc: Any) -> str:
    """One Server-Sent Event: ``event: KIND`` and the JSON document as its data line."""
    return f"event: {kind}\ndata: {json.dumps(doc, separators=(',', ':'))}\n\n"


class WebServer:
    """Serves static files, JSON routes and event streams (see the module docstring).

    Parameters
    ----------
    host, port
        Where to listen; ``port=0`` picks a free port (read :attr:`port` after :meth:`start`).
    static_dir
        Files served under ``/static/NAME``.
    pages
        ``{"/path": "file.html"}``: pages served from ``static_dir`` at those paths.
    require_token
        ``None``: a token is required exactly when ``host`` is not loopback. A token is then
        generated unless ``token`` is given.
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        static_dir: Path,
        pages: dict[str, str] | None = None,
        require_token: bool | None = None,
        token: str | None = None,
        stream_depth: int = 256,
        drain_timeout_s: float = 2.0,
    ) -> None:
        if not 0 <= port <= 65535:
            raise InputError(f"web server port must be in 0..65535, got {port}")
        needs_token = (not is_loopback(host)) if require_token is None else require_token
        self.host = host
        self._port = port
        self.token: str | None = (token or secrets.token_urlsafe(18)) if needs_token else None
        self._static_dir = Path(static_dir)
        self._pages = dict(pages or {})
        self._routes: dict[tuple[str, str], Handler] = {}
        self._stream_opened: StreamOpened | None = None
        self._stream_closed: StreamClosed | None = None
        self._depth = stream_depth
        self._drain_timeout_s = drain_timeout_s
        self._streams: dict[int, _Stream] = {}
        self._ids = itertools.count(1)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: asyncio.base_events.Server | None = None
        self._thread: threading.Thread | None = None
        self.streams_dropped = 0

    # -- configuration (before start) -------------------------------------------------------
    def route(self, method: str, path: str, handler: Handler) -> None:
        self._routes[(method.upper(), path)] = handler

    def on_stream(self, opened: StreamOpened, closed: StreamClosed) -> None:
        """``GET /events`` opens a stream; ``opened`` gives its first events."""
        self._stream_opened = opened
        self._stream_closed = closed

    # -- lifecycle --------------------------------------------------------------------------
    @property
    def port(self) -> int:
        return self._port

    def url(self, path: str = "/") -> str:
        """The address to open (with the token when one is required)."""
        host = self.host if ":" not in self.host else f"[{self.host}]"
        query = f"?token={self.token}" if self.token else ""
        return f"http://{host}:{self._port}{path}{query}"

    def start(self) -> None:
        ready = threading.Event()
        failure: list[BaseException] = []

        def run() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            try:
                self._server = loop.run_until_complete(
                    asyncio.start_server(self._serve, self.host, self._port, limit=MAX_HEADER_BYTES)
                )
                self._port = self._server.sockets[0].getsockname()[1]
            except (OSError, OverflowError) as exc:
                failure.append(exc)
                ready.set()
                loop.close()
                return
            ready.set()
            try:
                loop.run_forever()
            finally:
                loop.run_until_complete(self._shutdown())
                loop.close()

        self._thread = threading.Thread(target=run, name="web-server", daemon=True)
        self._thread.start()
        ready.wait()
        if failure:
            raise WebServerError(
                f"cannot serve on {self.host}:{self._port}: {failure[0]} (give another port, or "
                "0 for a free one)"
            )

    def close(self, *, flush_s: float = 0.5) -> None:
        """Stop serving; the events already queued get up to ``flush_s`` to leave."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None:
            return

        async def drain_then_stop() -> None:
            deadline = loop.time() + flush_s
            while loop.time() < deadline and any(
                not s.queue.empty() for s in self._streams.values()
            ):
                await asyncio.sleep(0.01)
            loop.stop()

        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(lambda: loop.create_task(drain_then_stop()))
        thread.join(timeout=5.0)
        self._loop = None

    async def _shutdown(self) -> None:
        """Close every stream and let its task end by itself (cancelling a connection's task
        makes asyncio log the cancellation as an error); what is left after 1 s is cancelled."""
        if self._server is not None:
            self._server.close()
        for stream in list(self._streams.values()):
            self._drop(stream, "the server is closing")
        current = asyncio.current_task()
        tasks = [t for t in asyncio.all_tasks() if t is not current]
        if tasks:
            _, pending = await asyncio.wait(tasks, timeout=1.0)
            for task in pending:
                task.cancel()
            await asyncio.gather(*pending, return_exceptions=True)

    # -- pushing events (any thread) -----------------------------------------------------------
    def broadcast(self, event: str | Callable[[], str]) -> None:
        """Queue ``event`` (text, or a function making it on the loop thread) for every
        stream. Never blocks; a stream whose queue is full is dropped."""
        loop = self._loop
        if loop is None or not self._streams:
            return
        with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
            loop.call_soon_threadsafe(self._fan_out, event, None)

    def send_to(self, stream_ids: Iterable[int], event: str | Callable[[], str]) -> None:
        loop = self._loop
        if loop is None:
            return
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(self._fan_out, event, tuple(stream_ids))

    @property
    def stream_count(self) -> int:
        return len(self._streams)

    def _fan_out(self, event: str | Callable[[], str], only: tuple[int, ...] | None) -> None:
        targets = [s for s in self._streams.values() if only is None or s.id in only]
        if not targets:
            return
        text = event() if callable(event) else event
        for stream in targets:
            try:
                stream.queue.put_nowait(text)
            except asyncio.QueueFull:
                self._drop(stream, "fell behind")

    def _drop(self, stream: _Stream, why: str) -> None:
        if self._streams.pop(stream.id, None) is None:
            return
        self.streams_dropped += 1
        log.info("event stream %d dropped: %s", stream.id, why)
        stream.writer.close()
        with contextlib.suppress(asyncio.QueueFull):
            stream.queue.put_nowait(None)
        if self._stream_closed is not None:
            self._stream_closed(stream.id)

    # -- serving (loop thread) -------------------------------------------------------------------
    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            request = await self._read_request(reader)
        except (InputError, asyncio.IncompleteReadError, ConnectionError, ValueError) as exc:
            await self._write(writer, Response.error(400, f"bad request: {exc}"))
            return
        if request is None:
            writer.close()
            return
        cookie = None
        if self.token is not None:
            given = request.query.get("token") or request.headers.get(TOKEN_HEADER, "")
            given = given or _cookie(request.headers.get("cookie", ""), TOKEN_COOKIE)
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                await self._write(writer, Response.error(403, "a valid token is required"))
                return
            cookie = f"{TOKEN_COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict"
        if request.method == "GET" and request.path == "/events":
            await self._stream(request, reader, writer)
            return
        response = self._dispatch(request)
        if cookie is not None:
            response.headers["Set-Cookie"] = cookie
        await self._write(writer, response)

    async def _read_request(self, reader: asyncio.StreamReader) -> Request | None:
        try:
            head = await reader.readuntil(b"\r\n\r\n")
        except asyncio.LimitOverrunError:
            raise InputError("request header too large") from None
        except asyncio.IncompleteReadError as exc:
            if not exc.partial:
                return None
            raise
        lines = head.decode("latin-1").split("\r\n")
        parts = lines[0].split(" ")
        if len(parts) != 3:
            raise InputError(f"malformed request line {lines[0][:80]!r}")
        method, target, _ = parts
        headers: dict[str, str] = {}
        for line in lines[1:]:
            name, sep, value = line.partition(":")
            if sep:
                headers[name.strip().lower()] = value.strip()
        length = int(headers.get("content-length", "0") or "0")
        if not 0 <= length <= MAX_BODY_BYTES:
            raise InputError(f"body of {length} bytes is over the {MAX_BODY_BYTES}-byte limit")
        body = await reader.readexactly(length) if length else b""
        split = urlsplit(target)
        query = {k: v[-1] for k, v in parse_qs(split.query).items()}
        return Request(method.upper(), unquote(split.path), query, headers, body)

    def _dispatch(self, request: Request) -> Response:
        handler = self._routes.get((request.method, request.path))
        try:
            if handler is not None:
                return handler(request)
            if any(path == request.path for _, path in self._routes):
                return Response.error(405, f"{request.method} is not allowed on {request.path}")
            if request.method == "GET":
                return self._static(request.path)
            return Response.error(404, f"no such endpoint {request.path}")
        except PermissionError as exc:
            return Response.error(403, str(exc))
        except InputError as exc:
            return Response.error(400, str(exc))
        except Exception:  # a handler bug must not kill the server
            log.exception("web handler for %s %s failed", request.method, request.path)
            return Response.error(500, "internal error (logged)")

    def _static(self, path: str) -> Response:
        name = self._pages.get(path)
        if name is None and path.startswith("/static/"):
            name = path[len("/static/") :]
        if name is None or "/" in name or name.startswith("."):
            return Response.error(404, f"no such page {path}")
        file = self._static_dir / name
        if not file.is_file():
            return Response.error(404, f"no such page {path}")
        kind = mimetypes.guess_type(file.name)[0] or "application/octet-stream"
        if kind.startswith("text/") or kind.endswith("javascript"):
            kind += "; charset=utf-8"
        return Response(200, file.read_bytes(), kind, {"Cache-Control": "no-cache"})

    async def _write(self, writer: asyncio.StreamWriter, response: Response) -> None:
        reason = _REASONS.get(response.status, "")
        head = [
            f"HTTP/1.1 {response.status} {reason}",
            f"Content-Type: {response.content_type}",
            f"Content-Length: {len(response.body)}",
            "Connection: close",
            *(f"{k}: {v}" for k, v in response.headers.items()),
        ]
        try:
            writer.write(("\r\n".join(head) + "\r\n\r\n").encode("latin-1") + response.body)
            await asyncio.wait_for(writer.drain(), self._drain_timeout_s)
        except (ConnectionError, TimeoutError):
            pass
        finally:
            writer.close()

    async def _stream(
        self, request: Request, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
    ) -> None:
        stream = _Stream(next(self._ids), writer, self._depth)
        try:
            first = list(self._stream_opened(stream.id, request)) if self._stream_opened else []
        except PermissionError as exc:
            await self._write(writer, Response.error(403, str(exc)))
            return
        self._streams[stream.id] = stream
        # A small send buffer, so that a browser that stops reading is noticed after some 50 KB
        # (its queue fills, or the drain times out) instead of after megabytes of kernel
        # buffer; a reading browser drains far faster than the tree produces events.
        sock = writer.get_extra_info("socket")
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, STREAM_SNDBUF_BYTES)
        writer.transport.set_write_buffer_limits(high=STREAM_SNDBUF_BYTES)
        head = (
            "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-cache\r\n"
            "Connection: keep-alive\r\nX-Accel-Buffering: no\r\n\r\nretry: 1000\n\n"
        )
        # A browser that goes away sends EOF: notice it now, not at the next event.
        eof = asyncio.ensure_future(reader.read(1))
        eof.add_done_callback(lambda _f: self._drop(stream, "browser closed the stream"))
        try:
            writer.write(head.encode("latin-1") + "".join(first).encode("utf-8"))
            while True:
                await asyncio.wait_for(writer.drain(), self._drain_timeout_s)
                text = await stream.queue.get()
                if text is None:
                    break
                writer.write(text.encode("utf-8"))
        except (ConnectionError, TimeoutError):
            pass
        finally:
            eof.cancel()
            self._drop(stream, "closed")


def _cookie(header: str, name: str) -> str:
    for part in header.split(";"):
        key, _, value = part.strip().partition("=")
        if key == name:
            return value
    return ""
