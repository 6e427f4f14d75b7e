"""R: performs the folding action through the execution backend, in a worker thread.

Why a worker with a stop event: a fold takes seconds to tens of seconds; the tick keeps polling
the operator, and when the stop branch preempts this leaf, ``terminate()`` sets the stop event so
the backend brakes smoothly within the joint limits (the stop branch then waits for rest).

Pixel points become table points through the backend's calibrated camera
(``CameraModel.pixel_to_table``). Execution failures (a fold that could not be planned, grasped
nothing or dropped the cloth) are recorded per action and the run goes on: they are never
counted as executed folds, and the paper leaves them out of its accuracies too.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from py_trees.common import Status

from baxter.backend import ExecutionBackend, FoldRequest, FoldResult
from behaviours import blackboard_keys as K
from behaviours.operator_channel import OperatorChannel
from behaviours.worker import WorkerBehaviour, get_or, register_keys
from behaviours.workflow_state import ExecutedAction, ShownAction
from plans.dialogue import ProgressUpdate, PromptUpdate, WaitingFor
from skeleton.errors import FoldtreeError

_log = logging.getLogger(__name__)


class ExecuteFold(WorkerBehaviour):
    """R: performs ``CURRENT_ACTION`` (from ``action_key``) and publishes its progress.

    Reads: ``action_key`` (default ``CURRENT_ACTION``), ``CURRENT_JOB``. Writes: ``TALLY``
    (executed actions), ``MOTION_FUTURE``.
    """

    def __init__(
        self,
        name: str = "Robot performs action",
        *,
        backend: ExecutionBackend | None,
        channel: OperatorChannel | None,
        action_key: str = K.CURRENT_ACTION,
    ) -> None:
        super().__init__(name=name)
        self._backend = backend
        self._channel = channel
        self._action_key = action_key
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._progress: tuple[str, float] | None = None
        self._published: tuple[str, float] | None = None
        self._action: ShownAction | None = None
        self._started = 0.0
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(
            self.blackboard,
            reads=(action_key, K.CURRENT_JOB),
            writes=(K.TALLY, K.MOTION_FUTURE),
        )

    def setup(self, **kwargs: Any) -> None:
        if self._backend is None or self._channel is None:
            raise FoldtreeError(f"{self.name!r} needs an execution backend and an operator channel")
        super().setup(**kwargs)

    def start_work(self) -> Callable[[], Any]:
        backend = self._backend
        if backend is None:
            raise FoldtreeError(f"{self.name!r} has no execution backend")
        action: ShownAction | None = get_or(self.blackboard, self._action_key, None)
        if action is None:
            raise FoldtreeError(f"{self.name!r}: there is no action to execute")
        self._action = action
        self._stop = threading.Event()
        stop = self._stop
        with self._lock:
            self._progress = ("planning", 0.0)
            self._published = None
        self._started = time.monotonic()
        job = self.blackboard.get(K.CURRENT_JOB)
        if self._channel is not None:
            self._channel.publish(
                PromptUpdate(
                    garment_index=job.index,
                    step=action.step,
                    waiting_for=WaitingFor.NOTHING,
                    message=f"robot executing step {action.step}",
                )
            )

        def progress(phase: str, fraction: float) -> None:
            with self._lock:
                self._progress = (phase, float(fraction))

        def work() -> FoldResult:
            camera = backend.camera()
            request = FoldRequest(
                p_world_pick=camera.pixel_to_table(action.pick_xy),
                p_world_place=camera.pixel_to_table(action.place_xy),
                lift_height_m=action.lift_height_m,
            )
            return backend.execute_fold(request, progress=progress, stop=stop)

        return work

    def initialise(self) -> None:
        super().initialise()
        self.blackboard.set(K.MOTION_FUTURE, self.future)

    def poll_running(self) -> str:
        with self._lock:
            current = self._progress
        if current is None:
            return "executing"
        if current != self._published and self._channel is not None and self._action is not None:
            job = self.blackboard.get(K.CURRENT_JOB)
            self._channel.publish(
                ProgressUpdate(
                    garment_index=job.index,
                    step=self._action.step,
                    phase=current[0],
                    fraction=current[1],
                )
            )
            self._published = current
        step = self._action.step if self._action else "?"
        return f"executing step {step}: {current[0]} {current[1]:.0%}"

    def _record(self, executed: ExecutedAction) -> None:
        tally = get_or(self.blackboard, K.TALLY, None)
        if tally is not None:
            tally.executed.append(executed)

    def on_done(self, result: Any) -> Status:
        action = self._action
        if action is None:  # pragma: no cover - start_work always sets it
            raise FoldtreeError("motion finished without an action")
        fold: FoldResult = result
        self._record(
            ExecutedAction(
                action=action,
                completed=fold.completed,
                arm=fold.arm,
                duration_s=fold.duration_s,
                wall_time_s=time.monotonic() - self._started,
                error=fold.failure,
                failure=fold.failure,
                fold_iou=fold.fidelity_iou,
            )
        )
        if fold.failure:
            _log.warning("step %d: execution failure: %s", action.step, fold.failure)
            self.feedback_message = f"step {action.step} failed: {fold.failure}"
            return Status.SUCCESS
        self.feedback_message = (
            f"step {action.step} {'done' if fold.completed else 'stopped'} with the {fold.arm} "
            f"arm ({fold.duration_s:.1f} s trajectory)"
        )
        return Status.SUCCESS

    def on_error(self, error: FoldtreeError) -> Status:
        action = self._action
        if action is not None:
            reason = f"{type(error).__name__}: {error}"
            self._record(
                ExecutedAction(
                    action=action,
                    completed=False,
                    wall_time_s=time.monotonic() - self._started,
                    error=reason,
                    failure=f"could not be planned: {reason}",
                )
            )
        _log.warning("execution of step %s failed: %s", action.step if action else "?", error)
        self.feedback_message = f"execution failed (not counted, as in the paper): {error}"
        return Status.SUCCESS

    def cancel_work(self) -> None:
        _log.warning("%s preempted: braking", self.name)
        self._stop.set()
        if self._action is not None:
            # recorded now, on the tree's thread: the fold will not complete, and the garment's
            # partial result should show where the robot was interrupted
            self._record(
                ExecutedAction(
                    action=self._action,
                    completed=False,
                    wall_time_s=time.monotonic() - self._started,
                    error="stopped by the operator: braked before the end of the fold",
                )
            )
