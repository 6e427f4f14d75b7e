"""Decoding of plain PNG files (8-bit RGB or RGBA, not interlaced) to RGB arrays, fast.

Why: on the command line's path (``foldtree skeleton`` over PNG files) OpenCV's decoder
(libpng and zlib) took 5-6 ms of CPU per 640x480 image, a third of the whole per-image cost
and more than the segmentation. The work is the inflate (zlib's is ~4 ms on a noisy photo)
and the row filters. Here libdeflate (through ``imagecodecs``) inflates in ~2.6 ms and one
compiled pass undoes the filters and drops an alpha channel: 6.1 -> 3.0-3.5 ms measured in one
loop on this (loaded) machine, most of what is left the inflate; much of the gain was page
faults saved (see :func:`_scratch`).

PNG is lossless, so the pixels are the file's, exactly what OpenCV returns (``IMREAD_COLOR``
ignores alpha without compositing; the tests compare the two on every filter type). Only the
simple case is decoded here: 8-bit truecolour with or without alpha, no interlacing, and no
ancillary chunk that could make a decoder change the pixels (gamma, colour profiles, EXIF
orientation, ...); every other file, and a file whose chunks, checksums or data are not as
the format says, gets ``None`` and goes to OpenCV, which decodes it or says why not.
"""

from __future__ import annotations

import struct
import threading
from typing import cast

import numba
import numpy as np
from imagecodecs import DeflateError, deflate_crc32, deflate_decode

#: The 8 bytes every PNG file starts with.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Chunks that do not change how the pixels decode: text, physical size, modification time.
_INERT_CHUNKS = frozenset({b"tEXt", b"zTXt", b"iTXt", b"pHYs", b"tIME"})
#: Bytes per pixel of the colour types decoded here: truecolour, truecolour with alpha.
_BYTES_PER_PIXEL = {2: 3, 6: 4}
#: Larger images (their filtered rows) are left to OpenCV, whose limits apply to them.
MAX_ROWS_BYTES = 1 << 28
#: The largest inflate buffer a thread keeps for the next image (a 4000x3000 RGBA photo's).
_KEEP_SCRATCH_BYTES = 48_100_000


def decode_png_rgb(data: bytes | bytearray | memoryview) -> np.ndarray | None:
    """The ``(H, W, 3)`` uint8 RGB pixels of a plain PNG file's bytes, or ``None`` when the
    file is not one this decoder takes (see the module's docstring): the caller then decodes
    it another way."""
    parsed = _parse(memoryview(data))
    if parsed is None:
        return None
    w, h, bpp, compressed = parsed
    expected = h * (1 + w * bpp)
    if expected > MAX_ROWS_BYTES:
        return None
    try:
        # One byte of room more than the rows need: a longer stream shows as a full buffer.
        raw = deflate_decode(_bytes_like(compressed), out=_scratch("inflate", expected + 1))
    except DeflateError:  # a corrupt stream: OpenCV's decoder reports it
        return None
    if len(raw) != expected:
        return None
    out = np.empty((h, w, 3), dtype=np.uint8)
    rows = np.frombuffer(raw, dtype=np.uint8)
    if not _unfilter_rgb(rows, bpp, out.reshape(h, w * 3)):
        return None
    return out


_local = threading.local()


def _bytes_like(view: bytes | memoryview) -> bytes:
    """``view`` as the type imagecodecs' stubs name: its functions read any contiguous
    buffer (typed memoryviews in Cython), so a slice of the file is passed without a copy."""
    return cast(bytes, view)


def _scratch(name: str, n_bytes: int) -> memoryview:
    """This thread's buffer ``name``, at least ``n_bytes`` long: reused from image to image,
    because a fresh megabyte per image is returned to the system and faulted in again (page
    faults cost more than the copy on the virtual machines here)."""
    buf: bytearray | None = getattr(_local, name, None)
    if buf is None or len(buf) < n_bytes:
        buf = bytearray(n_bytes)
        if n_bytes <= _KEEP_SCRATCH_BYTES:
            setattr(_local, name, buf)
    return memoryview(buf)[:n_bytes]


