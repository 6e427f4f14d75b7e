"""The topics of an episode (and of the live ROS 2 view): names, message types, schemas.

``docs/data.md`` lists what each carries. The frames: ``base`` is Baxter's base frame, our
world (x forward, y left, z up) [m]; ``table`` is the table top's centre; ``overhead_camera``
is the camera's optical frame (OpenCV convention: x right, y down, z along the view), in which
the images, the skeleton and the proposals are given.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from trees.episodes.msg_definitions import DEFINITIONS

WORLD_FRAME = "base"
TABLE_FRAME = "table"
CAMERA_FRAME = "overhead_camera"


@dataclass(frozen=True)
class Topic:
    """A topic; ``latched`` ones are published once, kept for late subscribers (transient
    local), and repeated at the start of every episode file."""

    name: str
    type: str
    latched: bool = False


CAMERA_IMAGE = Topic("/camera/image/compressed", "sensor_msgs/CompressedImage")
CAMERA_INFO = Topic("/camera/camera_info", "sensor_msgs/CameraInfo")
SKELETON_MARKERS = Topic("/skeleton/markers", "visualization_msgs/MarkerArray")
SKELETON_JSON = Topic("/skeleton/json", "std_msgs/String")
PROPOSAL_MARKERS = Topic("/proposal/markers", "visualization_msgs/MarkerArray")
PROPOSAL_JSON = Topic("/proposal/json", "std_msgs/String")
PATH_PREVIEW = Topic("/proposal/path", "std_msgs/String")
PROMPT = Topic("/operator/prompt", "std_msgs/String")
DECISION = Topic("/operator/decision", "std_msgs/String")
STEP_OUTCOME = Topic("/foldtree/step_outcome", "std_msgs/String")
PROGRESS = Topic("/foldtree/progress", "std_msgs/String")
EPISODE = Topic("/foldtree/episode", "std_msgs/String")
JOINT_STATES = Topic("/joint_states", "sensor_msgs/JointState")
TRAJECTORY = Topic("/joint_trajectory", "trajectory_msgs/JointTrajectory")
TRAJECTORY_INFO = Topic("/joint_trajectory/info", "std_msgs/String")
GRIPPER = Topic("/gripper/events", "std_msgs/String")
GRASP = Topic("/grasp/results", "std_msgs/String")
TF = Topic("/tf", "tf2_msgs/TFMessage")
TF_STATIC = Topic("/tf_static", "tf2_msgs/TFMessage", latched=True)
ROBOT_DESCRIPTION = Topic("/robot_description", "std_msgs/String", latched=True)
TRUTH_MARKERS = Topic("/ground_truth/markers", "visualization_msgs/MarkerArray")
TRUTH_JSON = Topic("/ground_truth/json", "std_msgs/String")
TRUTH_CLOTH = Topic("/ground_truth/cloth", "sensor_msgs/PointCloud2")
TREE_STATUS = Topic("/tree/status", "std_msgs/String")

ALL_TOPICS: tuple[Topic, ...] = (
    CAMERA_IMAGE,
    CAMERA_INFO,
    SKELETON_MARKERS,
    SKELETON_JSON,
    PROPOSAL_MARKERS,
    PROPOSAL_JSON,
    PATH_PREVIEW,
    PROMPT,
    DECISION,
    STEP_OUTCOME,
    PROGRESS,
    EPISODE,
    JOINT_STATES,
    TRAJECTORY,
    TRAJECTORY_INFO,
    GRIPPER,
    GRASP,
    TF,
    TF_STATIC,
    ROBOT_DESCRIPTION,
    TRUTH_MARKERS,
    TRUTH_JSON,
    TRUTH_CLOTH,
    TREE_STATUS,
)

_PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}


def _dependencies(type_name: str) -> list[str]:
    """The message types ``type_name``'s fields name, as ``pkg/Type``, in order of use."""
    pkg = type_name.split("/")[0]
    found: list[str] = []
    for line in DEFINITIONS[type_name].splitlines():
        if "=" in line:
            continue  # a constant
        field_type = re.sub(r"(\[.*\]|<=\d+)$", "", line.split()[0])
        if field_type in _PRIMITIVES:
            continue
        full = field_type if "/" in field_type else f"{pkg}/{field_type}"
        if full == "Header":
            full = "std_msgs/Header"
        found.append(full)
    return found


def schema_text(type_name: str) -> str:
    """The ``ros2msg`` schema of ``type_name``: its definition, then every nested one after a
    separator line (the layout ``ros2 bag`` writes and Foxglove reads)."""
    order: list[str] = []

    def visit(name: str) -> None:
        for dep in _dependencies(name):
            if dep not in order:
                order.append(dep)
                visit(dep)

    visit(type_name)
    parts = [DEFINITIONS[type_name].rstrip("\n")]
    for dep in order:
        parts.append("=" * 80 + f"\nMSG: {dep}\n" + DEFINITIONS[dep].rstrip("\n"))
    return "\n".join(parts) + "\n"


def ros_type(type_name: str) -> str:
    """``pkg/Type`` as ROS 2 names it on the wire and in a bag: ``pkg/msg/Type``."""
    pkg, name = type_name.split("/")
    return f"{pkg}/msg/{name}"
