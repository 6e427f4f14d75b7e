"""The episode recorder: one MCAP file per garment repetition, written while the run goes on.

What it listens to: the backend's telemetry (joint states at the control rate, trajectories,
gripper events, grasps, camera frames, ground truth; on the backend's threads), and on the
tree's thread the updates the tree publishes, the decisions it receives, the tree's status
changes and each finished garment. Every listener only stamps the event on the run's clock and
queues it; a writer thread turns the events into messages (:class:`RunEncoder`) and hands them
to the sinks: the current episode's file and, with ``--ros``, the live publisher.

Why the writer takes the queue in batches (every :data:`DRAIN_PERIOD_S`) rather than waking
for each event: a thread woken per event takes the interpreter lock from the simulation up to
120 times a second, and each handover can stall the physics for a switch interval (5 ms):
a PyBullet run with recording took 1.46 times as long with per-event wakeups, 1.08 times
with batches (one run each, same machine and load).

Episodes: a garment's episode starts with the first update about it (``LayGarment`` prompts
before the stage lays it) and ends when the tree records its outcome; a STOP, Ctrl-C or a
failure ends the open one as ``stopped`` when the run closes. Log times never decrease within a
file (events stamped on two threads can cross by a few steps; such a message is logged at its
predecessor's time, its header keeps its own stamp).
"""

from __future__ import annotations

import collections
import logging
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baxter.backend import Telemetry, TelemetryEvent
from behaviours.workflow_state import GarmentJob, GarmentOutcome
from plans.dialogue import (
    CameraImageUpdate,
    Decision,
    DecisionKind,
    OperatorUpdate,
    PromptUpdate,
    ProposalUpdate,
)
from trees.episodes.encoders import Message, RunEncoder, prompt_doc, to_ns
from trees.episodes.episode_file import EpisodeFile
from trees.episodes.topics import Topic

_log = logging.getLogger(__name__)

#: sink(topic, log_time_ns, payload): where messages go besides the episode file
Sink = Callable[[Topic, int, bytes], None]
Clock = Callable[[], float]

EPISODES_DIR = "episodes"

#: How often the writer thread takes the queued events [s] (see the module docstring).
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


def episode_path(out_dir: Path, garment_index: int) -> Path:
    return out_dir / EPISODES_DIR / f"episode_{garment_index:04d}.mcap"