def _chunk_code(kind: bytes) -> int:
    """A chunk type as the big-endian integer :func:`_chunk_table` reports."""
    (code,) = struct.unpack(">I", kind)
    return int(code)


_IHDR, _IDAT, _IEND = _chunk_code(b"IHDR"), _chunk_code(b"IDAT"), _chunk_code(b"IEND")
_INERT_CODES = frozenset(_chunk_code(k) for k in _INERT_CHUNKS)


def _parse(buf: memoryview) -> tuple[int, int, int, memoryview] | None:
    """``(width, height, bytes per pixel, the zlib stream)`` of a plain PNG file, or ``None``.

    The chunks are walked, and the IDAT chunks' data gathered into this thread's buffer, in
    one compiled pass (a Python loop over the ~60 chunks of 8 KiB a 640x480 file has cost a
    tenth of the decode). Every chunk's CRC is checked, as libpng does, so that a damaged
    file is not decoded here into something OpenCV would refuse."""
    if buf[: len(PNG_SIGNATURE)] != PNG_SIGNATURE:
        return None
    data = np.frombuffer(buf, dtype=np.uint8)
    stream = np.frombuffer(_scratch("stream", max(len(buf), 1)), dtype=np.uint8)
    table, n_stream = _chunk_table(data, stream)
    if len(table) < 2 or table[0, 0] != _IHDR or table[0, 2] != 13 or table[-1, 0] != _IEND:
        return None  # no header first, or no IEND: truncated or not a PNG
    for kind, start, length, crc in table.tolist():
        if kind != _IDAT and kind not in _INERT_CODES and kind not in (_IHDR, _IEND):
            return None
        if deflate_crc32(_bytes_like(buf[start : start + 4 + length])) != crc:
            return None  # over the chunk's type and data
    if (table[1:, 0] == _IHDR).any() or n_stream == 0:
        return None
    header_at = int(table[0, 1]) + 4
    w, h, depth, colour, compression, filtering, interlace = struct.unpack_from(
        ">IIBBBBB", buf, header_at
    )
    bpp = _BYTES_PER_PIXEL.get(colour)
    if bpp is None or depth != 8 or (compression, filtering, interlace) != (0, 0, 0):
        return None
    if not (0 < w < 2**31 and 0 < h < 2**31):
        return None
    return w, h, bpp, stream.data[:n_stream]


@numba.njit(cache=True, nogil=True)
def _be32(data: np.ndarray, i: int) -> int:
    """The big-endian unsigned 32-bit integer at ``data[i:i + 4]``."""
    return int(
        (np.int64(data[i]) << 24)
        | (np.int64(data[i + 1]) << 16)
        | (np.int64(data[i + 2]) << 8)
        | np.int64(data[i + 3])
    )


@numba.njit(cache=True, nogil=True)
def _copy(src: np.ndarray, start: int, dst: np.ndarray, at: int, n: int) -> None:
    """``dst[at:at + n] = src[start:start + n]`` in a plain loop over views, which compiles
    to a copy 10x faster than numba's slice assignment (or a loop with offset indices, which
    numba checks for negative values one by one)."""
    a, b = src[start : start + n], dst[at : at + n]
    for i in range(n):
        b[i] = a[i]


@numba.njit(cache=True, nogil=True)
def _chunk_table(data: np.ndarray, stream: np.ndarray) -> tuple[np.ndarray, int]:
    """The chunks of a PNG file after its signature, up to and including IEND: rows of
    ``(type as a big-endian integer, offset of the type field, data length, stored CRC)``,
    ``(n, 4)`` int64; and the IDAT chunks' data copied one after another into ``stream``
    (as long as the file at least), with their total length. The walk stops at a chunk that
    runs past the end of the file (the table then does not end with IEND)."""
    end = data.shape[0]
    n = 0
    pos = 8
    while pos + 12 <= end:
        stop = pos + 8 + _be32(data, pos)
        if stop + 4 > end:
            break
        n += 1
        if _be32(data, pos + 4) == 0x49454E44:  # IEND
            break
        pos = stop + 4
    table = np.empty((n, 4), dtype=np.int64)
    pos, n_stream = 8, 0
    for r in range(n):
        length = _be32(data, pos)
        kind = _be32(data, pos + 4)
        stop = pos + 8 + length
        table[r, 0], table[r, 1], table[r, 2] = kind, pos + 4, length
        table[r, 3] = _be32(data, stop)
        if kind == 0x49444154:  # IDAT
            _copy(data, pos + 8, stream, n_stream, length)
            n_stream += length
        pos = stop + 4
    return table, n_stream


