"""ExecuteFold on the dry-run workcell (real IK and ruckig planning): the fold is recorded in the
garment's tally, its progress shown; an unplannable fold is recorded and the garment goes on;
preemption brakes the arm."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import time

import pytest
from py_trees.common import Status

from baxter.dry_run_backend import DryRunBackend
from behaviours import blackboard_keys as K
from behaviours.motion import ExecuteFold
from behaviours.workflow_state import GarmentTally, ShownAction
from plans.dialogue import ProgressUpdate, PromptUpdate, WaitingFor
from skeleton.errors import FoldtreeError
from tests.behaviours.conftest import JOB
from tests.behaviours.leaf_rig import ShowingChannel, board_client, run_to_end


def _sleeve_onto_chest(backend: DryRunBackend) -> ShownAction:
    parts = backend.lay_garment(JOB)
    return ShownAction(
        step=1,
        pick_node=None,
        place_node=None,
        pick_xy=parts["left_sleeve_end"],
        place_xy=parts["chest"],
        lift_height_m=0.12,
    )


def _start(backend: DryRunBackend, channel: ShowingChannel, action: ShownAction | None) -> tuple:
    board = board_client([K.CURRENT_ACTION, K.CURRENT_JOB, K.TALLY, K.MOTION_FUTURE])
    board.set(K.CURRENT_JOB, JOB)
    board.set(K.CURRENT_ACTION, action)
    tally = GarmentTally(JOB, plan_steps=2, started_s=0.0)
    board.set(K.TALLY, tally)
    leaf = ExecuteFold(backend=backend, channel=channel)
    leaf.setup()
    return leaf, board, tally


def test_a_fold_is_executed_recorded_and_its_progress_shown(
    dry_run: DryRunBackend, channel: ShowingChannel
) -> None:
    action = _sleeve_onto_chest(dry_run)
    leaf, board, tally = _start(dry_run, channel, action)
    assert run_to_end(leaf) == Status.SUCCESS
    (executed,) = tally.executed
    assert executed.action == action and executed.completed and executed.error == ""
    assert executed.arm in ("left", "right") and executed.duration_s > 0
    assert leaf.feedback_message.startswith(f"step 1 done with the {executed.arm} arm")
    future = board.get(K.MOTION_FUTURE)
    assert isinstance(future, concurrent.futures.Future) and future.result().completed
    (prompt,) = channel.of_type(PromptUpdate)
    assert prompt.waiting_for is WaitingFor.NOTHING and prompt.step == 1
    assert prompt.message == "robot executing step 1"
    phases = [u.phase for u in channel.of_type(ProgressUpdate)]
    assert phases[0] == "planning" and phases[-1] == "done"
    assert all(
        u.step == 1 and u.garment_index == JOB.index for u in channel.of_type(ProgressUpdate)
    )


def test_a_fold_that_grasps_nothing_is_an_execution_failure_not_an_executed_fold(
    dry_run: DryRunBackend, channel: ShowingChannel
) -> None:
    fold = _sleeve_onto_chest(dry_run)
    metres_per_px = dry_run.camera().metres_per_pixel_on_table()
    x, y = fold.pick_xy
    off_cloth = dataclasses.replace(fold, pick_xy=(x - 0.15 / metres_per_px, y))  # 15 cm off
    leaf, _, tally = _start(dry_run, channel, off_cloth)
    assert run_to_end(leaf) == Status.SUCCESS  # the garment goes on
    (executed,) = tally.executed
    assert executed.completed  # the arm moved all the way ...
    assert not executed.executed  # ... but folded nothing
    assert executed.failure.startswith("nothing grasped: the pick point is 0.1")
    assert executed.to_json_dict()["execution_failure"] == executed.failure
    assert leaf.feedback_message == f"step 1 failed: {executed.failure}"


def test_a_fold_that_cannot_be_planned_is_recorded_as_failed_and_the_garment_goes_on(
    dry_run: DryRunBackend, channel: ShowingChannel
) -> None:
    # a pick point at the image's far corner lies on the table far beyond Baxter's reach
    action = ShownAction(
        step=0,
        pick_node=None,
        place_node=None,
        pick_xy=(1.0, 1.0),
        place_xy=(2.0, 2.0),
        lift_height_m=0.1,
    )
    leaf, _, tally = _start(dry_run, channel, action)
    assert run_to_end(leaf) == Status.SUCCESS
    (executed,) = tally.executed
    assert not executed.completed and executed.error
    assert executed.failure == f"could not be planned: {executed.error}"
    assert not executed.executed
    assert leaf.feedback_message.startswith("execution failed")


def test_preempting_a_fold_brakes_the_arm_and_records_the_interrupted_fold(
    channel: ShowingChannel,
) -> None:
    slow = DryRunBackend(time_scale=1.0)  # walks the trajectory in real time
    action = _sleeve_onto_chest(slow)
    leaf, board, tally = _start(slow, channel, action)
    try:
        deadline = time.monotonic() + 30.0
        while not any(u.phase != "planning" for u in channel.of_type(ProgressUpdate)):
            assert time.monotonic() < deadline, "the arm never started moving"
            leaf.tick_once()
            assert leaf.status == Status.RUNNING
            time.sleep(0.001)
        future = board.get(K.MOTION_FUTURE)
        assert not future.done()
        leaf.stop(Status.INVALID)  # the stop branch preempts the fold
        fold = future.result(timeout=30.0)
    finally:
        leaf.shutdown()
    assert not fold.completed  # braked before the end of the trajectory
    (executed,) = tally.executed
    assert not executed.completed and "stopped by the operator" in executed.error
    assert executed.failure == ""  # stopped: neither executed nor an execution failure


def test_executing_without_an_action_is_an_error_naming_the_leaf(
    dry_run: DryRunBackend, channel: ShowingChannel
) -> None:
    leaf, _, tally = _start(dry_run, channel, None)
    try:
        with pytest.raises(FoldtreeError, match="there is no action to execute"):
            leaf.tick_once()
    finally:
        leaf.shutdown()
    assert tally.executed == []


def test_execute_fold_needs_a_backend_and_a_channel(channel: ShowingChannel) -> None:
    with pytest.raises(FoldtreeError, match="needs an execution backend"):
        ExecuteFold(backend=None, channel=channel).setup()
