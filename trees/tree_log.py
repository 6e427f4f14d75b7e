"""The tree log of a run: every status change, feedback and blackboard write, tick by tick.

Why: a behaviour tree is debugged by seeing which branch ran and why, live and after the
fact. :class:`TreeLog` watches a :class:`py_trees.trees.BehaviourTree` (a post-tick handler)
and makes one record for each tick in which something changed; its sinks are the run's log
file (:class:`TreeLogWriter`, ``DIR/tree_log.jsonl``) and the live viewer. ``foldtree viewer
DIR`` reads the file back (:func:`read_tree_log`).

File format (JSON Lines): the first line is the tree, ``{"type": "tree", "nodes": [...]}``,
each node ``{"id", "name", "kind", "parent", "children", "memory"}`` with ids in pre-order;
then records:

* ``{"type": "tick", "tick": N, "t": s, "s": {id: status}, "f": {id: feedback},
  "tip": id, "bb": {key: {"by": writer, "v": summary}}}``: only what changed in tick ``N``
  (``t`` [s] since the log started; statuses ``SUCCESS``/``FAILURE``/``RUNNING``/``INVALID``);
* ``{"type": "ctx", "tick": N, "t": s, "kind": K, "doc": {...}}``: the folding context the
  operator was shown (prompt, skeleton, proposal, progress phase, decision, tally).

A node's status is its ``status`` after the tick (py_trees keeps a finished node's last
status until it runs again), so replaying the records up to tick ``N`` gives the tree as it
stood after tick ``N``.
"""

from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import json
import os
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from py_trees import composites, decorators

from skeleton.errors import InputError, SchemaError

Record = dict[str, Any]
Sink = Callable[[Record], None]
LOG_NAME = "tree_log.jsonl"
_WRITES = ("WRITE", "INITIALISED")


def node_kind(node: py_trees.behaviour.Behaviour) -> str:
    if isinstance(node, composites.Selector):
        return "selector"
    if isinstance(node, composites.Sequence):
        return "sequence"
    if isinstance(node, composites.Parallel):
        return "parallel"
    if isinstance(node, decorators.Decorator):
        return "decorator"
    if isinstance(node, py_trees.behaviours.CheckBlackboardVariableValue):
        return "condition"
    return "action"


def preorder(root: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    """Every node under ``root`` in pre-order (the order of the ids in the log)."""
    out = [root]
    for child in root.children:
        out += preorder(child)
    return out


def tree_structure(root: py_trees.behaviour.Behaviour) -> dict[str, Any]:
    nodes = preorder(root)
    ids = {n.id: i for i, n in enumerate(nodes)}
    return {
        "type": "tree",
        "nodes": [
            {
                "id": i,
                "name": n.name,
                "kind": node_kind(n),
                "parent": None if n.parent is None or n is root else ids.get(n.parent.id),
                "children": [ids[c.id] for c in n.children],
                "memory": getattr(n, "memory", None),
            }
            for i, n in enumerate(nodes)
        ],
    }


def summarise(value: Any, *, limit: int = 100) -> str:
    """A short, cheap description of a blackboard value (never a full image or skeleton)."""
    if value is None or isinstance(value, bool | int | float | str):
        text = repr(value)
    elif isinstance(value, np.ndarray):
        text = f"array {tuple(value.shape)} {value.dtype}"
    elif isinstance(value, concurrent.futures.Future):
        text = "future (" + ("done" if value.done() else "running") + ")"
    elif hasattr(value, "nodes") and hasattr(value, "edges"):
        text = f"{type(value).__name__} ({len(value.nodes)} nodes, {len(value.edges)} edges)"
    elif isinstance(value, collections.deque | list | tuple | dict | set):
        text = f"{type(value).__name__} of {len(value)}"
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = [
            f"{f.name}={getattr(value, f.name)!r}"
            for f in dataclasses.fields(value)[:4]
            if isinstance(getattr(value, f.name), bool | int | float | str | type(None))
        ]
        text = f"{type(value).__name__}({', '.join(fields)})"
    else:
        text = type(value).__name__
    return text if len(text) <= limit else text[: limit - 1] + "\u2026"


class TreeLog:
    """Makes the tree log of ``tree`` (see the module docstring); records go to ``sinks``.

    Runs in the tick (post-tick handler): it compares each node's status and feedback with
    the previous tick's, which is a few microseconds for this tree. :meth:`add_context` may be
    called from the tick thread only (the run's channel callbacks are).
    """

    def __init__(
        self,
        tree: py_trees.trees.BehaviourTree,
        *,
        sinks: Sequence[Sink] = (),
        clock: Callable[[], float] = time.monotonic,
        blackboard: bool = True,
    ) -> None:
        self._tree = tree
        self._nodes = preorder(tree.root)
        self._index = {n.id: i for i, n in enumerate(self._nodes)}
        self.structure = tree_structure(tree.root)
        self._sinks = list(sinks)
        self._clock = clock
        self._t0 = clock()
        self._last: list[tuple[str, str]] = [("", "")] * len(self._nodes)
        self._tip: int | None = None
        self._bb: dict[str, tuple[str, str]] = {}
        self._blackboard = blackboard
        if blackboard and py_trees.blackboard.Blackboard.activity_stream is None:
            py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=5000)
        self.records = 0
        tree.add_post_tick_handler(self._after_tick)

    def add_sink(self, sink: Sink) -> None:
        self._sinks.append(sink)

    def node_id(self, node: py_trees.behaviour.Behaviour) -> int | None:
        return self._index.get(node.id)

    def _emit(self, record: Record) -> None:
        self.records += 1
        for sink in self._sinks:
            sink(record)

    def _now(self) -> float:
        return round(self._clock() - self._t0, 4)

    def add_context(self, kind: str, doc: Any) -> None:
        self._emit(
            {"type": "ctx", "tick": self._tree.count, "t": self._now(), "kind": kind, "doc": doc}
        )

    def _after_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        statuses: dict[str, str] = {}
        feedback: dict[str, str] = {}
        for i, node in enumerate(self._nodes):
            now = (node.status.value, node.feedback_message)
            before = self._last[i]
            if now != before:
                if now[0] != before[0]:
                    statuses[str(i)] = now[0]
                if now[1] != before[1]:
                    feedback[str(i)] = now[1]
                self._last[i] = now
        tip = tree.tip()
        tip_id = None if tip is None else self._index.get(tip.id)
        writes = self._blackboard_writes()
        if not statuses and not feedback and not writes and tip_id == self._tip:
            return
        self._tip = tip_id
        record: Record = {"type": "tick", "tick": tree.count, "t": self._now(), "tip": tip_id}
        if statuses:
            record["s"] = statuses
        if feedback:
            record["f"] = feedback
        if writes:
            record["bb"] = writes
        self._emit(record)

    def _blackboard_writes(self) -> dict[str, dict[str, str]]:
        stream = py_trees.blackboard.Blackboard.activity_stream
        if not self._blackboard or stream is None:
            return {}
        latest: dict[str, tuple[str, Any]] = {}
        for item in stream.data:
            if item.activity_type in _WRITES:
                latest[item.key] = (item.client_name, item.current_value)
        stream.clear()
        out: dict[str, dict[str, str]] = {}
        for key, (by, value) in latest.items():
            entry = (by, summarise(value))
            if self._bb.get(key) != entry:
                self._bb[key] = entry
                out[key] = {"by": entry[0], "v": entry[1]}
        return out


