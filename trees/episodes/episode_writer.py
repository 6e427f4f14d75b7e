"""The episode writer: the run's stamped events in, episode files and messages out.

Why apart from the recorder: the recorder listens on the run's threads and only queues; this
is the work behind it (encoding every message, compressing, writing), which runs in a process
of its own (:mod:`trees.episodes.writer_process`) so that it never holds the simulation's
interpreter lock. It knows nothing of threads or processes: it is handed the events in the
order they were stamped and keeps the state an episode needs (the open file, the prompt
last shown, the steps reset).

Episodes: a garment's episode starts with its ``begin`` event (the first update about it)
and ends with its ``end`` event (the outcome recorded, or ``None``: stopped). Log times never
decrease within a file (events stamped on two threads can cross by a few steps; such a
message is logged at its predecessor's time, its header keeps its own stamp).
"""

from __future__ import annotations

import logging
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from behaviours.workflow_state import GarmentJob, GarmentOutcome
from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptUpdate, ProposalUpdate
from trees.episodes.encoders import Message, RunEncoder, to_ns
from trees.episodes.episode_file import EpisodeFile
from trees.episodes.topics import Topic

_log = logging.getLogger(__name__)

#: sink(topic, log_time_ns, payload): where messages go besides the episode file
Sink = Callable[[Topic, int, bytes], None]
#: one stamped event: its kind, its stamp on the run's clock [s], what it carries
Event = tuple[str, float, Any]

EPISODES_DIR = "episodes"
#: Faults reported with their tracebacks; the rest are only counted.
MAX_FAULTS_REPORTED = 3


def log_fault(kind: str, trace: str) -> None:
    """Log an event the writer could not record (wherever the writer runs, the run's log
    says so: a writer in a process of its own sends its faults to the run)."""
    _log.error("episode recorder: could not record a %s event:\n%s", kind, trace)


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


@dataclass(frozen=True)
class WriterSetup:
    """What a writer needs to know of its run (sent once to the writer's process).

    ``out_dir``: the run's folder (``None``: no files, only the sink); ``own_images``: the
    camera images come from the tree's updates (no backend telemetry reports them)."""

    out_dir: Path | None
    jobs: tuple[GarmentJob, ...]
    plan_doc: Mapping[str, Any]
    run_doc: Mapping[str, Any]
    encoder: RunEncoder
    own_images: bool


class EpisodeWriter:
    """Turns one run's events into its episode files (see the module docstring).

    ``sink`` is given every message as well (the live ROS 2 view); ``on_written`` each
    finished episode.
    """

    def __init__(
        self,
        setup: WriterSetup,
        *,
        sink: Sink | None = None,
        on_written: Callable[[EpisodeWritten], None] = lambda _w: None,
        on_fault: Callable[[str, str], None] = log_fault,
    ) -> None:
        self._setup = setup
        self._jobs = {j.index: j for j in setup.jobs}
        self._encoder = setup.encoder
        self._sink = sink
        self._on_written = on_written
        self._on_fault = on_fault
        self._file: EpisodeFile | None = None
        self._file_job: GarmentJob | None = None
        self._last_ns = 0
        self._prompt: PromptUpdate | None = None
        self._shown: ProposalUpdate | None = None
        self._reset_steps: set[int] = set()
        self.errors = 0

    def write(self, events: Sequence[Event]) -> None:
        """Handle ``events``; a fault in one is counted (the first few handed to ``on_fault``
        with their tracebacks), never raised: a recording fault must not end the run."""
        for kind, stamp_s, payload in events:
            try:
                self._handle(kind, to_ns(stamp_s), payload)
            except Exception as exc:
                self.errors += 1
                if self.errors <= MAX_FAULTS_REPORTED:
                    self._on_fault(kind, "".join(traceback.format_exception(exc)))

    def _handle(self, kind: str, stamp: int, payload: Any) -> None:
        enc = self._encoder
        if kind == "telemetry":
            self._emit(enc.telemetry(payload))
        elif kind == "update":
            self._on_shown(payload)
            self._emit(enc.update(payload, stamp, images=self._setup.own_images))
        elif kind == "decision":
            self._emit(
                [enc.decision(payload, self._prompt, stamp), *self._step_outcome(payload, stamp)]
            )
        elif kind == "tree":
            self._emit([enc.tree_status(payload, stamp)])
        elif kind == "begin":
            self._begin(self._jobs[payload], stamp)
        elif kind == "end":
            self._end(payload, stamp)
        elif kind == "latched":
            self._emit(enc.latched(stamp), files=False)
        else:
            raise ValueError(f"unknown event kind {kind!r}")

    def _emit(self, messages: Sequence[Message], *, files: bool = True) -> None:
        for topic, stamp, payload in messages:
            log_ns = max(stamp, self._last_ns)
            self._last_ns = log_ns
            if files and self._file is not None:
                self._file.write(topic, log_ns, payload)
            if self._sink is not None:
                self._sink(topic, log_ns, payload)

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
        if self._setup.out_dir is not None:
            self._file = EpisodeFile(episode_path(self._setup.out_dir, job.index))
        self._file_job = job
        self._prompt = self._shown = None
        self._reset_steps = set()
        self._emit(self._encoder.latched(stamp))
        doc = {
            "event": "begin",
            "job": job.to_json_dict(),
            "plan": dict(self._setup.plan_doc),
            "run": dict(self._setup.run_doc),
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
            "plan": str(self._setup.plan_doc.get("name", "")),
            "stopped": "true" if outcome is None else "false",
        }
        size = file.close(meta)
        span = 0.0 if file.first_ns is None else (file.last_ns - file.first_ns) / 1e9
        written = EpisodeWritten(job.index, file.path, size, file.messages, span, outcome is None)
        _log.info(
            "episode %s: %d messages, %d bytes, %.1f s", file.path.name, file.messages, size, span
        )
        self._on_written(written)


__all__ = [
    "EPISODES_DIR",
    "EpisodeWriter",
    "EpisodeWritten",
    "Event",
    "Sink",
    "WriterSetup",
    "episode_path",
    "log_fault",
]
