"""The embedded headset channel: decisions over real TCP into the tree's inbox, exactly once."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from std_msgs.msg import String, UInt64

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
from skeleton.graph import GarmentFrame, SkeletonEdge, SkeletonGraph, SkeletonNode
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


def small_skeleton() -> SkeletonGraph:
    nodes = (
        SkeletonNode(0, (100.0, 50.0), "end", "neck"),
        SkeletonNode(1, (40.0, 90.0), "end", "left_sleeve_end"),
        SkeletonNode(2, (100.0, 90.0), "junction", "chest"),
    )
    edges = (
        SkeletonEdge.from_path(0, 2, [(100, 50), (100, 70), (100, 90)]),
        SkeletonEdge.from_path(1, 2, [(40, 90), (100, 90)]),
    )
    return SkeletonGraph(
        image_size=(200, 150),
        nodes=nodes,
        edges=edges,
        mask_area_px=5000,
        frame=GarmentFrame((100.0, 80.0), 0.1, 70.7),
    )


@pytest.fixture
def channel() -> Iterator[HeadsetChannel]:
    ch = open_headset_channel(port=0)
    yield ch
    ch.close()


def headset(ch: HeadsetChannel, *, subscribe: tuple[str, ...] = ()) -> HeadsetClient:
    c = HeadsetClient("127.0.0.1", ch.port)
    c.connect()
    for topic in hi.DECISION_TOPICS.values():
        c.register_publisher(topic, hi.TOPICS_BY_NAME[topic].message_name)
    for topic in subscribe:
        c.subscribe(topic, hi.TOPICS_BY_NAME[topic].message_name)
    return c


def read_topic(c: HeadsetClient, topic: str, timeout_s: float = WAIT_S) -> object:
    frame = c.read_topic(topic, timeout_s)
    return hi.deserialize(frame.payload, hi.topic_message_class(topic))


ALL_DECISIONS = [
    Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=0),
    Decision(DecisionKind.REJECT_REPRESENTATION, seq=1),
    Decision(DecisionKind.MOVE_NODE, seq=2, node_id=3, xy=(120.5, 88.25)),
    Decision(DecisionKind.PROPOSE_ACTION, seq=3),
    Decision(DecisionKind.SEND_ACTION_TO_ROBOT, seq=4),
    Decision(DecisionKind.RESET_ACTION, seq=5),
    Decision(DecisionKind.DEFINE_ACTION, seq=6, pick_node=1, place_node=2, lift_height_m=0.12),
    Decision(
        DecisionKind.DEFINE_ACTION,
        seq=7,
        pick_node=1,
        place_node=2,
        pick_xy=(10.0, 20.0),
        place_xy=(30.0, 40.5),
        lift_height_m=0.1,
    ),
    Decision(
        DecisionKind.DEFINE_ACTION, seq=12, pick_xy=(1.0, 2.0), place_node=0, lift_height_m=None
    ),
    Decision(DecisionKind.SET_LIFT_HEIGHT, seq=8, lift_height_m=0.2),
    Decision(DecisionKind.ADD_ACTION_TO_PLAN, seq=9),
    Decision(DecisionKind.SAVE_PLAN, seq=10),
    Decision(DecisionKind.STOP, seq=11),
]


@pytest.mark.parametrize("decision", ALL_DECISIONS, ids=lambda d: f"{d.kind.value}-{d.seq}")
def test_every_decision_survives_the_ros_message_round_trip(decision: Decision) -> None:
    topic, msg = hi.decision_to_message(decision)
    back = hi.deserialize(hi.serialize(msg), hi.topic_message_class(topic))
    assert hi.decision_from_message(topic, back) == decision


def test_every_decision_kind_has_its_own_topic() -> None:
    assert set(hi.DECISION_TOPICS) == set(DecisionKind)
    assert len(set(hi.DECISION_TOPICS.values())) == len(DecisionKind)


@pytest.mark.parametrize(
    ("topic_kind", "names", "values", "message"),
    [
        (DecisionKind.MOVE_NODE, ["seq", "node_id", "x_px"], [1, 2, 3], "missing field 'y_px'"),
        (DecisionKind.MOVE_NODE, ["seq", "node_id", "x_px", "y_px"], [1, 2.5, 3, 4], "integer"),
        (
            DecisionKind.SET_LIFT_HEIGHT,
            ["seq", "lift_height_m"],
            [1, -0.1],
            r"must be in \(0, 0\.5\] m",
        ),
        (DecisionKind.DEFINE_ACTION, ["seq", "pick_node"], [1, 2], "give place_node or"),
        (DecisionKind.DEFINE_ACTION, ["seq", "pick_x_px", "place_node"], [1, 2, 3], "pick_y_px"),
        (DecisionKind.SET_LIFT_HEIGHT, ["seq", "seq"], [1, 2], "duplicate"),
        (DecisionKind.SET_LIFT_HEIGHT, ["seq", "lift_height_m"], [1, float("nan")], "finite"),
    ],
)
def test_bad_decision_records_are_rejected_naming_the_field(
    topic_kind: DecisionKind, names: list[str], values: list[float], message: str
) -> None:
    from sensor_msgs.msg import JointState

    msg = JointState(name=names, position=[float(v) for v in values])
    with pytest.raises(InputError, match=message):
        hi.decision_from_message(hi.DECISION_TOPICS[topic_kind], msg)


def test_decision_sent_over_tcp_reaches_poll_exactly_once(channel: HeadsetChannel) -> None:
    c = headset(channel, subscribe=(hi.NEXT_SEQ_TOPIC,))
    assert read_topic(c, hi.NEXT_SEQ_TOPIC).data == 0  # type: ignore[attr-defined]
    wait_until(channel.is_connected)
    d = Decision(DecisionKind.MOVE_NODE, seq=0, node_id=1, xy=(5.0, 6.0))
    c.publish(*hi.decision_to_message(d))
    assert poll_one(channel) == d
    assert read_topic(c, hi.NEXT_SEQ_TOPIC).data == 1  # type: ignore[attr-defined]
    c.publish(*hi.decision_to_message(d))  # re-sent (e.g. no ack seen): dropped
    c.publish(*hi.decision_to_message(Decision(DecisionKind.STOP, seq=1)))
    assert poll_one(channel).kind is DecisionKind.STOP
    assert channel.poll() is None and channel.duplicates_dropped == 1
    c.close()


def test_invalid_decision_is_refused_with_error_and_the_link_survives(
    channel: HeadsetChannel,
) -> None:
    from sensor_msgs.msg import JointState

    c = headset(channel)
    bad = JointState(name=["seq", "lift_height_m"], position=[0.0, -1.0])
    c.publish(hi.DECISION_TOPICS[DecisionKind.SET_LIFT_HEIGHT], bad)
    errors = []
    deadline = time.monotonic() + WAIT_S
    while not errors and time.monotonic() < deadline:
        errors = [f for f in c.read(0.05) if isinstance(f, p.Frame) and f.destination == p.ERROR]
    assert "must be in (0, 0.5] m" in p.parse_syscommand_params(errors[0])["text"]
    c.publish(hi.DECISION_TOPICS[DecisionKind.STOP], UInt64(data=0))
    assert poll_one(channel).kind is DecisionKind.STOP
    c.close()


def test_disconnect_pauses_and_reconnect_resends_latest_state_without_losing_decisions(
    channel: HeadsetChannel,
) -> None:
    c = headset(channel, subscribe=(hi.PROMPT_TOPIC,))
    wait_until(channel.is_connected)
    channel.publish(PromptUpdate(0, 0, WaitingFor.REPRESENTATION))
    read_topic(c, hi.PROMPT_TOPIC)
    c.publish(*hi.decision_to_message(Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=0)))
    c.close()
    wait_until(lambda: not channel.is_connected())
    # the tree moves on while the headset is away
    channel.publish(PromptUpdate(0, 0, WaitingFor.PROPOSE_REQUEST, "press Propose"))
    assert channel.flush()
    assert poll_one(channel).kind is DecisionKind.ACCEPT_REPRESENTATION  # not lost

    again = headset(channel, subscribe=(hi.NEXT_SEQ_TOPIC, hi.PROMPT_TOPIC))
    wait_until(channel.is_connected)
    prompt = hi.update_from_message(hi.PROMPT_TOPIC, read_topic(again, hi.PROMPT_TOPIC))
    assert prompt == PromptUpdate(0, 0, WaitingFor.PROPOSE_REQUEST, "press Propose")
    # the headset re-sends seq 0 (unsure whether it arrived) and continues with seq 1
    again.publish(*hi.decision_to_message(Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=0)))
    again.publish(*hi.decision_to_message(Decision(DecisionKind.PROPOSE_ACTION, seq=1)))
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
    time.sleep(0.05)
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
