"""ROS 2 messages as the bridge sees them: type names to rosidl classes, CDR bytes, and the
two record shapes of the interface (``sensor_msgs/JointState`` as named values, ``std_msgs/String``
as JSON).

Why rclpy is imported lazily: the command line and the frame codec must load without ROS 2.
"""

from __future__ import annotations

import importlib
import json
import math
from typing import Any

from skeleton.errors import InputError
from vr_bridge.interface_table import TOPICS_BY_NAME


def message_class(message_name: str, *, kind: str = "msg") -> Any:
    """The rosidl Python class of ``"pkg/Type"`` (``kind="srv"`` for services)."""
    parts = message_name.split("/")
    if len(parts) == 3 and parts[1] == kind:  # also accept "pkg/msg/Type"
        parts = [parts[0], parts[2]]
    if len(parts) != 2 or not all(parts):
        raise InputError(f"type name {message_name!r} is not of the form 'pkg/Type'")
    module = importlib.import_module(f"{parts[0]}.{kind}")
    return getattr(module, parts[1])


def topic_message_class(topic: str) -> Any:
    return message_class(TOPICS_BY_NAME[topic].message_name)


def serialize(msg: Any) -> bytes:
    from rclpy.serialization import serialize_message

    data: bytes = serialize_message(msg)
    return data


def deserialize(payload: bytes, cls: Any) -> Any:
    """CDR bytes to a message; malformed bytes raise :class:`InputError`."""
    from rclpy.serialization import deserialize_message

    try:
        return deserialize_message(payload, cls)
    except Exception as exc:  # rclpy raises RMWError/RuntimeError without a common base
        raise InputError(
            f"payload of {len(payload)} bytes is not a valid {cls.__name__} CDR message: {exc}"
        ) from None


def stamp(msg_header: Any, t_s: float) -> None:
    sec = math.floor(t_s)
    msg_header.stamp.sec = int(sec)
    msg_header.stamp.nanosec = min(int((t_s - sec) * 1e9), 999_999_999)


def named_values_message(values: dict[str, float], *, frame_id: str, t_s: float) -> Any:
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.frame_id = frame_id
    stamp(msg.header, t_s)
    msg.name = list(values)
    msg.position = [float(v) for v in values.values()]
    return msg


def named_values(msg: Any, *, where: str) -> dict[str, float]:
    """The fields of a named-values record (a ``sensor_msgs/JointState`` message)."""
    return checked_named_values(list(msg.name), list(msg.position), where=where)


def checked_named_values(names: list[str], pos: list[float], *, where: str) -> dict[str, float]:
    """``{name: value}``; one value per name, names unique, values finite, or InputError."""
    if len(names) != len(pos):
        raise InputError(f"{where}: {len(names)} names but {len(pos)} positions")
    if len(set(names)) != len(names):
        raise InputError(f"{where}: duplicate field names in {names}")
    out = dict(zip(names, (float(p) for p in pos), strict=True))
    bad = [n for n, v in out.items() if not math.isfinite(v)]
    if bad:
        raise InputError(f"{where}: fields {bad} are not finite")
    return out


def json_string(doc: dict[str, Any]) -> Any:
    """A ``std_msgs/String`` holding ``doc`` as compact JSON."""
    from std_msgs.msg import String

    return String(data=json.dumps(doc, separators=(",", ":")))