@numba.njit(cache=True, nogil=True)
def _unfilter_rgb(raw: np.ndarray, bpp: int, out: np.ndarray) -> bool:
    """Undo the PNG row filters of ``raw`` (rows of a filter byte and ``w * bpp`` bytes)
    into the RGB rows ``out`` ``(h, w * 3)``; an alpha channel is skipped (every filter
    predicts a byte from the same channel's bytes only). Returns ``False`` on an unknown
    filter type.

    The three channels' left neighbours stay in registers: through memory, each byte would
    wait for the store of the one a pixel to its left (twice the time). Each row is read
    through a view indexed from 0 with a constant stride (``bpp`` 3 and 4 get a loop each):
    an offset or a variable stride keeps numba's check for negative indices in the loop
    (twice the time again)."""
    h, row3 = out.shape
    stride = row3 // 3 * bpp + 1
    zeros = np.zeros(row3, dtype=np.uint8)
    for r in range(h):
        kind = np.int32(raw[r * stride])
        if kind > 4:
            return False
        src = raw[r * stride + 1 : (r + 1) * stride]
        prev = out[r - 1] if r > 0 else zeros
        if bpp == 3:
            _unfilter_row(kind, src, prev, out[r], 3)
        else:
            _unfilter_row(kind, src, prev, out[r], 4)
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _unfilter_row(
    kind: np.int32, src: np.ndarray, prev: np.ndarray, cur: np.ndarray, bpp: int
) -> None:
    """One row: ``src`` its filtered bytes (``bpp`` per pixel), ``prev`` the RGB row above
    (zeros for the first), ``cur`` the RGB row written."""
    if kind == 1:  # Sub, the common case (OpenCV writes it), gets its own, tighter loop
        s0 = s1 = s2 = np.uint8(0)
        for x in range(cur.shape[0] // 3):
            s, o = x * bpp, 3 * x
            s0, s1, s2 = np.uint8(src[s] + s0), np.uint8(src[s + 1] + s1), np.uint8(src[s + 2] + s2)
            cur[o], cur[o + 1], cur[o + 2] = s0, s1, s2
        return
    l0 = l1 = l2 = np.int32(0)
    c0 = c1 = c2 = np.int32(0)
    for x in range(cur.shape[0] // 3):
        s, o = x * bpp, 3 * x
        u0, u1, u2 = np.int32(prev[o]), np.int32(prev[o + 1]), np.int32(prev[o + 2])
        l0 = (np.int32(src[s]) + _predict(kind, l0, u0, c0)) & 0xFF
        l1 = (np.int32(src[s + 1]) + _predict(kind, l1, u1, c1)) & 0xFF
        l2 = (np.int32(src[s + 2]) + _predict(kind, l2, u2, c2)) & 0xFF
        c0, c1, c2 = u0, u1, u2
        cur[o], cur[o + 1], cur[o + 2] = l0, l1, l2


@numba.njit(cache=True, nogil=True, inline="always")
def _predict(kind: np.int32, left: np.int32, up: np.int32, up_left: np.int32) -> np.int32:
    """PNG's prediction of a byte from its left, upper and upper-left neighbours by filter
    type: None 0, Sub 1 (left), Up 2 (above), Average 3 (of left and above, rounded down),
    Paeth 4 (whichever of the three is nearest to left + above - upper left)."""
    if kind == 1:
        return left
    if kind == 2:
        return up
    if kind == 3:
        return (left + up) >> 1
    if kind == 4:
        pa, pb, pc = abs(up - up_left), abs(left - up_left), abs(left + up - 2 * up_left)
        if pa <= pb and pa <= pc:
            return left
        return up if pb <= pc else up_left
    return np.int32(0)


__all__ = ["PNG_SIGNATURE", "decode_png_rgb"]
