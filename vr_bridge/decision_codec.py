"""Operator decisions on the wire: the message a headset publishes for a :class:`Decision`,
and the validated decision a received frame carries.

Every decision is a named-values record (``sensor_msgs/JointState``: ``name[i]`` names a field,
``position[i]`` holds its value; ``header.frame_id`` ``"image"`` for pixel coordinates, x right,
y down). ``seq`` is always present, ``prompt_id`` names the prompt the decision answers (STOP
may omit it), ``session_id`` and ``relay_id`` are added by the relay on the ROS 2 side.
Integers travel as exact doubles, so they must stay below 2**53. Every field is checked here,
at the edge: a value out of range is refused with a message naming it before anything
downstream sees it.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Final, NamedTuple

from baxter.backend import LIFT_HEIGHT_RANGE_TEXT, lift_height_in_range
from plans.dialogue import Decision, DecisionKind
from skeleton.errors import InputError
from vr_bridge.cdr import (
    checked_named_values,
    deserialize,
    named_values,
    named_values_message,
    topic_message_class,
)
from vr_bridge.interface_table import (
    DECISION_TOPICS,
    KIND_BY_TOPIC,
    POINT_FRAME,
    RECORD_TOPICS,
    is_decision_topic,
)

#: Integers (seq, ids) must be exact doubles.
MAX_WIRE_INT: Final = 2**53 - 1
#: Pixel coordinates beyond this are refused outright (the waits check against the image).
MAX_ABS_PX: Final = 1e6

_COMMON: Final = ("seq", "prompt_id", "session_id", "relay_id")


class RelayStamp(NamedTuple):
    """What the relay adds to a decision it forwards: the tree's run it is for, and which
    relay numbered it (its ``seq`` counts in that relay's sequence)."""

    session_id: int | None = None
    relay_id: int | None = None


_FIELDS: Final[dict[DecisionKind, tuple[str, ...]]] = {
    DecisionKind.MOVE_NODE: ("node_id", "x_px", "y_px"),
    DecisionKind.DEFINE_ACTION: (
        "pick_node",
        "pick_x_px",
        "pick_y_px",
        "place_node",
        "place_x_px",
        "place_y_px",
        "lift_height_m",
    ),
    DecisionKind.SET_LIFT_HEIGHT: ("lift_height_m",),
}


_ALLOWED: Final = {k: frozenset(_COMMON + _FIELDS.get(k, ())) for k in DecisionKind}


def _int_field(values: dict[str, float], name: str, *, where: str) -> int:
    if name not in values:
        raise InputError(f"{where}: missing field {name!r} (fields given: {sorted(values)})")
    v = values[name]
    if v != int(v) or not 0 <= v <= MAX_WIRE_INT:
        raise InputError(f"{where}: field {name!r} must be an integer in 0..2**53-1, got {v!r}")
    return int(v)


def _px_field(values: dict[str, float], name: str, *, where: str) -> float:
    if name not in values:
        raise InputError(f"{where}: missing field {name!r} (fields given: {sorted(values)})")
    v = values[name]
    if abs(v) > MAX_ABS_PX:
        raise InputError(f"{where}: field {name!r} = {v!r} px is far outside any image")
    return v


def _lift(values: dict[str, float], *, where: str, required: bool) -> float | None:
    if "lift_height_m" not in values:
        if required:
            raise InputError(f"{where}: missing field 'lift_height_m'")
        return None
    lift = values["lift_height_m"]
    if not lift_height_in_range(lift):
        raise InputError(f"{where}: lift_height_m must be in {LIFT_HEIGHT_RANGE_TEXT}, got {lift}")
    return lift


def _opt_xy(values: dict[str, float], prefix: str, *, where: str) -> tuple[float, float] | None:
    kx, ky = f"{prefix}_x_px", f"{prefix}_y_px"
    if kx not in values and ky not in values:
        return None
    return (_px_field(values, kx, where=where), _px_field(values, ky, where=where))


def _define_values(decision: Decision) -> dict[str, float]:
    values: dict[str, float] = {}
    for name, node, xy in (
        ("pick", decision.pick_node, decision.pick_xy),
        ("place", decision.place_node, decision.place_xy),
    ):
        if node is None and xy is None:
            raise InputError(
                f"define_action decision {decision.seq} gives neither {name}_node nor {name}_xy"
            )
        if node is not None:
            values[f"{name}_node"] = node
        if xy is not None:
            values |= {f"{name}_x_px": xy[0], f"{name}_y_px": xy[1]}
    if decision.lift_height_m is not None:
        values["lift_height_m"] = decision.lift_height_m
    return values


def decision_values(decision: Decision, *, stamp: RelayStamp | None = None) -> dict[str, float]:
    """The named values of ``decision``'s record (what :func:`decision_to_message` sends)."""
    values: dict[str, float] = {"seq": float(decision.seq)}
    if decision.prompt_id is not None:
        values["prompt_id"] = float(decision.prompt_id)
    if stamp is not None and stamp.session_id is not None:
        values["session_id"] = float(stamp.session_id)
    if stamp is not None and stamp.relay_id is not None:
        values["relay_id"] = float(stamp.relay_id)
    kind = decision.kind
    if kind is DecisionKind.MOVE_NODE:
        if decision.node_id is None or decision.xy is None:
            raise InputError(f"move_node decision {decision.seq} needs node_id and xy")
        values |= {"node_id": decision.node_id, "x_px": decision.xy[0], "y_px": decision.xy[1]}
    elif kind is DecisionKind.DEFINE_ACTION:
        values |= _define_values(decision)
    elif kind is DecisionKind.SET_LIFT_HEIGHT:
        if decision.lift_height_m is None:
            raise InputError(f"set_lift_height decision {decision.seq} needs lift_height_m")
        values["lift_height_m"] = decision.lift_height_m
    return values


def decision_to_message(
    decision: Decision, *, t_s: float | None = None, session_id: int | None = None
) -> tuple[str, Any]:
    """The (topic, message) a headset publishes for ``decision`` (the relay adds
    ``session_id``)."""
    now = time.time() if t_s is None else t_s
    topic = DECISION_TOPICS[decision.kind]
    values = decision_values(decision, stamp=RelayStamp(session_id))
    return topic, named_values_message(values, frame_id=POINT_FRAME, t_s=now)


def decision_from_frame(topic: str, payload: bytes) -> Decision:
    """The decision a headset frame carries: checks the topic, decodes the CDR payload and
    validates its fields. A payload that does not decode is a :class:`ProtocolError` (the
    connection is malformed); a topic without decisions or a bad field is an
    :class:`InputError` (answered with ``__error``, the connection stays)."""
    return decision_and_session_of_payload(topic, payload)[0]


def decision_and_session_of_payload(topic: str, payload: bytes) -> tuple[Decision, RelayStamp]:
    """:func:`decision_and_session` straight from CDR bytes (the fast path of every decision);
    bytes that are no record raise :class:`ProtocolError`."""
    from vr_bridge.record_cdr import read_named_values

    if not is_decision_topic(topic):
        raise InputError(f"topic {topic!r} carries no decision")
    _, names, positions = read_named_values(payload, where=topic)
    return _decision_from_values(topic, checked_named_values(names, positions, where=topic))


def decision_payload(decision: Decision, *, stamp: RelayStamp | None = None) -> bytes:
    """The CDR bytes of ``decision``'s record (header stamp 0), without rclpy."""
    from vr_bridge.record_cdr import named_values_payload

    return named_values_payload(decision_values(decision, stamp=stamp), frame_id=POINT_FRAME)


def decode_record(topic: str, payload: bytes) -> Any:
    """The message of a decision frame; undecodable bytes are a :class:`ProtocolError`."""
    from vr_bridge.protocol import ProtocolError

    if not is_decision_topic(topic):
        raise InputError(f"topic {topic!r} carries no decision")
    try:
        return deserialize(payload, topic_message_class(topic))
    except InputError as exc:
        raise ProtocolError(str(exc)) from None


def decision_from_message(topic: str, msg: Any) -> Decision:
    """Inverse of :func:`decision_to_message`; bad fields raise :class:`InputError`."""
    return decision_and_session(topic, msg)[0]


def decision_and_session(topic: str, msg: Any) -> tuple[Decision, RelayStamp]:
    """The decision of a record and what the relay stamped on it (if anything)."""
    if topic not in KIND_BY_TOPIC:
        raise InputError(f"topic {topic!r} carries no operator decision")
    return _decision_from_values(topic, named_values(msg, where=topic))


def _decision_from_values(topic: str, values: dict[str, float]) -> tuple[Decision, RelayStamp]:
    kind = KIND_BY_TOPIC[topic]
    allowed = _ALLOWED[kind]
    if not allowed.issuperset(values):
        unknown = sorted(set(values) - allowed)
        valid = list(_COMMON + _FIELDS.get(kind, ()))
        raise InputError(f"{topic}: unknown fields {unknown}; valid: {valid}")
    seq = _int_field(values, "seq", where=topic)
    if "prompt_id" in values or kind is not DecisionKind.STOP:
        prompt_id: int | None = _int_field(values, "prompt_id", where=topic)
    else:
        prompt_id = None
    stamp = RelayStamp(
        *(_int_field(values, k, where=topic) if k in values else None for k in RelayStamp._fields)
    )
    decision = Decision(kind=kind, seq=seq, prompt_id=prompt_id)
    return _with_fields(decision, values, where=topic), stamp


def _with_fields(decision: Decision, values: dict[str, float], *, where: str) -> Decision:
    kind = decision.kind
    if kind is DecisionKind.MOVE_NODE:
        xy = (_px_field(values, "x_px", where=where), _px_field(values, "y_px", where=where))
        return replace(decision, node_id=_int_field(values, "node_id", where=where), xy=xy)
    if kind is DecisionKind.SET_LIFT_HEIGHT:
        return replace(decision, lift_height_m=_lift(values, where=where, required=True))
    if kind is not DecisionKind.DEFINE_ACTION:
        return decision
    ends: dict[str, tuple[int | None, tuple[float, float] | None]] = {}
    for name in ("pick", "place"):
        key = f"{name}_node"
        node = _int_field(values, key, where=where) if key in values else None
        end_xy = _opt_xy(values, name, where=where)
        if node is None and end_xy is None:
            raise InputError(
                f"{where}: give {name}_node or {name}_x_px/{name}_y_px "
                f"(fields given: {sorted(values)})"
            )
        ends[name] = (node, end_xy)
    return replace(
        decision,
        pick_node=ends["pick"][0],
        place_node=ends["place"][0],
        pick_xy=ends["pick"][1],
        place_xy=ends["place"][1],
        lift_height_m=_lift(values, where=where, required=False),
    )


def next_seq_message(next_seq: int) -> Any:
    from std_msgs.msg import UInt64

    return UInt64(data=max(0, next_seq))


__all__ = [
    "MAX_ABS_PX",
    "MAX_WIRE_INT",
    "RECORD_TOPICS",
    "RelayStamp",
    "decision_and_session",
    "decision_and_session_of_payload",
    "decision_from_frame",
    "decision_from_message",
    "decision_payload",
    "decision_to_message",
    "decision_values",
    "decode_record",
    "next_seq_message",
]
