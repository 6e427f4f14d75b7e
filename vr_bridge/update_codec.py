"""What the operator is shown, on the wire: the messages that show an update on the headset, and
(for the simulated headset and the tests) the update a received message stands for."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import Any, Final

from plans.dialogue import (
    CameraImageUpdate,
    GroundTruthUpdate,
    OperatorUpdate,
    PathPreviewUpdate,
    ProgressUpdate,
    PromptUpdate,
    ProposalUpdate,
    SkeletonUpdate,
    TreeStatusUpdate,
    WaitingFor,
)
from skeleton.errors import InputError, SchemaError
from skeleton.graph import SkeletonGraph
from vr_bridge.cdr import json_string, named_values, named_values_message, stamp
from vr_bridge.interface_table import (
    CAMERA_TOPIC,
    GROUND_TRUTH_TOPIC,
    PATH_PREVIEW_TOPIC,
    POINT_FRAME,
    PROGRESS_TOPIC,
    PROMPT_TOPIC,
    PROPOSAL_MARKERS_TOPIC,
    PROPOSAL_TOPIC,
    SKELETON_GRAPH_TOPIC,
    SKELETON_MARKERS_TOPIC,
    TREE_STATUS_TOPIC,
)
from vr_bridge.jpeg import decode_jpeg, encode_jpeg
from vr_bridge.markers import proposal_markers, skeleton_markers

_Field = tuple[str, Callable[[Any], Any]]

#: Updates shown as a ``std_msgs/String`` JSON record: topic, type, fields with their converter
#: (what the headset side applies to the JSON value); ``message`` and ``ascii`` may be absent.
_JSON_RECORDS: Final[dict[type, tuple[str, tuple[_Field, ...]]]] = {
    ProgressUpdate: (
        PROGRESS_TOPIC,
        (("garment_index", int), ("step", int), ("phase", str), ("fraction", float)),
    ),
    TreeStatusUpdate: (
        TREE_STATUS_TOPIC,
        (("status", str), ("tip", str), ("feedback", str), ("ascii", str)),
    ),
    PromptUpdate: (
        PROMPT_TOPIC,
        (
            ("garment_index", int),
            ("step", int),
            ("waiting_for", WaitingFor),
            ("message", str),
            ("prompt_id", int),
            ("attempt", int),
        ),
    ),
}
_RECORD_BY_TOPIC: Final = {topic: (cls, fields) for cls, (topic, fields) in _JSON_RECORDS.items()}
_OPTIONAL_FIELDS: Final[dict[str, Any]] = {
    "message": "",
    "ascii": "",
    "prompt_id": 0,
    "attempt": 0,
}


def _camera_messages(update: CameraImageUpdate, jpeg_quality: int) -> list[tuple[str, Any]]:
    from sensor_msgs.msg import CompressedImage

    img = CompressedImage()
    img.header.frame_id = "camera"
    stamp(img.header, update.stamp_s)
    img.format = "jpeg"
    img.data = encode_jpeg(update.image_rgb, quality=jpeg_quality)
    return [(CAMERA_TOPIC, img)]


def _proposal_messages(update: ProposalUpdate, t_s: float) -> list[tuple[str, Any]]:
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
        (PROPOSAL_TOPIC, named_values_message(values, frame_id=POINT_FRAME, t_s=t_s)),
        (PROPOSAL_MARKERS_TOPIC, proposal_markers(update, t_s=t_s)),
    ]


def update_to_messages(
    update: OperatorUpdate, *, jpeg_quality: int = 85, t_s: float | None = None
) -> list[tuple[str, Any]]:
    """The (topic, message) pairs that show ``update`` on the headset."""
    now = time.time() if t_s is None else t_s
    record = _JSON_RECORDS.get(type(update))
    if record is not None:
        topic, fields = record
        return [(topic, json_string({name: getattr(update, name) for name, _ in fields}))]
    if isinstance(update, CameraImageUpdate):
        return _camera_messages(update, jpeg_quality)
    if isinstance(update, SkeletonUpdate):
        doc = {"garment_index": update.garment_index, "skeleton": update.skeleton.to_json_dict()}
        return [
            (SKELETON_GRAPH_TOPIC, json_string(doc)),
            (SKELETON_MARKERS_TOPIC, skeleton_markers(update.skeleton, t_s=now)),
        ]
    if isinstance(update, ProposalUpdate):
        return _proposal_messages(update, now)
    if isinstance(update, PathPreviewUpdate):
        return [(PATH_PREVIEW_TOPIC, json_string(update.to_json_dict()))]
    if isinstance(update, GroundTruthUpdate):
        doc = {
            "garment_index": update.garment_index,
            "garment_class": update.garment_class,
            "points_xy": {k: [v[0], v[1]] for k, v in update.points_xy.items()},
        }
        return [(GROUND_TRUTH_TOPIC, json_string(doc))]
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


def _proposal_from(msg: Any) -> ProposalUpdate:
    v = named_values(msg, where=PROPOSAL_TOPIC)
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


def _ground_truth_from(msg: Any) -> GroundTruthUpdate:
    topic = GROUND_TRUTH_TOPIC
    doc = _json_doc(topic, msg)
    pts = doc["points_xy"]
    if not isinstance(pts, dict):
        raise SchemaError(f"{topic}: points_xy must be an object")
    return GroundTruthUpdate(
        garment_index=int(doc["garment_index"]),
        garment_class=str(doc["garment_class"]),
        points_xy={str(k): _xy(p, where=f"{topic} {k}") for k, p in pts.items()},
    )


def _decode(topic: str, msg: Any) -> OperatorUpdate | None:
    record = _RECORD_BY_TOPIC.get(topic)
    if record is not None:
        cls, fields = record
        doc = _json_doc(topic, msg)
        values = {
            name: conv(doc[name] if name not in _OPTIONAL_FIELDS else doc.get(name, default))
            for name, conv in fields
            for default in (_OPTIONAL_FIELDS.get(name),)
        }
        update: OperatorUpdate = cls(**values)
        return update
    if topic == CAMERA_TOPIC:
        t_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        return CameraImageUpdate(image_rgb=decode_jpeg(bytes(msg.data)), stamp_s=t_s)
    if topic == SKELETON_GRAPH_TOPIC:
        doc = _json_doc(topic, msg)
        return SkeletonUpdate(
            garment_index=int(doc["garment_index"]),
            skeleton=SkeletonGraph.from_json_dict(doc["skeleton"]),
        )
    if topic == PROPOSAL_TOPIC:
        return _proposal_from(msg)
    if topic == GROUND_TRUTH_TOPIC:
        return _ground_truth_from(msg)
    if topic == PATH_PREVIEW_TOPIC:
        return PathPreviewUpdate.from_json_dict(_json_doc(topic, msg))
    return None


def update_from_message(topic: str, msg: Any) -> OperatorUpdate | None:
    """The update a headset-side message stands for; ``None`` for display-only topics
    (markers) and the sequence acknowledgement."""
    try:
        return _decode(topic, msg)
    except SchemaError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise SchemaError(f"{topic}: malformed record ({type(exc).__name__}: {exc})") from None
