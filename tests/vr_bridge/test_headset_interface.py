"""The headset interface table against ``docs/headset_interface.md``: the Unity developer builds
the app from that page alone, so every topic and service the bridge accepts must be documented
there with its exact type, in the section of its direction."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from vr_bridge import headset_interface as hi

DOC = Path(__file__).resolve().parents[2] / "docs" / "headset_interface.md"


def _sections() -> dict[str, str]:
    """Markdown text per heading (``"3.1 Operator events ..."`` -> its body)."""
    out: dict[str, str] = {}
    title = ""
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"#+\s+(.*)", line)
        if m:
            title = m.group(1)
            out[title] = ""
        else:
            out[title] = out.get(title, "") + line + "\n"
    return out


def _section(prefix: str) -> str:
    (body,) = [b for t, b in _sections().items() if t.startswith(prefix)]
    return body


def _table_row(body: str, name: str) -> list[str]:
    """The cells of the table row whose first cell is `` `name` ``."""
    for line in body.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0] == f"`{name}`":
            return cells
    raise AssertionError(f"{name} has no table row in this section of {DOC.name}")


_SECTION_OF = {
    hi.Direction.HEADSET_TO_BRIDGE: "3.1 ",
    hi.Direction.BRIDGE_TO_HEADSET: "3.2 ",
}


@pytest.mark.parametrize("spec", hi.TOPICS, ids=lambda s: s.name)
def test_every_interface_topic_is_documented_with_its_type_in_its_direction(
    spec: hi.TopicSpec,
) -> None:
    cells = _table_row(_section(_SECTION_OF[spec.direction]), spec.name)
    assert cells[1] == f"`{spec.message_name}`", f"{spec.name}: doc says {cells[1]}"
    assert len(cells) >= 3 and cells[2], f"{spec.name}: no meaning documented"


@pytest.mark.parametrize("spec", hi.SERVICES, ids=lambda s: s.name)
def test_every_interface_service_is_documented_with_its_type_and_caller(
    spec: hi.ServiceSpec,
) -> None:
    cells = _table_row(_section("4. Services"), spec.name)
    assert cells[1] == f"`{spec.srv_name}`"
    caller = (
        "__ros_service"
        if spec.direction is hi.ServiceDirection.HEADSET_CALLS
        else ("__unity_service")
    )
    assert caller in cells[2], f"{spec.name}: doc does not say it is registered with {caller}"


def test_documented_foldtree_topics_all_exist_in_the_interface() -> None:
    """The reverse direction: no name in the doc that the bridge would refuse."""
    known = (
        set(hi.TOPICS_BY_NAME)
        | set(hi.SERVICES_BY_NAME)
        | set(hi.ROS_ONLY_TOPICS)
        | {hi.PREFIX + "/"}
    )
    text = DOC.read_text(encoding="utf-8")
    named = set(re.findall(r"`(/foldtree/[A-Za-z0-9_/]*)`", text))
    assert named, "the doc names no /foldtree topic at all"
    assert sorted(named - known) == []


def test_relay_connected_topic_is_documented_for_the_ros2_side() -> None:
    assert f"`{hi.HEADSET_CONNECTED_TOPIC}` (`std_msgs/Bool`" in _section("8. Relay mode")


def _hex_dumps() -> list[bytes]:
    """The bytes of every ``0000  ..`` hex dump in the example session (§7)."""
    blocks = re.findall(r"```\n(0000 .*?)```", _section("7. Example session"), re.S)
    return [
        b"".join(bytes.fromhex(line[6:53]) for line in block.strip().splitlines())
        for block in blocks
    ]


#: Alignment padding of the example press's JointState CDR (rclpy leaves it uninitialised);
#: the doc shows it as 0.
_PRESS_PADDING = ((0x47, 0x49), (0x63, 0x65), (0x69, 0x6D), (0x85, 0x8D))


def _zeroed(frame: bytes, ranges: tuple[tuple[int, int], ...]) -> bytes:
    out = bytearray(frame)
    for a, b in ranges:
        out[a:b] = bytes(b - a)
    return bytes(out)


def test_example_session_hex_dumps_are_the_bytes_the_code_produces() -> None:
    from std_msgs.msg import UInt64
    from std_srvs.srv import Trigger

    from plans.dialogue import Decision
    from vr_bridge import protocol as p

    accept = hi.DECISION_TOPICS[hi.DecisionKind.ACCEPT_REPRESENTATION]
    _, press = hi.decision_to_message(
        Decision(hi.DecisionKind.ACCEPT_REPRESENTATION, seq=0, prompt_id=4194305), t_s=0.0
    )
    expected = [
        p.encode_handshake(hi.INTERFACE_VERSION),
        p.encode_syscommand(
            p.PUBLISH,
            {
                "topic": accept,
                "message_name": "sensor_msgs/JointState",
                "queue_size": 10,
                "latch": False,
            },
            null_terminate=True,
        ),
        _zeroed(p.encode_frame(accept, hi.serialize(press), null_terminate=True), _PRESS_PADDING),
        p.encode_frame(hi.NEXT_SEQ_TOPIC, hi.serialize(UInt64(data=1))),
        p.encode_syscommand(p.REQUEST, {"srv_id": p.FIRST_UNITY_SRV_ID}, null_terminate=True)
        + p.encode_frame(
            hi.RESEND_STATE_SERVICE, hi.serialize(Trigger.Request()), null_terminate=True
        ),
    ]

    def zero_padding(frames: list[bytes]) -> list[bytes]:
        # the Trigger request's last 3 bytes are CDR padding that rclpy leaves uninitialised
        return [*frames[:-1], frames[-1][:-3] + b"\x00\x00\x00"]

    assert zero_padding(_hex_dumps()) == zero_padding(expected)


def test_the_example_press_decodes_to_the_decision_the_doc_describes() -> None:
    from vr_bridge import protocol as p

    (frame,) = p.FrameDecoder().feed(_hex_dumps()[2])
    decision = hi.decision_from_frame(frame.destination, frame.payload)
    assert decision.kind is hi.DecisionKind.ACCEPT_REPRESENTATION
    assert (decision.seq, decision.prompt_id) == (0, 4194305)


def test_the_doc_names_the_interface_version_the_bridge_announces() -> None:
    text = DOC.read_text(encoding="utf-8")
    assert f"**`{hi.INTERFACE_VERSION}`**" in text
