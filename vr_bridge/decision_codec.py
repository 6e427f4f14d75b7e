"""Operator decisions on the wire: the message a headset publishes for a :class:`Decision`,
and the validated decision a received frame carries.

Conventions (``docs/headset_interface.md`` §3.1): a plain button is a ``std_msgs/UInt64`` whose
``data`` is the decision's sequence number; a decision with parameters is a named-values record
(``sensor_msgs/JointState``: ``name[i]`` names a field, ``position[i]`` holds its value,
``"seq"`` always present, ``header.frame_id`` ``"image"`` for pixel coordinates, x right, y down).
"""

from __future__ import annotations

import time
from typing import Any

from plans.dialogue import Decision, DecisionKind
from skeleton.errors import InputError
from vr_bridge.cdr import deserialize, named_values, named_values_message, topic_message_class
from vr_bridge.interface_table import (
    BUTTON_TOPICS,
    KIND_BY_TOPIC,
    POINT_FRAME,
    RECORD_TOPICS,
    is_decision_topic,
)


def _int_field(values: dict[str, float], name: str, *, where: str) -> int:
    if name not in values:
        raise InputError(f"{where}: missing field {name!r} (fields given: {sorted(values)})")
    v = values[name]
    if v != int(v) or not 0 <= v < 2**53:
        raise InputError(f"{where}: field {name!r} must be a non-negative integer, got {v!r}")
    return int(v)


def _float_field(values: dict[str, float], name: str, *, where: str) -> float:
    if name not in values:
        raise InputError(f"{where}: missing field {name!r} (fields given: {sorted(values)})")
    return values[name]


def _opt_xy(values: dict[str, float], prefix: str, *, where: str) -> tuple[float, float] | None:
    kx, ky = f"{prefix}_x_px", f"{prefix}_y_px"
    if kx not in values and ky not in values:
        return None
    return (_float_field(values, kx, where=where), _float_field(values, ky, where=where))


# -- decisions ---------------------------------------------------------------------------------
def decision_to_message(decision: Decision, *, t_s: float | None = None) -> tuple[str, Any]:
    """The (topic, message) a headset publishes for ``decision``."""
    from std_msgs.msg import UInt64

    now = time.time() if t_s is None else t_s
    kind = decision.kind
    if kind in BUTTON_TOPICS:
        return BUTTON_TOPICS[kind], UInt64(data=decision.seq)
    values: dict[str, float] = {"seq": float(decision.seq)}
    if kind is DecisionKind.MOVE_NODE:
        if decision.node_id is None or decision.xy is None:
            raise InputError(f"move_node decision {decision.seq} needs node_id and xy")
        values |= {"node_id": decision.node_id, "x_px": decision.xy[0], "y_px": decision.xy[1]}
    elif kind is DecisionKind.DEFINE_ACTION:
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
    elif kind is DecisionKind.SET_LIFT_HEIGHT:
        if decision.lift_height_m is None:
            raise InputError(f"set_lift_height decision {decision.seq} needs lift_height_m")
        values["lift_height_m"] = decision.lift_height_m
    return RECORD_TOPICS[kind], named_values_message(values, frame_id=POINT_FRAME, t_s=now)


def decision_from_frame(topic: str, payload: bytes) -> Decision:
    """The decision a headset frame carries: checks the topic, decodes the CDR payload and
    validates its fields. A payload that does not decode is a :class:`ProtocolError` (the
    connection is malformed); a topic without decisions or a bad field is an
    :class:`InputError` (answered with ``__error``, the connection stays)."""
    from vr_bridge.protocol import ProtocolError

    if not is_decision_topic(topic):
        raise InputError(f"topic {topic!r} carries no decision")
    try:
        msg = deserialize(payload, topic_message_class(topic))
    except InputError as exc:
        raise ProtocolError(str(exc)) from None
    return decision_from_message(topic, msg)


def decision_from_message(topic: str, msg: Any) -> Decision:
    """Inverse of :func:`decision_to_message`; bad fields raise :class:`InputError`."""
    kind = KIND_BY_TOPIC.get(topic)
    if kind is None:
        raise InputError(f"topic {topic!r} carries no operator decision")
    if kind in BUTTON_TOPICS:
        seq = int(msg.data)
        if seq >= 2**63:
            raise InputError(f"{topic}: seq {seq} does not fit a signed 64-bit integer")
        return Decision(kind=kind, seq=seq)
    values = named_values(msg, where=topic)
    seq = _int_field(values, "seq", where=topic)
    if kind is DecisionKind.MOVE_NODE:
        return Decision(
            kind=kind,
            seq=seq,
            node_id=_int_field(values, "node_id", where=topic),
            xy=(
                _float_field(values, "x_px", where=topic),
                _float_field(values, "y_px", where=topic),
            ),
        )
    if kind is DecisionKind.DEFINE_ACTION:
        lift = values.get("lift_height_m")
        if lift is not None and lift <= 0.0:
            raise InputError(f"{topic}: lift_height_m must be > 0, got {lift}")
        ends: dict[str, tuple[int | None, tuple[float, float] | None]] = {}
        for name in ("pick", "place"):
            node = (
                _int_field(values, f"{name}_node", where=topic)
                if f"{name}_node" in values
                else None
            )
            xy = _opt_xy(values, name, where=topic)
            if node is None and xy is None:
                raise InputError(
                    f"{topic}: give {name}_node or {name}_x_px/{name}_y_px "
                    f"(fields given: {sorted(values)})"
                )
            ends[name] = (node, xy)
        return Decision(
            kind=kind,
            seq=seq,
            pick_node=ends["pick"][0],
            place_node=ends["place"][0],
            pick_xy=ends["pick"][1],
            place_xy=ends["place"][1],
            lift_height_m=lift,
        )
    lift = _float_field(values, "lift_height_m", where=topic)
    if lift <= 0.0:
        raise InputError(f"{topic}: lift_height_m must be > 0, got {lift}")
    return Decision(kind=kind, seq=seq, lift_height_m=lift)


def next_seq_message(next_seq: int) -> Any:
    from std_msgs.msg import UInt64

    return UInt64(data=max(0, next_seq))
