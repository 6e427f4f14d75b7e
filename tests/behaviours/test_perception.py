"""The perception leaves on the dry-run workcell: the camera image and the skeleton land on the
blackboard and are shown to the operator; a failed extraction is recorded, not a tree failure;
the operator's node moves are checked."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from py_trees.common import Status

from baxter.dry_run_backend import DryRunBackend
from behaviours import blackboard_keys as K
from behaviours.perception import CaptureAndExtract, CaptureImage, apply_move_node
from behaviours.workflow_state import GarmentTally
from plans.dialogue import CameraImageUpdate, Decision, DecisionKind, SkeletonUpdate
from skeleton.errors import FoldtreeError, InputError, SkeletonError
from skeleton.garment_classes import GarmentClass
from skeleton.graph import SkeletonGraph
from tests.behaviours.conftest import JOB
from tests.behaviours.leaf_rig import (
    FakeClock,
    ShowingChannel,
    board_client,
    run_to_end,
)


def _extractor(
    dry_run: DryRunBackend, channel: ShowingChannel, clock: FakeClock, **kwargs: object
) -> CaptureAndExtract:
    leaf = CaptureAndExtract(backend=dry_run, channel=channel, clock=clock, **kwargs)  # type: ignore[arg-type]
    leaf.setup()
    return leaf


def test_capture_and_extract_puts_image_and_skeleton_on_the_board_and_shows_both(
    dry_run: DryRunBackend, channel: ShowingChannel, fake_clock: FakeClock
) -> None:
    board = board_client([K.CURRENT_JOB, K.BEFORE_IMAGE, K.TALLY])
    board.set(K.CURRENT_JOB, JOB)
    board.set(K.TALLY, GarmentTally(JOB, plan_steps=2, started_s=0.0))
    leaf = _extractor(dry_run, channel, fake_clock)
    assert run_to_end(leaf) == Status.SUCCESS
    reader = board_client([K.CAMERA_IMAGE, K.SKELETON, K.SKELETON_ERROR])
    image = reader.get(K.CAMERA_IMAGE)
    assert image.shape == (dry_run.camera().height, dry_run.camera().width, 3)
    assert board.get(K.BEFORE_IMAGE) is image  # the first image of the garment is its "before"
    skeleton: SkeletonGraph = reader.get(K.SKELETON)
    assert reader.get(K.SKELETON_ERROR) == ""
    assert {"left_sleeve_end", "right_sleeve_end"} <= {n.part for n in skeleton.nodes}
    assert leaf.feedback_message == f"skeleton with {len(skeleton.nodes)} nodes"
    (shown_image,) = channel.of_type(CameraImageUpdate)
    assert shown_image.image_rgb is image and shown_image.stamp_s == fake_clock()
    (shown,) = channel.of_type(SkeletonUpdate)
    assert shown.skeleton is skeleton and shown.garment_index == JOB.index


def test_a_failed_extraction_is_recorded_and_the_garment_goes_on(
    dry_run: DryRunBackend, channel: ShowingChannel, fake_clock: FakeClock
) -> None:
    def no_skeleton(image: np.ndarray, garment_class: GarmentClass) -> SkeletonGraph:
        raise SkeletonError("no garment found in the image")

    earlier = np.zeros((4, 4, 3), np.uint8)
    board = board_client([K.CURRENT_JOB, K.BEFORE_IMAGE, K.TALLY])
    board.set(K.CURRENT_JOB, JOB)
    board.set(K.BEFORE_IMAGE, earlier)  # a second capture of the same garment
    tally = GarmentTally(JOB, plan_steps=2, started_s=0.0)
    board.set(K.TALLY, tally)
    leaf = _extractor(dry_run, channel, fake_clock, extract=no_skeleton)
    assert run_to_end(leaf) == Status.SUCCESS
    reader = board_client([K.SKELETON, K.SKELETON_ERROR])
    assert reader.get(K.SKELETON) is None
    assert reader.get(K.SKELETON_ERROR) == "SkeletonError: no garment found in the image"
    assert tally.skeleton_error == reader.get(K.SKELETON_ERROR)
    assert board.get(K.BEFORE_IMAGE) is earlier  # kept
    assert leaf.feedback_message == "no skeleton: SkeletonError: no garment found in the image"
    assert channel.of_type(SkeletonUpdate) == [] and len(channel.of_type(CameraImageUpdate)) == 1


def test_preempted_extraction_writes_nothing_when_it_finishes_late(
    dry_run: DryRunBackend, channel: ShowingChannel, fake_clock: FakeClock
) -> None:
    gate, finished = threading.Event(), threading.Event()

    def slow(image: np.ndarray, garment_class: GarmentClass) -> SkeletonGraph:
        gate.wait(10.0)
        finished.set()
        raise SkeletonError("late")

    board = board_client([K.CURRENT_JOB, K.SKELETON_ERROR])
    board.set(K.CURRENT_JOB, JOB)
    board.set(K.SKELETON_ERROR, "untouched")
    leaf = _extractor(dry_run, channel, fake_clock, extract=slow)
    try:
        leaf.tick_once()
        assert leaf.status == Status.RUNNING
        assert leaf.feedback_message == "capturing image and extracting the skeleton"
        leaf.stop(Status.INVALID)
        gate.set()
        assert finished.wait(10.0)
    finally:
        leaf.shutdown()  # waits for the worker
    assert board.get(K.SKELETON_ERROR) == "untouched"
    assert channel.published == []


def test_capture_and_extract_needs_a_backend_and_a_channel(
    channel: ShowingChannel, fake_clock: FakeClock
) -> None:
    leaf = CaptureAndExtract(backend=None, channel=channel, clock=fake_clock)
    with pytest.raises(FoldtreeError, match="needs an execution backend"):
        leaf.setup()


def test_capture_image_writes_its_key_and_the_camera_image_and_shows_it(
    dry_run: DryRunBackend, channel: ShowingChannel, fake_clock: FakeClock
) -> None:
    leaf = CaptureImage(backend=dry_run, channel=channel, clock=fake_clock)
    leaf.setup()
    assert run_to_end(leaf) == Status.SUCCESS
    reader = board_client([K.AFTER_IMAGE, K.CAMERA_IMAGE])
    after = reader.get(K.AFTER_IMAGE)
    assert after is reader.get(K.CAMERA_IMAGE)
    assert np.array_equal(after, dry_run.capture_image())  # exact: the same rendered pixels
    assert leaf.feedback_message == "image captured"
    (shown,) = channel.of_type(CameraImageUpdate)
    assert shown.image_rgb is after


def test_capture_image_before_a_garment_is_laid_fails_saying_so(
    channel: ShowingChannel, fake_clock: FakeClock
) -> None:
    empty = DryRunBackend()
    leaf = CaptureImage(backend=empty, channel=channel, clock=fake_clock)
    leaf.setup()
    assert run_to_end(leaf) == Status.FAILURE
    assert "no garment has been laid yet" in leaf.feedback_message


def _skeleton(dry_run: DryRunBackend) -> SkeletonGraph:
    from behaviours.perception import default_extract

    return default_extract(dry_run.capture_image(), GarmentClass.SHORT_SLEEVE_TOP)


def test_move_node_moves_one_node_and_keeps_the_others(dry_run: DryRunBackend) -> None:
    skeleton = _skeleton(dry_run)
    moved = apply_move_node(
        skeleton, Decision(kind=DecisionKind.MOVE_NODE, seq=4, node_id=0, xy=(10.0, 20.0))
    )
    assert moved.node(0).xy == (10.0, 20.0)
    assert [n.xy for n in moved.nodes[1:]] == [n.xy for n in skeleton.nodes[1:]]


@pytest.mark.parametrize(
    ("node_id", "xy", "message"),
    [
        (None, (1.0, 1.0), "needs node_id and xy"),
        (0, None, "needs node_id and xy"),
        (999, (1.0, 1.0), "unknown node 999"),
        (0, (-1.0, 5.0), "outside the"),
        (0, (5.0, 1e6), "outside the"),
    ],
)
def test_a_bad_move_node_is_refused_naming_the_problem(
    dry_run: DryRunBackend,
    node_id: int | None,
    xy: tuple[float, float] | None,
    message: str,
) -> None:
    decision = Decision(kind=DecisionKind.MOVE_NODE, seq=4, node_id=node_id, xy=xy)
    with pytest.raises(InputError, match=message):
        apply_move_node(_skeleton(dry_run), decision)
