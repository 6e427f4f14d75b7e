"""The one interface between the behaviour tree and its human (or scripted) operator.

Why one interface: the same tree runs with an in-process scripted operator (simulated approval
scripts), an embedded VR headset (``vr_bridge`` server in this process) or a headset reached over
ROS 2 (``vr_bridge`` relay). Behaviours only ever see an :class:`OperatorChannel`.

Threading contract (py_trees_ros ``subscribers.py`` style): the operator side runs in its own
threads (sockets, ROS callbacks, a scripted operator) and hands decisions over through a
lock-guarded queue; the tree consumes them only from ``update()`` via :meth:`poll`, which never
blocks. Publishing to the operator never blocks either: a slow headset must not stall a tick.

Exactly-once decisions: every :class:`Decision` carries a ``seq`` assigned by the operator side,
strictly increasing per session. A channel drops a decision whose ``seq`` it has already
delivered (a headset that re-sends after a reconnect), and :meth:`poll` removes a decision only
when it hands it out, so a disconnect neither loses nor repeats one. While
:meth:`is_connected` is false, waiting behaviours pause (RUNNING, timeouts suspended); on
reconnect the channel re-sends the latest update of each kind (:meth:`latest_updates`).
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable

from plans.dialogue import Decision, OperatorUpdate


class OperatorChannel(ABC):
    """Tree side of the operator connection. All methods are non-blocking and thread safe."""

    @abstractmethod
    def poll(self) -> Decision | None:
        """Hand out the next undelivered decision, or ``None``."""

    @abstractmethod
    def publish(self, update: OperatorUpdate) -> None:
        """Show something to the operator; never blocks (drops/coalesces if the link is slow)."""

    @abstractmethod
    def is_connected(self) -> bool:
        """Whether an operator is attached right now (waits pause while it is not)."""

    @abstractmethod
    def latest_updates(self) -> list[OperatorUpdate]:
        """The most recent update of each kind, re-sent to an operator that (re)connects."""


class DecisionInbox:
    """The lock-guarded handoff shared by channel implementations: dedupes by ``seq``."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._queue: deque[Decision] = deque()
        self._highest_seq = -1

    def put(self, decision: Decision) -> bool:
        """Queue a decision; returns ``False`` (and drops it) when its seq was already seen."""
        with self._lock:
            if decision.seq <= self._highest_seq:
                return False
            self._highest_seq = decision.seq
            self._queue.append(decision)
            return True

    def get(self) -> Decision | None:
        with self._lock:
            return self._queue.popleft() if self._queue else None

    @property
    def highest_seq(self) -> int:
        with self._lock:
            return self._highest_seq


class LatestUpdates:
    """Keeps the newest update per type so a reconnecting operator gets the current state."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._latest: dict[type, OperatorUpdate] = {}

    def record(self, update: OperatorUpdate) -> None:
        with self._lock:
            self._latest[type(update)] = update

    def snapshot(self) -> list[OperatorUpdate]:
        with self._lock:
            return list(self._latest.values())


class BufferedChannel(OperatorChannel):
    """What every channel implementation shares: the deduplicating inbox, the latest update
    of each kind (re-sent on reconnect) and the link flag. Subclasses fill the inbox from
    their transport and decide how :meth:`publish` reaches the operator."""

    def __init__(self) -> None:
        self._inbox = DecisionInbox()
        self._latest = LatestUpdates()
        self._connected = threading.Event()

    def poll(self) -> Decision | None:
        return self._inbox.get()

    def is_connected(self) -> bool:
        return self._connected.is_set()

    def latest_updates(self) -> list[OperatorUpdate]:
        return self._latest.snapshot()


class InProcessChannel(BufferedChannel):
    """Channel for an operator living in this process (scripted operators, tests).

    The operator side calls :meth:`submit` (from any thread) and receives updates through the
    ``on_update`` callback, which runs in the tree's thread and so must return quickly.
    """

    def __init__(self, on_update: Callable[[OperatorUpdate], None] | None = None) -> None:
        super().__init__()
        self._on_update = on_update
        self._connected.set()

    # operator side
    def submit(self, decision: Decision) -> bool:
        return self._inbox.put(decision)

    def set_on_update(self, on_update: Callable[[OperatorUpdate], None] | None) -> None:
        self._on_update = on_update

    def set_connected(self, connected: bool) -> None:
        if connected and not self._connected.is_set():
            self._connected.set()
            if self._on_update is not None:
                for update in self._latest.snapshot():
                    self._on_update(update)
        elif not connected:
            self._connected.clear()

    # tree side
    def publish(self, update: OperatorUpdate) -> None:
        self._latest.record(update)
        if self._on_update is not None and self._connected.is_set():
            self._on_update(update)
