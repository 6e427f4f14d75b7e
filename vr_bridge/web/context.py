"""What the browser pages are shown of the folding: the operator updates as JSON events.

Why one encoding for both pages: the tree viewer shows the folding context (camera image,
skeleton, proposal, prompt, decisions, tally) beside the tree, and the operator console shows
the same things to the person who decides; both read the events made here.

Camera images are not sent inside events: an event carries the frame's number and size, and
the page loads ``/api/camera.jpg?v=N``; the JPEG is encoded once, on the first request for it.
"""

from __future__ import annotations

import dataclasses
import threading
from typing import Any

import cv2
import numpy as np

from plans.dialogue import (
    CameraImageUpdate,
    Decision,
    GroundTruthUpdate,
    OperatorUpdate,
    PathPreviewUpdate,
    ProgressUpdate,
    PromptUpdate,
    ProposalUpdate,
    SkeletonUpdate,
    TreeStatusUpdate,
)


def skeleton_doc(update: SkeletonUpdate) -> dict[str, Any]:
    sk = update.skeleton
    return {
        "garment": update.garment_index,
        "width": int(sk.image_size[0]),
        "height": int(sk.image_size[1]),
        "nodes": [
            {"id": n.id, "x": round(float(n.xy[0]), 1), "y": round(float(n.xy[1]), 1)}
            for n in sk.nodes
        ],
        "edges": [
            [
                int(e.u),
                int(e.v),
                [[round(x, 1), round(y, 1)] for x, y in e.path_xy[:: max(1, len(e.path_xy) // 12)]],
            ]
            for e in sk.edges
        ],
    }


def update_event(update: OperatorUpdate) -> tuple[str, dict[str, Any]] | None:
    """``(kind, document)`` for the pages, or ``None`` for what they do not show (ground
    truth, which only a simulated operator may see; camera frames go through
    :class:`CameraFrames`)."""
    if isinstance(update, SkeletonUpdate):
        return "skeleton", skeleton_doc(update)
    if isinstance(update, ProposalUpdate):
        doc = dataclasses.asdict(update)
        doc["garment"] = doc.pop("garment_index")
        return "proposal", doc
    if isinstance(update, PathPreviewUpdate):
        doc = update.to_json_dict()
        doc["garment"] = doc.pop("garment_index")
        return "path_preview", doc
    if isinstance(update, PromptUpdate):
        doc = {
            k: (v.value if hasattr(v, "value") else v)
            for k, v in dataclasses.asdict(update).items()
        }
        doc["garment"] = doc.pop("garment_index")
        return "prompt", doc
    if isinstance(update, ProgressUpdate):
        doc = dataclasses.asdict(update)
        doc["garment"] = doc.pop("garment_index")
        return "progress", doc
    if isinstance(update, TreeStatusUpdate):
        return "tree_status", {
            "status": update.status,
            "tip": update.tip,
            "feedback": update.feedback,
        }
    if isinstance(update, CameraImageUpdate | GroundTruthUpdate):
        return None
    return None


def decision_event(decision: Decision) -> dict[str, Any]:
    return decision.to_json_dict()


class CameraFrames:
    """The newest camera frame, JPEG-encoded lazily (thread safe)."""

    def __init__(self, *, jpeg_quality: int = 80) -> None:
        self._lock = threading.Lock()
        self._quality = jpeg_quality
        self._image: np.ndarray | None = None
        self._jpeg: bytes | None = None
        self.version = 0

    def put(self, image_rgb: np.ndarray) -> dict[str, Any]:
        """Keep ``image_rgb`` ((H, W, 3) uint8) as the newest frame; returns its event."""
        with self._lock:
            self._image = image_rgb
            self._jpeg = None
            self.version += 1
            h, w = image_rgb.shape[:2]
            return {"v": self.version, "width": int(w), "height": int(h)}

    def jpeg(self) -> bytes | None:
        with self._lock:
            if self._jpeg is None and self._image is not None:
                bgr = cv2.cvtColor(np.ascontiguousarray(self._image), cv2.COLOR_RGB2BGR)
                ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, self._quality])
                self._jpeg = buf.tobytes() if ok else None
            return self._jpeg

    def size(self) -> tuple[int, int] | None:
        """(width, height) [px] of the newest frame."""
        with self._lock:
            if self._image is None:
                return None
            return int(self._image.shape[1]), int(self._image.shape[0])
