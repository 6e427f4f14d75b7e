"""The episode writer's own process: the same files as a writer in the run's process, a
writer that dies does not stop the run, and a Ctrl-C to the process group does not end it.

Events are fed to a real :class:`EpisodeRecorder` the way a run feeds them (the backend's
telemetry on a thread, progress updates from the tree); the files are read back with the
``mcap_ros2`` decoder.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from baxter.backend import CameraFrame, JointStateSample, Telemetry
from baxter.dry_run_backend import workcell_camera
from baxter.link_frames import default_link_frames
from behaviours.workflow_state import GarmentJob
from plans.dialogue import ProgressUpdate
from skeleton.garment_classes import GarmentClass
from tests.trees.episode_checks import DEADLINE_S, by_topic, check_types, json_docs, wait_until
from trees.episodes.encoders import RunEncoder
from trees.episodes.options import RecordingOptions
from trees.episodes.recorder import MAX_QUEUED_EVENTS, EpisodeRecorder, episode_path

JOBS = [
    GarmentJob(index=i, item=f"g{i}", repeat=0, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    for i in range(2)
]


class Run:
    """A recorder on a simulated clock, and the events of a run fed to it."""

    def __init__(self, out_dir: Path, *, own_process: bool) -> None:
        self.now_s = 0.0
        self.telemetry = Telemetry(lambda: self.now_s, simulated=True)
        self.recorder = EpisodeRecorder(
            out_dir,
            jobs=JOBS,
            plan_doc={"name": "p"},
            encoder=RunEncoder(
                camera=workcell_camera(), frames=default_link_frames(), options=RecordingOptions()
            ),
            telemetry=self.telemetry,
            clock=self.telemetry.now_s,
            own_process=own_process,
        )

    def garment(self, index: int, samples: int) -> None:
        """Garment ``index``'s episode: a progress update, ``samples`` joint states at 100 Hz
        on a backend thread, a camera frame."""
        self.recorder.on_update(ProgressUpdate(index, 0, "lift", 0.0))
        start = self.now_s

        def backend() -> None:
            for k in range(samples):
                q = np.full(14, 0.001 * k)
                self.telemetry.emit(JointStateSample(start + 0.01 * k, q, q, (0.0, 1.0)))
            image = np.full((120, 160, 3), 90 + index, dtype=np.uint8)
            self.telemetry.emit(CameraFrame(start + 0.01 * samples, image, "stream"))

        thread = threading.Thread(target=backend)
        thread.start()
        thread.join(DEADLINE_S)
        assert not thread.is_alive(), "the backend thread waited for the writer"
        self.now_s = start + 0.01 * samples + 0.01


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    """Each message as written: topic, log time [ns], serialized bytes."""
    with path.open("rb") as f:
        return [
            (channel.topic, message.log_time, message.data)
            for _, channel, message in make_reader(f).iter_messages(log_time_order=False)
        ]


def test_the_writer_process_writes_what_a_writer_in_the_run_writes(tmp_path: Path) -> None:
    paths = {}
    for own_process in (True, False):
        out = tmp_path / f"own_process_{own_process}"
        run = Run(out, own_process=own_process)
        pid = run.recorder.writer_pid
        assert (pid is not None and pid != os.getpid()) == own_process
        run.garment(0, samples=300)
        run.garment(1, samples=120)  # ends garment 0's episode (as stopped)
        written = run.recorder.close(timeout_s=DEADLINE_S)
        assert [w.garment_index for w in written] == [0, 1]
        assert run.recorder.errors == 0
        paths[own_process] = [episode_path(out, i) for i in (0, 1)]
    # an episode starts with the joint state the robot was last in (none before the first)
    for in_process, in_thread, states in zip(
        paths[True], paths[False], (300, 1 + 120), strict=True
    ):
        messages = _messages(in_process)
        assert messages == _messages(in_thread)
        topics = [m[0] for m in messages]
        assert topics.count("/joint_states") == states
        assert topics.count("/camera/image/compressed") == 1
    check_types(by_topic(paths[True][0]))


def test_a_writer_process_that_dies_lets_the_run_go_on(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    run = Run(tmp_path, own_process=True)
    run.garment(0, samples=50)
    pid = run.recorder.writer_pid
    assert pid is not None
    os.kill(pid, signal.SIGKILL)
    with caplog.at_level(logging.ERROR, logger="trees.episodes.recorder"):
        wait_until(lambda: "not recorded" in caplog.text, "the recorder notices")
        # more than a queue's worth: a backend never waits for a writer that is gone
        run.garment(1, samples=3 * MAX_QUEUED_EVENTS)
        run.recorder.close(timeout_s=DEADLINE_S)
    assert "the episode writer's process ended (exit code -9)" in caplog.text
    assert run.recorder.written == []
    assert not episode_path(tmp_path, 1).exists()


def test_ctrl_c_to_the_process_group_does_not_end_the_writer(tmp_path: Path) -> None:
    run = Run(tmp_path, own_process=True)
    run.garment(0, samples=50)
    run.garment(1, samples=50)
    # garment 0's episode is written: the writer is past its start, in its loop
    wait_until(lambda: len(run.recorder.written) == 1, "the first episode")
    pid = run.recorder.writer_pid
    assert pid is not None
    os.kill(pid, signal.SIGINT)  # what a terminal's Ctrl-C sends to every process of the run
    os.kill(pid, signal.SIGTERM)
    run.garment(1, samples=50)
    written = run.recorder.close(timeout_s=DEADLINE_S)
    assert [w.garment_index for w in written] == [0, 1]
    messages = by_topic(episode_path(tmp_path, 1))
    assert len(messages["/joint_states"]) == 1 + 100  # the last state, then both batches
    assert json_docs(messages, "/foldtree/episode")[-1]["stopped"]


@pytest.mark.skipif(not hasattr(os, "SCHED_BATCH"), reason="SCHED_BATCH is Linux's")
def test_the_writer_process_runs_as_lower_priority_batch_work(tmp_path: Path) -> None:
    """A writer woken by the run's batch of events must not preempt the simulation's thread:
    it runs 5 nice steps below the run, as ``SCHED_BATCH`` (never preempts on waking)."""
    run = Run(tmp_path, own_process=True)
    try:
        run.garment(0, samples=10)
        pid = run.recorder.writer_pid
        assert pid is not None and pid != os.getpid()
        wait_until(lambda: os.sched_getscheduler(pid) == os.SCHED_BATCH, "the writer's start")
        assert os.getpriority(os.PRIO_PROCESS, pid) == min(19, os.nice(0) + 5)
    finally:
        run.recorder.close(timeout_s=DEADLINE_S)
