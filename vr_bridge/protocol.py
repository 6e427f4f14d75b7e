"""The wire protocol of Unity's ROS-TCP-Connector / ROS-TCP-Endpoint 0.7 in ROS 2 mode.

Why our own implementation: the stock endpoint is a ROS node that lets any client publish to any
topic and trusts every length it reads. The bridge must speak the same bytes (so the stock Unity
package connects unchanged) while refusing oversize and malformed input precisely.

A frame is::

    [u32 LE len(destination)][destination bytes][u32 LE len(payload)][payload bytes]

* ``destination`` starting with ``__`` is a system command; its payload is UTF-8 JSON.
* any other non-empty destination is a topic or service name; its payload is ROS 2 CDR including
  the 4-byte encapsulation header (what ``rclpy.serialization.serialize_message`` produces).
* an empty destination with an empty payload is a keepalive (8 zero bytes).

Unity null-terminates the destination and the JSON of the system commands it sends and counts
the terminator in the length; frames the server sends carry no terminator. The decoder accepts
both (one trailing NUL is stripped from the destination and from JSON payloads, never from CDR
payloads).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from typing import Any, Final

from skeleton.errors import InputError

# -- system commands ---------------------------------------------------------------------------
HANDSHAKE: Final = "__handshake"
PUBLISH: Final = "__publish"
SUBSCRIBE: Final = "__subscribe"
ROS_SERVICE: Final = "__ros_service"
UNITY_SERVICE: Final = "__unity_service"
REQUEST: Final = "__request"
RESPONSE: Final = "__response"
TOPIC_LIST: Final = "__topic_list"
LOG: Final = "__log"
WARN: Final = "__warn"
ERROR: Final = "__error"
REMOVE_SUBSCRIBER: Final = "__remove_subscriber"
REMOVE_PUBLISHER: Final = "__remove_publisher"
REMOVE_ROS_SERVICE: Final = "__remove_ros_service"
REMOVE_UNITY_SERVICE: Final = "__remove_unity_service"
#: foldtree extension: ``{"secret": "..."}`` authenticates a connection (see docs).
AUTH: Final = "__auth"

SYSCOMMAND_PREFIX: Final = "__"
PROTOCOL_VERSION: Final = "v0.7.0"
#: System command payloads are small; a larger one is refused before it is parsed.
MAX_SYSCOMMAND_JSON_BYTES: Final = 64 * 1024
#: Unity numbers the service requests it sends from 101; the server numbers its own from 1001.
FIRST_UNITY_SRV_ID: Final = 101
FIRST_SERVER_SRV_ID: Final = 1001

#: The keepalive frame: empty destination, empty payload.
KEEPALIVE: Final = b"\x00\x00\x00\x00\x00\x00\x00\x00"

DEFAULT_MAX_FRAME_BYTES: Final = 1 << 20  # 1 MiB: headset -> bridge frames are small
DEFAULT_MAX_DESTINATION_BYTES: Final = 256

_U32 = struct.Struct("<I")


class ProtocolError(InputError):
    """A peer sent bytes that are not a valid frame (the connection must be closed)."""


class FrameTooLargeError(ProtocolError):
    """A length field announces more bytes than the configured limit."""


@dataclass(frozen=True)
class Frame:
    """One decoded frame; ``destination`` has its NUL terminator (if any) removed."""

    destination: str
    payload: bytes

    @property
    def is_keepalive(self) -> bool:
        return not self.destination and not self.payload

    @property
    def is_syscommand(self) -> bool:
        return self.destination.startswith(SYSCOMMAND_PREFIX)


# -- encoding ----------------------------------------------------------------------------------
def encode_frame(destination: str, payload: bytes, *, null_terminate: bool = False) -> bytes:
    """Encode one frame.

    ``null_terminate`` reproduces what Unity sends (a NUL after the destination, counted in its
    length); the server never sets it. The payload is taken as is: CDR for topics, JSON bytes
    for system commands (see :func:`encode_syscommand`).
    """
    dest = destination.encode("utf-8")
    if null_terminate:
        dest += b"\x00"
    return b"".join((_U32.pack(len(dest)), dest, _U32.pack(len(payload)), payload))


def encode_syscommand(
    command: str, params: dict[str, Any] | None = None, *, null_terminate: bool = False
) -> bytes:
    """Encode a system command with its JSON parameters (Unity style when ``null_terminate``)."""
    if not command.startswith(SYSCOMMAND_PREFIX):
        raise ValueError(f"system command {command!r} must start with {SYSCOMMAND_PREFIX!r}")
    body = json.dumps(params or {}, separators=(",", ":")).encode("utf-8")
    if null_terminate:
        body += b"\x00"
    return encode_frame(command, body, null_terminate=null_terminate)


def handshake_metadata(interface: str | None = None) -> str:
    """The handshake's ``metadata``: a JSON string, ``{"protocol": "ROS2"}`` plus the version
    of the interface served when given (the stock connector ignores the extra key)."""
    doc = {"protocol": "ROS2"}
    if interface is not None:
        doc["interface"] = interface
    return json.dumps(doc)


def encode_handshake(interface: str | None = None) -> bytes:
    """The server's first frame: ``__handshake {"version": "v0.7.0", "metadata": ...}``."""
    return encode_syscommand(
        HANDSHAKE, {"version": PROTOCOL_VERSION, "metadata": handshake_metadata(interface)}
    )


