"""Breakpoints, stepping and forced results for a running tree.

How a pause works: the debugger wraps the ``tick`` of every node it may hold. A node is
*about to run* when it is ticked while not RUNNING (py_trees is then about to call its
``initialise``). If it has a breakpoint, or the debugger was asked to pause, the node is held:
it reports RUNNING without running, so its parents wait on it, and it is held on every later
tick until *continue* or *step*. Releasing it lets it start on the next tick as if nothing
happened (``initialise``, then ``update``).

Why hold a node rather than stop ticking: the tree keeps ticking while paused, so the
operator inbox still reads STOP and the stop branch still preempts (the nodes outside the
workflow are ``protected``: never held, never forced). A node already RUNNING is never
interrupted: a pause asked for while the robot folds takes effect when the fold ends and
the next node is about to start (:meth:`TreeDebugger.state` says so meanwhile).

Forced results (allowed only where the run says so, i.e. the dry-run backend): the next time
a node is about to run it does not run, and ends with the forced status instead (``once``),
or every time (``always``); e.g. make ``Robot performs action`` fail to watch the tree take
its other branch.

Threading: commands (from the web page's thread) are queued under a lock and applied by a
pre-tick handler, so the tick thread alone touches the tree.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import py_trees
from py_trees.common import Status

from skeleton.errors import InputError
from trees.tree_log import preorder

_log = logging.getLogger(__name__)

FORCEABLE = {"SUCCESS": Status.SUCCESS, "FAILURE": Status.FAILURE}


@dataclass
class _Force:
    status: Status
    always: bool


class TreeDebugger:
    """Breakpoints and forced results on ``tree`` (see the module docstring).

    Parameters
    ----------
    tree
        The tree; its nodes are numbered in pre-order, as in the tree log.
    protected
        Node ids never held or forced (the inbox and the stop branch).
    allow_forcing
        Whether forced results are allowed (the dry-run backend only).
    on_change
        Called (in the tick thread) with :meth:`state` whenever it changes.
    """

    def __init__(
        self,
        tree: py_trees.trees.BehaviourTree,
        *,
        protected: Iterable[int] = (),
        allow_forcing: bool = False,
        on_change: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        self._tree = tree
        self._nodes = preorder(tree.root)
        self._protected = frozenset(protected)
        self._allow_forcing = allow_forcing
        self._on_change = on_change
        self._lock = threading.Lock()
        self._commands: list[dict[str, Any]] = []
        self._breakpoints: set[int] = set()
        self._forced: dict[int, _Force] = {}
        self._pause_requested = False
        self._held: int | None = None
        self._release = False
        self._hits = 0
        for i, node in enumerate(self._nodes):
            if i not in self._protected:
                node.tick = self._wrap(i, node, node.tick)  # type: ignore[method-assign]
        tree.add_pre_tick_handler(self._before_tick)
        tree.add_post_tick_handler(self._after_tick)

    # -- lookup -------------------------------------------------------------------------------
    def ids_named(self, name: str) -> list[int]:
        """The ids of the nodes called ``name``; :class:`InputError` listing the names when
        there is none."""
        ids = [i for i, n in enumerate(self._nodes) if n.name == name]
        if not ids:
            names = ", ".join(sorted({repr(n.name) for n in self._nodes}))
            raise InputError(f"the tree has no node named {name!r}; its nodes: {names}")
        if all(i in self._protected for i in ids):
            raise InputError(
                f"{name!r} cannot be held or forced: it is part of the operator inbox or the "
                "stop branch, which must run on every tick"
            )
        return ids

    # -- commands (any thread) ------------------------------------------------------------------
    def command(self, cmd: dict[str, Any]) -> dict[str, Any]:
        """Queue a command; answers at once (the tick applies it). Commands:
        ``{"op": "break", "node": id, "on": bool}``, ``{"op": "force", "node": id,
        "status": "FAILURE"|"SUCCESS"|null, "always": bool}``, ``{"op": "pause"}``,
        ``{"op": "step"}``, ``{"op": "continue"}``."""
        op = cmd.get("op")
        if op not in ("break", "force", "pause", "step", "continue"):
            raise InputError(
                f"unknown debugger command {op!r}; valid: break, force, pause, step, continue"
            )
        if op in ("break", "force"):
            node = cmd.get("node")
            if (
                isinstance(node, bool)
                or not isinstance(node, int)
                or not 0 <= node < len(self._nodes)
            ):
                raise InputError(
                    f"{op}: node must be a node id 0..{len(self._nodes) - 1}, got {node!r}"
                )
            if node in self._protected:
                raise InputError(
                    f"{op}: {self._nodes[node].name!r} runs every tick and cannot be held or forced"
                )
        if op == "force":
            if not self._allow_forcing:
                raise PermissionError("forcing results is allowed with the dry-run backend only")
            status = cmd.get("status")
            if status is not None and status not in FORCEABLE:
                raise InputError(f"force: status must be SUCCESS, FAILURE or null, got {status!r}")
        with self._lock:
            self._commands.append(dict(cmd))
        return {"ok": True, "queued": op}

    def set_breakpoint(self, node_id: int, on: bool = True) -> None:
        self.command({"op": "break", "node": node_id, "on": on})

    def force(self, node_id: int, status: str | None, *, always: bool = False) -> None:
        self.command({"op": "force", "node": node_id, "status": status, "always": always})

    # -- state --------------------------------------------------------------------------------
    @property
    def paused(self) -> bool:
        return self._held is not None

    @property
    def held_name(self) -> str | None:
        return None if self._held is None else self._nodes[self._held].name

    def state(self) -> dict[str, Any]:
        note = ""
        if self._held is not None:
            note = f"paused before {self._nodes[self._held].name!r}"
        elif self._pause_requested:
            running = [
                n.name
                for i, n in enumerate(self._nodes)
                if n.status == Status.RUNNING and not n.children and i not in self._protected
            ]
            note = (
                f"pausing: {', '.join(map(repr, running))} is running and is not interrupted; "
                "the tree pauses before the next node starts"
                if running
                else "pausing before the next node starts"
            )
        return {
            "paused": self._held is not None,
            "held": self._held,
            "pause_requested": self._pause_requested,
            "breakpoints": sorted(self._breakpoints),
            "forced": {
                str(k): {"status": f.status.value, "always": f.always}
                for k, f in self._forced.items()
            },
            "protected": sorted(self._protected),
            "allow_forcing": self._allow_forcing,
            "hits": self._hits,
            "note": note,
        }

    def _changed(self) -> None:
        if self._on_change is not None:
            self._on_change(self.state())

    # -- the tick (tick thread) ------------------------------------------------------------------
    def _before_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        with self._lock:
            commands, self._commands = self._commands, []
        for cmd in commands:
            self._apply(cmd)
        if commands:
            self._changed()

    def _apply(self, cmd: dict[str, Any]) -> None:
        op = cmd["op"]
        if op == "break":
            (self._breakpoints.add if cmd.get("on", True) else self._breakpoints.discard)(
                cmd["node"]
            )
        elif op == "force":
            if cmd.get("status") is None:
                self._forced.pop(cmd["node"], None)
            else:
                self._forced[cmd["node"]] = _Force(
                    FORCEABLE[cmd["status"]], bool(cmd.get("always"))
                )
        elif op == "pause":
            self._pause_requested = True
        elif op in ("step", "continue"):
            self._pause_requested = op == "step"
            if self._held is not None:
                self._release = True

    def _after_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        held = self._held
        if held is not None and self._nodes[held].status != Status.RUNNING:
            _log.info("the held node %r was preempted (STOP?)", self._nodes[held].name)
            self._held = None
            self._release = False
            self._changed()

    def _wrap(
        self, node_id: int, node: py_trees.behaviour.Behaviour, tick: Callable[[], Iterator[Any]]
    ) -> Callable[[], Iterator[Any]]:
        def debug_tick() -> Iterator[Any]:
            if self._held == node_id:
                if not self._release:
                    node.feedback_message = "paused by the debugger"
                    yield node
                    return
                self._held, self._release = None, False
                node.status = Status.INVALID  # so py_trees initialises it now
                self._changed()
                yield from self._run(node_id, node, tick)
                return
            entering = node.status != Status.RUNNING
            if (
                entering
                and self._held is None
                and (self._pause_requested or node_id in self._breakpoints)
            ):
                self._held = node_id
                self._pause_requested = False
                self._hits += 1
                node.status = Status.RUNNING
                node.feedback_message = "paused by the debugger"
                _log.info("debugger: paused before %r", node.name)
                self._changed()
                yield node
                return
            yield from self._run(node_id, node, tick)

        return debug_tick

    def _run(
        self, node_id: int, node: py_trees.behaviour.Behaviour, tick: Callable[[], Iterator[Any]]
    ) -> Iterator[Any]:
        force = self._forced.get(node_id)
        if force is None or node.status == Status.RUNNING:
            yield from tick()
            return
        if not force.always:
            del self._forced[node_id]
        node.stop(force.status)
        node.feedback_message = f"forced {force.status.value} by the debugger"
        _log.warning("debugger: forced %r to %s", node.name, force.status.value)
        self._changed()
        yield node


def protected_ids(root: py_trees.behaviour.Behaviour, workflow_name: str) -> set[int]:
    """The ids outside the subtree named ``workflow_name`` (the inbox, the stop branch and
    their parents): they must run on every tick."""
    nodes = preorder(root)
    top = next((n for n in nodes if n.name == workflow_name), None)
    if top is None:
        return set(range(len(nodes)))
    inside = {n.id for n in preorder(top)}
    return {i for i, n in enumerate(nodes) if n.id not in inside}
