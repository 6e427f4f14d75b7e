"""The trajectory preview of the action shown, planned beside the tick.

Why a helper of the waits rather than a leaf: the action shown changes while the operator
decides (a new lift height, a redefined action), and each change needs a new preview; the
waits that show actions ask for one whenever the action differs from the last previewed and
publish it, from the tick, once the worker has planned it. Planning (IK and ruckig, tens to
hundreds of milliseconds) never runs in the tick, and a preview of an action no longer shown
is dropped.
"""

from __future__ import annotations

import concurrent.futures
import logging
from typing import Any

from baxter.backend import FoldRequest
from baxter.errors import IKError, TrajectoryError
from baxter.fold_preview import preview_fold
from behaviours.workflow_state import ShownAction
from plans.dialogue import PathPreviewUpdate
from skeleton.graph import XY

_log = logging.getLogger(__name__)

_Key = tuple[int, int, XY, XY, float]


def _key(garment_index: int, action: ShownAction) -> _Key:
    return (garment_index, action.step, action.pick_xy, action.place_xy, action.lift_height_m)


class PathPreviewer:
    """Plans previews of ``backend``'s folds in one worker thread (see the module docstring)."""

    def __init__(self, backend: Any) -> None:
        self._backend = backend
        self._executor: concurrent.futures.ThreadPoolExecutor | None = None
        self._future: concurrent.futures.Future[PathPreviewUpdate | None] | None = None
        self._key: _Key | None = None
        self.previews_planned = 0

    def show(self, garment_index: int, action: ShownAction) -> None:
        """``action`` is shown now: plan its preview unless it is the one already previewed."""
        key = _key(garment_index, action)
        if key == self._key:
            return
        self._key = key
        if self._future is not None:
            self._future.cancel()
        if self._executor is None:
            self._executor = concurrent.futures.ThreadPoolExecutor(
                max_workers=1, thread_name_prefix="path preview"
            )
        self._future = self._executor.submit(self._preview, garment_index, action)

    @property
    def planning(self) -> bool:
        """Whether a preview is being planned."""
        return self._future is not None and not self._future.done()

    def poll(self) -> PathPreviewUpdate | None:
        """The preview of the action last shown, once, when it is ready."""
        future = self._future
        if future is None or not future.done() or future.cancelled():
            return None
        self._future = None
        try:
            return future.result()
        except Exception:  # a bug in planning must not end the wait; the fold plans again
            _log.exception("the trajectory preview failed")
            return None

    def close(self) -> None:
        """Stop the worker (a preview being planned is dropped); :meth:`show` starts anew."""
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
        self._future = None
        self._key = None

    def _preview(self, garment_index: int, action: ShownAction) -> PathPreviewUpdate | None:
        camera = self._backend.camera()
        request = FoldRequest(
            p_world_pick=camera.pixel_to_table(action.pick_xy),
            p_world_place=camera.pixel_to_table(action.place_xy),
            lift_height_m=action.lift_height_m,
        )
        try:
            path = preview_fold(self._backend, request)
        except (IKError, TrajectoryError) as exc:
            return _update(garment_index, action, reachable=False, reason=str(exc))
        if path is None:
            return None  # this backend cannot plan without moving
        self.previews_planned += 1
        return _update(
            garment_index,
            action,
            arm=path.arm,
            duration_s=path.duration_s,
            path_xy=tuple(camera.world_to_pixel(p) for p in path.p_world_m),
            height_m=tuple(float(z - camera.table_height_m) for z in path.p_world_m[:, 2]),
            phases=path.phases,
        )


def _update(
    garment_index: int,
    action: ShownAction,
    *,
    arm: str = "",
    duration_s: float = 0.0,
    path_xy: tuple[XY, ...] = (),
    height_m: tuple[float, ...] = (),
    phases: tuple[str, ...] = (),
    reachable: bool = True,
    reason: str = "",
) -> PathPreviewUpdate:
    return PathPreviewUpdate(
        garment_index=garment_index,
        step=action.step,
        pick_xy=action.pick_xy,
        place_xy=action.place_xy,
        lift_height_m=action.lift_height_m,
        arm=arm,
        duration_s=duration_s,
        path_xy=path_xy,
        height_m=height_m,
        phases=phases,
        reachable=reachable,
        reason=reason,
    )
