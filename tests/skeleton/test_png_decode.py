"""The fast PNG decoder gives OpenCV's pixels on every file it takes, and declines the rest."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skeleton.errors import InputError
from skeleton.pipeline import load_image
from skeleton.png_decode import PNG_SIGNATURE, decode_png_rgb

FILTERS = {
    "none": cv2.IMWRITE_PNG_FILTER_NONE,
    "sub": cv2.IMWRITE_PNG_FILTER_SUB,
    "up": cv2.IMWRITE_PNG_FILTER_UP,
    "average": cv2.IMWRITE_PNG_FILTER_AVG,
    "paeth": cv2.IMWRITE_PNG_FILTER_PAETH,
    "adaptive": cv2.IMWRITE_PNG_ALL_FILTERS,
}


def _image(rng: np.random.Generator, h: int, w: int, channels: int) -> np.ndarray:
    """Noise blurred a little, so that the encoder's filters see both flat runs and edges."""
    noise = rng.integers(0, 256, (h, w, channels), dtype=np.uint8)
    return np.asarray(cv2.GaussianBlur(noise, (0, 0), 0.8)).reshape(h, w, channels)


def _png(img_bgr: np.ndarray, png_filter: int) -> bytes:
    ok, enc = cv2.imencode(".png", img_bgr, [cv2.IMWRITE_PNG_FILTER, png_filter])
    assert ok
    return enc.tobytes()


def _opencv_rgb(data: bytes) -> np.ndarray:
    """The reference: OpenCV's decoder, as ``load_image`` used it alone."""
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    return np.asarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))


def _filter_types(data: bytes) -> set[int]:
    """The filter bytes of a PNG's rows (IDAT chunks inflated with zlib)."""
    w, h, depth, colour = struct.unpack(">IIBB", data[16:26])
    pos, stream = 8, b""
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        if data[pos + 4 : pos + 8] == b"IDAT":
            stream += data[pos + 8 : pos + 8 + n]
        pos += 12 + n
    raw = zlib.decompress(stream)
    stride = w * {2: 3, 6: 4}[colour] * depth // 8
    return {raw[r * (stride + 1)] for r in range(h)}


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def _with_chunk_after_header(data: bytes, kind: bytes, body: bytes) -> bytes:
    """The PNG with one more chunk right after its IHDR (8 + 25 bytes)."""
    return data[:33] + _chunk(kind, body) + data[33:]


@pytest.mark.parametrize("name", list(FILTERS))
@pytest.mark.parametrize("channels", [3, 4])
def test_every_filter_type_decodes_to_opencvs_pixels(name: str, channels: int) -> None:
    rng = np.random.default_rng(len(name) + channels)
    data = _png(_image(rng, 37, 53, channels), FILTERS[name])
    if name != "adaptive":
        assert _filter_types(data) == {list(FILTERS).index(name)}
    else:
        assert len(_filter_types(data)) >= 2  # rows of several types in one image
    got = decode_png_rgb(data)
    assert got is not None, "the fast path declined a plain PNG"
    assert got.shape == (37, 53, 3) and got.dtype == np.uint8
    assert np.array_equal(got, _opencv_rgb(data))  # alpha dropped, no compositing


@settings(max_examples=25, deadline=None)
@given(
    h=st.integers(1, 40),
    w=st.integers(1, 40),
    channels=st.sampled_from([3, 4]),
    name=st.sampled_from(list(FILTERS)),
    seed=st.integers(0, 2**16),
)
def test_any_size_and_filter_decodes_to_opencvs_pixels(
    h: int, w: int, channels: int, name: str, seed: int
) -> None:
    data = _png(_image(np.random.default_rng(seed), h, w, channels), FILTERS[name])
    got = decode_png_rgb(data)
    assert got is not None and np.array_equal(got, _opencv_rgb(data))


def test_text_and_size_chunks_are_read_past() -> None:
    data = _png(_image(np.random.default_rng(3), 20, 30, 3), FILTERS["paeth"])
    tagged = _with_chunk_after_header(data, b"tEXt", b"Comment\x00a garment")
    tagged = _with_chunk_after_header(tagged, b"pHYs", struct.pack(">IIB", 2835, 2835, 1))
    got = decode_png_rgb(tagged)
    assert got is not None and np.array_equal(got, _opencv_rgb(data))


