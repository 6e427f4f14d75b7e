"""What watches a run: its tree log, the live web pages (viewer, console) and the debugger.

Why one object: the run loop (:mod:`trees.run`) should call one thing at each of its moments
(channel callbacks, the tree built, a garment done, the end), not know about logs, web
servers and breakpoints. :class:`RunWatch`

* always writes the tree log ``DIR/tree_log.jsonl`` (:mod:`trees.tree_log`);
* with ``viewer`` (or an operator console, or a breakpoint) serves the pages of
  :mod:`vr_bridge.web` on one port and pushes the tree's records and the folding context
  into them;
* installs the :class:`~trees.tree_debugger.TreeDebugger` when there is a page to drive it
  (``--break-at`` breakpoints are set before the first tick; forced results only with the
  dry-run backend).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import py_trees

from plans.dialogue import Decision, OperatorUpdate, ProgressUpdate
from skeleton.errors import InputError
from trees.tree_debugger import TreeDebugger, protected_ids
from trees.tree_log import LOG_NAME, TreeLog, TreeLogWriter

if TYPE_CHECKING:
    from behaviours.workflow_state import GarmentOutcome
    from vr_bridge.web.app import WebApp
    from vr_bridge.web.console import ConsoleChannel

_log = logging.getLogger(__name__)

#: The subtree the debugger may hold or force; the nodes outside it run every tick.
WORKFLOW_NODE = "Algorithm 1"
#: Context kinds written to the tree log (the camera is in the garment folders).
_LOGGED_KINDS = ("prompt", "skeleton", "proposal")


@dataclass(frozen=True)
class WatchOptions:
    """The watching part of ``foldtree run``'s options."""

    viewer: bool = False
    host: str = "127.0.0.1"
    port: int = 8765
    console: bool = False
    break_at: Sequence[str] = ()
    force: Sequence[tuple[str, str]] = ()  # (node name, "FAILURE" | "SUCCESS")
    allow_forcing: bool = False
    require_token: bool | None = None
    on_web_ready: Callable[[WebApp], None] | None = None

    @property
    def web(self) -> bool:
        return self.viewer or self.console or bool(self.break_at) or bool(self.force)


class RunWatch:
    """See the module docstring. Create it before the channel, :meth:`attach` the tree, and
    :meth:`close` at the end (in a ``finally``)."""

    def __init__(
        self,
        out_dir: Path,
        options: WatchOptions,
        *,
        total_garments: int,
        carried: Sequence[GarmentOutcome] = (),
        line: Callable[[str], None] = _log.info,
    ) -> None:
        if options.force and not options.allow_forcing:
            raise InputError("forcing a node's result is allowed with --backend dry-run only")
        self._out_dir = Path(out_dir)
        self._options = options
        self._total = total_garments
        self._line = line
        self._outcomes: list[GarmentOutcome] = list(carried)
        self._log: TreeLog | None = None
        self._writer: TreeLogWriter | None = None
        self.debugger: TreeDebugger | None = None
        self.app: WebApp | None = None
        self.console: ConsoleChannel | None = None
        self._phase: tuple[int, int, str] | None = None
        if options.web:
            self._open_web()

    def _open_web(self) -> None:
        from vr_bridge.web.app import WebApp

        o = self._options
        self.app = WebApp(host=o.host, port=o.port, require_token=o.require_token)
        from trees.recorded_viewer import add_garment_images

        add_garment_images(self.app, self._out_dir)
        if o.console:
            from vr_bridge.web.console import ConsoleChannel

            self.console = ConsoleChannel(self.app)
        self.app.start()
        if o.console:
            self._line(f"operator console: {self.app.url('/console')}")
        self._line(f"tree viewer: {self.app.url('/viewer')}")
        if self.app.server.token:
            self._line(
                "(the pages need the token in these addresses: the server is not on loopback)"
            )
        if o.on_web_ready is not None:
            o.on_web_ready(self.app)

    # -- the run's moments ---------------------------------------------------------------------
    def attach(
        self, tree: py_trees.trees.BehaviourTree, *, scale_px_per_m: float | None = None
    ) -> None:
        """Start the tree log (and the debugger, with a page) on the built ``tree``."""
        log = TreeLog(tree)
        self._writer = TreeLogWriter(self._out_dir / LOG_NAME, log.structure)
        log.add_sink(self._writer.write)
        self._log = log
        app = self.app
        if app is None:
            return
        app.set_tree(log.structure)
        log.add_sink(app.add_record)
        if scale_px_per_m:
            app.publish("scale", {"metres_per_px": 1.0 / scale_px_per_m})
        debugger = TreeDebugger(
            tree,
            protected=protected_ids(tree.root, WORKFLOW_NODE),
            allow_forcing=self._options.allow_forcing,
            on_change=app.set_debug_state,
        )
        for name in self._options.break_at:
            for node in debugger.ids_named(name):
                debugger.set_breakpoint(node)
        for name, status in self._options.force:
            for node in debugger.ids_named(name):
                debugger.force(node, status)
        app.set_debug_handler(debugger.command)
        app.set_debug_state(debugger.state())
        self.debugger = debugger

    def on_update(self, update: OperatorUpdate) -> None:
        """Every update the tree publishes (tick thread)."""
        if self.app is not None and self.console is None:
            self.app.show(update)  # the console channel shows its own updates
        if self._log is None:
            return
        from vr_bridge.web.context import update_event

        if isinstance(update, ProgressUpdate):
            phase = (update.garment_index, update.step, update.phase)
            if phase != self._phase:
                self._phase = phase
                self._log.add_context(
                    "progress", {"garment": phase[0], "step": phase[1], "phase": phase[2]}
                )
            return
        event = update_event(update)
        if event is not None and event[0] in _LOGGED_KINDS:
            self._log.add_context(*event)

    def on_decision(self, decision: Decision) -> None:
        if self.app is not None:
            self.app.note_decision(decision)
        if self._log is not None:
            self._log.add_context("decision", decision.to_json_dict())

    def on_garment_done(self, outcome: GarmentOutcome) -> None:
        self._outcomes.append(outcome.without_images())  # the tally needs the counts only
        doc = tally_doc(self._outcomes, total=self._total)
        if self.app is not None:
            self.app.set_tally(doc)
        if self._log is not None:
            self._log.add_context("tally", doc)

    def finish(self, status: str, message: str) -> None:
        """The run ended: the pages say so."""
        if self.app is not None:
            self.app.publish("run", {"status": status, "message": message})

    def close(self) -> None:
        """Stop serving and close the tree log (idempotent)."""
        if self.app is not None:
            self.app.close()
        if self._writer is not None:
            self._writer.close()

    @property
    def tree_log(self) -> TreeLog | None:
        return self._log


def tally_doc(outcomes: Sequence[GarmentOutcome], *, total: int) -> dict[str, Any]:
    """The Table-I tally so far (what the pages show)."""
    return {
        "garments_done": len(outcomes),
        "garments_total": total,
        "representation_accepted": sum(bool(o.representation_accepted) for o in outcomes),
        "proposals_correct": sum(o.proposals_correct for o in outcomes),
        "proposals_total": sum(o.plan_steps for o in outcomes),
    }
