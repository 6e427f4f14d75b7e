"""Leaves that run blocking work (camera, skeleton extraction, robot motion) off the tick.

Why: a tick must never block, yet capturing an image, extracting a skeleton or executing a fold
takes from milliseconds to tens of seconds. A :class:`WorkerBehaviour` submits the work to its own
single-thread executor in ``initialise()``, reports RUNNING while the future is pending, and
turns the result (or a :class:`~skeleton.errors.FoldtreeError`) into a status in ``update()``.
The future is the one lock-guarded handoff between the worker thread and the tree.
"""

from __future__ import annotations

import concurrent.futures
import logging
from collections.abc import Callable, Iterable
from typing import Any

import py_trees
from py_trees.common import Access, Status

from skeleton.errors import FoldtreeError

_log = logging.getLogger(__name__)

#: How long shutdown waits for work still running [s] (planning is bounded well below it).
SHUTDOWN_WAIT_S = 10.0


def register_keys(
    client: py_trees.blackboard.Client,
    *,
    reads: Iterable[str] = (),
    writes: Iterable[str] = (),
) -> None:
    """Register blackboard keys on a client (write access also allows reading)."""
    for key in reads:
        client.register_key(key=key, access=Access.READ)
    for key in writes:
        client.register_key(key=key, access=Access.WRITE)


def get_or(client: py_trees.blackboard.Client, key: str, default: Any) -> Any:
    """The value of ``key``, or ``default`` when it has not been written yet."""
    return client.get(key) if client.exists(key) else default


class WorkerBehaviour(py_trees.behaviour.Behaviour):
    """Base of leaves whose work runs in a worker thread.

    Subclasses implement :meth:`start_work` (called from ``initialise()``, returns the callable to
    run in the worker), :meth:`on_done` and optionally :meth:`on_error`, :meth:`poll_running`
    (called on every RUNNING tick) and :meth:`cancel_work` (called when preempted).
    """

    def __init__(self, name: str) -> None:
        super().__init__(name=name)
        self._executor: concurrent.futures.ThreadPoolExecutor | None = None
        self._future: concurrent.futures.Future[Any] | None = None

    # -- py_trees lifecycle ----------------------------------------------------------------
    def setup(self, **kwargs: Any) -> None:
        if self._executor is None:
            self._executor = concurrent.futures.ThreadPoolExecutor(
                max_workers=1, thread_name_prefix=f"foldtree-{self.name}"
            )

    def initialise(self) -> None:
        if self._executor is None:
            raise FoldtreeError(
                f"behaviour {self.name!r} was ticked before setup(); call tree.setup() first"
            )
        work = self.start_work()
        self._future = self._executor.submit(work)

    def update(self) -> Status:
        future = self._future
        if future is None:
            self.feedback_message = "no work was started"
            return Status.FAILURE
        if not future.done():
            self.feedback_message = self.poll_running()
            return Status.RUNNING
        try:
            result = future.result()
        except FoldtreeError as exc:
            self.poll_running()
            return self.on_error(exc)
        except Exception as exc:  # a bug or exhaustion in the work: the run ends, reported
            _log.exception("%s: the work failed unexpectedly", self.name)
            self.poll_running()
            return self.on_error(
                FoldtreeError(f"{self.name}: unexpected {type(exc).__name__}: {exc}")
            )
        self.poll_running()
        return self.on_done(result)

    def terminate(self, new_status: Status) -> None:
        future = self._future
        if new_status == Status.INVALID and future is not None and not future.done():
            self.cancel_work()
            future.cancel()
        self._future = None

    def shutdown(self) -> None:
        """Stop the worker; waits at most :data:`SHUTDOWN_WAIT_S` for work still running."""
        if self._executor is not None:
            future = self._future
            if future is not None and not future.done():
                self.cancel_work()
            self._executor.shutdown(wait=False, cancel_futures=True)
            if future is not None and not future.done():
                try:
                    future.exception(timeout=SHUTDOWN_WAIT_S)
                except (concurrent.futures.TimeoutError, concurrent.futures.CancelledError):
                    _log.warning(
                        "%s: work still running %.0f s after shutdown; leaving it",
                        self.name,
                        SHUTDOWN_WAIT_S,
                    )
            self._executor = None

    # -- for subclasses ---------------------------------------------------------------------
    def start_work(self) -> Callable[[], Any]:
        raise NotImplementedError

    def on_done(self, result: Any) -> Status:
        raise NotImplementedError

    def on_error(self, error: FoldtreeError) -> Status:
        self.feedback_message = f"failed: {error}"
        return Status.FAILURE

    def poll_running(self) -> str:
        return "working"

    def cancel_work(self) -> None:
        """Ask the work to stop early (the default cannot)."""

    @property
    def future(self) -> concurrent.futures.Future[Any] | None:
        return self._future
