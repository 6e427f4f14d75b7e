"""Perception leaves: capture the camera image and extract the garment's skeleton, off the tick.

Why a worker: segmentation and skeletonisation take tens to hundreds of milliseconds; the tick
must keep polling the operator (STOP) meanwhile. The operator's MOVE_NODE edits are applied here
too (:func:`apply_move_node`), so every change of the representation goes through one function.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np
from py_trees.common import Status

from baxter.backend import ExecutionBackend
from behaviours import blackboard_keys as K
from behaviours.operator_channel import OperatorChannel
from behaviours.worker import WorkerBehaviour, get_or, register_keys
from plans.dialogue import CameraImageUpdate, Decision, SkeletonUpdate
from skeleton.errors import FoldtreeError, InputError
from skeleton.garment_classes import GarmentClass
from skeleton.graph import SkeletonGraph

_log = logging.getLogger(__name__)

#: extract(image_rgb, garment_class) -> SkeletonGraph
ExtractFn = Callable[[np.ndarray, GarmentClass], SkeletonGraph]
Clock = Callable[[], float]


def default_extract(image_rgb: np.ndarray, garment_class: GarmentClass) -> SkeletonGraph:
    """The skeleton pipeline (``skeleton.pipeline.extract_skeleton``) with the class known."""
    from skeleton.pipeline import extract_skeleton

    return extract_skeleton(image_rgb, garment_class=garment_class)


def apply_move_node(skeleton: SkeletonGraph, decision: Decision) -> SkeletonGraph:
    """The operator's MOVE_NODE on ``skeleton``; raises :class:`InputError` for a bad edit."""
    if decision.node_id is None or decision.xy is None:
        raise InputError(f"move_node (seq {decision.seq}) needs node_id and xy")
    if not 0 <= decision.node_id < len(skeleton.nodes):
        raise InputError(
            f"move_node (seq {decision.seq}): unknown node {decision.node_id}; the skeleton has "
            f"nodes 0..{len(skeleton.nodes) - 1}"
        )
    w, h = skeleton.image_size
    x, y = decision.xy
    if not (0 <= x < w and 0 <= y < h):
        raise InputError(
            f"move_node (seq {decision.seq}): xy {decision.xy} is outside the {w}x{h} image"
        )
    return skeleton.with_node_moved(decision.node_id, decision.xy)


class CaptureAndExtract(WorkerBehaviour):
    """R: captures the camera image and extracts the skeleton representation, then shows both.

    A failed extraction is not a tree failure: ``SKELETON`` is ``None`` and ``SKELETON_ERROR``
    says why; the representation wait then counts a representation error and the operator
    defines the plan on the image.

    Reads: ``CURRENT_JOB``, ``BEFORE_IMAGE``. Writes: ``CAMERA_IMAGE``, ``BEFORE_IMAGE``,
    ``SKELETON``, ``SKELETON_ERROR``.
    """

    def __init__(
        self,
        name: str = "Capture image, extract skeleton",
        *,
        backend: ExecutionBackend | None,
        channel: OperatorChannel | None,
        clock: Clock,
        extract: ExtractFn | None = None,
    ) -> None:
        super().__init__(name=name)
        self._backend = backend
        self._channel = channel
        self._clock = clock
        self._extract = extract or default_extract
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(
            self.blackboard,
            reads=(K.CURRENT_JOB,),
            writes=(K.CAMERA_IMAGE, K.BEFORE_IMAGE, K.SKELETON, K.SKELETON_ERROR, K.TALLY),
        )

    def setup(self, **kwargs: Any) -> None:
        if self._backend is None or self._channel is None:
            raise FoldtreeError(f"{self.name!r} needs an execution backend and an operator channel")
        super().setup(**kwargs)

    def start_work(self) -> Callable[[], Any]:
        backend = self._backend
        job = self.blackboard.get(K.CURRENT_JOB)
        extract = self._extract
        if backend is None:
            raise FoldtreeError(f"{self.name!r} has no execution backend")

        def work() -> tuple[np.ndarray, SkeletonGraph | None, str]:
            image = backend.capture_image()
            try:
                return image, extract(image, job.garment_class), ""
            except FoldtreeError as exc:
                return image, None, f"{type(exc).__name__}: {exc}"

        return work

    def poll_running(self) -> str:
        return "capturing image and extracting the skeleton"

    def on_done(self, result: Any) -> Status:
        image, skeleton, error = result
        job = self.blackboard.get(K.CURRENT_JOB)
        self.blackboard.set(K.CAMERA_IMAGE, image)
        if get_or(self.blackboard, K.BEFORE_IMAGE, None) is None:
            self.blackboard.set(K.BEFORE_IMAGE, image)
        self.blackboard.set(K.SKELETON, skeleton)
        self.blackboard.set(K.SKELETON_ERROR, error)
        tally = get_or(self.blackboard, K.TALLY, None)
        if tally is not None and error:
            tally.skeleton_error = error
        if self._channel is not None:
            self._channel.publish(CameraImageUpdate(image_rgb=image, stamp_s=self._clock()))
            if skeleton is not None:
                self._channel.publish(SkeletonUpdate(garment_index=job.index, skeleton=skeleton))
        if skeleton is None:
            _log.warning("garment %d: skeleton extraction failed: %s", job.index, error)
            self.feedback_message = f"no skeleton: {error}"
        else:
            self.feedback_message = f"skeleton with {len(skeleton.nodes)} nodes"
        return Status.SUCCESS


class CaptureImage(WorkerBehaviour):
    """Captures one camera image into ``key`` (the "after" image of a garment) and shows it.

    Writes: ``key`` (default ``AFTER_IMAGE``), ``CAMERA_IMAGE``.
    """

    def __init__(
        self,
        name: str = "Capture image",
        *,
        backend: ExecutionBackend | None,
        channel: OperatorChannel | None,
        clock: Clock,
        key: str = K.AFTER_IMAGE,
    ) -> None:
        super().__init__(name=name)
        self._backend = backend
        self._channel = channel
        self._clock = clock
        self._key = key
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(self.blackboard, writes=(key, K.CAMERA_IMAGE))

    def setup(self, **kwargs: Any) -> None:
        if self._backend is None:
            raise FoldtreeError(f"{self.name!r} needs an execution backend")
        super().setup(**kwargs)

    def start_work(self) -> Callable[[], Any]:
        backend = self._backend
        if backend is None:
            raise FoldtreeError(f"{self.name!r} has no execution backend")
        return backend.capture_image

    def poll_running(self) -> str:
        return "capturing image"

    def on_done(self, result: Any) -> Status:
        self.blackboard.set(self._key, result)
        self.blackboard.set(K.CAMERA_IMAGE, result)
        if self._channel is not None:
            self._channel.publish(CameraImageUpdate(image_rgb=result, stamp_s=self._clock()))
        self.feedback_message = "image captured"
        return Status.SUCCESS
