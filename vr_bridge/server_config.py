"""The bridge server's limits, its errors and its counters.

Why apart from the server: the embedded channel, the relay and the command line build a
:class:`ServerConfig` and catch :class:`BridgeError` without needing the event-loop machinery.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from skeleton.errors import FoldtreeError, InputError
from vr_bridge import protocol as p


class BridgeError(FoldtreeError):
    """The bridge could not do what was asked (bind, reach a headset, get an answer)."""


class ServiceTimeoutError(BridgeError):
    """A service call got no answer within its timeout."""


_POSITIVE_TIMES = (
    "service_timeout_s",
    "auth_timeout_s",
    "handshake_timeout_s",
    "frame_timeout_s",
    "decision_rate_hz",
    "idle_timeout_s",
    "keepalive_interval_s",
    "stall_timeout_s",
)


@dataclass(frozen=True)
class ServerConfig:
    """Limits and addresses of the server; all times in seconds.

    What keeps a real headset able to get in (``docs/headset_interface.md`` §6): a connection
    must send a complete frame within ``handshake_timeout_s`` and, with a secret, authenticate
    within ``auth_timeout_s``; a frame it started must be complete within ``frame_timeout_s``
    (a client trickling bytes is closed); ``idle_timeout_s`` counts from the last complete
    frame. ``max_clients`` headsets may be authenticated at once; with a secret, up to
    ``max_pending`` more may wait to authenticate, and a newcomer displaces the oldest of those.
    Decisions other than STOP are limited per connection to ``decision_rate_hz`` on average
    with bursts of ``decision_burst``; beyond that they are refused with ``__error``.
    """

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
    max_pending: int = 8
    handshake_timeout_s: float = 5.0
    frame_timeout_s: float = 2.0
    decision_rate_hz: float = 20.0
    decision_burst: int = 64
    #: refusals (``__error`` answers) one connection may earn before it is closed: a client
    #: that keeps sending what the interface refuses is broken or hostile, and each refusal
    #: costs a logged warning.
    max_refusals: int = 64

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise InputError(f"port {self.port} is not in 0..65535")
        if self.secret is not None and not self.secret:
            raise InputError("the shared secret must not be empty (omit it to disable auth)")
        for name in _POSITIVE_TIMES:
            if getattr(self, name) <= 0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.max_frame_bytes < 64:
            raise InputError(f"max_frame_bytes must be >= 64, got {self.max_frame_bytes}")
        for name in ("max_clients", "max_pending", "decision_burst"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.max_refusals < 1:
            raise InputError(f"max_refusals must be >= 1, got {self.max_refusals}")
        if self.max_queued_frames < 4:
            raise InputError(f"max_queued_frames must be >= 4, got {self.max_queued_frames}")


@dataclass
class ServerStats:
    """Counters for benchmarks and logs (read with :meth:`BridgeServer.stats`)."""

    frames_sent: dict[str, int] = field(default_factory=dict)
    frames_coalesced: dict[str, int] = field(default_factory=dict)
    connections: int = 0
    refused: int = 0
    closed_for_errors: int = 0

    def copy(self) -> ServerStats:
        return ServerStats(
            frames_sent=dict(self.frames_sent),
            frames_coalesced=dict(self.frames_coalesced),
            connections=self.connections,
            refused=self.refused,
            closed_for_errors=self.closed_for_errors,
        )
