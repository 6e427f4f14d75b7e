"""Decisions on the wire: every kind survives the round trip through its record (CDR bytes and
the rclpy message), and every bad field is refused at the edge with a message naming it."""

from __future__ import annotations

import math

import pytest

from plans.dialogue import Decision, DecisionKind
from skeleton.errors import InputError
from vr_bridge.decision_codec import (
    MAX_ABS_PX,
    MAX_WIRE_INT,
    RelayStamp,
    decision_and_session,
    decision_and_session_of_payload,
    decision_from_frame,
    decision_from_message,
    decision_payload,
    decision_to_message,
    decision_values,
    decode_record,
    next_seq_message,
)
from vr_bridge.interface_table import DECISION_TOPICS, POINT_FRAME
from vr_bridge.protocol import ProtocolError
from vr_bridge.record_cdr import named_values_payload

K = DecisionKind
STAMP = RelayStamp(session_id=77, relay_id=5)

#: One decision of every kind, each field set that its kind carries.
EVERY_KIND = [
    Decision(K.ACCEPT_REPRESENTATION, seq=1, prompt_id=10),
    Decision(K.REJECT_REPRESENTATION, seq=2, prompt_id=10),
    Decision(K.PROPOSE_ACTION, seq=3, prompt_id=11),
    Decision(K.SEND_ACTION_TO_ROBOT, seq=4, prompt_id=12),
    Decision(K.RESET_ACTION, seq=5, prompt_id=12),
    Decision(K.ADD_ACTION_TO_PLAN, seq=6, prompt_id=13),
    Decision(K.SAVE_PLAN, seq=7, prompt_id=13),
    Decision(K.STOP, seq=8, prompt_id=None),
    Decision(K.STOP, seq=9, prompt_id=14),
    Decision(K.MOVE_NODE, seq=10, prompt_id=15, node_id=4, xy=(12.5, 30.25)),
    Decision(K.SET_LIFT_HEIGHT, seq=11, prompt_id=16, lift_height_m=0.5),
    Decision(K.DEFINE_ACTION, seq=12, prompt_id=17, pick_node=1, place_node=2),
    Decision(
        K.DEFINE_ACTION,
        seq=13,
        prompt_id=17,
        pick_xy=(1.5, 2.5),
        place_xy=(3.5, 4.5),
        lift_height_m=0.12,
    ),
    Decision(
        K.DEFINE_ACTION,
        seq=14,
        prompt_id=17,
        pick_node=3,
        pick_xy=(10.0, 20.0),
        place_node=0,
        lift_height_m=0.3,
    ),
]


def _frame(kind: DecisionKind, **values: float) -> tuple[str, bytes]:
    return DECISION_TOPICS[kind], named_values_payload(values, frame_id=POINT_FRAME)


def _refused(kind: DecisionKind, **values: float) -> str:
    topic, payload = _frame(kind, **values)
    with pytest.raises(InputError) as info:
        decision_from_frame(topic, payload)
    return str(info.value)


def _ids(decision: Decision) -> tuple[int | None, ...]:
    return (decision.seq, decision.prompt_id)


@pytest.mark.parametrize("decision", EVERY_KIND, ids=lambda d: f"{d.kind.value}-{d.seq}")
def test_every_kind_round_trips_through_its_cdr_bytes_with_the_relay_stamp(
    decision: Decision,
) -> None:
    topic = DECISION_TOPICS[decision.kind]
    back, stamp = decision_and_session_of_payload(topic, decision_payload(decision, stamp=STAMP))
    assert back == decision and _ids(back) == _ids(decision)
    assert stamp == STAMP
    plain = decision_from_frame(topic, decision_payload(decision))
    assert plain == decision and _ids(plain) == _ids(decision)