def _declined() -> dict[str, bytes]:
    rng = np.random.default_rng(4)
    rgb = _png(_image(rng, 20, 30, 3), FILTERS["sub"])
    ok, jpeg = cv2.imencode(".jpg", _image(rng, 20, 30, 3))
    assert ok
    grey = _png(_image(rng, 20, 30, 1)[:, :, 0], FILTERS["sub"])
    deep = _png((_image(rng, 20, 30, 3).astype(np.uint16) * 257), FILTERS["sub"])
    bad_crc = bytearray(rgb)
    bad_crc[29] ^= 0xFF  # the IHDR's CRC
    return {
        "jpeg": jpeg.tobytes(),
        "grey": grey,
        "16 bit": deep,
        "gamma chunk": _with_chunk_after_header(rgb, b"gAMA", struct.pack(">I", 45455)),
        "bad crc": bytes(bad_crc),
        "truncated": rgb[: len(rgb) // 2],
        "signature only": PNG_SIGNATURE,
        "empty": b"",
    }


@pytest.mark.parametrize("case", list(_declined()))
def test_other_files_are_left_to_opencv(case: str, tmp_path: Path) -> None:
    data = _declined()[case]
    assert decode_png_rgb(data) is None
    path = tmp_path / "image.png"
    path.write_bytes(data)
    decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR) if data else None
    if decoded is None:  # OpenCV refuses it: so does load_image, naming the file
        with pytest.raises(InputError, match="not an image"):
            load_image(path)
    else:  # OpenCV decodes it (a JPEG, grey, 16 bit, gamma): load_image gives its pixels
        assert np.array_equal(load_image(path), _opencv_rgb(data))


def test_a_damaged_stream_is_left_to_opencv(tmp_path: Path) -> None:
    data = bytearray(_png(_image(np.random.default_rng(5), 64, 64, 3), FILTERS["sub"]))
    # Corrupt the compressed data and fix up its chunk's CRC: only the stream is wrong.
    (n,) = struct.unpack(">I", data[33:37])
    assert data[37:41] == b"IDAT"
    data[41 + n // 2] ^= 0x55
    data[41 + n : 45 + n] = struct.pack(">I", zlib.crc32(bytes(data[37 : 41 + n])))
    assert decode_png_rgb(bytes(data)) is None


def test_an_image_beyond_the_size_limit_is_left_to_opencv() -> None:
    # a header claiming 2^15 x 2^15 RGB pixels (3 GiB of rows): not decoded here
    header = struct.pack(">IIBBBBB", 1 << 15, 1 << 15, 8, 2, 0, 0, 0)
    stream = zlib.compress(b"\x00" * 64)
    data = PNG_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", stream) + _chunk(b"IEND", b"")
    assert decode_png_rgb(data) is None


def _split_idat(data: bytes, sizes: list[int]) -> bytes:
    """The PNG with its (single) IDAT chunk's data re-split into chunks of ``sizes`` bytes
    (the rest in a last chunk), each with its own CRC."""
    (n,) = struct.unpack(">I", data[33:37])
    assert data[37:41] == b"IDAT"
    stream, rest = data[41 : 41 + n], data[45 + n :]
    chunks, pos = [], 0
    for size in sizes:
        chunks.append(_chunk(b"IDAT", stream[pos : pos + size]))
        pos += size
    chunks.append(_chunk(b"IDAT", stream[pos:]))
    return data[:33] + b"".join(chunks) + rest


def test_data_split_over_many_chunks_decodes_to_opencvs_pixels() -> None:
    # libpng writes 8 KiB chunks: a 640x480 photo has ~60; here some are empty or a byte long
    data = _png(_image(np.random.default_rng(6), 48, 64, 3), FILTERS["sub"])
    split = _split_idat(data, [1, 0, 100, 7, 0, 1000])
    assert split.count(b"IDAT") == 7
    got = decode_png_rgb(split)
    assert got is not None and np.array_equal(got, _opencv_rgb(data))
    assert np.array_equal(got, _opencv_rgb(split))


def test_a_bad_crc_of_any_data_chunk_is_left_to_opencv() -> None:
    data = _png(_image(np.random.default_rng(7), 48, 64, 3), FILTERS["sub"])
    split = bytearray(_split_idat(data, [50]))
    second = 33 + 12 + 50  # the second IDAT chunk starts after the first (50 bytes of data)
    assert split[second + 4 : second + 8] == b"IDAT"
    (n,) = struct.unpack(">I", split[second : second + 4])
    split[second + 8 + n] ^= 0x01  # its CRC's first byte
    assert decode_png_rgb(bytes(split)) is None
