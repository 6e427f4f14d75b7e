"""What becomes which message: the run's events turned into ``(topic, stamp, bytes)``.

Why one place: the episode files and the live ROS 2 view carry the same messages, so both
take them from here (the recorder's writer thread calls it; nothing here is thread-safe).
Stamps are nanoseconds on the run's one clock (:class:`~baxter.backend.Telemetry`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np

from baxter.backend import (
    ARM_JOINT_ORDER,
    CameraFrame,
    GarmentTruth,
    GraspReport,
    GripperCommanded,
    JointStateSample,
    TelemetryEvent,
    TrajectoryStarted,
)
from baxter.link_frames import LinkFrames, LinkTransform, quaternion_from_matrix
from behaviours.workflow_state import GarmentJob, GarmentOutcome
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
)
from skeleton.camera import CameraModel
from trees.episodes import messages as msg
from trees.episodes import topics as T
from trees.episodes.markers import ImagePoints, proposal_markers, skeleton_markers, truth_markers
from trees.episodes.options import RecordingOptions

Message = tuple[T.Topic, int, bytes]


def _json(doc: Any) -> bytes:
    return msg.string_msg(json.dumps(doc, separators=(",", ":")))


def to_ns(stamp_s: float) -> int:
    return round(stamp_s * 1e9)


class RunEncoder:
    """Turns the events of one run into messages (see the module docstring)."""

    def __init__(
        self, *, camera: CameraModel, frames: LinkFrames, options: RecordingOptions
    ) -> None:
        self._camera = camera
        self._points = ImagePoints(camera)
        self._frames = frames
        self._options = options
        fingers = [n for n in frames.moving_joint_names if "_gripper_" in n]
        others = [
            n for n in frames.moving_joint_names if n not in ARM_JOINT_ORDER and n not in fingers
        ]
        self.joint_names: tuple[str, ...] = (*ARM_JOINT_ORDER, *others, *fingers)
        self._fingers = tuple(fingers)
        self._n_other = len(others)
        self._joint_state_msg = msg.JointStateTemplate(self.joint_names)
        self._extra_by_closure: dict[tuple[float, float], np.ndarray] = {}
        self._extra_velocities = np.zeros(self._n_other + len(fingers))
        self._tf_msg: msg.TfTemplate | None = None  # its frames are known at the first /tf
        self._tf_period_ns = to_ns(1.0 / options.tf_rate_hz)
        self._next_tf_ns = -(2**62)
        self.last_state: JointStateSample | None = None

    # -- what every episode starts with ------------------------------------------------------
    def latched(self, stamp_ns: int) -> list[Message]:
        """``/robot_description``, ``/tf_static`` (the URDF's fixed joints, the table and the
        camera) and the joint state the robot was last in."""
        cam = self._camera
        T_world_camera = np.asarray(cam.T_world_camera)
        t = T_world_camera[:3, 3]
        statics = [
            *self._frames.static_transforms(),
            LinkTransform(
                T.WORLD_FRAME,
                T.TABLE_FRAME,
                (0.0, 0.0, float(cam.table_height_m)),
                (0.0, 0.0, 0.0, 1.0),
            ),
            LinkTransform(
                T.WORLD_FRAME,
                T.CAMERA_FRAME,
                (float(t[0]), float(t[1]), float(t[2])),
                quaternion_from_matrix(T_world_camera[:3, :3]),
            ),
        ]
        out: list[Message] = [
            (T.ROBOT_DESCRIPTION, stamp_ns, msg.string_msg(self._frames.urdf_text())),
            (T.TF_STATIC, stamp_ns, msg.tf_message(stamp_ns, [_tf(s) for s in statics])),
        ]
        if self.last_state is not None:
            self._next_tf_ns = -(2**62)
            out += self._joint_state(self.last_state, stamp_ns)
        return out

    # -- the backend's telemetry ---------------------------------------------------------------
    def telemetry(self, event: TelemetryEvent) -> list[Message]:
        stamp = to_ns(event.stamp_s)
        if isinstance(event, JointStateSample):
            self.last_state = event
            return self._joint_state(event, stamp)
        if isinstance(event, CameraFrame):
            return self.image(event.image_rgb, stamp)
        if isinstance(event, TrajectoryStarted):
            return self._trajectory(event, stamp)
        if isinstance(event, GripperCommanded):
            command = {"arm": event.arm, "command": "close" if event.closed else "open"}
            return [(T.GRIPPER, stamp, _json(command))]
        if isinstance(event, GraspReport):
            doc: dict[str, Any] = {
                "arm": event.arm,
                "grasped_vertices": event.grasped_vertices,
                "p_world_tip": event.p_world_tip,
            }
            return [(T.GRASP, stamp, _json(doc))]
        if isinstance(event, GarmentTruth):
            return self._truth(event, stamp)
        return []

    def _joint_state(self, sample: JointStateSample, stamp: int) -> list[Message]:
        extra = self._extra_positions(sample.gripper_closed)
        positions = np.concatenate([sample.positions_rad, extra])
        velocities = np.concatenate([sample.velocities_rad_s, self._extra_velocities])
        out: list[Message] = [
            (T.JOINT_STATES, stamp, self._joint_state_msg.encode(stamp, positions, velocities))
        ]
        if stamp >= self._next_tf_ns:
            behind = stamp - self._next_tf_ns > self._tf_period_ns
            self._next_tf_ns = (
                stamp + self._tf_period_ns if behind else self._next_tf_ns + self._tf_period_ns
            )
            moving = self._frames.moving_transforms(
                dict(zip(self.joint_names, positions.tolist(), strict=True))
            )
            out.append((T.TF, stamp, self._tf(stamp, moving)))
        return out

    def _extra_positions(self, gripper_closed: tuple[float, float]) -> np.ndarray:
        """The head's and the fingers' positions [rad, m] for the grippers' closures: a
        gripper holds its closure for hundreds of samples, so each is computed once (a real
        gripper's measured closure varies: the cache is kept small)."""
        extra = self._extra_by_closure.get(gripper_closed)
        if extra is None:
            fingers = self._frames.finger_positions(*gripper_closed)
            extra = np.array([0.0] * self._n_other + [fingers[n] for n in self._fingers])
            if len(self._extra_by_closure) >= 16:
                self._extra_by_closure.clear()
            self._extra_by_closure[gripper_closed] = extra
        return extra

    def _tf(self, stamp: int, moving: Sequence[LinkTransform]) -> bytes:
        frames = [(m.parent, m.child) for m in moving]
        if self._tf_msg is None or list(self._tf_msg.frames) != frames:
            self._tf_msg = msg.TfTemplate(frames)
        return self._tf_msg.encode(stamp, [(*m.t, *m.q) for m in moving])

    def _trajectory(self, event: TrajectoryStarted, stamp: int) -> list[Message]:
        """The planned motion, and what ``JointTrajectory`` has no field for: the arm, what
        the motion is for, its phases and gripper events [s from its start]."""
        traj: Any = event.trajectory
        payload = msg.joint_trajectory(
            stamp,
            T.WORLD_FRAME,
            traj.joint_names,
            np.asarray(traj.times_s),
            np.asarray(traj.positions),
            np.asarray(traj.velocities),
            np.asarray(traj.accelerations),
        )
        info = {
            "arm": event.arm,
            "kind": event.kind,
            "duration_s": float(traj.times_s[-1]),
            "phases": [[p.label, p.t_start_s, p.t_end_s] for p in traj.phases],
            "gripper_events": [[e.time_s, e.command] for e in traj.gripper_events],
        }
        return [(T.TRAJECTORY, stamp, payload), (T.TRAJECTORY_INFO, stamp, _json(info))]

    def image(self, image_rgb: np.ndarray, stamp: int) -> list[Message]:
        """The image as JPEG, and the camera's intrinsics at the image's size."""
        h, w = image_rgb.shape[:2]
        bgr = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR)
        ok, jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, self._options.jpeg_quality])
        if not ok:
            return []
        cam = self._camera
        K = np.array(cam.K, dtype=float)
        K[0] *= w / cam.width
        K[1] *= h / cam.height
        return [
            (T.CAMERA_IMAGE, stamp, msg.compressed_image(stamp, T.CAMERA_FRAME, jpeg.tobytes())),
            (T.CAMERA_INFO, stamp, msg.camera_info(stamp, T.CAMERA_FRAME, width=w, height=h, K=K)),
        ]

    def _truth(self, event: GarmentTruth, stamp: int) -> list[Message]:
        parts = {k: [float(c) for c in v] for k, v in event.parts_world.items()}
        doc = {
            "source": "capture",
            "parts_world": parts,
            "cloth_vertices": len(event.vertices_world),
        }
        out: list[Message] = [
            (T.TRUTH_JSON, stamp, _json(doc)),
            (T.TRUTH_MARKERS, stamp, msg.marker_array(stamp, T.WORLD_FRAME, truth_markers(parts))),
        ]
        if len(event.vertices_world):
            out.append(
                (
                    T.TRUTH_CLOTH,
                    stamp,
                    msg.point_cloud_xyz(stamp, T.WORLD_FRAME, event.vertices_world),
                )
            )
        return out

    # -- what the operator is shown and decides ----------------------------------------------
    def update(self, update: OperatorUpdate, stamp: int, *, images: bool) -> list[Message]:
        """An update the tree published (``images``: record its camera images, when the
        backend does not report its captures itself)."""
        if isinstance(update, SkeletonUpdate):
            doc = {
                "garment_index": update.garment_index,
                "skeleton": update.skeleton.to_json_dict(),
            }
            markers = skeleton_markers(self._points, update.skeleton)
            return [
                (T.SKELETON_JSON, stamp, _json(doc)),
                (T.SKELETON_MARKERS, stamp, msg.marker_array(stamp, T.CAMERA_FRAME, markers)),
            ]
        if isinstance(update, ProposalUpdate):
            markers = proposal_markers(self._points, update)
            return [
                (T.PROPOSAL_JSON, stamp, _json(self.proposal_doc(update))),
                (T.PROPOSAL_MARKERS, stamp, msg.marker_array(stamp, T.CAMERA_FRAME, markers)),
            ]
        if isinstance(update, PathPreviewUpdate):
            return [(T.PATH_PREVIEW, stamp, _json(update.to_json_dict()))]
        if isinstance(update, PromptUpdate):
            return [(T.PROMPT, stamp, _json(prompt_doc(update)))]
        if isinstance(update, ProgressUpdate):
            doc = {
                "garment_index": update.garment_index,
                "step": update.step,
                "phase": update.phase,
                "fraction": update.fraction,
            }
            return [(T.PROGRESS, stamp, _json(doc))]
        if isinstance(update, GroundTruthUpdate):
            doc = {
                "source": "stage",
                "garment_class": update.garment_class,
                "parts_px": {k: list(v) for k, v in update.points_xy.items()},
            }
            return [(T.TRUTH_JSON, stamp, _json(doc))]
        if isinstance(update, CameraImageUpdate) and images:
            return self.image(update.image_rgb, stamp)
        return []

    def proposal_doc(self, update: ProposalUpdate) -> dict[str, Any]:
        """A shown action with its points in pixels and on the table [m]."""
        cam = self._camera
        return {
            "garment_index": update.garment_index,
            "step": update.step,
            "source": update.source,
            "pick_node": update.pick_node,
            "place_node": update.place_node,
            "pick_xy": list(update.pick_xy),
            "place_xy": list(update.place_xy),
            "pick_world": list(cam.pixel_to_table(update.pick_xy)),
            "place_world": list(cam.pixel_to_table(update.place_xy)),
            "lift_height_m": update.lift_height_m,
            "confidence": update.confidence,
        }

    def decision(self, decision: Decision, prompt: PromptUpdate | None, stamp: int) -> Message:
        doc = {
            "decision": decision.to_json_dict(),
            "prompt": None if prompt is None else prompt_doc(prompt),
        }
        return (T.DECISION, stamp, _json(doc))

    @staticmethod
    def step_outcome(doc: dict[str, Any], stamp: int) -> Message:
        return (T.STEP_OUTCOME, stamp, _json(doc))

    @staticmethod
    def tree_status(doc: dict[str, Any], stamp: int) -> Message:
        return (T.TREE_STATUS, stamp, _json(doc))

    # -- the episode itself ------------------------------------------------------------------
    @staticmethod
    def episode(doc: dict[str, Any], stamp: int) -> Message:
        return (T.EPISODE, stamp, _json(doc))

    def outcome_doc(self, outcome: GarmentOutcome) -> dict[str, Any]:
        """The garment's outcome (``result.json``'s document) with every executed action's
        pick and place on the table [m]."""
        doc = outcome.to_json_dict()
        cam = self._camera
        for action in doc["executed"]:
            action["pick"]["world"] = list(cam.pixel_to_table(action["pick"]["xy"]))
            action["place"]["world"] = list(cam.pixel_to_table(action["place"]["xy"]))
        return doc


def prompt_doc(prompt: PromptUpdate) -> dict[str, Any]:
    return {
        "garment_index": prompt.garment_index,
        "step": prompt.step,
        "waiting_for": prompt.waiting_for.value,
        "message": prompt.message,
    }


def job_doc(job: GarmentJob) -> dict[str, Any]:
    return job.to_json_dict()


def _tf(t: LinkTransform) -> msg.Transform:
    return msg.Transform(t.parent, t.child, t.t, t.q)


def names_of(messages: Sequence[Message]) -> list[str]:
    """The topic names of ``messages`` (for logs and tests)."""
    return [m[0].name for m in messages]
