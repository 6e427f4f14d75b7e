"""A plain client of the web pages' server for tests: JSON requests and an event-stream reader
on a real loopback socket."""

from __future__ import annotations

import json
import socket
import time
import urllib.error
import urllib.request
from typing import Any


def request(
    url: str, doc: dict[str, Any] | None = None, *, headers: dict[str, str] | None = None
) -> tuple[int, Any, dict[str, str]]:
    """``(status, body as JSON or bytes, headers)``; POST when ``doc`` is given."""
    data = None if doc is None else json.dumps(doc).encode()
    req = urllib.request.Request(
        url, data=data, headers={"Content-Type": "application/json", **(headers or {})}
    )
    try:
        with urllib.request.urlopen(req, timeout=5) as res:
            body, status, head = res.read(), res.status, dict(res.headers)
    except urllib.error.HTTPError as exc:
        body, status, head = exc.read(), exc.code, dict(exc.headers)
    try:
        return status, json.loads(body), head
    except ValueError:
        return status, body, head


class EventStream:
    """``GET /events?QUERY`` on a raw socket; :meth:`next_event` reads one event."""

    def __init__(
        self, port: int, query: str = "role=viewer&client=test", *, read: bool = True
    ) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.sock.sendall(f"GET /events?{query} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        self._buf = b""
        self.status = 0
        if read:
            head = self._until(b"\r\n\r\n")
            self.status = int(head.split(b" ")[1])

    def _until(self, sep: bytes, timeout_s: float = 5.0) -> bytes:
        deadline = time.monotonic() + timeout_s
        while sep not in self._buf:
            if time.monotonic() > deadline:
                raise TimeoutError(f"no {sep!r} within {timeout_s} s")
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("the server closed the stream")
            self._buf += chunk
        out, self._buf = self._buf.split(sep, 1)
        return out

    def next_event(self, timeout_s: float = 5.0) -> tuple[str, Any]:
        """``(kind, document)`` of the next event (comments and ``retry`` lines skipped)."""
        while True:
            block = self._until(b"\n\n", timeout_s).decode()
            kind, data = "", None
            for line in block.splitlines():
                if line.startswith("event: "):
                    kind = line[7:]
                elif line.startswith("data: "):
                    data = json.loads(line[6:])
            if kind:
                return kind, data

    def events_until(self, kind: str, timeout_s: float = 5.0) -> list[tuple[str, Any]]:
        """Every event up to and including the first of ``kind``."""
        out = []
        while True:
            event = self.next_event(timeout_s)
            out.append(event)
            if event[0] == kind:
                return out

    def close(self) -> None:
        self.sock.close()
