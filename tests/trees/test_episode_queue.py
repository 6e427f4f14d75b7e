"""The episode recorder's queue stays bounded and never deadlocks.

A backend reports faster than the writer encodes (a dry run walks a trajectory in
microseconds), so the queue must push back on the backend's thread; and however the run ends
(the garments done, a STOP, SIGTERM: each closes the recorder), a backend thread waiting for
room must be let go. The writer is held by a sink that blocks until the test opens a gate,
so "the queue is full" is a state the test waits for, not a race it hopes to win.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from baxter.backend import JointStateSample, Telemetry
from baxter.dry_run_backend import workcell_camera
from baxter.link_frames import default_link_frames
from behaviours.workflow_state import GarmentJob
from skeleton.garment_classes import GarmentClass
from tests.trees.episode_checks import DEADLINE_S, wait_until
from trees.episodes.encoders import RunEncoder
from trees.episodes.options import RecordingOptions
from trees.episodes.recorder import MAX_QUEUED_EVENTS, EpisodeRecorder
from trees.episodes.topics import JOINT_STATES, Topic


class GatedSink:
    """Counts the joint states it is given; blocks the writer while the gate is shut."""

    def __init__(self) -> None:
        self.gate = threading.Event()
        self.joint_states = 0

    def __call__(self, topic: Topic, log_ns: int, payload: bytes) -> None:
        self.gate.wait()
        if topic == JOINT_STATES:
            self.joint_states += 1


class Backend(threading.Thread):
    """A backend thread reporting ``count`` joint states as fast as it can."""

    def __init__(self, telemetry: Telemetry, count: int) -> None:
        super().__init__(name="test backend", daemon=True)
        self._telemetry = telemetry
        self._count = count
        self.sent = 0

    def run(self) -> None:
        q = np.zeros(14)
        for i in range(self._count):
            self._telemetry.emit(JointStateSample(i * 0.01, q, q, (0.0, 0.0)))
            self.sent += 1


@pytest.fixture
def gated(tmp_path: Path) -> Iterator[tuple[EpisodeRecorder, Telemetry, GatedSink]]:
    clock = {"now_s": 0.0}
    telemetry = Telemetry(lambda: clock["now_s"], simulated=True)
    sink = GatedSink()
    job = GarmentJob(index=0, item="a", repeat=0, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    recorder = EpisodeRecorder(
        None,
        jobs=[job],
        plan_doc={"name": "p"},
        encoder=RunEncoder(
            camera=workcell_camera(), frames=default_link_frames(), options=RecordingOptions()
        ),
        telemetry=telemetry,
        clock=telemetry.now_s,
        sinks=[sink],
    )
    try:
        yield recorder, telemetry, sink
    finally:
        sink.gate.set()
        recorder.close(timeout_s=DEADLINE_S)


def _start_until_it_waits(recorder: EpisodeRecorder, telemetry: Telemetry) -> Backend:
    """A backend sending three queues' worth, once it waits for room (unbounded, it would
    send every event into the queue and end instead)."""
    backend = Backend(telemetry, 3 * MAX_QUEUED_EVENTS)
    backend.start()
    wait_until(
        lambda: recorder.backends_waiting == 1 or not backend.is_alive(), "the backend waits"
    )
    assert backend.is_alive(), "the backend queued every event while the writer was held"
    return backend


def test_a_backend_faster_than_the_writer_waits_at_the_bound(
    gated: tuple[EpisodeRecorder, Telemetry, GatedSink],
) -> None:
    recorder, telemetry, sink = gated
    backend = _start_until_it_waits(recorder, telemetry)
    assert backend.sent <= MAX_QUEUED_EVENTS
    assert recorder.peak_queued <= MAX_QUEUED_EVENTS
    sink.gate.set()
    backend.join(DEADLINE_S)
    assert not backend.is_alive()
    recorder.close(timeout_s=DEADLINE_S)
    assert recorder.peak_queued <= MAX_QUEUED_EVENTS
    assert sink.joint_states == 3 * MAX_QUEUED_EVENTS  # each one written, none dropped


def test_closing_lets_a_waiting_backend_go_while_the_writer_is_still_held(
    gated: tuple[EpisodeRecorder, Telemetry, GatedSink],
) -> None:
    recorder, telemetry, sink = gated
    backend = _start_until_it_waits(recorder, telemetry)
    queued_before_close = backend.sent  # it waits: nothing more is queued until the close
    # the run ends (done, STOP or SIGTERM all close the recorder) with the writer still busy
    closer = threading.Thread(target=recorder.close, kwargs={"timeout_s": DEADLINE_S})
    closer.start()
    backend.join(DEADLINE_S)
    assert not backend.is_alive(), "closing the recorder left the backend waiting"
    assert closer.is_alive()  # the writer is still held: closing waits for what is queued
    queued = backend.sent
    sink.gate.set()
    closer.join(DEADLINE_S)
    assert not closer.is_alive()
    # what was queued before the close is written; after it the backend reports to nobody
    assert MAX_QUEUED_EVENTS // 2 < queued_before_close <= sink.joint_states <= queued
