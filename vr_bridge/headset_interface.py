"""The headset interface: every topic and service the headset may use, and the conversions
between them and the operator channel's :class:`Decision` / update values.

Why a table: the bridge refuses everything that is not in it (the stock endpoint lets any client
publish anything, robot commands included), the relay forwards exactly these topics, and
``docs/headset_interface.md`` documents the same table for the Unity developer.

Conventions (documented in ``docs/headset_interface.md``):

* One topic per button. A plain button is a ``std_msgs/UInt64`` whose ``data`` is the
  decision's sequence number. A decision with parameters (move node, define action, set the
  middle-node height) is a ``sensor_msgs/JointState`` used as a *named-values record*:
  ``name[i]`` names the field, ``position[i]`` holds its value, ``"seq"`` is always present,
  ``header.frame_id`` is ``"image"`` (pixel coordinates, x right, y down) and ``header.stamp``
  the press time.
* Sequence numbers: strictly increasing per operator session, starting at the value of
  ``/foldtree/operator/next_seq`` that the bridge sends on every (re)connect; a decision whose
  seq is below ``next_seq`` is a re-send and is dropped, so a headset may re-send every decision
  it has no acknowledgement (a higher ``next_seq``) for.
* What the headset shows: camera JPEGs, skeleton and proposal as ``MarkerArray`` (RViz and
  Foxglove show them too; positions are pixels scaled by :data:`MARKER_M_PER_PX` in frame
  :data:`MARKER_FRAME`), the proposal as a named-values record, and records with text (tree
  status, prompt, progress, the skeleton graph) as ``std_msgs/String`` JSON.
"""

from __future__ import annotations

import importlib
import json
import math
import time
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Final

import numpy as np

from baxter.backend import LIFT_HEIGHT_RANGE_TEXT, lift_height_in_range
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
from skeleton.errors import InputError, SchemaError
from skeleton.graph import SkeletonGraph


class Direction(StrEnum):
    """Who sends on a topic."""

    HEADSET_TO_BRIDGE = "headset_to_bridge"  # Unity registers it with __publish
    BRIDGE_TO_HEADSET = "bridge_to_headset"  # Unity registers it with __subscribe


