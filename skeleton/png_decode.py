"""Decoding of plain PNG files (8-bit RGB or RGBA, not interlaced) to RGB arrays, fast.

Why: on the command line's path (``foldtree skeleton`` over PNG files) OpenCV's decoder
(libpng and zlib) took 5-6 ms of CPU per 640x480 image, a third of the whole per-image cost
and more than the segmentation. The work is the inflate (zlib's is ~4 ms on a noisy photo)
and the row filters. Here libdeflate (through ``imagecodecs``) inflates in ~2.6 ms and one
compiled pass undoes the filters and drops an alpha channel: 6.1 -> 3.3-3.8 ms measured in one
loop on this (loaded) machine, half of it page faults saved (see :func:`_scratch`).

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


def decode_png_rgb(data: bytes) -> np.ndarray | None:
    """The ``(H, W, 3)`` uint8 RGB pixels of a plain PNG file's bytes, or ``None`` when the
    file is not one this decoder takes (see the module's docstring): the caller then decodes
    it another way."""
    buf = memoryview(data)
    parsed = _parse(buf)
    if parsed is None:
        return None
    w, h, bpp, compressed = parsed
    expected = h * (1 + w * bpp)
    if expected > MAX_ROWS_BYTES:
        return None
    try:
        # One byte of room more than the rows need: a longer stream shows as a full buffer.
        raw = deflate_decode(_bytes_like(compressed), out=_scratch(expected + 1))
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


def _scratch(n_bytes: int) -> memoryview:
    """This thread's inflate buffer, at least ``n_bytes`` long: reused from image to image,
    because a fresh megabyte per image is returned to the system and faulted in again (page
    faults cost more than the copy on the virtual machines here)."""
    buf: bytearray | None = getattr(_local, "inflate", None)
    if buf is None or len(buf) < n_bytes:
        buf = bytearray(n_bytes)
        if n_bytes <= _KEEP_SCRATCH_BYTES:
            _local.inflate = buf
    return memoryview(buf)[:n_bytes]


def _parse(buf: memoryview) -> tuple[int, int, int, bytes | memoryview] | None:
    """``(width, height, bytes per pixel, the zlib stream)`` of a plain PNG file, or ``None``.

    Every chunk's CRC is checked, as libpng does, so that a damaged file is not decoded here
    into something OpenCV would refuse."""
    if buf[: len(PNG_SIGNATURE)] != PNG_SIGNATURE:
        return None
    pos, end = len(PNG_SIGNATURE), len(buf)
    header: tuple[int, ...] | None = None
    idat: list[memoryview] = []
    while pos + 12 <= end:
        (length,) = struct.unpack_from(">I", buf, pos)
        kind = bytes(buf[pos + 4 : pos + 8])
        stop = pos + 8 + length
        if stop + 4 > end:
            return None
        body = buf[pos + 8 : stop]
        (crc,) = struct.unpack_from(">I", buf, stop)
        if deflate_crc32(_bytes_like(buf[pos + 4 : stop])) != crc:  # over the chunk's type and data
            return None
        if header is None:
            if kind != b"IHDR" or length != 13:
                return None
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        elif kind not in _INERT_CHUNKS:
            return None
        pos = stop + 4
    else:
        return None  # no IEND
    assert header is not None  # the loop broke at IEND, after the IHDR
    w, h, depth, colour, compression, filtering, interlace = header
    bpp = _BYTES_PER_PIXEL.get(colour)
    if bpp is None or depth != 8 or (compression, filtering, interlace) != (0, 0, 0):
        return None
    if not (0 < w < 2**31 and 0 < h < 2**31) or not idat:
        return None
    return w, h, bpp, idat[0] if len(idat) == 1 else b"".join(idat)


@numba.njit(cache=True, nogil=True)
def _unfilter_rgb(raw: np.ndarray, bpp: int, out: np.ndarray) -> bool:
    """Undo the PNG row filters of ``raw`` (rows of a filter byte and ``w * bpp`` bytes)
    into the RGB rows ``out`` ``(h, w * 3)``; an alpha channel is skipped (every filter
    predicts a byte from the same channel's bytes only). Returns ``False`` on an unknown
    filter type.

    The three channels' left neighbours stay in registers: through memory, each byte would
    wait for the store of the one a pixel to its left (twice the time)."""
    h, row3 = out.shape
    w = row3 // 3
    zeros = np.zeros(row3, dtype=np.uint8)
    for r in range(h):
        base = r * (w * bpp + 1) + 1
        kind = np.int32(raw[base - 1])
        if kind > 4:
            return False
        cur = out[r]
        prev = out[r - 1] if r > 0 else zeros
        if kind == 1:  # the common case (OpenCV writes it) gets its own, tighter loop
            _unfilter_sub_row(raw, base, bpp, cur)
            continue
        l0 = l1 = l2 = np.int32(0)
        c0 = c1 = c2 = np.int32(0)
        for x in range(w):
            s, o = base + x * bpp, 3 * x
            u0, u1, u2 = np.int32(prev[o]), np.int32(prev[o + 1]), np.int32(prev[o + 2])
            l0 = (np.int32(raw[s]) + _predict(kind, l0, u0, c0)) & 0xFF
            l1 = (np.int32(raw[s + 1]) + _predict(kind, l1, u1, c1)) & 0xFF
            l2 = (np.int32(raw[s + 2]) + _predict(kind, l2, u2, c2)) & 0xFF
            c0, c1, c2 = u0, u1, u2
            cur[o], cur[o + 1], cur[o + 2] = l0, l1, l2
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _unfilter_sub_row(raw: np.ndarray, base: int, bpp: int, cur: np.ndarray) -> None:
    """One row of filter type Sub (each byte + the same channel's byte a pixel left)."""
    l0 = l1 = l2 = np.uint8(0)
    for x in range(cur.shape[0] // 3):
        s, o = base + x * bpp, 3 * x
        l0, l1, l2 = np.uint8(raw[s] + l0), np.uint8(raw[s + 1] + l1), np.uint8(raw[s + 2] + l2)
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
