"""The embedded headset channel: decisions over real TCP into the tree's inbox, exactly once."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from std_msgs.msg import String

from plans.dialogue import (
    CameraImageUpdate,
    Decision,
    DecisionKind,
    GroundTruthUpdate,
    OperatorUpdate,
    ProgressUpdate,
    PromptUpdate,
    ProposalUpdate,
    SkeletonUpdate,
    TreeStatusUpdate,
    WaitingFor,
)
from skeleton.errors import InputError
from tests.behaviours.graphs import small_skeleton
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p
from vr_bridge.embedded import HeadsetChannel, open_headset_channel
from vr_bridge.headset_sim import HeadsetClient, IncomingRequest

WAIT_S = 3.0


def wait_until(pred: Callable[[], bool], timeout_s: float = WAIT_S) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached")
        time.sleep(0.002)


def poll_one(ch: HeadsetChannel) -> Decision:
    out: list[Decision] = []

    def got() -> bool:
        d = ch.poll()
        if d is not None:
            out.append(d)
        return bool(out)

    wait_until(got)
    return out[0]


@pytest.fixture
def channel() -> Iterator[HeadsetChannel]:
    ch = open_headset_channel(port=0)
    yield ch
    ch.close()


def headset(
    ch: HeadsetChannel, *, subscribe: tuple[str, ...] = (), client_id: str | None = None
) -> HeadsetClient:
    c = HeadsetClient("127.0.0.1", ch.port)
    c.connect()
    for topic in (*hi.DECISION_TOPICS.values(), hi.CLIENT_TOPIC):
        c.register_publisher(topic, hi.TOPICS_BY_NAME[topic].message_name)
    for topic in subscribe:
        c.subscribe(topic, hi.TOPICS_BY_NAME[topic].message_name)
    if client_id is not None:
        c.publish(hi.CLIENT_TOPIC, String(data=client_id))
    return c


def read_topic(c: HeadsetClient, topic: str, timeout_s: float = WAIT_S) -> object:
    frame = c.read_topic(topic, timeout_s)
    return hi.deserialize(frame.payload, hi.topic_message_class(topic))


P = 2**52 + 5  # a prompt id near the top of the range: must survive as an exact double

ALL_DECISIONS = [
    Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=0, prompt_id=P),
    Decision(DecisionKind.REJECT_REPRESENTATION, seq=1, prompt_id=P),
    Decision(DecisionKind.MOVE_NODE, seq=2, node_id=3, xy=(120.5, 88.25), prompt_id=P),
    Decision(DecisionKind.PROPOSE_ACTION, seq=3, prompt_id=P),
    Decision(DecisionKind.SEND_ACTION_TO_ROBOT, seq=4, prompt_id=P),
    Decision(DecisionKind.RESET_ACTION, seq=5, prompt_id=P),
    Decision(
        DecisionKind.DEFINE_ACTION,
        seq=6,
        pick_node=1,
        place_node=2,
        lift_height_m=0.12,
        prompt_id=P,
    ),
    Decision(
        DecisionKind.DEFINE_ACTION,
        seq=7,
        pick_node=1,
        place_node=2,
        pick_xy=(10.0, 20.0),
        place_xy=(30.0, 40.5),
        lift_height_m=0.1,
        prompt_id=P,
    ),
    Decision(
        DecisionKind.DEFINE_ACTION,
        seq=12,
        pick_xy=(1.0, 2.0),
        place_node=0,
        lift_height_m=None,
        prompt_id=P,
    ),
    Decision(DecisionKind.SET_LIFT_HEIGHT, seq=8, lift_height_m=0.2, prompt_id=P),
    Decision(DecisionKind.ADD_ACTION_TO_PLAN, seq=9, prompt_id=P),
    Decision(DecisionKind.SAVE_PLAN, seq=10, prompt_id=P),
    Decision(DecisionKind.STOP, seq=11),
    Decision(DecisionKind.STOP, seq=13, prompt_id=P),
]


@pytest.mark.parametrize("decision", ALL_DECISIONS, ids=lambda d: f"{d.kind.value}-{d.seq}")
def test_every_decision_survives_the_ros_message_round_trip(decision: Decision) -> None:
    topic, msg = hi.decision_to_message(decision)
    back = hi.deserialize(hi.serialize(msg), hi.topic_message_class(topic))
    got = hi.decision_from_message(topic, back)
    assert got == decision and got.prompt_id == decision.prompt_id


def test_every_decision_kind_has_its_own_topic() -> None:
    assert set(hi.DECISION_TOPICS) == set(DecisionKind)
    assert len(set(hi.DECISION_TOPICS.values())) == len(DecisionKind)


@pytest.mark.parametrize(
    ("topic_kind", "names", "values", "message"),
    [
        (DecisionKind.MOVE_NODE, ["node_id", "x_px"], [2, 3], "missing field 'y_px'"),
        (DecisionKind.MOVE_NODE, ["node_id", "x_px", "y_px"], [2.5, 3, 4], "integer"),
        (DecisionKind.MOVE_NODE, ["node_id", "x_px", "y_px"], [2, 1e12, 4], "outside any image"),
        (DecisionKind.SET_LIFT_HEIGHT, ["lift_height_m"], [-0.1], "lift_height_m must be in"),
        (DecisionKind.SET_LIFT_HEIGHT, ["lift_height_m"], [7.0], "lift_height_m must be in"),
        (DecisionKind.DEFINE_ACTION, ["pick_node"], [2], "give place_node or"),
        (DecisionKind.DEFINE_ACTION, ["pick_x_px", "place_node"], [2, 3], "pick_y_px"),
        (DecisionKind.SET_LIFT_HEIGHT, ["seq"], [2], "duplicate"),
        (DecisionKind.SET_LIFT_HEIGHT, ["lift_height_m"], [float("nan")], "finite"),
        (DecisionKind.SEND_ACTION_TO_ROBOT, ["x"], [1.0], "unknown fields"),
    ],
)
def test_bad_decision_records_are_rejected_naming_the_field(
    topic_kind: DecisionKind, names: list[str], values: list[float], message: str
) -> None:
    from sensor_msgs.msg import JointState

    msg = JointState(name=["seq", "prompt_id", *names], position=[1.0, 5.0, *map(float, values)])
    with pytest.raises(InputError, match=message):
        hi.decision_from_message(hi.DECISION_TOPICS[topic_kind], msg)


@pytest.mark.parametrize(
    ("names", "values", "message"),
    [
        (["seq"], [1.0], "missing field 'prompt_id'"),
        (["seq", "prompt_id"], [2.0**53, 1.0], "0..2\\*\\*53-1"),
        (["seq", "prompt_id"], [-1.0, 1.0], "'seq' must be an integer"),
    ],
)
def test_a_decision_without_its_prompt_or_with_a_seq_out_of_range_is_refused(
    names: list[str], values: list[float], message: str
) -> None:
    from sensor_msgs.msg import JointState

    msg = JointState(name=names, position=values)
    with pytest.raises(InputError, match=message):
        hi.decision_from_message(hi.DECISION_TOPICS[DecisionKind.PROPOSE_ACTION], msg)


def show_prompt(ch: HeadsetChannel, waiting_for: WaitingFor = WaitingFor.REPRESENTATION) -> int:
    """Publish a prompt as a wait does; returns its id."""
    prompt_id = ch.new_prompt_id()
    ch.publish(PromptUpdate(0, 0, waiting_for, prompt_id=prompt_id))
    return prompt_id


def errors_of(c: HeadsetClient, n: int = 1) -> list[str]:
    """The texts of the next ``n`` ``__error`` frames."""
    out: list[str] = []
    deadline = time.monotonic() + WAIT_S
    while len(out) < n:
        assert time.monotonic() < deadline, f"only {len(out)} of {n} __error frames: {out}"
        for f in c.read(0.05):
            if isinstance(f, p.Frame) and f.destination == p.ERROR:
                out.append(str(p.parse_syscommand_params(f)["text"]))
    return out


def test_decision_sent_over_tcp_reaches_poll_exactly_once(channel: HeadsetChannel) -> None:
    c = headset(channel, subscribe=(hi.NEXT_SEQ_TOPIC,))
    wait_until(channel.is_connected)
    pid = show_prompt(channel)
    d = Decision(DecisionKind.MOVE_NODE, seq=0, node_id=1, xy=(5.0, 6.0), prompt_id=pid)
    c.publish(*hi.decision_to_message(d))
    assert poll_one(channel) == d
    assert read_topic(c, hi.NEXT_SEQ_TOPIC).data == 1  # type: ignore[attr-defined]
    c.publish(*hi.decision_to_message(d))  # re-sent (e.g. no ack seen): dropped, and said so
    assert "dropped as a re-send" in errors_of(c)[0]
    c.publish(*hi.decision_to_message(Decision(DecisionKind.STOP, seq=1)))
    assert poll_one(channel).kind is DecisionKind.STOP
    assert channel.poll() is None and channel.duplicates_dropped == 1
    c.close()


def test_invalid_decision_is_refused_with_error_and_the_link_survives(
    channel: HeadsetChannel,
) -> None:
    from sensor_msgs.msg import JointState

    c = headset(channel)
    pid = show_prompt(channel)
    bad = JointState(name=["seq", "prompt_id", "lift_height_m"], position=[0.0, pid, -1.0])
    c.publish(hi.DECISION_TOPICS[DecisionKind.SET_LIFT_HEIGHT], bad)
    assert "lift_height_m must be in" in errors_of(c)[0]
    c.publish(*hi.decision_to_message(Decision(DecisionKind.STOP, seq=1)))
    assert poll_one(channel).kind is DecisionKind.STOP
    c.close()


def test_disconnect_pauses_and_reconnect_resends_latest_state_without_losing_decisions(
    channel: HeadsetChannel,
) -> None:
    c = headset(channel, subscribe=(hi.PROMPT_TOPIC,), client_id="quest-1")
    wait_until(channel.is_connected)
    pid = show_prompt(channel)
    read_topic(c, hi.PROMPT_TOPIC)
    accept = Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=0, prompt_id=pid)
    c.publish(*hi.decision_to_message(accept))
    c.close()
    wait_until(lambda: not channel.is_connected())
    # the tree moves on while the headset is away
    pid2 = channel.new_prompt_id()
    channel.publish(PromptUpdate(0, 0, WaitingFor.PROPOSE_REQUEST, "press Propose", pid2))
    assert channel.flush()
    assert poll_one(channel).kind is DecisionKind.ACCEPT_REPRESENTATION  # not lost

    again = headset(channel, subscribe=(hi.NEXT_SEQ_TOPIC, hi.PROMPT_TOPIC), client_id="quest-1")
    assert read_topic(again, hi.NEXT_SEQ_TOPIC).data == 1  # type: ignore[attr-defined]
    prompt = hi.update_from_message(hi.PROMPT_TOPIC, read_topic(again, hi.PROMPT_TOPIC))
    assert prompt == PromptUpdate(0, 0, WaitingFor.PROPOSE_REQUEST, "press Propose", pid2)
    # the headset re-sends seq 0 (unsure whether it arrived) and continues with seq 1
    again.publish(*hi.decision_to_message(accept))
    again.publish(
        *hi.decision_to_message(Decision(DecisionKind.PROPOSE_ACTION, seq=1, prompt_id=pid2))
    )
    assert poll_one(channel).kind is DecisionKind.PROPOSE_ACTION
    assert channel.poll() is None
    again.close()


def test_latest_updates_keeps_one_of_each_kind(channel: HeadsetChannel) -> None:
    channel.publish(ProgressUpdate(0, 0, "lift", 0.2))
    channel.publish(ProgressUpdate(0, 0, "lift", 0.6))
    channel.publish(TreeStatusUpdate("RUNNING", "WaitForDecision", "waiting"))
    latest = channel.latest_updates()
    assert ProgressUpdate(0, 0, "lift", 0.6) in latest and len(latest) == 2


def test_ping_reaches_the_headset_and_returns_its_answer(channel: HeadsetChannel) -> None:
    from std_srvs.srv import Trigger

    c = headset(channel)
    c.register_unity_service(hi.PING_SERVICE, "std_srvs/Trigger")
    wait_until(channel.is_connected)
    wait_until(
        lambda: any(hi.PING_SERVICE in r["unity_services"] for r in channel.server.registrations())
    )
    import threading

    answer: list[str] = []
    t = threading.Thread(target=lambda: answer.append(channel.ping_headset(timeout_s=2.0)))
    t.start()
    deadline = time.monotonic() + WAIT_S
    while t.is_alive() and time.monotonic() < deadline:
        for item in c.read(0.05):
            if isinstance(item, IncomingRequest):
                c.respond(item, Trigger.Response(success=True, message="quest2 app 1.0"))
    t.join(WAIT_S)
    assert answer == ["quest2 app 1.0"]
    c.close()


def test_camera_frames_are_jpeg_and_a_burst_never_blocks_publish(channel: HeadsetChannel) -> None:
    c = headset(channel, subscribe=(hi.CAMERA_TOPIC,))
    wait_until(channel.is_connected)
    rng = np.random.default_rng(0)
    base = rng.integers(0, 255, size=(480, 640, 3), dtype=np.uint8)
    for i in range(20):
        channel.publish(CameraImageUpdate(image_rgb=base, stamp_s=100.0 + i))
    assert channel.flush()
    last = None
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline and (last is None or last.header.stamp.sec != 119):
        last = read_topic(c, hi.CAMERA_TOPIC)  # type: ignore[assignment]
    assert last is not None and last.format == "jpeg"
    img = hi.decode_jpeg(bytes(last.data))
    assert img.shape == (480, 640, 3)
    c.close()


def _roundtrip(update: OperatorUpdate) -> list[OperatorUpdate | None]:
    out = []
    for topic, msg in hi.update_to_messages(update, t_s=1.5):
        back = hi.deserialize(hi.serialize(msg), hi.topic_message_class(topic))
        out.append(hi.update_from_message(topic, back))
    return out


@pytest.mark.parametrize(
    "update",
    [
        SkeletonUpdate(2, small_skeleton()),
        ProposalUpdate(1, 2, 1, 2, (40.0, 90.0), (100.0, 50.0), 0.12, 0.87, "operator"),
        ProposalUpdate(1, 2, 1, 2, (40.0, 90.0), (100.0, 50.0), 0.12, 0.87),
        ProgressUpdate(1, 0, "grasp", 0.25),
        TreeStatusUpdate("RUNNING", "WaitProposal", "waiting for operator", "[-] root"),
        PromptUpdate(3, 1, WaitingFor.NEW_PLAN, "define a plan"),
        GroundTruthUpdate(0, "skirt", {"waist": (1.0, 2.0), "hem": (3.5, 4.0)}),
    ],
    ids=type,
)
def test_updates_survive_the_ros_message_round_trip(update: OperatorUpdate) -> None:
    assert update in _roundtrip(update)


def test_skeleton_markers_clear_then_show_each_node_with_its_id() -> None:
    from visualization_msgs.msg import Marker

    arr = hi.skeleton_markers(small_skeleton(), t_s=0.0)
    assert arr.markers[0].action == Marker.DELETEALL
    nodes = [m for m in arr.markers if m.ns == "skeleton_nodes"]
    assert [m.id for m in nodes] == [0, 1, 2]
    assert nodes[1].pose.position.x == pytest.approx(40.0 * hi.MARKER_M_PER_PX)
    assert all(m.header.frame_id == hi.MARKER_FRAME for m in arr.markers)
    assert len([m for m in arr.markers if m.ns == "skeleton_edges"]) == 2


def test_state_published_before_any_headset_is_delivered_on_first_connect(
    channel: HeadsetChannel,
) -> None:
    channel.publish(TreeStatusUpdate("RUNNING", "tip", "waiting"))
    assert channel.flush()
    c = headset(channel, subscribe=(hi.TREE_STATUS_TOPIC,))
    msg = read_topic(c, hi.TREE_STATUS_TOPIC)
    assert isinstance(msg, String)
    assert hi.update_from_message(hi.TREE_STATUS_TOPIC, msg) == TreeStatusUpdate(
        "RUNNING", "tip", "waiting"
    )
    c.close()
