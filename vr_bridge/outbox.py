"""A coalescing outbox: the tree hands updates over without waiting; a worker thread encodes
them (JPEG, CDR) and sends them.

Why: encoding a 640x480 camera frame takes milliseconds, and ``OperatorChannel.publish`` must
never block a tick. Every update the operator sees is *state*, so when the worker falls behind
only the newest update of each kind is worth sending: the outbox keeps one slot per update type,
ordered by the time of its latest publish (so the operator still sees a skeleton before the
prompt that refers to it). A type may be given a deeper slot (``depth``): camera frames keep up
to a few pending so that a worker delayed by a busy CPU catches up instead of dropping one.
"""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict, deque
from collections.abc import Callable, Mapping

from plans.dialogue import CameraImageUpdate, OperatorUpdate
from skeleton.errors import FoldtreeError

log = logging.getLogger(__name__)

#: Camera frames may wait 3 deep (100 ms at 30 fps) before the oldest is dropped.
CAMERA_DEPTH: Mapping[type, int] = {CameraImageUpdate: 3}


class CoalescingOutbox:
    """Pending slots per update type (``depth``, default 1), drained in order by a daemon
    thread."""

    def __init__(
        self,
        send: Callable[[OperatorUpdate], None],
        *,
        name: str = "outbox",
        depth: Mapping[type, int] | None = None,
    ) -> None:
        self._send = send
        self._depth = dict(depth or {})
        self._cond = threading.Condition()
        self._pending: OrderedDict[type, deque[OperatorUpdate]] = OrderedDict()
        self._closed = False
        self._busy = False
        self.coalesced = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def put(self, update: OperatorUpdate) -> None:
        """Queue ``update``; replaces a pending update of the same type. Never blocks long."""
        with self._cond:
            if self._closed:
                return
            key = type(update)
            slot = self._pending.get(key)
            if slot is None:
                slot = self._pending[key] = deque()
            slot.append(update)
            if len(slot) > self._depth.get(key, 1):
                slot.popleft()
                self.coalesced += 1
            self._pending.move_to_end(key)
            self._cond.notify()

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until everything queued so far has been sent (tests, shutdown)."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._pending and not self._busy, timeout_s)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while True:
            with self._cond:
                self._busy = False
                self._cond.notify_all()
                self._cond.wait_for(lambda: self._pending or self._closed)
                if self._closed:
                    return
                key, slot = next(iter(self._pending.items()))
                update = slot.popleft()
                if not slot:
                    del self._pending[key]
                self._busy = True
            try:
                self._send(update)
            except FoldtreeError as exc:
                log.warning("could not send %s to the operator: %s", type(update).__name__, exc)
            except Exception:
                log.exception("sending %s to the operator failed", type(update).__name__)
