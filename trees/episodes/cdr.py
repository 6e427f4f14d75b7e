"""A small CDR (little-endian, XCDR1) serializer for the ROS 2 messages an episode holds.

Why our own: the run records joint states at the control rate and camera images at 10 Hz, and
a general-purpose encoder that writes every byte of an image or every float of an array one
call at a time costs more than the run can spare (the recording budget is 10 % of its wall
time). Arrays go out as one ``numpy`` buffer here. The bytes are exactly what ROS 2 puts on
the wire, so the same payload is written to the MCAP file and published live
(``rclpy`` publishes serialized bytes as they are); tests decode them with the ``mcap_ros2``
decoder, an independent implementation.

Alignment: every primitive is aligned to its size, counted from the end of the 4-byte
encapsulation header.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Sequence

import numpy as np

_HEADER = b"\x00\x01\x00\x00"  # CDR_LE, no options


class CdrWriter:
    """Appends CDR primitives and arrays to one message buffer."""

    def __init__(self) -> None:
        self._buf = bytearray(_HEADER)

    def _align(self, n: int) -> None:
        pad = (-(len(self._buf) - 4)) % n
        if pad:
            self._buf += b"\x00" * pad

    def bool(self, value: bool) -> None:
        self._buf.append(1 if value else 0)

    def u8(self, value: int) -> None:
        self._buf.append(value & 0xFF)

    def i32(self, value: int) -> None:
        self._align(4)
        self._buf += struct.pack("<i", value)

    def u32(self, value: int) -> None:
        self._align(4)
        self._buf += struct.pack("<I", value)

    def f32(self, value: float) -> None:
        self._align(4)
        self._buf += struct.pack("<f", value)

    def f64(self, value: float) -> None:
        self._align(8)
        self._buf += struct.pack("<d", value)

    def f64s(self, *values: float) -> None:
        """Consecutive float64 fields (a Point, a Quaternion) in one go."""
        self._align(8)
        self._buf += struct.pack(f"<{len(values)}d", *values)

    def string(self, value: str) -> None:
        data = value.encode("utf-8")
        self.u32(len(data) + 1)
        self._buf += data
        self._buf.append(0)

    def strings(self, values: Sequence[str]) -> None:
        self.u32(len(values))
        for value in values:
            self.string(value)

    def bytes_seq(self, data: bytes | np.ndarray) -> None:
        """``uint8[]``: the count, then the bytes."""
        raw = data.tobytes() if isinstance(data, np.ndarray) else data
        self.u32(len(raw))
        self._buf += raw

    def f64_seq(self, values: Iterable[float] | np.ndarray) -> None:
        """``float64[]``: the count, then the values."""
        array = np.ascontiguousarray(values, dtype="<f8").reshape(-1)
        self.u32(array.size)
        if array.size:
            self._align(8)
            self._buf += array.tobytes()

    def f64_fixed(self, values: Iterable[float] | np.ndarray, n: int) -> None:
        """``float64[n]``: the values only."""
        array = np.ascontiguousarray(values, dtype="<f8").reshape(-1)
        if array.size != n:
            raise ValueError(f"a float64[{n}] field got {array.size} values")
        self._align(8)
        self._buf += array.tobytes()

    def time(self, stamp_ns: int) -> None:
        """``builtin_interfaces/Time`` (or ``Duration``) from nanoseconds."""
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self.i32(sec)
        self.u32(nanosec)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        """``std_msgs/Header``."""
        self.time(stamp_ns)
        self.string(frame_id)

    @property
    def size(self) -> int:
        """Bytes written so far, the encapsulation header included (template offsets)."""
        return len(self._buf)

    def getvalue(self) -> bytes:
        return bytes(self._buf)


def put_time(buf: bytearray, offset: int, stamp_ns: int) -> None:
    """Overwrite the ``builtin_interfaces/Time`` at ``offset`` of an encoded message (a
    template's stamp: its layout does not depend on the value)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    struct.pack_into("<iI", buf, offset, sec, nanosec)
