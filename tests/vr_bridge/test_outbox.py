"""The coalescing outbox between the tree and the bridge's encoder thread."""

from __future__ import annotations

import threading

import numpy as np

from plans.dialogue import (
    CameraImageUpdate,
    OperatorUpdate,
    ProgressUpdate,
    PromptUpdate,
    WaitingFor,
)
from vr_bridge.outbox import CAMERA_DEPTH, CoalescingOutbox


class HeldSink:
    """Records what the outbox sends; the first send blocks until released."""

    def __init__(self) -> None:
        self.sent: list[OperatorUpdate] = []
        self.entered = threading.Event()
        self.release = threading.Event()

    def __call__(self, update: OperatorUpdate) -> None:
        self.entered.set()
        self.release.wait(5.0)
        self.sent.append(update)


def frame(i: int) -> CameraImageUpdate:
    return CameraImageUpdate(image_rgb=np.zeros((2, 2, 3), np.uint8), stamp_s=float(i))


def test_a_busy_worker_gets_only_the_newest_update_of_each_kind_in_latest_publish_order() -> None:
    sink = HeldSink()
    box = CoalescingOutbox(sink)
    try:
        box.put(ProgressUpdate(0, 0, "lift", 0.0))  # occupies the worker
        assert sink.entered.wait(5.0)
        box.put(PromptUpdate(0, 0, WaitingFor.NOTHING))
        box.put(ProgressUpdate(0, 0, "lift", 0.5))
        box.put(ProgressUpdate(0, 0, "lift", 0.9))
        box.put(PromptUpdate(1, 0, WaitingFor.REPRESENTATION))  # moves behind the progress
        sink.release.set()
        assert box.flush(5.0)
        assert sink.sent[1:] == [
            ProgressUpdate(0, 0, "lift", 0.9),
            PromptUpdate(1, 0, WaitingFor.REPRESENTATION),
        ]
        assert box.coalesced == 2
    finally:
        box.close()


def test_camera_frames_wait_three_deep_before_the_oldest_is_dropped() -> None:
    sink = HeldSink()
    box = CoalescingOutbox(sink, depth=CAMERA_DEPTH)
    try:
        box.put(frame(0))
        assert sink.entered.wait(5.0)
        for i in range(1, 5):
            box.put(frame(i))
        sink.release.set()
        assert box.flush(5.0)
        stamps = [u.stamp_s for u in sink.sent if isinstance(u, CameraImageUpdate)]
        assert stamps == [0.0, 2.0, 3.0, 4.0] and box.coalesced == 1
    finally:
        box.close()


def test_a_failing_send_is_logged_and_the_outbox_keeps_going() -> None:
    from skeleton.errors import InputError

    sent: list[OperatorUpdate] = []

    def send(update: OperatorUpdate) -> None:
        if isinstance(update, ProgressUpdate):
            raise InputError("cannot show this")
        sent.append(update)

    box = CoalescingOutbox(send)
    try:
        box.put(ProgressUpdate(0, 0, "grasp", 0.1))
        box.put(PromptUpdate(0, 0, WaitingFor.NOTHING))
        assert box.flush(5.0)
        assert sent == [PromptUpdate(0, 0, WaitingFor.NOTHING)]
    finally:
        box.close()
