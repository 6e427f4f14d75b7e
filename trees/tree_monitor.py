"""Watching a running tree: per-tick snapshots, tree status for the operator, a live display.

Why: debugging a behaviour tree means seeing which branch is running and why. A
:class:`TreeMonitor` attaches a py_trees :class:`~py_trees.visitors.SnapshotVisitor` and a
post-tick handler to a :class:`~py_trees.trees.BehaviourTree`. On every tick it keeps a
:class:`TickSnapshot` (statuses and feedback of the visited behaviours) in a ring buffer for a
live viewer; whenever the tree changes (a status along the path, the tip, or the tip's feedback)
it publishes a :class:`TreeStatusUpdate` to the operator and calls the ``on_change`` listeners
(``foldtree run --show-tree`` prints ``py_trees.display.unicode_tree`` there).
"""

from __future__ import annotations

import collections
import threading
from collections.abc import Callable
from dataclasses import dataclass

import py_trees

from behaviours.operator_channel import OperatorChannel
from plans.dialogue import TreeStatusUpdate


@dataclass(frozen=True)
class TickSnapshot:
    """The visited part of the tree after one tick: ``statuses``/``feedback`` by node name
    path (``"Foldtree/Stop or fold/..."``), the tip's name and the root status."""

    tick: int
    root_status: str
    tip: str
    tip_feedback: str
    statuses: dict[str, str]
    feedback: dict[str, str]


def _paths(root: py_trees.behaviour.Behaviour) -> dict[object, str]:
    out: dict[object, str] = {}

    def walk(node: py_trees.behaviour.Behaviour, prefix: str) -> None:
        path = f"{prefix}/{node.name}" if prefix else node.name
        out[node.id] = path
        for child in node.children:
            walk(child, path)

    walk(root, "")
    return out


class TreeMonitor:
    """Snapshots, status publishing and change listeners for one tree (see module docstring)."""

    def __init__(
        self,
        tree: py_trees.trees.BehaviourTree,
        *,
        channel: OperatorChannel | None = None,
        history: int = 256,
        with_ascii: bool = True,
    ) -> None:
        self._tree = tree
        self._channel = channel
        self._with_ascii = with_ascii
        self._snapshot = py_trees.visitors.SnapshotVisitor()
        tree.visitors.append(self._snapshot)
        tree.add_post_tick_handler(self._after_tick)
        self._paths = _paths(tree.root)
        self._lock = threading.Lock()
        self._history: collections.deque[TickSnapshot] = collections.deque(maxlen=history)
        self._last_key: tuple[str, str, str] | None = None
        self._listeners: list[Callable[[str], None]] = []
        self.changes = 0

    def add_change_listener(self, listener: Callable[[str], None]) -> None:
        """``listener(unicode_tree_with_status)`` is called (in the tick) whenever a status on
        the ticked path or the tip changes (not for mere feedback such as motion progress)."""
        self._listeners.append(listener)

    @property
    def snapshots(self) -> list[TickSnapshot]:
        """The recent per-tick snapshots, oldest first (thread safe)."""
        with self._lock:
            return list(self._history)

    def latest(self) -> TickSnapshot | None:
        with self._lock:
            return self._history[-1] if self._history else None

    def render(self) -> str:
        return py_trees.display.unicode_tree(
            self._tree.root,
            show_status=True,
            visited=self._snapshot.visited,
            previously_visited=self._snapshot.previously_visited,
        )

    def _after_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        tip = tree.tip()
        tip_name = tip.name if tip is not None else ""
        tip_feedback = tip.feedback_message if tip is not None else ""
        nodes = {n.id: n for n in tree.root.iterate()}
        statuses = {
            self._paths.get(uid, str(uid)): status.value
            for uid, status in self._snapshot.visited.items()
        }
        feedback = {
            self._paths.get(uid, str(uid)): nodes[uid].feedback_message
            for uid in self._snapshot.visited
            if uid in nodes and nodes[uid].feedback_message
        }
        snap = TickSnapshot(
            tick=tree.count,
            root_status=tree.root.status.value,
            tip=tip_name,
            tip_feedback=tip_feedback,
            statuses=statuses,
            feedback=feedback,
        )
        with self._lock:
            self._history.append(snap)
        key = (snap.root_status, tip_name, tip_feedback)
        structure_changed = self._snapshot.changed or self._last_key is None
        structure_changed = structure_changed or key[:2] != self._last_key[:2]  # type: ignore[index]
        if not structure_changed and key == self._last_key:
            return
        self._last_key = key
        self.changes += 1
        text = self.render() if (self._with_ascii or self._listeners) else ""
        if self._channel is not None:
            self._channel.publish(
                TreeStatusUpdate(
                    status=snap.root_status,
                    tip=tip_name,
                    feedback=tip_feedback,
                    ascii=text if self._with_ascii else "",
                )
            )
        if structure_changed:
            for listener in self._listeners:
                listener(text)