class TreeLogWriter:
    """Streams the log to ``<path>.partial`` (flushed per record, so a crash keeps it) and
    moves it to ``path`` on :meth:`close`; a sink of :class:`TreeLog`."""

    def __init__(self, path: str | Path, structure: dict[str, Any]) -> None:
        self.path = Path(path)
        self._partial = self.path.with_name(self.path.name + ".partial")
        self._lock = threading.Lock()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self._partial, "w", encoding="utf-8")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise InputError(f"cannot write the tree log {self.path}: {exc.strerror}") from None
        self.write(structure)

    def write(self, record: Record) -> None:
        line = json.dumps(record, separators=(",", ":"))
        with self._lock:
            if not self._file.closed:
                self._file.write(line + "\n")

    def flush(self) -> None:
        with self._lock:
            if not self._file.closed:
                self._file.flush()

    def close(self) -> None:
        with self._lock:
            if self._file.closed:
                return
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            os.replace(self._partial, self.path)


def read_tree_log(path: str | Path) -> tuple[dict[str, Any], list[Record]]:
    """``(tree structure, records)`` of a log file; a run folder finds its ``tree_log.jsonl``
    (or the ``.partial`` file of a run that did not end).

    Raises
    ------
    InputError
        No log in the folder, an unreadable file, or a line that is not a log record.
    """
    p = Path(path)
    if p.is_dir():
        for name in (LOG_NAME, LOG_NAME + ".partial"):
            if (p / name).is_file():
                p = p / name
                break
        else:
            raise InputError(
                f"{path} holds no {LOG_NAME}: record one with 'foldtree run ... --out {path}' "
                "(every run writes its tree log)"
            )
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise InputError(f"cannot read the tree log {p}: {exc.strerror or exc}") from None
    structure: dict[str, Any] | None = None
    records: list[Record] = []
    for lineno, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            doc = json.loads(line)
        except json.JSONDecodeError as exc:
            if lineno == len(lines):
                break  # a line cut off by a crash
            raise SchemaError(f"{p}:{lineno}: not valid JSON ({exc.msg})") from None
        if not isinstance(doc, dict) or doc.get("type") not in ("tree", "tick", "ctx"):
            raise SchemaError(f"{p}:{lineno}: not a tree log record: {line[:80]!r}")
        if doc["type"] == "tree":
            structure = doc
        else:
            records.append(doc)
    if structure is None:
        raise SchemaError(f"{p}: the first line must be the tree ({{'type': 'tree', ...}})")
    return structure, records


def statuses_at(structure: dict[str, Any], records: Sequence[Record], tick: int) -> list[str]:
    """Every node's status after tick ``tick`` (what the viewer shows when scrubbed there)."""
    status = ["INVALID"] * len(structure["nodes"])
    for record in records:
        if record.get("type") != "tick":
            continue
        if record["tick"] > tick:
            break
        for key, value in record.get("s", {}).items():
            status[int(key)] = value
    return status
