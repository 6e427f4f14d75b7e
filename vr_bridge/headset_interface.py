"""The headset interface in one import: the topic and service table and the conversions between
its messages and the operator channel's :class:`~plans.dialogue.Decision` / update values.

Why one facade over several modules: the bridge, the relay, the simulated headset and the tests
all speak the whole interface; each concept lives in its own module
(:mod:`~vr_bridge.interface_table` the table, :mod:`~vr_bridge.cdr` messages and CDR bytes,
:mod:`~vr_bridge.decision_codec` decisions, :mod:`~vr_bridge.update_codec` what the headset
shows, :mod:`~vr_bridge.markers`, :mod:`~vr_bridge.jpeg`), and callers import it as ``hi``.
The contract for the Unity developer is ``docs/headset_interface.md``.
"""

from __future__ import annotations

from plans.dialogue import DecisionKind
from vr_bridge.cdr import (
    deserialize,
    json_string,
    message_class,
    named_values,
    named_values_message,
    serialize,
    topic_message_class,
)
from vr_bridge.decision_codec import (
    decision_and_session,
    decision_from_frame,
    decision_from_message,
    decision_to_message,
    next_seq_message,
)
from vr_bridge.interface_table import (
    AUTH_TOPIC,
    CAMERA_TOPIC,
    CLIENT_TOPIC,
    DECISION_TOPICS,
    GROUND_TRUTH_TOPIC,
    HEADSET_CONNECTED_TOPIC,
    INTERFACE_VERSION,
    MARKER_FRAME,
    MARKER_M_PER_PX,
    NEXT_SEQ_TOPIC,
    PATH_PREVIEW_TOPIC,
    PING_SERVICE,
    POINT_FRAME,
    PREFIX,
    PROGRESS_TOPIC,
    PROMPT_TOPIC,
    PROPOSAL_MARKERS_TOPIC,
    PROPOSAL_TOPIC,
    REFUSALS_TOPIC,
    RESEND_STATE_SERVICE,
    ROS_ONLY_TOPICS,
    SERVICES,
    SERVICES_BY_NAME,
    SESSION_TOPIC,
    SKELETON_GRAPH_TOPIC,
    SKELETON_MARKERS_TOPIC,
    TOPICS,
    TOPICS_BY_NAME,
    TREE_STATUS_TOPIC,
    Direction,
    ServiceDirection,
    ServiceSpec,
    TopicSpec,
    headset_topics,
    is_decision_topic,
)
from vr_bridge.jpeg import decode_jpeg, encode_jpeg
from vr_bridge.markers import proposal_markers, skeleton_markers
from vr_bridge.update_codec import update_from_message, update_to_messages

__all__ = [
    "AUTH_TOPIC",
    "CAMERA_TOPIC",
    "CLIENT_TOPIC",
    "DECISION_TOPICS",
    "GROUND_TRUTH_TOPIC",
    "HEADSET_CONNECTED_TOPIC",
    "INTERFACE_VERSION",
    "MARKER_FRAME",
    "MARKER_M_PER_PX",
    "NEXT_SEQ_TOPIC",
    "PATH_PREVIEW_TOPIC",
    "PING_SERVICE",
    "POINT_FRAME",
    "PREFIX",
    "PROGRESS_TOPIC",
    "PROMPT_TOPIC",
    "PROPOSAL_MARKERS_TOPIC",
    "PROPOSAL_TOPIC",
    "REFUSALS_TOPIC",
    "RESEND_STATE_SERVICE",
    "ROS_ONLY_TOPICS",
    "SERVICES",
    "SERVICES_BY_NAME",
    "SESSION_TOPIC",
    "SKELETON_GRAPH_TOPIC",
    "SKELETON_MARKERS_TOPIC",
    "TOPICS",
    "TOPICS_BY_NAME",
    "TREE_STATUS_TOPIC",
    "DecisionKind",
    "Direction",
    "ServiceDirection",
    "ServiceSpec",
    "TopicSpec",
    "decision_and_session",
    "decision_from_frame",
    "decision_from_message",
    "decision_to_message",
    "decode_jpeg",
    "deserialize",
    "encode_jpeg",
    "headset_topics",
    "is_decision_topic",
    "json_string",
    "message_class",
    "named_values",
    "named_values_message",
    "next_seq_message",
    "proposal_markers",
    "serialize",
    "skeleton_markers",
    "topic_message_class",
    "update_from_message",
    "update_to_messages",
]
