"""One headset connection and its flow control.

Why per-connection queues: :meth:`BridgeServer.publish` must never block the tree, and a slow
headset must not delay the others. Each connection has a bounded FIFO of system frames (answers,
errors, service traffic: none may be dropped, so overflowing it means the client stalled) and
one pending slot per topic (a slow client gets the newest camera frame, not a backlog). Frames
are written until the transport's buffer is full (``pause_writing``); what is left waits for
``resume_writing``.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass, field

#: ``count(topic, sent)``: called for every topic frame written (``sent``) or replaced by a
#: newer one before it was written (not ``sent``).
FrameCounter = Callable[[str, bool], None]


@dataclass
class Connection:
    """The state of one headset connection (owned by the server's event-loop thread)."""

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
    paused_since: float | None = None  # the transport's buffer is full
    closing: bool = False
    refusals: int = 0
    first_frame_at: float | None = None
    partial_since: float | None = None  # a frame has started arriving but is not complete
    tokens: float = -1.0  # decision rate limit bucket (-1: not yet filled)
    tokens_at: float = 0.0

    def take_token(self, now: float, *, rate_hz: float, burst: int) -> bool:
        """One decision's worth of the rate limit (a token bucket); ``False`` when empty."""
        if self.tokens < 0:
            self.tokens = float(burst)
        else:
            self.tokens = min(float(burst), self.tokens + (now - self.tokens_at) * rate_hz)
        self.tokens_at = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True

    def frames_arrived(self, now: float, *, complete: int, buffered: int) -> None:
        """Track receive progress: ``complete`` frames decoded, ``buffered`` bytes of a frame
        still incomplete."""
        if complete:
            self.last_rx = now
            if self.first_frame_at is None:
                self.first_frame_at = now
            self.partial_since = now if buffered else None
        elif buffered and self.partial_since is None:
            self.partial_since = now

    def queue_system(self, data: bytes, *, limit: int, count: FrameCounter) -> bool:
        """Queue a system frame; ``False`` when ``limit`` frames are already waiting (the
        client stalled: the caller closes it)."""
        if self.closing:
            return True
        if len(self.fifo) >= limit:
            return False
        self.fifo.append(data)
        self.flush(count)
        return True

    def queue_topic(self, topic: str, frame: bytes, count: FrameCounter) -> None:
        """Queue a topic frame, replacing a pending one of the same topic."""
        if topic in self.latest:
            count(topic, False)
        self.latest[topic] = frame
        self.latest.move_to_end(topic)
        self.flush(count)

    def flush(self, count: FrameCounter) -> None:
        """Write queued frames until the transport asks us to pause; system frames first,
        then the pending topics in the order of their latest publish."""
        transport = self.transport
        while (self.fifo or self.latest) and self.paused_since is None:
            if self.closing:
                return
            if self.fifo:
                transport.write(self.fifo.popleft())
            else:
                topic, data = self.latest.popitem(last=False)
                transport.write(data)
                count(topic, True)
            self.last_tx = time.monotonic()