@pytest.mark.parametrize("decision", EVERY_KIND, ids=lambda d: f"{d.kind.value}-{d.seq}")
def test_every_kind_round_trips_through_the_ros_message(decision: Decision) -> None:
    topic, msg = decision_to_message(decision, t_s=12.25, session_id=77)
    assert topic == DECISION_TOPICS[decision.kind]
    assert msg.header.frame_id == POINT_FRAME
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 250_000_000)
    back, stamp = decision_and_session(topic, msg)
    assert back == decision and _ids(back) == _ids(decision)
    assert stamp == RelayStamp(session_id=77, relay_id=None)
    assert decision_from_message(topic, msg) == decision


def test_the_ros_message_is_stamped_now_without_a_time() -> None:
    import time

    before = time.time()
    _, msg = decision_to_message(Decision(K.SAVE_PLAN, seq=1, prompt_id=2))
    stamped = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    assert before - 1.0 <= stamped <= time.time() + 1.0


def test_a_decision_without_a_relay_stamp_has_none_on_either_path() -> None:
    decision = Decision(K.PROPOSE_ACTION, seq=3, prompt_id=4)
    topic = DECISION_TOPICS[decision.kind]
    assert decision_values(decision) == {"seq": 3.0, "prompt_id": 4.0}
    _, stamp = decision_and_session_of_payload(topic, decision_payload(decision))
    assert stamp == RelayStamp(None, None)
    _, msg = decision_to_message(decision, t_s=0.0)
    assert decision_and_session(topic, msg)[1] == RelayStamp(None, None)


def test_the_record_names_exactly_the_fields_the_decision_carries() -> None:
    move = Decision(K.MOVE_NODE, seq=1, prompt_id=2, node_id=3, xy=(4.0, 5.0))
    assert decision_values(move, stamp=STAMP) == {
        "seq": 1.0,
        "prompt_id": 2.0,
        "session_id": 77.0,
        "relay_id": 5.0,
        "node_id": 3,
        "x_px": 4.0,
        "y_px": 5.0,
    }
    by_node = Decision(K.DEFINE_ACTION, seq=1, prompt_id=2, pick_node=3, place_node=4)
    assert decision_values(by_node) == {"seq": 1, "prompt_id": 2, "pick_node": 3, "place_node": 4}
    by_xy = Decision(
        K.DEFINE_ACTION, seq=1, prompt_id=2, pick_xy=(1, 2), place_xy=(3, 4), lift_height_m=0.2
    )
    assert decision_values(by_xy) == {
        "seq": 1,
        "prompt_id": 2,
        "pick_x_px": 1,
        "pick_y_px": 2,
        "place_x_px": 3,
        "place_y_px": 4,
        "lift_height_m": 0.2,
    }
    lift = Decision(K.SET_LIFT_HEIGHT, seq=1, prompt_id=2, lift_height_m=0.25)
    assert decision_values(lift) == {"seq": 1, "prompt_id": 2, "lift_height_m": 0.25}
    stop = Decision(K.STOP, seq=9)
    assert decision_values(stop, stamp=RelayStamp(relay_id=3)) == {"seq": 9, "relay_id": 3}


@pytest.mark.parametrize(
    ("decision", "needs"),
    [
        (Decision(K.MOVE_NODE, seq=1, prompt_id=2, xy=(1.0, 2.0)), "move_node decision 1 needs"),
        (Decision(K.MOVE_NODE, seq=1, prompt_id=2, node_id=0), "move_node decision 1 needs"),
        (Decision(K.SET_LIFT_HEIGHT, seq=4, prompt_id=2), "set_lift_height decision 4 needs"),
        (
            Decision(K.DEFINE_ACTION, seq=5, prompt_id=2, place_node=1),
            "decision 5 gives neither pick_node nor pick_xy",
        ),
        (
            Decision(K.DEFINE_ACTION, seq=6, prompt_id=2, pick_node=1),
            "decision 6 gives neither place_node nor place_xy",
        ),
    ],
)
def test_a_decision_missing_what_its_kind_needs_is_not_sent(decision: Decision, needs: str) -> None:
    with pytest.raises(InputError, match=needs):
        decision_values(decision)


