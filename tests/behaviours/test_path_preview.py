"""The trajectory preview: the planner's own gripper path of the action shown, planned in a
worker, one per change of the action, never a stale one."""

from __future__ import annotations

import time

import numpy as np
import pytest

from baxter.backend import FoldRequest
from baxter.dry_run_backend import DryRunBackend
from baxter.fold_preview import gripper_path
from behaviours.path_preview import PathPreviewer
from behaviours.workflow_state import ShownAction
from plans.dialogue import PathPreviewUpdate
from skeleton.camera import CameraModel


def _ready(previewer: PathPreviewer, timeout_s: float = 60.0) -> PathPreviewUpdate:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        update = previewer.poll()
        if update is not None:
            return update
        time.sleep(0.01)  # polling a worker's result, as the tick does
    raise AssertionError(f"no preview within {timeout_s} s")


@pytest.fixture
def backend() -> DryRunBackend:
    return DryRunBackend()


def _action(backend: DryRunBackend, *, lift_m: float = 0.12, dx_px: float = 0.0) -> ShownAction:
    cam = backend.camera()
    cx, cy = cam.width / 2, cam.height / 2
    return ShownAction(
        step=0,
        pick_node=3,
        place_node=7,
        pick_xy=(cx - 90.0 + dx_px, cy + 20.0),
        place_xy=(cx + 40.0, cy + 10.0),
        lift_height_m=lift_m,
    )


def test_the_preview_is_the_planner_s_path_through_the_middle_node(backend: DryRunBackend) -> None:
    previewer = PathPreviewer(backend)
    action = _action(backend)
    previewer.show(2, action)
    update = _ready(previewer)
    assert update.reachable and update.reason == ""
    assert (update.garment_index, update.step) == (2, 0)
    assert (update.pick_xy, update.place_xy) == (action.pick_xy, action.place_xy)

    cam = backend.camera()
    request = FoldRequest(
        p_world_pick=cam.pixel_to_table(action.pick_xy),
        p_world_place=cam.pixel_to_table(action.place_xy),
        lift_height_m=action.lift_height_m,
    )
    plan = backend.plan_fold(request)
    path = gripper_path(plan, backend.model)
    expected_xy = np.array([cam.world_to_pixel(p) for p in path.p_world_m])
    np.testing.assert_allclose(np.array(update.path_xy), expected_xy, atol=1e-6)
    assert update.arm == plan.arm and update.duration_s == pytest.approx(plan.duration_s)

    heights = np.array(update.height_m)
    xy = np.array(update.path_xy)
    # the tool comes down to the pick, rises to the middle node's height, comes down at the place
    d_pick = np.linalg.norm(xy - action.pick_xy, axis=1)
    d_place = np.linalg.norm(xy - action.place_xy, axis=1)
    i_pick, i_place = int(np.argmin(d_pick)), int(np.argmin(d_place))
    assert i_pick < i_place
    assert d_pick[i_pick] < 6 and d_place[i_place] < 6  # px: within the sampling of the path
    assert heights[i_pick] < 0.04 and heights[i_place] < 0.04
    carried = heights[i_pick : i_place + 1]
    assert carried.max() == pytest.approx(action.lift_height_m, abs=0.02)


def test_one_preview_per_action_and_none_for_an_action_no_longer_shown(
    backend: DryRunBackend,
) -> None:
    previewer = PathPreviewer(backend)
    first = _action(backend)
    previewer.show(0, first)
    assert _ready(previewer).lift_height_m == first.lift_height_m
    previewer.show(0, first)  # the same action again: nothing new to plan or publish
    assert previewer.poll() is None and previewer.previews_planned == 1

    higher = _action(backend, lift_m=0.2)
    moved = _action(backend, lift_m=0.2, dx_px=15.0)
    previewer.show(0, higher)
    previewer.show(0, moved)  # changed again before the first preview was read
    update = _ready(previewer)
    assert update.pick_xy == moved.pick_xy and update.lift_height_m == 0.2
    assert previewer.poll() is None  # the preview of ``higher`` is never delivered


def test_an_unreachable_action_is_previewed_as_unreachable_with_the_planner_s_reason(
    backend: DryRunBackend,
) -> None:
    previewer = PathPreviewer(backend)
    far = ShownAction(
        step=1,
        pick_node=None,
        place_node=None,
        pick_xy=(-4000.0, -3000.0),  # metres beyond the table, out of either arm's reach
        place_xy=(300.0, 240.0),
        lift_height_m=0.1,
    )
    previewer.show(0, far)
    update = _ready(previewer)
    assert not update.reachable
    assert update.reason and update.path_xy == () and update.height_m == ()


def test_a_backend_that_cannot_plan_gives_no_preview() -> None:
    class CameraOnly:
        def camera(self) -> CameraModel:
            return DryRunBackend().camera()

    previewer = PathPreviewer(CameraOnly())
    previewer.show(0, _action(DryRunBackend()))
    deadline = time.monotonic() + 30
    while previewer.planning:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    assert previewer.poll() is None
    previewer.close()
