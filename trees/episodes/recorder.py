"""The episode recorder: one MCAP file per garment repetition, written while the run goes on.

What it listens to: the backend's telemetry (joint states at the control rate, trajectories,
gripper events, grasps, camera frames, ground truth; on the backend's threads), and on the
tree's thread the updates the tree publishes, the decisions it receives, the tree's status
changes and each finished garment. Every listener only stamps the event on the run's clock and
queues it. A shipping thread hands the queue to the episode writer
(:class:`~trees.episodes.episode_writer.EpisodeWriter`), which turns the events into messages
for the current episode's file and, with ``--ros``, the live publisher. The writer runs in a
process of its own (:mod:`trees.episodes.writer_process`: its Python work would otherwise
hold the interpreter lock the simulation's thread needs); if that process cannot be started,
on the shipping thread.

Why the queue goes in batches (every :data:`DRAIN_PERIOD_S`) rather than per event: a thread
woken per event takes the interpreter lock from the simulation up to 120 times a second, and
each handover can stall the physics for a switch interval (5 ms): a PyBullet run with
recording took 1.46 times as long with per-event wakeups, 1.08 times with batches (one run
each, same machine and load).

Episodes: a garment's episode starts with the first update about it (``LayGarment`` prompts
before the stage lays it) and ends when the tree records its outcome; a STOP, Ctrl-C or a
failure ends the open one as ``stopped`` when the run closes.
"""

from __future__ import annotations

import collections
import logging
import threading
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from baxter.backend import Telemetry, TelemetryEvent
from behaviours.workflow_state import GarmentJob, GarmentOutcome
from plans.dialogue import CameraImageUpdate, Decision, OperatorUpdate
from trees.episodes.encoders import RunEncoder, prompt_doc
from trees.episodes.episode_writer import (
    EPISODES_DIR,
    EpisodeWriter,
    EpisodeWritten,
    Event,
    Sink,
    WriterSetup,
    episode_path,
)
from trees.episodes.topics import Topic
from trees.episodes.writer_process import WriterProcess, WriterProcessError

_log = logging.getLogger(__name__)

Clock = Callable[[], float]

#: How often the shipping thread takes the queued events [s] (see the module docstring).
DRAIN_PERIOD_S = 0.25
#: The most telemetry events queued before the backend's thread waits for the writer: a dry
#: run (or a simulation on a loaded machine) reports faster than the writer encodes, and an
#: unbounded queue grew by ~1,200 events (camera frames among them) per garment, to 5 GB in a
#: 500-garment run. The wait falls on the backend's thread (a worker), never on the tree's
#: tick; it ends when the writer has taken half the queue, when the recorder closes, or when
#: the writer is gone. A few seconds of telemetry at the control rate.
MAX_QUEUED_EVENTS = 2_000
#: How often a waiting backend thread looks again whether the writer is still there [s].
_RECHECK_S = 1.0


