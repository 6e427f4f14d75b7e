"""The run loop's one hook into recording: :func:`record_run`.

What it wires: an :class:`~trees.episodes.recorder.EpisodeRecorder` on the backend's
telemetry and clock, listening to the tree's channel (a pass-through
:class:`~trees.decision_recorder.RecordingChannel`), its status changes (the
:class:`~trees.tree_monitor.TreeMonitor`) and its finished garments; the live publisher with
``--ros``. And SIGTERM: it becomes the operator's STOP, like Ctrl-C, so that a terminated run
brakes the robot, ends the open episode and writes its files (a second one aborts).
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from baxter.backend import ExecutionBackend, Telemetry
from baxter.link_frames import default_link_frames
from behaviours.operator_channel import OperatorChannel
from behaviours.workflow_state import GarmentJob, GarmentOutcome
from trees.decision_recorder import RecordingChannel
from trees.episodes.encoders import RunEncoder
from trees.episodes.options import RecordingOptions
from trees.episodes.recorder import EpisodeRecorder, EpisodeWritten, Sink, tree_status_doc
from trees.tree_monitor import TreeMonitor

_log = logging.getLogger(__name__)


class RunRecording:
    """What the run loop calls; every method is a no-op when nothing is recorded."""

    def __init__(self, recorder: EpisodeRecorder | None) -> None:
        self.recorder = recorder

    def wrap(self, channel: OperatorChannel) -> OperatorChannel:
        """``channel`` as the tree should use it: its updates and decisions recorded."""
        rec = self.recorder
        if rec is None:
            return channel
        return RecordingChannel(channel, on_decision=rec.on_decision, on_update=rec.on_update)

    def watch_tree(self, monitor: TreeMonitor) -> None:
        rec = self.recorder
        if rec is not None:
            monitor.add_change_listener(lambda _text: _tree_changed(rec, monitor))

    def garment_done(self, outcome: GarmentOutcome) -> None:
        if self.recorder is not None:
            self.recorder.on_garment_done(outcome)

    @property
    def written(self) -> list[EpisodeWritten]:
        return [] if self.recorder is None else list(self.recorder.written)


def _tree_changed(recorder: EpisodeRecorder, monitor: TreeMonitor) -> None:
    snapshot = monitor.latest()
    if snapshot is not None:
        recorder.on_tree_status(tree_status_doc(snapshot))


def telemetry_of(backend: ExecutionBackend) -> Telemetry | None:
    telemetry = getattr(backend, "telemetry", None)
    return telemetry if isinstance(telemetry, Telemetry) else None


@contextlib.contextmanager
def record_run(
    options: RecordingOptions,
    *,
    out_dir: Path,
    backend: ExecutionBackend,
    jobs: Sequence[GarmentJob],
    plan_doc: dict[str, object],
    run_doc: dict[str, object] | None = None,
) -> Iterator[RunRecording]:
    """Record the run for the duration of the block (see the module docstring)."""
    with contextlib.ExitStack() as stack:
        if not options.active:
            yield RunRecording(None)
            return
        telemetry = telemetry_of(backend)
        sinks: list[Sink] = []
        if options.ros:
            from trees.episodes.live import LivePublisher

            live = LivePublisher(simulated_clock=bool(telemetry and telemetry.simulated))
            stack.callback(live.close)
            sinks.append(live)
        encoder = RunEncoder(camera=backend.camera(), frames=default_link_frames(), options=options)
        recorder = EpisodeRecorder(
            out_dir if options.record else None,
            jobs=jobs,
            plan_doc=plan_doc,
            encoder=encoder,
            telemetry=telemetry,
            clock=telemetry.now_s if telemetry is not None else time.time,
            sinks=sinks,
            run_doc=run_doc,
        )
        stack.callback(recorder.close)
        if telemetry is not None:
            telemetry.request_camera(options.camera_rate_hz, scale=options.stream_scale)
            stack.callback(telemetry.request_camera, None)
        yield RunRecording(recorder)