def parse_syscommand_params(frame: Frame) -> dict[str, Any]:
    """The JSON object of a system command frame (one trailing NUL allowed).

    Raises :class:`ProtocolError` naming the command when the payload is not UTF-8 JSON
    describing an object, is larger than :data:`MAX_SYSCOMMAND_JSON_BYTES`, nests too deep or
    holds an integer too long to convert. An empty payload means ``{}`` (Unity's
    ``__topic_list``).
    """
    raw = frame.payload
    if raw.endswith(b"\x00"):
        raw = raw[:-1]
    if not raw.strip():
        return {}
    if len(raw) > MAX_SYSCOMMAND_JSON_BYTES:
        raise ProtocolError(
            f"system command {frame.destination!r}: {len(raw)} bytes of JSON exceed the limit "
            f"of {MAX_SYSCOMMAND_JSON_BYTES}"
        )
    try:
        doc = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ProtocolError(
            f"system command {frame.destination!r}: payload is not UTF-8 ({exc.reason} at byte "
            f"{exc.start})"
        ) from None
    except json.JSONDecodeError as exc:
        raise ProtocolError(
            f"system command {frame.destination!r}: payload is not JSON ({exc.msg} at column "
            f"{exc.colno}): {raw[:80]!r}"
        ) from None
    except (ValueError, RecursionError) as exc:  # over-long integers, too deep nesting
        raise ProtocolError(
            f"system command {frame.destination!r}: payload is not acceptable JSON "
            f"({type(exc).__name__}: {str(exc)[:120]})"
        ) from None
    if not isinstance(doc, dict):
        raise ProtocolError(
            f"system command {frame.destination!r}: JSON payload must be an object, got "
            f"{type(doc).__name__}"
        )
    return doc


# -- decoding ----------------------------------------------------------------------------------
class FrameDecoder:
    """Incremental decoder: :meth:`feed` bytes as they arrive, get complete frames back.

    Why incremental: TCP delivers arbitrary slices, and a hostile length must be rejected as
    soon as its 4 bytes arrive, before anything is buffered for it. After a
    :class:`ProtocolError` the decoder is poisoned (every further call raises): the stream
    has lost its framing and the connection must be closed.
    """

    def __init__(
        self,
        *,
        max_frame_bytes: int = DEFAULT_MAX_FRAME_BYTES,
        max_destination_bytes: int = DEFAULT_MAX_DESTINATION_BYTES,
    ) -> None:
        if max_frame_bytes < 8:
            raise ValueError(f"max_frame_bytes must be >= 8, got {max_frame_bytes}")
        if max_destination_bytes < 1:
            raise ValueError(f"max_destination_bytes must be >= 1, got {max_destination_bytes}")
        self._max_frame = max_frame_bytes
        self._max_dest = max_destination_bytes
        self._buf = bytearray()
        self._error: ProtocolError | None = None
        self._offset = 0  # stream offset of self._buf[0], for error messages

    @property
    def buffered_bytes(self) -> int:
        return len(self._buf)

    def feed(self, data: bytes) -> list[Frame]:
        if self._error is not None:
            raise self._error
        self._buf += data
        frames: list[Frame] = []
        try:
            while True:
                frame = self._next_frame()
                if frame is None:
                    return frames
                frames.append(frame)
        except ProtocolError as exc:
            self._error = exc
            raise

    def _next_frame(self) -> Frame | None:
        buf = self._buf
        if len(buf) < 4:
            return None
        (dest_len,) = _U32.unpack_from(buf, 0)
        if dest_len > self._max_dest:
            raise FrameTooLargeError(
                f"frame at stream byte {self._offset}: destination length {dest_len} exceeds "
                f"the limit of {self._max_dest} bytes"
            )
        if len(buf) < 4 + dest_len + 4:
            return None
        (payload_len,) = _U32.unpack_from(buf, 4 + dest_len)
        total = 8 + dest_len + payload_len
        if total > self._max_frame:
            raise FrameTooLargeError(
                f"frame at stream byte {self._offset}: {total} bytes (payload {payload_len}) "
                f"exceed the limit of {self._max_frame} bytes"
            )
        if len(buf) < total:
            return None
        raw_dest = bytes(buf[4 : 4 + dest_len])
        payload = bytes(buf[8 + dest_len : total])
        destination = self._decode_destination(raw_dest)
        del buf[:total]
        self._offset += total
        if not destination and payload:
            raise ProtocolError(
                f"frame at stream byte {self._offset - total}: empty destination with a "
                f"{len(payload)}-byte payload (only the 8-byte keepalive may be empty)"
            )
        return Frame(destination, payload)

    def _decode_destination(self, raw: bytes) -> str:
        if raw.endswith(b"\x00"):
            raw = raw[:-1]
        if b"\x00" in raw:
            raise ProtocolError(
                f"frame at stream byte {self._offset}: destination {raw[:60]!r} contains a NUL "
                "byte before its end"
            )
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ProtocolError(
                f"frame at stream byte {self._offset}: destination is not UTF-8 "
                f"({exc.reason} at byte {exc.start}): {raw[:60]!r}"
            ) from None
        if any(ch.isspace() or not ch.isprintable() for ch in text):
            raise ProtocolError(
                f"frame at stream byte {self._offset}: destination {text[:60]!r} contains "
                "whitespace or control characters"
            )
        return text