@pytest.mark.parametrize("value", [MAX_WIRE_INT, 0])
def test_integers_up_to_two_to_the_53_minus_one_are_exact(value: int) -> None:
    topic, payload = _frame(K.MOVE_NODE, seq=value, prompt_id=value, node_id=value, x_px=0, y_px=0)
    decision = decision_from_frame(topic, payload)
    assert (decision.seq, decision.prompt_id, decision.node_id) == (value, value, value)


@pytest.mark.parametrize("value", [-1.0, 1.5, float(2**53), 1e300])
@pytest.mark.parametrize("field", ["seq", "prompt_id", "session_id", "relay_id"])
def test_an_id_that_is_no_exact_non_negative_integer_is_refused(field: str, value: float) -> None:
    values = {"seq": 1.0, "prompt_id": 2.0} | {field: value}
    message = _refused(K.ACCEPT_REPRESENTATION, **values)
    assert f"field {field!r} must be an integer in 0..2**53-1, got {value!r}" in message
    assert DECISION_TOPICS[K.ACCEPT_REPRESENTATION] in message


def test_seq_is_required_and_prompt_id_too_except_for_stop() -> None:
    message = _refused(K.ACCEPT_REPRESENTATION, prompt_id=1)
    assert "missing field 'seq' (fields given: ['prompt_id'])" in message
    message = _refused(K.SAVE_PLAN, seq=1)
    assert "missing field 'prompt_id' (fields given: ['seq'])" in message
    topic, payload = _frame(K.STOP, seq=1)
    assert decision_from_frame(topic, payload).prompt_id is None


def test_a_field_the_kind_does_not_carry_is_refused_naming_the_valid_ones() -> None:
    message = _refused(K.PROPOSE_ACTION, seq=1, prompt_id=2, node_id=3, zzz=1)
    assert "unknown fields ['node_id', 'zzz']" in message
    assert "valid: ['seq', 'prompt_id', 'session_id', 'relay_id']" in message
    message = _refused(K.SET_LIFT_HEIGHT, seq=1, prompt_id=2, lift_height_m=0.1, x_px=1)
    assert "valid: ['seq', 'prompt_id', 'session_id', 'relay_id', 'lift_height_m']" in message


@pytest.mark.parametrize("px", [MAX_ABS_PX, -MAX_ABS_PX])
def test_pixels_up_to_the_bound_pass_to_the_waits(px: float) -> None:
    topic, payload = _frame(K.MOVE_NODE, seq=1, prompt_id=2, node_id=0, x_px=px, y_px=-px)
    assert decision_from_frame(topic, payload).xy == (px, -px)


@pytest.mark.parametrize("px", [MAX_ABS_PX * 1.001, -MAX_ABS_PX * 1.001])
@pytest.mark.parametrize("field", ["x_px", "y_px"])
def test_pixels_beyond_the_bound_are_refused(field: str, px: float) -> None:
    values = {"seq": 1.0, "prompt_id": 2.0, "node_id": 0.0, "x_px": 1.0, "y_px": 1.0}
    message = _refused(K.MOVE_NODE, **(values | {field: px}))
    assert f"field {field!r} = {px!r} px is far outside any image" in message


def test_move_node_needs_its_node_and_both_coordinates() -> None:
    assert "missing field 'node_id'" in _refused(K.MOVE_NODE, seq=1, prompt_id=2, x_px=1, y_px=1)
    assert "missing field 'y_px'" in _refused(K.MOVE_NODE, seq=1, prompt_id=2, node_id=0, x_px=1)
    assert "missing field 'x_px'" in _refused(K.MOVE_NODE, seq=1, prompt_id=2, node_id=0, y_px=1)


