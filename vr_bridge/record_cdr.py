"""The two CDR shapes on the decision path, read and written without rclpy: a named-values
record (``sensor_msgs/JointState``) from the headset, and ``std_msgs/UInt64`` (``next_seq``)
back to it.

Why by hand: every operator decision crosses this code, and rclpy's generic deserializer builds
a full message object (about 65 us for a record, the largest share of a decision's path through
the bridge); reading the few fields we need takes a fraction of that. Why it is safe: every
length is checked against the bytes that are there before anything is read or allocated, so a
lying count fails at once (:class:`ProtocolError`), and the values then go through the same
validation as records decoded by rclpy (``vr_bridge.cdr.named_values``).

CDR (XCDR1) as ROS 2 writes it: a 4-byte encapsulation header (``00 01`` little-endian, ``00 00``
big-endian, then two option bytes), then the fields, each aligned to its size relative to the
end of that header; strings are a u32 length including the NUL terminator, the bytes, the NUL;
sequences a u32 count, then the elements.
"""

from __future__ import annotations

import struct
from typing import Final

from vr_bridge.protocol import ProtocolError

#: Field names per record and characters per name; far above what the interface uses.
MAX_FIELDS: Final = 64
MAX_NAME_BYTES: Final = 256

_ENDIAN: Final = {b"\x00\x01": "<", b"\x00\x00": ">"}
_U32: Final = {"<": struct.Struct("<I"), ">": struct.Struct(">I")}


class _Reader:
    def __init__(self, payload: bytes, where: str) -> None:
        if len(payload) < 4 or payload[:2] not in _ENDIAN:
            raise ProtocolError(f"{where}: {len(payload)} bytes are not a CDR message")
        self._data = payload
        self._end = _ENDIAN[payload[:2]]
        self._u32 = _U32[self._end]
        self._pos = 4
        self._where = where

    def _need(self, pos: int, n: int) -> None:
        if pos + n > len(self._data):
            raise ProtocolError(
                f"{self._where}: CDR field at byte {pos} needs {n} bytes, only "
                f"{len(self._data) - pos} left"
            )

    def u32(self) -> int:
        pos = self._pos + (-self._pos) % 4  # 4-aligned after the 4-byte header is 4-aligned
        self._need(pos, 4)
        self._pos = pos + 4
        value: int = self._u32.unpack_from(self._data, pos)[0]
        return value

    def string(self) -> str:
        n = self.u32()
        if not 1 <= n <= MAX_NAME_BYTES + 1:
            raise ProtocolError(f"{self._where}: CDR string of {n} bytes (limit {MAX_NAME_BYTES})")
        pos = self._pos
        self._need(pos, n)
        self._pos = pos + n
        if self._data[pos + n - 1] != 0:
            raise ProtocolError(f"{self._where}: CDR string without its NUL terminator")
        try:
            return self._data[pos : pos + n - 1].decode("utf-8")
        except UnicodeDecodeError:
            raise ProtocolError(f"{self._where}: CDR string is not UTF-8") from None

    def count(self) -> int:
        n = self.u32()
        if n > MAX_FIELDS:
            raise ProtocolError(f"{self._where}: {n} entries exceed the limit of {MAX_FIELDS}")
        return n

    def doubles(self) -> list[float]:
        n = self.count()
        if n == 0:
            return []
        pos = self._pos + (-(self._pos - 4)) % 8  # 8-aligned relative to the header's end
        self._need(pos, 8 * n)
        self._pos = pos + 8 * n
        return list(struct.unpack_from(f"{self._end}{n}d", self._data, pos))


def read_named_values(payload: bytes, *, where: str) -> tuple[str, list[str], list[float]]:
    """``(header.frame_id, name, position)`` of a ``sensor_msgs/JointState`` CDR payload.

    Bytes after the last field are ignored, as rclpy does. Raises :class:`ProtocolError` for
    anything that is not such a message."""
    r = _Reader(payload, where)
    r.u32()  # header.stamp.sec
    r.u32()  # header.stamp.nanosec
    frame_id = r.string()
    names = [r.string() for _ in range(r.count())]
    positions = r.doubles()
    r.doubles()  # velocity
    r.doubles()  # effort
    return frame_id, names, positions


def uint64_payload(value: int) -> bytes:
    """The CDR of ``std_msgs/UInt64(data=value)`` (little-endian, as rclpy writes it)."""
    return b"\x00\x01\x00\x00" + struct.pack("<Q", value)


def named_values_payload(
    values: dict[str, float], *, frame_id: str, stamp_sec: int = 0, stamp_nanosec: int = 0
) -> bytes:
    """The CDR of a ``sensor_msgs/JointState`` named-values record (little-endian), as rclpy
    would write it but with zeroed padding."""
    buf = bytearray(b"\x00\x01\x00\x00")

    def align(size: int) -> None:
        buf.extend(bytes((-(len(buf) - 4)) % size))

    def string(text: str) -> None:
        raw = text.encode("utf-8") + b"\x00"
        align(4)
        buf.extend(struct.pack("<I", len(raw)))
        buf.extend(raw)

    align(4)
    buf.extend(struct.pack("<iI", stamp_sec, stamp_nanosec))
    string(frame_id)
    align(4)
    buf.extend(struct.pack("<I", len(values)))
    for name in values:
        string(name)
    align(4)
    buf.extend(struct.pack("<I", len(values)))
    if values:
        align(8)
        buf.extend(struct.pack(f"<{len(values)}d", *(float(v) for v in values.values())))
    for _ in ("velocity", "effort"):
        align(4)
        buf.extend(struct.pack("<I", 0))
    return bytes(buf)