@dataclass(frozen=True)
class EpisodeWritten:
    """A finished episode file: its garment, size [bytes], messages and span [s]."""

    garment_index: int
    path: Path
    bytes: int
    messages: int
    duration_s: float
    stopped: bool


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
    ) -> None:
        self._out_dir = out_dir
        self._jobs = {j.index: j for j in jobs}
        self._plan_doc = dict(plan_doc)
        self._run_doc = dict(run_doc or {})
        self._encoder = encoder
        self._clock = clock
        self._sinks = list(sinks)
        self._own_images = telemetry is None
        self._queue: collections.deque[tuple[str, float, Any]] = collections.deque()
        self._room = threading.Condition()  # the writer took events: waiting telemetry may go on
        self._waiting = 0  # backend threads waiting for room (guarded by ``_room``)
        self.peak_queued = 0  # the most telemetry events the queue held
        self._closing = threading.Event()
        self._current: int | None = None  # garment of the open episode (tick thread's view)
        self._finished: set[int] = set()
        self._file: EpisodeFile | None = None
        self._file_job: GarmentJob | None = None
        self._last_ns = 0
        self._prompt: PromptUpdate | None = None
        self._shown: ProposalUpdate | None = None
        self._reset_steps: set[int] = set()
        self.written: list[EpisodeWritten] = []
        self.errors = 0
        self._thread = threading.Thread(target=self._drain, name="episode recorder", daemon=True)
        self._thread.start()
        self._put("latched", None)
        self._unsubscribe = telemetry.subscribe(self._on_telemetry) if telemetry else None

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
            self._put("begin", self._jobs[index])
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
        return list(self.written)

    # -- the writer thread ---------------------------------------------------------------------
    def _drain(self) -> None:
        try:
            while True:
                closing = self._closing.wait(DRAIN_PERIOD_S)
                while self._queue:
                    self._write(*self._queue.popleft())
                    if self._waiting and len(self._queue) < MAX_QUEUED_EVENTS // 2:
                        self._wake_waiting()
                if closing:
                    return
        finally:
            self._wake_waiting()  # nobody waits on a writer that is gone

    def _write(self, kind: str, stamp_s: float, payload: Any) -> None:
        try:
            self._handle(kind, to_ns(stamp_s), payload)
        except Exception:  # a recording fault must not end the run; the first few are logged
            self.errors += 1
            if self.errors <= 3:
                _log.exception("episode recorder: could not record a %s event", kind)

    def _handle(self, kind: str, stamp: int, payload: Any) -> None:
        enc = self._encoder
        if kind == "telemetry":
            self._emit(enc.telemetry(payload))
        elif kind == "update":
            self._on_shown(payload)
            self._emit(enc.update(payload, stamp, images=self._own_images))
        elif kind == "decision":
            self._emit(
                [enc.decision(payload, self._prompt, stamp), *self._step_outcome(payload, stamp)]
            )
        elif kind == "tree":
            self._emit([enc.tree_status(payload, stamp)])
        elif kind == "begin":
            self._begin(payload, stamp)
        elif kind == "end":
            self._end(payload, stamp)
        elif kind == "latched":
            self._emit(enc.latched(stamp), files=False)

    def _emit(self, messages: Sequence[Message], *, files: bool = True) -> None:
        for topic, stamp, payload in messages:
            log_ns = max(stamp, self._last_ns)
            self._last_ns = log_ns
            if files and self._file is not None:
                self._file.write(topic, log_ns, payload)
            for sink in self._sinks:
                sink(topic, log_ns, payload)

    def _on_shown(self, update: OperatorUpdate) -> None:
        if isinstance(update, PromptUpdate):
            self._prompt = update
        elif isinstance(update, ProposalUpdate):
            self._shown = update

    def _step_outcome(self, decision: Decision, stamp: int) -> list[Message]:
        """Table I's outcome of a step, when a decision settles it: sent unchanged, reset and
        redefined, or (for the whole garment) the representation rejected."""
        shown = self._shown
        if decision.kind == DecisionKind.RESET_ACTION and shown is not None:
            self._reset_steps.add(shown.step)
            return []
        if decision.kind == DecisionKind.REJECT_REPRESENTATION:
            doc: dict[str, Any] = {"step": None, "outcome": "representation_rejected"}
        elif decision.kind == DecisionKind.SEND_ACTION_TO_ROBOT and shown is not None:
            redefined = shown.step in self._reset_steps or shown.source != "proposal"
            doc = {
                "step": shown.step,
                "outcome": "reset_and_redefined" if redefined else "accepted_unchanged",
                "action": self._encoder.proposal_doc(shown),
            }
        else:
            return []
        doc["garment_index"] = self._file_job.index if self._file_job else None
        return [self._encoder.step_outcome(doc, stamp)]

    def _begin(self, job: GarmentJob, stamp: int) -> None:
        if self._out_dir is not None:
            self._file = EpisodeFile(episode_path(self._out_dir, job.index))
        self._file_job = job
        self._prompt = self._shown = None
        self._reset_steps = set()
        self._emit(self._encoder.latched(stamp))
        doc = {
            "event": "begin",
            "job": job.to_json_dict(),
            "plan": self._plan_doc,
            "run": self._run_doc,
        }
        self._emit([self._encoder.episode(doc, stamp)])

    def _end(self, outcome: GarmentOutcome | None, stamp: int) -> None:
        job = self._file_job
        if job is None:
            return
        doc: dict[str, Any] = {
            "event": "end",
            "garment_index": job.index,
            "stopped": outcome is None,
        }
        if outcome is not None:
            doc["outcome"] = self._encoder.outcome_doc(outcome)
        self._emit([self._encoder.episode(doc, stamp)])
        file, self._file, self._file_job = self._file, None, None
        if file is None:
            return
        meta = {
            "garment_index": str(job.index),
            "garment_class": job.garment_class.value,
            "item": job.item,
            "repeat": str(job.repeat),
            "plan": str(self._plan_doc.get("name", "")),
            "stopped": "true" if outcome is None else "false",
        }
        size = file.close(meta)
        span = 0.0 if file.first_ns is None else (file.last_ns - file.first_ns) / 1e9
        self.written.append(
            EpisodeWritten(job.index, file.path, size, file.messages, span, outcome is None)
        )
        _log.info(
            "episode %s: %d messages, %d bytes, %.1f s", file.path.name, file.messages, size, span
        )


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
    "EpisodeRecorder",
    "EpisodeWritten",
    "Sink",
    "episode_path",
    "prompt_doc",
    "tree_status_doc",
]
