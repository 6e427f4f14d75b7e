"""The one interface between the behaviour tree and its human (or scripted) operator.

Why one interface: the same tree runs with an in-process scripted operator (simulated approval
scripts), an embedded VR headset (``vr_bridge`` server in this process) or a headset reached over
ROS 2 (``vr_bridge`` relay). Behaviours only ever see an :class:`OperatorChannel`.

Threading contract (py_trees_ros ``subscribers.py`` style): the operator side runs in its own
threads (sockets, ROS callbacks, a scripted operator) and hands decisions over through a
lock-guarded queue; the tree consumes them only from ``update()`` via :meth:`poll`, which never
blocks. Publishing to the operator never blocks either: a slow headset must not stall a tick.

What a channel accepts (:meth:`BufferedChannel.accept`):

* **Exactly once, per sender.** Every :class:`Decision` carries a ``seq`` assigned by its
  sender (a headset connection, or a headset's declared client id), strictly increasing per
  sender. A seq at or below the sender's highest is a re-send and is dropped; one sender's
  numbers never affect another's. :meth:`poll` removes a decision only when it hands it out,
  so a disconnect neither loses nor repeats one.
* **One prompt per decision.** A decision names the prompt it answers; one for a prompt other
  than the latest the tree published is refused (the waits check again, since a decision may
  sit queued while the tree moves on).
* **STOP always.** STOP is never dropped for its seq or its prompt, from any sender.

Every refusal is reported to the sender with its reason (:meth:`OperatorChannel.refuse`). While
:meth:`is_connected` is false, waiting behaviours pause (RUNNING, timeouts suspended); on
reconnect the channel re-sends the latest update of each kind (:meth:`latest_updates`).
"""

from __future__ import annotations

import logging
import threading
from abc import ABC, abstractmethod
from collections import OrderedDict, deque
from collections.abc import Callable, Hashable
from dataclasses import replace

from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptIds, PromptUpdate

_log = logging.getLogger(__name__)

#: Senders whose highest seq is remembered; the least recently heard is forgotten first.
MAX_SENDERS = 64
#: How every refusal of a re-sent decision ends (a headset may tell them from other refusals:
#: a re-send after a reconnect is expected).
RESEND_REFUSAL = "dropped as a re-send"


def resend_refusal(decision: Decision, next_seq: int) -> str:
    return (
        f"{decision.kind.value} seq {decision.seq} was already received from this sender "
        f"(next_seq {next_seq}): {RESEND_REFUSAL}"
    )


class OperatorChannel(ABC):
    """Tree side of the operator connection. All methods are non-blocking and thread safe."""

    _prompt_ids: PromptIds | None = None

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

    def new_prompt_id(self) -> int:
        """A prompt id no earlier prompt (of this run or another) had."""
        if self._prompt_ids is None:
            self._prompt_ids = PromptIds()
        return self._prompt_ids.next()

    def refuse(self, decision: Decision, reason: str) -> None:
        """Tell the decision's sender that the tree refused it, and why (default: log)."""
        _log.warning("refused %s (seq %d): %s", decision.kind.value, decision.seq, reason)


class DecisionInbox:
    """The lock-guarded handoff shared by channel implementations: dedupes by ``seq`` per
    sender (at most :data:`MAX_SENDERS` remembered)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._queue: deque[Decision] = deque()
        self._highest: OrderedDict[Hashable, int] = OrderedDict()

    def admit(self, decision: Decision, sender: Hashable = None) -> bool:
        """Record ``decision``'s seq for ``sender``; ``False`` when it was seen already (a
        re-send). STOP is always admitted."""
        with self._lock:
            highest = self._highest.get(sender, -1)
            self._highest[sender] = max(highest, decision.seq)
            self._highest.move_to_end(sender)
            while len(self._highest) > MAX_SENDERS:
                self._highest.popitem(last=False)
            return decision.seq > highest or decision.kind is DecisionKind.STOP

    def queue(self, decision: Decision) -> None:
        with self._lock:
            self._queue.append(decision)

    def put(self, decision: Decision, sender: Hashable = None) -> bool:
        """:meth:`admit` and, when admitted, :meth:`queue`."""
        if not self.admit(decision, sender):
            return False
        self.queue(decision)
        return True

    def get(self) -> Decision | None:
        with self._lock:
            return self._queue.popleft() if self._queue else None

    def next_seq(self, sender: Hashable = None) -> int:
        """The lowest seq ``sender`` may send next (acknowledges every lower one)."""
        with self._lock:
            return self._highest.get(sender, -1) + 1

    @property
    def highest_seq(self) -> int:
        """The highest seq of the default sender (``None``)."""
        return self.next_seq(None) - 1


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
    """What every channel implementation shares: the deduplicating inbox, the prompt the
    operator is answering, the latest update of each kind (re-sent on reconnect) and the link
    flag. Subclasses fill the inbox through :meth:`accept` and decide how :meth:`publish`
    reaches the operator."""

    def __init__(self) -> None:
        self._inbox = DecisionInbox()
        self._latest = LatestUpdates()
        self._connected = threading.Event()
        self._prompt_ids = PromptIds()
        self._current_prompt_id = 0

    def poll(self) -> Decision | None:
        return self._inbox.get()

    def is_connected(self) -> bool:
        return self._connected.is_set()

    def latest_updates(self) -> list[OperatorUpdate]:
        return self._latest.snapshot()

    @property
    def current_prompt_id(self) -> int:
        """The id of the latest prompt published (0 before the first)."""
        return self._current_prompt_id

    def _record(self, update: OperatorUpdate) -> None:
        """Remember ``update`` for reconnects (and the prompt it is, if one)."""
        if isinstance(update, PromptUpdate):
            self._current_prompt_id = update.prompt_id
        self._latest.record(update)

    def accept(self, decision: Decision, sender: Hashable = None) -> str | None:
        """Queue ``decision`` for the tree, or return why it is refused (it is then not
        queued, but its seq counts as seen: the sender must not send it again)."""
        if not self._inbox.admit(decision, sender):
            return resend_refusal(decision, self._inbox.next_seq(sender))
        if decision.kind is not DecisionKind.STOP:
            current = self._current_prompt_id
            if decision.prompt_id != current:
                return (
                    f"{decision.kind.value} seq {decision.seq} answers prompt "
                    f"{decision.prompt_id}, but the prompt shown now is {current}: refused, "
                    "nothing was done"
                )
        self._inbox.queue(decision)
        return None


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
    def submit(self, decision: Decision, *, sender: Hashable = None) -> bool:
        """Hand over a decision of the in-process operator; ``False`` when refused.

        The operator lives in this process and sees every update as it is published, so
        the decision answers the prompt it is shown now: it is stamped with that prompt.
        ``sender`` names the seq space (several operator threads number on their own).
        """
        stamped = replace(decision, prompt_id=self._current_prompt_id)
        reason = self.accept(stamped, sender)
        if reason is not None:
            self.refuse(stamped, reason)
        return reason is None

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
        self._record(update)
        if self._on_update is not None and self._connected.is_set():
            self._on_update(update)