class EpisodeRecorder:
    """Records the episodes of one run (see the module docstring).

    Parameters
    ----------
    out_dir : the run's folder (episodes go to ``out_dir/episodes/``); ``None``: no files,
        only the sinks (``--ros --no-record``).
    jobs : the garments of the run, by ``GarmentJob.index``.
    plan_doc : the plan being replicated, as JSON.
    encoder : turns events into messages.
    telemetry : the backend's; its clock stamps every event (else the system clock does, and
        the camera images come from the tree's updates).
    own_process : write in a process of its own (else on the shipping thread).
    """

    def __init__(
        self,
        out_dir: Path | None,
        *,
        jobs: Sequence[GarmentJob],
        plan_doc: Mapping[str, Any],
        encoder: RunEncoder,
        telemetry: Telemetry | None,
        clock: Clock,
        sinks: Sequence[Sink] = (),
        run_doc: Mapping[str, Any] | None = None,
        own_process: bool = True,
    ) -> None:
        self._jobs = {j.index: j for j in jobs}
        self._clock = clock
        self._sinks = list(sinks)
        self._own_images = telemetry is None
        self._queue: collections.deque[Event] = collections.deque()
        self._room = threading.Condition()  # the writer took events: waiting telemetry may go on
        self._waiting = 0  # backend threads waiting for room (guarded by ``_room``)
        self.peak_queued = 0  # the most telemetry events the queue held
        self._closing = threading.Event()
        self._gone = threading.Event()  # the writer's process ended before the close
        self._current: int | None = None  # garment of the open episode (tick thread's view)
        self._finished: set[int] = set()
        self.written: list[EpisodeWritten] = []
        setup = WriterSetup(
            out_dir, tuple(jobs), dict(plan_doc), dict(run_doc or {}), encoder, self._own_images
        )
        self._process: WriterProcess | None = None
        self._local: EpisodeWriter | None = None
        if own_process:
            self._process = self._start_process(setup)
        if self._process is None:
            self._local = EpisodeWriter(setup, sink=self._to_sinks, on_written=self._written)
        self._thread = threading.Thread(target=self._drain, name="episode shipper", daemon=True)
        self._thread.start()
        self._put("latched", None)
        self._unsubscribe = telemetry.subscribe(self._on_telemetry) if telemetry else None

    def _start_process(self, setup: WriterSetup) -> WriterProcess | None:
        try:
            return WriterProcess(
                setup,
                sink=self._to_sinks if self._sinks else None,
                on_written=self._written,
                on_gone=self._writer_gone,
            )
        except WriterProcessError as exc:
            _log.warning("%s; writing the episodes in this process", exc)
            return None

    @property
    def errors(self) -> int:
        """Events that could not be recorded (the first few are logged)."""
        if self._process is not None:
            return self._process.errors
        return self._local.errors if self._local is not None else 0

    @property
    def writer_pid(self) -> int | None:
        """The writer process's id, while it has one."""
        return None if self._process is None else self._process.pid

    # -- listeners (any thread): stamp and queue -----------------------------------------------
    def _put(self, kind: str, payload: Any, stamp_s: float | None = None) -> None:
        self._queue.append((kind, self._clock() if stamp_s is None else stamp_s, payload))

    def _on_telemetry(self, event: TelemetryEvent) -> None:
        """A backend thread's event: queued once the writer has room (see
        :data:`MAX_QUEUED_EVENTS`)."""
        if len(self._queue) >= MAX_QUEUED_EVENTS:
            with self._room:
                self._waiting += 1
                try:
                    while not self._room.wait_for(self._has_room, timeout=_RECHECK_S):
                        pass
                finally:
                    self._waiting -= 1
        self._queue.append(("telemetry", event.stamp_s, event))
        self.peak_queued = max(self.peak_queued, len(self._queue))

    @property
    def backends_waiting(self) -> int:
        """How many backend threads wait for the writer to make room now."""
        return self._waiting

    def _has_room(self) -> bool:
        return (
            len(self._queue) < MAX_QUEUED_EVENTS // 2
            or self._closing.is_set()
            or self._gone.is_set()
            or not self._thread.is_alive()
        )

    def _wake_waiting(self) -> None:
        with self._room:
            self._room.notify_all()

    def on_update(self, update: OperatorUpdate) -> None:
        """The tree published ``update`` (tree thread)."""
        index = getattr(update, "garment_index", None)
        if (
            index is not None
            and index != self._current
            and index in self._jobs
            and index not in self._finished
        ):
            if self._current is not None:
                self._put("end", None)
            self._current = index
            self._put("begin", index)
        if isinstance(update, CameraImageUpdate) and not self._own_images:
            return  # the backend reports its captures, stamped at the capture
        self._put("update", update)

    def on_decision(self, decision: Decision) -> None:
        """The tree received ``decision`` (tree thread)."""
        self._put("decision", decision)

    def on_tree_status(self, doc: Mapping[str, Any]) -> None:
        """The tree's node statuses changed (tree thread)."""
        self._put("tree", dict(doc))

    def on_garment_done(self, outcome: GarmentOutcome) -> None:
        """The tree recorded ``outcome``: its episode ends (tree thread)."""
        self._finished.add(outcome.job.index)
        if self._current == outcome.job.index:
            self._current = None
            self._put("end", outcome)

    def close(self, *, timeout_s: float = 60.0) -> list[EpisodeWritten]:
        """Stop listening, end the open episode (as stopped), write out what is queued."""
        if self._unsubscribe is not None:
            self._unsubscribe()
            self._unsubscribe = None
        if self._thread.is_alive():
            if self._current is not None:
                self._current = None
                self._put("end", None)
            self._closing.set()
            self._wake_waiting()
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                _log.error("the episode recorder did not finish writing within %.0f s", timeout_s)
        if self._process is not None and not self._process.close(timeout_s):
            _log.error("the episode writer did not finish within %.0f s", timeout_s)
        return list(self.written)

    # -- the shipping thread -------------------------------------------------------------------
    def _drain(self) -> None:
        try:
            while True:
                closing = self._closing.wait(DRAIN_PERIOD_S)
                batch = [self._queue.popleft() for _ in range(len(self._queue))]
                if self._waiting:
                    self._wake_waiting()
                if batch:
                    self._ship(batch)
                if closing and not self._queue:
                    return
        finally:
            self._wake_waiting()  # nobody waits on a writer that is gone

    def _ship(self, batch: list[Event]) -> None:
        if self._local is not None:
            self._local.write(batch)
        elif (
            self._process is not None and not self._gone.is_set() and not self._process.send(batch)
        ):
            self._writer_gone("the episode writer's process is gone")

    def _writer_gone(self, reason: str) -> None:
        if not self._gone.is_set():
            self._gone.set()
            _log.error("%s: the rest of this run is not recorded", reason)
            self._wake_waiting()

    def _written(self, written: EpisodeWritten) -> None:
        self.written.append(written)

    def _to_sinks(self, topic: Topic, log_ns: int, payload: bytes) -> None:
        for sink in self._sinks:
            sink(topic, log_ns, payload)


def tree_status_doc(snapshot: Any) -> dict[str, Any]:
    """A :class:`~trees.tree_monitor.TickSnapshot` as the ``/tree/status`` document."""
    return {
        "tick": snapshot.tick,
        "root_status": snapshot.root_status,
        "tip": snapshot.tip,
        "tip_feedback": snapshot.tip_feedback,
        "statuses": dict(snapshot.statuses),
        "feedback": dict(snapshot.feedback),
    }


__all__ = [
    "EPISODES_DIR",
    "EpisodeRecorder",
    "EpisodeWritten",
    "Sink",
    "episode_path",
    "prompt_doc",
    "tree_status_doc",
]