class ServiceDirection(StrEnum):
    HEADSET_CALLS = "headset_calls"  # Unity registers it with __ros_service and calls it
    BRIDGE_CALLS = "bridge_calls"  # Unity implements it (__unity_service), the bridge calls it


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the headset interface.

    ``latched``: the bridge keeps the last message and sends it to every client that
    subscribes (so a reconnecting headset gets the current state). ``coalesce``: for a slow
    client only the newest pending message is kept (camera frames).
    """

    name: str
    message_name: str  # "pkg/Type" as on the wire
    direction: Direction
    meaning: str
    latched: bool = True
    coalesce: bool = True


@dataclass(frozen=True)
class ServiceSpec:
    name: str
    srv_name: str  # "pkg/Srv"
    direction: ServiceDirection
    meaning: str


PREFIX: Final = "/foldtree"
MARKER_FRAME: Final = "foldtree_image"
MARKER_M_PER_PX: Final = 0.001  # 1 px is shown as 1 mm in RViz/Foxglove
POINT_FRAME: Final = "image"

# -- headset -> bridge ---------------------------------------------------------------------
AUTH_TOPIC: Final = f"{PREFIX}/auth"
_BUTTON_TOPICS: Final[dict[DecisionKind, str]] = {
    DecisionKind.ACCEPT_REPRESENTATION: f"{PREFIX}/operator/accept_representation",
    DecisionKind.REJECT_REPRESENTATION: f"{PREFIX}/operator/reject_representation",
    DecisionKind.PROPOSE_ACTION: f"{PREFIX}/operator/propose_action",
    DecisionKind.SEND_ACTION_TO_ROBOT: f"{PREFIX}/operator/send_action_to_robot",
    DecisionKind.RESET_ACTION: f"{PREFIX}/operator/reset_action",
    DecisionKind.ADD_ACTION_TO_PLAN: f"{PREFIX}/operator/add_action_to_plan",
    DecisionKind.SAVE_PLAN: f"{PREFIX}/operator/save_plan",
    DecisionKind.STOP: f"{PREFIX}/operator/stop",
}
_RECORD_TOPICS: Final[dict[DecisionKind, str]] = {
    DecisionKind.MOVE_NODE: f"{PREFIX}/operator/move_node",
    DecisionKind.DEFINE_ACTION: f"{PREFIX}/operator/define_action",
    DecisionKind.SET_LIFT_HEIGHT: f"{PREFIX}/operator/set_lift_height",
}
DECISION_TOPICS: Final[dict[DecisionKind, str]] = {**_BUTTON_TOPICS, **_RECORD_TOPICS}
_KIND_BY_TOPIC: Final[dict[str, DecisionKind]] = {t: k for k, t in DECISION_TOPICS.items()}

# -- bridge -> headset ---------------------------------------------------------------------
CAMERA_TOPIC: Final = f"{PREFIX}/camera/image/compressed"
SKELETON_MARKERS_TOPIC: Final = f"{PREFIX}/skeleton/markers"
SKELETON_GRAPH_TOPIC: Final = f"{PREFIX}/skeleton/graph"
PROPOSAL_TOPIC: Final = f"{PREFIX}/proposal"
PROPOSAL_MARKERS_TOPIC: Final = f"{PREFIX}/proposal/markers"
PROGRESS_TOPIC: Final = f"{PREFIX}/progress"
TREE_STATUS_TOPIC: Final = f"{PREFIX}/tree/status"
PROMPT_TOPIC: Final = f"{PREFIX}/prompt"
NEXT_SEQ_TOPIC: Final = f"{PREFIX}/operator/next_seq"
GROUND_TRUTH_TOPIC: Final = f"{PREFIX}/sim/ground_truth"
#: ROS 2 side only (relay -> tree): whether a headset is attached to the relay.
HEADSET_CONNECTED_TOPIC: Final = f"{PREFIX}/headset/connected"

# -- services ------------------------------------------------------------------------------
RESEND_STATE_SERVICE: Final = f"{PREFIX}/resend_state"
PING_SERVICE: Final = f"{PREFIX}/headset/ping"

_BUTTON_MEANING: Final[dict[DecisionKind, str]] = {
    DecisionKind.ACCEPT_REPRESENTATION: "the skeleton shown is correct (Accept Representation)",
    DecisionKind.REJECT_REPRESENTATION: "the skeleton is wrong: the operator will define a new "
    "plan (Reject Representation)",
    DecisionKind.PROPOSE_ACTION: "ask the robot for its next proposed action (Propose Action)",
    DecisionKind.SEND_ACTION_TO_ROBOT: "execute the action shown (Send Action to Robot)",
    DecisionKind.RESET_ACTION: "reject the proposal; the operator defines the action instead "
    "(Reset Action)",
    DecisionKind.ADD_ACTION_TO_PLAN: "append the defined action to the plan being built "
    "(Add Action to Plan)",
    DecisionKind.SAVE_PLAN: "the new plan is complete (Save Plan)",
    DecisionKind.STOP: "stop the robot now and halt the run (Stop)",
}

TOPICS: Final[tuple[TopicSpec, ...]] = (
    *(
        TopicSpec(t, "std_msgs/UInt64", Direction.HEADSET_TO_BRIDGE, _BUTTON_MEANING[k])
        for k, t in _BUTTON_TOPICS.items()
    ),
    TopicSpec(
        _RECORD_TOPICS[DecisionKind.MOVE_NODE],
        "sensor_msgs/JointState",
        Direction.HEADSET_TO_BRIDGE,
        "move a skeleton node: seq, node_id, x_px, y_px",
    ),
    TopicSpec(
        _RECORD_TOPICS[DecisionKind.DEFINE_ACTION],
        "sensor_msgs/JointState",
        Direction.HEADSET_TO_BRIDGE,
        "define the action: seq, pick_node and/or pick_x_px, pick_y_px, place_node and/or "
        "place_x_px, place_y_px, optional lift_height_m",
    ),
    TopicSpec(
        _RECORD_TOPICS[DecisionKind.SET_LIFT_HEIGHT],
        "sensor_msgs/JointState",
        Direction.HEADSET_TO_BRIDGE,
        "set the middle-node height of the action shown: seq, lift_height_m",
    ),
    TopicSpec(
        AUTH_TOPIC,
        "std_msgs/String",
        Direction.HEADSET_TO_BRIDGE,
        "the shared secret (alternative to the __auth command for the stock Unity connector)",
    ),
    TopicSpec(
        CAMERA_TOPIC,
        "sensor_msgs/CompressedImage",
        Direction.BRIDGE_TO_HEADSET,
        "the workspace camera, JPEG",
        latched=True,
        coalesce=True,
    ),
    TopicSpec(
        SKELETON_MARKERS_TOPIC,
        "visualization_msgs/MarkerArray",
        Direction.BRIDGE_TO_HEADSET,
        "the skeleton: nodes (spheres, id = node id), labels, edges",
    ),
    TopicSpec(
        SKELETON_GRAPH_TOPIC,
        "std_msgs/String",
        Direction.BRIDGE_TO_HEADSET,
        'JSON {"garment_index", "skeleton": foldtree.skeleton/1}: the node ids to decide on',
    ),
    TopicSpec(
        PROPOSAL_TOPIC,
        "sensor_msgs/JointState",
        Direction.BRIDGE_TO_HEADSET,
        "the action shown (named values record)",
    ),
    TopicSpec(
        PROPOSAL_MARKERS_TOPIC,
        "visualization_msgs/MarkerArray",
        Direction.BRIDGE_TO_HEADSET,
        "the action shown: pick, middle node at the lift height, place",
    ),
    TopicSpec(
        PROGRESS_TOPIC,
        "std_msgs/String",
        Direction.BRIDGE_TO_HEADSET,
        'JSON {"garment_index", "step", "phase", "fraction"}: execution progress',
    ),
    TopicSpec(
        TREE_STATUS_TOPIC,
        "std_msgs/String",
        Direction.BRIDGE_TO_HEADSET,
        'JSON {"status", "tip", "feedback", "ascii"}: the behaviour tree',
    ),
    TopicSpec(
        PROMPT_TOPIC,
        "std_msgs/String",
        Direction.BRIDGE_TO_HEADSET,
        'JSON {"garment_index", "step", "waiting_for", "message"}: what the tree waits for',
    ),
    TopicSpec(
        NEXT_SEQ_TOPIC,
        "std_msgs/UInt64",
        Direction.BRIDGE_TO_HEADSET,
        "the lowest decision seq the bridge accepts next (acknowledges all below)",
    ),
    TopicSpec(
        GROUND_TRUTH_TOPIC,
        "std_msgs/String",
        Direction.BRIDGE_TO_HEADSET,
        'simulation only, JSON {"garment_index", "garment_class", "points_xy"}',
    ),
)

SERVICES: Final[tuple[ServiceSpec, ...]] = (
    ServiceSpec(
        RESEND_STATE_SERVICE,
        "std_srvs/Trigger",
        ServiceDirection.HEADSET_CALLS,
        "re-send the latest message of every latched topic to the caller",
    ),
    ServiceSpec(
        PING_SERVICE,
        "std_srvs/Trigger",
        ServiceDirection.BRIDGE_CALLS,
        "liveness check; the headset answers success=true, message=its app name and version",
    ),
)

TOPICS_BY_NAME: Final[dict[str, TopicSpec]] = {t.name: t for t in TOPICS}
SERVICES_BY_NAME: Final[dict[str, ServiceSpec]] = {s.name: s for s in SERVICES}


# -- type resolution -------------------------------------------------------------------------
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


def _stamp(msg_header: Any, t_s: float) -> None:
    sec = math.floor(t_s)
    msg_header.stamp.sec = int(sec)
    msg_header.stamp.nanosec = min(int((t_s - sec) * 1e9), 999_999_999)


# -- named values (sensor_msgs/JointState as a record) --------------------------------------
def named_values_message(values: dict[str, float], *, frame_id: str, t_s: float) -> Any:
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.frame_id = frame_id
    _stamp(msg.header, t_s)
    msg.name = list(values)
    msg.position = [float(v) for v in values.values()]
    return msg


def named_values(msg: Any, *, where: str) -> dict[str, float]:
    names = list(msg.name)
    pos = list(msg.position)
    if len(names) != len(pos):
        raise InputError(f"{where}: {len(names)} names but {len(pos)} positions")
    if len(set(names)) != len(names):
        raise InputError(f"{where}: duplicate field names in {names}")
    out = dict(zip(names, (float(p) for p in pos), strict=True))
    bad = [n for n, v in out.items() if not math.isfinite(v)]
    if bad:
        raise InputError(f"{where}: fields {bad} are not finite")
    return out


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
    if kind in _BUTTON_TOPICS:
        return _BUTTON_TOPICS[kind], UInt64(data=decision.seq)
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
    return _RECORD_TOPICS[kind], named_values_message(values, frame_id=POINT_FRAME, t_s=now)


def is_decision_topic(topic: str) -> bool:
    return topic in _KIND_BY_TOPIC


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
    kind = _KIND_BY_TOPIC.get(topic)
    if kind is None:
        raise InputError(f"topic {topic!r} carries no operator decision")
    if kind in _BUTTON_TOPICS:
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
        if lift is not None and not lift_height_in_range(lift):
            raise InputError(
                f"{topic}: lift_height_m must be in {LIFT_HEIGHT_RANGE_TEXT}, got {lift}"
            )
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
    if not lift_height_in_range(lift):
        raise InputError(f"{topic}: lift_height_m must be in {LIFT_HEIGHT_RANGE_TEXT}, got {lift}")
    return Decision(kind=kind, seq=seq, lift_height_m=lift)


def next_seq_message(next_seq: int) -> Any:
    from std_msgs.msg import UInt64

    return UInt64(data=max(0, next_seq))


# -- updates: tree -> headset ------------------------------------------------------------------
def _json_string(doc: dict[str, Any]) -> Any:
    from std_msgs.msg import String

    return String(data=json.dumps(doc, separators=(",", ":")))


def encode_jpeg(image_rgb: np.ndarray, *, quality: int = 85) -> bytes:
    """JPEG bytes of an ``(H, W, 3)`` uint8 RGB image."""
    import cv2

    if image_rgb.ndim != 3 or image_rgb.shape[2] != 3 or image_rgb.dtype != np.uint8:
        raise InputError(
            f"camera image must be (H, W, 3) uint8, got {image_rgb.shape} {image_rgb.dtype}"
        )
    ok, buf = cv2.imencode(
        ".jpg", np.ascontiguousarray(image_rgb[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality]
    )
    if not ok:
        raise InputError(f"JPEG encoding failed for an image of shape {image_rgb.shape}")
    return bytes(buf.tobytes())


def decode_jpeg(data: bytes) -> np.ndarray:
    import cv2

    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{len(data)} bytes are not a decodable JPEG image")
    return np.ascontiguousarray(img[:, :, ::-1])


def _marker(ns: str, mid: int, mtype: int, t_s: float) -> Any:
    from visualization_msgs.msg import Marker

    m = Marker()
    m.header.frame_id = MARKER_FRAME
    _stamp(m.header, t_s)
    m.ns = ns
    m.id = mid
    m.type = mtype
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.color.a = 1.0
    return m


def _point(xy: tuple[float, float], z_m: float = 0.0) -> Any:
    from geometry_msgs.msg import Point

    return Point(x=xy[0] * MARKER_M_PER_PX, y=xy[1] * MARKER_M_PER_PX, z=z_m)


_KIND_COLOURS: Final[dict[str, tuple[float, float, float]]] = {
    "end": (0.95, 0.3, 0.2),
    "junction": (0.2, 0.5, 0.95),
    "along": (0.95, 0.85, 0.2),
}


def skeleton_markers(skeleton: SkeletonGraph, *, t_s: float) -> Any:
    """The skeleton as markers: a DELETEALL first (so stale nodes vanish), then one sphere
    (ns ``skeleton_nodes``, id = node id), one label and one line strip per edge."""
    from visualization_msgs.msg import Marker, MarkerArray

    arr = MarkerArray()
    clear = _marker("", 0, Marker.SPHERE, t_s)
    clear.action = Marker.DELETEALL
    arr.markers.append(clear)
    for nd in skeleton.nodes:
        m = _marker("skeleton_nodes", nd.id, Marker.SPHERE, t_s)
        m.pose.position = _point(nd.xy)
        m.scale.x = m.scale.y = m.scale.z = 0.012
        m.color.r, m.color.g, m.color.b = _KIND_COLOURS[nd.kind]
        arr.markers.append(m)
        label = _marker("skeleton_labels", nd.id, Marker.TEXT_VIEW_FACING, t_s)
        label.pose.position = _point(nd.xy, 0.01)
        label.scale.z = 0.012
        label.color.r = label.color.g = label.color.b = 1.0
        label.text = f"{nd.id}" + (f" {nd.part}" if nd.part else "")
        arr.markers.append(label)
    for i, e in enumerate(skeleton.edges):
        m = _marker("skeleton_edges", i, Marker.LINE_STRIP, t_s)
        m.scale.x = 0.003
        m.color.r, m.color.g, m.color.b = (0.2, 0.9, 0.3)
        path = e.path_xy or (skeleton.nodes[e.u].xy, skeleton.nodes[e.v].xy)
        m.points = [_point(p) for p in path]
        arr.markers.append(m)
    return arr


def proposal_markers(p: ProposalUpdate, *, t_s: float) -> Any:
    """Pick (id 0), middle node at the lift height (id 1), place (id 2), the arc (id 3) and
    the confidence text (id 4), all in ns ``proposal``."""
    from visualization_msgs.msg import Marker, MarkerArray

    mid_xy = ((p.pick_xy[0] + p.place_xy[0]) / 2, (p.pick_xy[1] + p.place_xy[1]) / 2)
    arr = MarkerArray()
    for mid, xy, z, rgb in (
        (0, p.pick_xy, 0.0, (0.1, 0.8, 0.1)),
        (1, mid_xy, p.lift_height_m, (0.9, 0.9, 0.1)),
        (2, p.place_xy, 0.0, (0.9, 0.1, 0.1)),
    ):
        m = _marker("proposal", mid, Marker.SPHERE, t_s)
        m.pose.position = _point(xy, z)
        m.scale.x = m.scale.y = m.scale.z = 0.02
        m.color.r, m.color.g, m.color.b = rgb
        arr.markers.append(m)
    arc = _marker("proposal", 3, Marker.LINE_STRIP, t_s)
    arc.scale.x = 0.004
    arc.color.r, arc.color.g, arc.color.b = (1.0, 1.0, 1.0)
    arc.points = [_point(p.pick_xy), _point(mid_xy, p.lift_height_m), _point(p.place_xy)]
    arr.markers.append(arc)
    text = _marker("proposal", 4, Marker.TEXT_VIEW_FACING, t_s)
    text.pose.position = _point(mid_xy, p.lift_height_m + 0.02)
    text.scale.z = 0.015
    text.color.r = text.color.g = text.color.b = 1.0
    text.text = f"{p.source} {p.pick_node}->{p.place_node} ({p.confidence:.2f})"
    arr.markers.append(text)
    return arr


def update_to_messages(
    update: OperatorUpdate, *, jpeg_quality: int = 85, t_s: float | None = None
) -> list[tuple[str, Any]]:
    """The (topic, message) pairs that show ``update`` on the headset."""
    from sensor_msgs.msg import CompressedImage

    now = time.time() if t_s is None else t_s
    if isinstance(update, CameraImageUpdate):
        img = CompressedImage()
        img.header.frame_id = "camera"
        _stamp(img.header, update.stamp_s)
        img.format = "jpeg"
        img.data = encode_jpeg(update.image_rgb, quality=jpeg_quality)
        return [(CAMERA_TOPIC, img)]
    if isinstance(update, SkeletonUpdate):
        doc = {"garment_index": update.garment_index, "skeleton": update.skeleton.to_json_dict()}
        return [
            (SKELETON_GRAPH_TOPIC, _json_string(doc)),
            (SKELETON_MARKERS_TOPIC, skeleton_markers(update.skeleton, t_s=now)),
        ]
    if isinstance(update, ProposalUpdate):
        values = {
            "garment_index": update.garment_index,
            "step": update.step,
            "pick_node": update.pick_node,
            "place_node": update.place_node,
            "pick_x_px": update.pick_xy[0],
            "pick_y_px": update.pick_xy[1],
            "place_x_px": update.place_xy[0],
            "place_y_px": update.place_xy[1],
            "lift_height_m": update.lift_height_m,
            "confidence": update.confidence,
            "from_operator": 1.0 if update.source == "operator" else 0.0,
        }
        return [
            (PROPOSAL_TOPIC, named_values_message(values, frame_id=POINT_FRAME, t_s=now)),
            (PROPOSAL_MARKERS_TOPIC, proposal_markers(update, t_s=now)),
        ]
    if isinstance(update, ProgressUpdate):
        doc = {
            "garment_index": update.garment_index,
            "step": update.step,
            "phase": update.phase,
            "fraction": update.fraction,
        }
        return [(PROGRESS_TOPIC, _json_string(doc))]
    if isinstance(update, TreeStatusUpdate):
        doc = {
            "status": update.status,
            "tip": update.tip,
            "feedback": update.feedback,
            "ascii": update.ascii,
        }
        return [(TREE_STATUS_TOPIC, _json_string(doc))]
    if isinstance(update, PromptUpdate):
        doc = {
            "garment_index": update.garment_index,
            "step": update.step,
            "waiting_for": update.waiting_for.value,
            "message": update.message,
        }
        return [(PROMPT_TOPIC, _json_string(doc))]
    if isinstance(update, GroundTruthUpdate):
        doc = {
            "garment_index": update.garment_index,
            "garment_class": update.garment_class,
            "points_xy": {k: [v[0], v[1]] for k, v in update.points_xy.items()},
        }
        return [(GROUND_TRUTH_TOPIC, _json_string(doc))]
    raise InputError(f"no headset topic shows an update of type {type(update).__name__}")


# -- updates: headset side (the simulated headset, the tests) -------------------------------
def _json_doc(topic: str, msg: Any) -> dict[str, Any]:
    try:
        doc = json.loads(msg.data)
    except json.JSONDecodeError as exc:
        raise SchemaError(f"{topic}: not JSON ({exc.msg} at column {exc.colno})") from None
    if not isinstance(doc, dict):
        raise SchemaError(f"{topic}: JSON must be an object, got {type(doc).__name__}")
    return doc


def _xy(v: Any, *, where: str) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2):
        raise SchemaError(f"{where}: expected [x, y], got {v!r}")
    return (float(v[0]), float(v[1]))


def update_from_message(topic: str, msg: Any) -> OperatorUpdate | None:
    """The update a headset-side message stands for; ``None`` for display-only topics
    (markers) and the sequence acknowledgement."""
    try:
        if topic == CAMERA_TOPIC:
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            return CameraImageUpdate(image_rgb=decode_jpeg(bytes(msg.data)), stamp_s=stamp)
        if topic == SKELETON_GRAPH_TOPIC:
            doc = _json_doc(topic, msg)
            return SkeletonUpdate(
                garment_index=int(doc["garment_index"]),
                skeleton=SkeletonGraph.from_json_dict(doc["skeleton"]),
            )
        if topic == PROPOSAL_TOPIC:
            v = named_values(msg, where=topic)
            return ProposalUpdate(
                garment_index=int(v["garment_index"]),
                step=int(v["step"]),
                pick_node=int(v["pick_node"]),
                place_node=int(v["place_node"]),
                pick_xy=(v["pick_x_px"], v["pick_y_px"]),
                place_xy=(v["place_x_px"], v["place_y_px"]),
                lift_height_m=v["lift_height_m"],
                confidence=v["confidence"],
                source="operator" if v.get("from_operator", 0.0) >= 0.5 else "proposal",
            )
        if topic == PROGRESS_TOPIC:
            doc = _json_doc(topic, msg)
            return ProgressUpdate(
                garment_index=int(doc["garment_index"]),
                step=int(doc["step"]),
                phase=str(doc["phase"]),
                fraction=float(doc["fraction"]),
            )
        if topic == TREE_STATUS_TOPIC:
            doc = _json_doc(topic, msg)
            return TreeStatusUpdate(
                status=str(doc["status"]),
                tip=str(doc["tip"]),
                feedback=str(doc["feedback"]),
                ascii=str(doc.get("ascii", "")),
            )
        if topic == PROMPT_TOPIC:
            doc = _json_doc(topic, msg)
            return PromptUpdate(
                garment_index=int(doc["garment_index"]),
                step=int(doc["step"]),
                waiting_for=WaitingFor(doc["waiting_for"]),
                message=str(doc.get("message", "")),
            )
        if topic == GROUND_TRUTH_TOPIC:
            doc = _json_doc(topic, msg)
            pts = doc["points_xy"]
            if not isinstance(pts, dict):
                raise SchemaError(f"{topic}: points_xy must be an object")
            return GroundTruthUpdate(
                garment_index=int(doc["garment_index"]),
                garment_class=str(doc["garment_class"]),
                points_xy={str(k): _xy(p, where=f"{topic} {k}") for k, p in pts.items()},
            )
    except SchemaError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise SchemaError(f"{topic}: malformed record ({type(exc).__name__}: {exc})") from None
    return None


def headset_topics(direction: Direction) -> list[TopicSpec]:
    return [t for t in TOPICS if t.direction is direction and t.name != AUTH_TOPIC]
