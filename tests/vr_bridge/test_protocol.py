"""Byte-level conformance of the ROS-TCP-Connector 0.7 frame codec."""

from __future__ import annotations

import contextlib
import itertools
import json
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vr_bridge import protocol as p


def unity_frame(destination: bytes, payload: bytes) -> bytes:
    """Hand-built frame, independent of encode_frame."""
    return (
        struct.pack("<I", len(destination))
        + destination
        + struct.pack("<I", len(payload))
        + payload
    )


def test_keepalive_is_eight_zero_bytes_and_decodes_as_keepalive() -> None:
    assert bytes(8) == p.KEEPALIVE
    (frame,) = p.FrameDecoder().feed(p.KEEPALIVE)
    assert frame.is_keepalive and frame.destination == "" and frame.payload == b""


def test_unity_null_terminated_syscommand_decodes_to_clean_destination_and_json() -> None:
    body = b'{"topic":"/foldtree/operator/stop","message_name":"std_msgs/UInt64"}\x00'
    raw = unity_frame(b"__publish\x00", body)
    assert raw[:4] == b"\x0a\x00\x00\x00"  # 9 chars + NUL counted in the length
    (frame,) = p.FrameDecoder().feed(raw)
    assert frame.destination == "__publish" and frame.is_syscommand
    assert p.parse_syscommand_params(frame) == {
        "topic": "/foldtree/operator/stop",
        "message_name": "std_msgs/UInt64",
    }


def test_encode_unity_style_counts_the_terminators() -> None:
    raw = p.encode_syscommand("__subscribe", {"topic": "/a"}, null_terminate=True)
    assert raw == unity_frame(b"__subscribe\x00", b'{"topic":"/a"}\x00')


def test_server_frames_carry_no_terminator() -> None:
    raw = p.encode_syscommand(p.ERROR, {"text": "no"})
    assert raw == unity_frame(b"__error", b'{"text":"no"}')
    topic = p.encode_frame("/foldtree/prompt", b"\x00\x01\x00\x00abc")
    assert topic == unity_frame(b"/foldtree/prompt", b"\x00\x01\x00\x00abc")


def test_handshake_announces_version_0_7_and_ros2_metadata_as_a_json_string() -> None:
    (frame,) = p.FrameDecoder().feed(p.encode_handshake("foldtree-headset/2"))
    assert frame.destination == "__handshake"
    doc = json.loads(frame.payload)
    assert doc["version"] == "v0.7.0"
    assert json.loads(doc["metadata"]) == {"protocol": "ROS2", "interface": "foldtree-headset/2"}
    (plain,) = p.FrameDecoder().feed(p.encode_handshake())
    assert json.loads(json.loads(plain.payload)["metadata"]) == {"protocol": "ROS2"}


def test_the_bridge_announces_the_interface_version() -> None:
    from vr_bridge import headset_interface as hi
    from vr_bridge.headset_sim import HeadsetClient
    from vr_bridge.server import BridgeServer, ServerConfig

    with BridgeServer(ServerConfig(port=0)) as srv:
        c = HeadsetClient("127.0.0.1", srv.port)
        c.connect()
        assert c.handshake is not None
        assert (
            json.loads(c.handshake["metadata"])["interface"]
            == hi.INTERFACE_VERSION
            == ("foldtree-headset/2")
        )
        c.close()


def test_cdr_payload_trailing_nul_is_kept() -> None:
    payload = b"\x00\x01\x00\x00\x05\x00\x00\x00"
    (frame,) = p.FrameDecoder().feed(unity_frame(b"/foldtree/operator/stop\x00", payload))
    assert frame.destination == "/foldtree/operator/stop" and frame.payload == payload


def test_decoder_reassembles_frames_split_at_every_byte() -> None:
    stream = (
        p.KEEPALIVE
        + p.encode_syscommand("__topic_list", {}, null_terminate=True)
        + p.encode_frame("/x", b"\x00\x01\x00\x00\x07", null_terminate=True)
    )
    dec = p.FrameDecoder()
    frames = [f for b in stream for f in dec.feed(bytes([b]))]
    assert [f.destination for f in frames] == ["", "__topic_list", "/x"]
    assert dec.buffered_bytes == 0


