"""The table of the headset interface: every topic and service the headset may use.

Why a table: the bridge refuses everything that is not in it (the stock endpoint lets any client
publish anything, robot commands included), the relay forwards exactly these topics, and
``docs/headset_interface.md`` documents the same table for the Unity developer (a test checks
the two agree).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Final

from plans.dialogue import DecisionKind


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


#: The version of this interface, announced in the handshake's metadata (``"interface"``).
#: 2: every decision is a named-values record naming the prompt it answers; sequence numbers
#: per connection (or declared client); next_seq per connection; STOP always accepted.
INTERFACE_VERSION: Final = "foldtree-headset/2"

PREFIX: Final = "/foldtree"
MARKER_FRAME: Final = "foldtree_image"
MARKER_M_PER_PX: Final = 0.001  # 1 px is shown as 1 mm in RViz/Foxglove
POINT_FRAME: Final = "image"

# -- headset -> bridge ---------------------------------------------------------------------
AUTH_TOPIC: Final = f"{PREFIX}/auth"
#: The headset's stable client id (``std_msgs/String``): its decisions' seq space survives
#: reconnects. Without it every connection numbers from 0 on its own.
CLIENT_TOPIC: Final = f"{PREFIX}/operator/client"
BUTTON_TOPICS: Final[dict[DecisionKind, str]] = {
    DecisionKind.ACCEPT_REPRESENTATION: f"{PREFIX}/operator/accept_representation",
    DecisionKind.REJECT_REPRESENTATION: f"{PREFIX}/operator/reject_representation",
    DecisionKind.PROPOSE_ACTION: f"{PREFIX}/operator/propose_action",
    DecisionKind.SEND_ACTION_TO_ROBOT: f"{PREFIX}/operator/send_action_to_robot",
    DecisionKind.RESET_ACTION: f"{PREFIX}/operator/reset_action",
    DecisionKind.ADD_ACTION_TO_PLAN: f"{PREFIX}/operator/add_action_to_plan",
    DecisionKind.SAVE_PLAN: f"{PREFIX}/operator/save_plan",
    DecisionKind.STOP: f"{PREFIX}/operator/stop",
    DecisionKind.GARMENT_PLACED: f"{PREFIX}/operator/garment_placed",
}
RECORD_TOPICS: Final[dict[DecisionKind, str]] = {
    DecisionKind.MOVE_NODE: f"{PREFIX}/operator/move_node",
    DecisionKind.DEFINE_ACTION: f"{PREFIX}/operator/define_action",
    DecisionKind.SET_LIFT_HEIGHT: f"{PREFIX}/operator/set_lift_height",
}
DECISION_TOPICS: Final[dict[DecisionKind, str]] = {**BUTTON_TOPICS, **RECORD_TOPICS}
KIND_BY_TOPIC: Final[dict[str, DecisionKind]] = {t: k for k, t in DECISION_TOPICS.items()}

# -- bridge -> headset ---------------------------------------------------------------------
CAMERA_TOPIC: Final = f"{PREFIX}/camera/image/compressed"
SKELETON_MARKERS_TOPIC: Final = f"{PREFIX}/skeleton/markers"
SKELETON_GRAPH_TOPIC: Final = f"{PREFIX}/skeleton/graph"
PROPOSAL_TOPIC: Final = f"{PREFIX}/proposal"
PROPOSAL_MARKERS_TOPIC: Final = f"{PREFIX}/proposal/markers"
PATH_PREVIEW_TOPIC: Final = f"{PREFIX}/proposal/path"
PROGRESS_TOPIC: Final = f"{PREFIX}/progress"
TREE_STATUS_TOPIC: Final = f"{PREFIX}/tree/status"
PROMPT_TOPIC: Final = f"{PREFIX}/prompt"
NEXT_SEQ_TOPIC: Final = f"{PREFIX}/operator/next_seq"
GROUND_TRUTH_TOPIC: Final = f"{PREFIX}/sim/ground_truth"
#: ROS 2 side only (relay -> tree): whether a headset is attached to the relay.
HEADSET_CONNECTED_TOPIC: Final = f"{PREFIX}/headset/connected"
#: ROS 2 side only (tree -> relay, ``std_msgs/UInt64``, latched): the run the tree is in; the
#: relay numbers and stamps the decisions it forwards for that run only.
SESSION_TOPIC: Final = f"{PREFIX}/operator/session"
#: ROS 2 side only (tree -> relay, ``std_msgs/String`` JSON ``{"session_id", "seq",
#: "reason"}``): a decision the tree refused; the relay tells the headset that sent it.
REFUSALS_TOPIC: Final = f"{PREFIX}/operator/refusals"
ROS_ONLY_TOPICS: Final = (HEADSET_CONNECTED_TOPIC, SESSION_TOPIC, REFUSALS_TOPIC)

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
    DecisionKind.GARMENT_PLACED: "the garment lies flat on the table, hands out of view (a real "
    "cell: Garment Placed)",
}

TOPICS: Final[tuple[TopicSpec, ...]] = (
    *(
        TopicSpec(
            t,
            "sensor_msgs/JointState",
            Direction.HEADSET_TO_BRIDGE,
            f"{_BUTTON_MEANING[k]}: "
            + ("seq (prompt_id optional)" if k is DecisionKind.STOP else "seq, prompt_id"),
        )
        for k, t in BUTTON_TOPICS.items()
    ),
    TopicSpec(
        RECORD_TOPICS[DecisionKind.MOVE_NODE],
        "sensor_msgs/JointState",
        Direction.HEADSET_TO_BRIDGE,
        "move a skeleton node: seq, prompt_id, node_id, x_px, y_px",
    ),
    TopicSpec(
        RECORD_TOPICS[DecisionKind.DEFINE_ACTION],
        "sensor_msgs/JointState",
        Direction.HEADSET_TO_BRIDGE,
        "define the action: seq, prompt_id, pick_node and/or pick_x_px, pick_y_px, place_node "
        "and/or place_x_px, place_y_px, optional lift_height_m",
    ),
    TopicSpec(
        RECORD_TOPICS[DecisionKind.SET_LIFT_HEIGHT],
        "sensor_msgs/JointState",
        Direction.HEADSET_TO_BRIDGE,
        "set the middle-node height of the action shown: seq, prompt_id, lift_height_m",
    ),
    TopicSpec(
        CLIENT_TOPIC,
        "std_msgs/String",
        Direction.HEADSET_TO_BRIDGE,
        "the headset's stable client id (1-64 printable characters)",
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
        PATH_PREVIEW_TOPIC,
        "std_msgs/String",
        Direction.BRIDGE_TO_HEADSET,
        'JSON {"garment_index", "step", "pick_xy", "place_xy", "lift_height_m", "arm", '
        '"duration_s", "path_xy", "height_m", "phases", "reachable", "reason"}: the planned '
        "gripper path of the action shown (image px, height above the table m), before SEND",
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
        'JSON {"garment_index", "step", "waiting_for", "message", "prompt_id", "attempt"}: '
        "what the tree waits for (attempt counts a wait's prompts from 0)",
    ),
    TopicSpec(
        NEXT_SEQ_TOPIC,
        "std_msgs/UInt64",
        Direction.BRIDGE_TO_HEADSET,
        "to one connection: the lowest decision seq it may send next (acknowledges all below)",
        latched=False,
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


def is_decision_topic(topic: str) -> bool:
    return topic in KIND_BY_TOPIC


def headset_topics(direction: Direction) -> list[TopicSpec]:
    """The topics of ``direction`` that carry data (the secret and the client id excluded)."""
    return [t for t in TOPICS if t.direction is direction and t.name not in _CONTROL_TOPICS]


_CONTROL_TOPICS: Final = (AUTH_TOPIC, CLIENT_TOPIC)
