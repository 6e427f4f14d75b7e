"""The hand-written CDR of the decision path against rclpy's: the same values out of the same
bytes, and lying lengths refused before anything is read."""

from __future__ import annotations

import contextlib
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64

from vr_bridge import headset_interface as hi
from vr_bridge.protocol import ProtocolError
from vr_bridge.record_cdr import read_named_values, uint64_payload

names = st.text(
    alphabet=st.characters(min_codepoint=0x20, max_codepoint=0x2FF), min_size=0, max_size=40
)


@settings(max_examples=200, deadline=None)
@given(
    frame_id=names,
    fields=st.lists(st.tuples(names, st.floats(allow_nan=False)), max_size=12),
    velocity=st.lists(st.floats(allow_nan=False), max_size=3),
    sec=st.integers(min_value=-(2**31), max_value=2**31 - 1),
)
def test_a_record_reads_as_rclpy_wrote_it(
    frame_id: str, fields: list[tuple[str, float]], velocity: list[float], sec: int
) -> None:
    msg = JointState(name=[n for n, _ in fields], position=[v for _, v in fields])
    msg.header.frame_id = frame_id
    msg.header.stamp.sec = sec
    msg.velocity = velocity
    got = read_named_values(hi.serialize(msg), where="t")
    assert got == (frame_id, [n for n, _ in fields], [v for _, v in fields])


@settings(max_examples=300, deadline=None)
@given(cut=st.integers(min_value=0, max_value=200), garbage=st.binary(max_size=200))
def test_truncated_or_garbage_records_raise_protocol_error_only(cut: int, garbage: bytes) -> None:
    msg = JointState(name=["seq", "prompt_id"], position=[1.0, 2.0])
    data = hi.serialize(msg)
    for payload in (data[:cut], b"\x00\x01\x00\x00" + garbage, garbage):
        with contextlib.suppress(ProtocolError):  # any other exception fails the test
            read_named_values(payload, where="t")


def test_a_lying_count_is_refused_before_anything_is_allocated() -> None:
    lying = (
        b"\x00\x01\x00\x00" + struct.pack("<IIIs3x", 0, 0, 1, b"\x00") + struct.pack("<I", 2**31)
    )
    with pytest.raises(ProtocolError, match="exceed the limit of 64"):
        read_named_values(lying, where="t")


@pytest.mark.parametrize("value", [0, 1, 2**53, 2**64 - 1])
def test_next_seq_bytes_are_rclpys(value: int) -> None:
    assert uint64_payload(value) == hi.serialize(UInt64(data=value))


@settings(max_examples=100, deadline=None)
@given(fields=st.dictionaries(names, st.floats(allow_nan=False), max_size=10), frame_id=names)
def test_a_record_written_by_hand_is_what_rclpy_reads(
    fields: dict[str, float], frame_id: str
) -> None:
    from vr_bridge.record_cdr import named_values_payload

    msg = hi.deserialize(named_values_payload(fields, frame_id=frame_id), JointState)
    assert (msg.header.frame_id, list(msg.name), list(msg.position)) == (
        frame_id,
        list(fields),
        list(fields.values()),
    )
    assert list(msg.velocity) == [] and list(msg.effort) == []