def test_empty_topic_list_payload_means_no_parameters() -> None:
    assert p.parse_syscommand_params(p.Frame("__topic_list", b"")) == {}
    assert p.parse_syscommand_params(p.Frame("__topic_list", b"\x00")) == {}


def test_oversize_payload_is_rejected_as_soon_as_its_length_arrives() -> None:
    dec = p.FrameDecoder(max_frame_bytes=1024)
    header = struct.pack("<I", 2) + b"/a" + struct.pack("<I", 10_000_000)
    with pytest.raises(p.FrameTooLargeError, match="exceed the limit of 1024 bytes"):
        dec.feed(header)


def test_oversize_destination_is_rejected() -> None:
    with pytest.raises(p.FrameTooLargeError, match="destination length 4000000000"):
        p.FrameDecoder().feed(struct.pack("<I", 4_000_000_000))


def test_decoder_stays_poisoned_after_an_error() -> None:
    dec = p.FrameDecoder()
    with pytest.raises(p.ProtocolError):
        dec.feed(unity_frame(b"/a\x00b", b""))
    with pytest.raises(p.ProtocolError, match="NUL"):
        dec.feed(p.KEEPALIVE)


@pytest.mark.parametrize(
    ("destination", "payload", "message"),
    [
        (b"/a\x00b", b"", "NUL byte before its end"),
        (b"\xff\xfe", b"", "not UTF-8"),
        (b"/a b", b"", "whitespace"),
        (b"/a\n", b"", "whitespace"),
        (b"", b"x", "empty destination"),
    ],
)
def test_malformed_destinations_raise_precise_errors(
    destination: bytes, payload: bytes, message: str
) -> None:
    with pytest.raises(p.ProtocolError, match=message):
        p.FrameDecoder().feed(unity_frame(destination, payload))


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        (b"{not json", "not JSON"),
        (b"[1, 2]", "must be an object"),
        (b"\xff{}", "not UTF-8"),
    ],
)
def test_malformed_syscommand_json_raises_naming_the_command(payload: bytes, message: str) -> None:
    with pytest.raises(p.ProtocolError, match=rf"__publish.*{message}"):
        p.parse_syscommand_params(p.Frame("__publish", payload))


destinations = st.text(
    alphabet=st.characters(min_codepoint=0x21, max_codepoint=0x7E), min_size=1, max_size=60
)


@settings(max_examples=150, deadline=None)
@given(
    frames=st.lists(
        st.tuples(destinations, st.binary(max_size=300), st.booleans()), min_size=1, max_size=8
    ),
    cuts=st.lists(st.integers(min_value=0, max_value=4000), max_size=10),
)
def test_any_frame_sequence_survives_any_chunking(
    frames: list[tuple[str, bytes, bool]], cuts: list[int]
) -> None:
    stream = b"".join(p.encode_frame(d, pl, null_terminate=nt) for d, pl, nt in frames)
    bounds = sorted({0, len(stream), *(c for c in cuts if c < len(stream))})
    dec = p.FrameDecoder()
    got = [f for a, b in itertools.pairwise(bounds) for f in dec.feed(stream[a:b])]
    assert [(f.destination, f.payload) for f in got] == [(d, pl) for d, pl, _ in frames]


@settings(max_examples=300, deadline=None)
@given(garbage=st.binary(max_size=600))
def test_garbage_either_decodes_or_raises_protocol_error(garbage: bytes) -> None:
    dec = p.FrameDecoder(max_frame_bytes=512)
    try:
        frames = dec.feed(garbage)
    except p.ProtocolError:
        return
    for f in frames:
        assert len(f.destination.encode()) <= p.DEFAULT_MAX_DESTINATION_BYTES
        if f.is_syscommand:
            with contextlib.suppress(p.ProtocolError):
                p.parse_syscommand_params(f)