@pytest.mark.parametrize("lift", [0.0, -0.1, 0.5000001, 2.0])
def test_a_lift_height_outside_the_one_range_is_refused(lift: float) -> None:
    message = _refused(K.SET_LIFT_HEIGHT, seq=1, prompt_id=2, lift_height_m=lift)
    assert f"lift_height_m must be in (0, 0.5] m, got {lift}" in message
    message = _refused(
        K.DEFINE_ACTION, seq=1, prompt_id=2, pick_node=0, place_node=1, **{"lift_height_m": lift}
    )
    assert "lift_height_m must be in" in message


def test_set_lift_height_needs_its_height() -> None:
    assert "missing field 'lift_height_m'" in _refused(K.SET_LIFT_HEIGHT, seq=1, prompt_id=2)


def test_define_action_takes_a_node_or_a_point_for_each_end() -> None:
    message = _refused(K.DEFINE_ACTION, seq=1, prompt_id=2, place_node=1)
    assert "give pick_node or pick_x_px/pick_y_px (fields given: ['place_node'," in message
    message = _refused(K.DEFINE_ACTION, seq=1, prompt_id=2, pick_node=1)
    assert "give place_node or place_x_px/place_y_px" in message
    # half a point is a missing coordinate, not "no point"
    message = _refused(K.DEFINE_ACTION, seq=1, prompt_id=2, pick_x_px=1, place_node=1)
    assert "missing field 'pick_y_px'" in message
    message = _refused(K.DEFINE_ACTION, seq=1, prompt_id=2, pick_node=1, place_y_px=1)
    assert "missing field 'place_x_px'" in message
    message = _refused(K.DEFINE_ACTION, seq=1, prompt_id=2, pick_node=1.5, place_node=1)
    assert "field 'pick_node' must be an integer" in message
    topic, payload = _frame(K.DEFINE_ACTION, seq=1, prompt_id=2, pick_node=1, place_node=2)
    assert decision_from_frame(topic, payload).lift_height_m is None


def test_a_topic_without_decisions_is_refused_on_every_path() -> None:
    decision = Decision(K.SAVE_PLAN, seq=1, prompt_id=2)
    payload = decision_payload(decision)
    _, msg = decision_to_message(decision, t_s=0.0)
    for call in (decision_from_frame, decision_and_session_of_payload, decode_record):
        with pytest.raises(InputError, match="topic '/foldtree/camera' carries no decision"):
            call("/foldtree/camera", payload)
    for call_msg in (decision_from_message, decision_and_session):
        with pytest.raises(InputError, match="carries no operator decision"):
            call_msg("/foldtree/camera", msg)


def test_bytes_that_are_no_record_are_a_protocol_error() -> None:
    topic = DECISION_TOPICS[K.SAVE_PLAN]
    for call in (decision_from_frame, decode_record):
        with pytest.raises(ProtocolError):
            call(topic, b"\x00\x01\x00\x00\x07")
    with pytest.raises(ProtocolError, match=r"^payload of 5 bytes is not a valid JointState CDR"):
        decode_record(topic, b"\x00\x01\x00\x00\x07")


def test_decode_record_gives_the_message_of_a_decision_frame() -> None:
    decision = Decision(K.SET_LIFT_HEIGHT, seq=3, prompt_id=4, lift_height_m=0.25)
    topic = DECISION_TOPICS[decision.kind]
    msg = decode_record(topic, decision_payload(decision))
    assert list(msg.name) == ["seq", "prompt_id", "lift_height_m"]
    assert [float(v) for v in msg.position] == [3.0, 4.0, 0.25]
    assert msg.header.frame_id == POINT_FRAME
    assert decision_from_message(topic, msg) == decision


def test_a_non_finite_field_is_refused() -> None:
    message = _refused(K.SET_LIFT_HEIGHT, seq=1, prompt_id=2, lift_height_m=math.nan)
    assert "not finite" in message


@pytest.mark.parametrize(("given", "sent"), [(7, 7), (0, 0), (-3, 0)])
def test_the_next_seq_message_is_never_negative(given: int, sent: int) -> None:
    assert next_seq_message(given).data == sent
