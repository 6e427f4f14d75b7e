"""What each connection registered: the topics it publishes or subscribes to and the services it
calls or implements, checked against the headset interface.

Why a check at registration: only the table of :mod:`vr_bridge.interface_table` exists on this
bridge, with its exact types; anything else is refused with a reason that lists the valid names,
so a mistyped topic is found at once instead of messages silently going nowhere.
"""

from __future__ import annotations

from typing import Any

from vr_bridge import interface_table as table
from vr_bridge import protocol as p
from vr_bridge.connection import Connection


def normalise_type(name: str, kind: str) -> str:
    """``"pkg/msg/Type"`` -> ``"pkg/Type"`` (both spellings reach us)."""
    parts = name.split("/")
    if len(parts) == 3 and parts[1] == kind:
        return f"{parts[0]}/{parts[2]}"
    return name


def str_param(params: dict[str, Any], name: str, command: str) -> str:
    """A string parameter of a system command; anything else is a protocol error."""
    value = params.get(name)
    if not isinstance(value, str):
        raise p.ProtocolError(f"{command}: parameter {name!r} must be a string, got {value!r}")
    return value


def _check(
    command: str, name: str, type_name: str, spec: Any, want: Any, valid: list[str], what: str
) -> str | None:
    if spec is None or spec.direction is not want:
        return f"{command}: {what} {name!r} is not in the headset interface; valid: {valid}"
    expected = spec.message_name if what == "topic" else spec.srv_name
    if expected != type_name:
        return f"{command}: {what} {name!r} has type {expected!r}, not {type_name!r}"
    return None


def register_topic(conn: Connection, command: str, params: dict[str, Any]) -> str | None:
    """Apply ``__publish`` / ``__subscribe``; returns the refusal text, or ``None`` when done."""
    topic = str_param(params, "topic", command)
    msg_name = normalise_type(str_param(params, "message_name", command), "msg")
    publish = command == p.PUBLISH
    want = table.Direction.HEADSET_TO_BRIDGE if publish else table.Direction.BRIDGE_TO_HEADSET
    valid = sorted(t.name for t in table.TOPICS if t.direction is want)
    spec = table.TOPICS_BY_NAME.get(topic)
    refusal = _check(command, topic, msg_name, spec, want, valid, "topic")
    if refusal is None and publish:
        conn.publishes[topic] = msg_name
    elif refusal is None:
        conn.subscriptions.add(topic)
    return refusal


def register_service(conn: Connection, command: str, params: dict[str, Any]) -> str | None:
    """Apply ``__ros_service`` / ``__unity_service``; returns the refusal text or ``None``."""
    name = str_param(params, "topic", command)
    srv_name = normalise_type(str_param(params, "message_name", command), "srv")
    calls = command == p.ROS_SERVICE
    want = table.ServiceDirection.HEADSET_CALLS if calls else table.ServiceDirection.BRIDGE_CALLS
    valid = sorted(s.name for s in table.SERVICES if s.direction is want)
    spec = table.SERVICES_BY_NAME.get(name)
    refusal = _check(command, name, srv_name, spec, want, valid, "service")
    if refusal is None:
        (conn.ros_services if calls else conn.unity_services).add(name)
    return refusal


REMOVALS = frozenset(
    (p.REMOVE_PUBLISHER, p.REMOVE_SUBSCRIBER, p.REMOVE_ROS_SERVICE, p.REMOVE_UNITY_SERVICE)
)


def remove_registration(conn: Connection, command: str, topic: str) -> bool:
    """Apply one of :data:`REMOVALS`; ``False`` when ``topic`` was not registered."""
    if command == p.REMOVE_PUBLISHER:
        return conn.publishes.pop(topic, None) is not None
    names = {
        p.REMOVE_SUBSCRIBER: conn.subscriptions,
        p.REMOVE_ROS_SERVICE: conn.ros_services,
        p.REMOVE_UNITY_SERVICE: conn.unity_services,
    }[command]
    if topic not in names:
        return False
    names.discard(topic)
    if command == p.REMOVE_SUBSCRIBER:
        conn.latest.pop(topic, None)
    return True


def topic_list_frame() -> bytes:
    """The answer to ``__topic_list``: the public table, nothing else."""
    return p.encode_syscommand(
        p.TOPIC_LIST,
        {
            "topics": [t.name for t in table.TOPICS],
            "types": [t.message_name for t in table.TOPICS],
        },
    )
