"""The one local web application of a run: the tree viewer and the operator console.

Why one: both pages show the same folding context, and a run with ``--viewer`` and
``--operator console`` should open one port, not two. :class:`WebApp` owns the
:class:`~vr_bridge.web.http_server.WebServer` and the state every page gets on connecting
(the latest event of each kind); what feeds it is outside this package:

* the tree viewer's tree structure, per-tick records and debugger state are pushed in by the
  run (``trees``) through :meth:`set_tree`, :meth:`add_record` and :meth:`set_debug_state`;
  debugger commands from the page go to the handler given to :meth:`set_debug_handler`;
* the folding context arrives as operator updates (:meth:`show`), decisions
  (:meth:`note_decision`) and the tally (:meth:`set_tally`);
* the operator console (:mod:`vr_bridge.web.console`) adds its own routes and stream hooks.

Pages: ``/viewer`` (the tree), ``/console`` (the operator), ``/`` links to both.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from plans.dialogue import CameraImageUpdate, Decision, OperatorUpdate
from vr_bridge.web.context import CameraFrames, decision_event, update_event
from vr_bridge.web.http_server import Request, Response, WebServer, sse_event

log = logging.getLogger(__name__)

STATIC_DIR = Path(__file__).resolve().parent / "static"
PAGES = {"/": "index.html", "/viewer": "viewer.html", "/console": "console.html"}

#: Decisions kept for the pages' decision log.
DECISION_LOG_LENGTH = 200
#: Tick records kept in memory for the live viewer's timeline.
MAX_RECORDS = 500_000

DebugHandler = Callable[[dict[str, Any]], dict[str, Any]]
StreamHook = Callable[[int, Request], Iterable[str]]


class WebApp:
    """State and routes shared by the pages (see the module docstring); thread safe."""

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        require_token: bool | None = None,
        live: bool = True,
    ) -> None:
        self.server = WebServer(
            host=host, port=port, static_dir=STATIC_DIR, pages=PAGES, require_token=require_token
        )
        self._lock = threading.Lock()
        self._latched: dict[str, str] = {}
        self._decisions: deque[dict[str, Any]] = deque(maxlen=DECISION_LOG_LENGTH)
        self._tree: dict[str, Any] | None = None
        self._records: list[dict[str, Any]] = []
        self._live = live
        self._debug_handler: DebugHandler | None = None
        self._stream_hooks: list[tuple[StreamHook, Callable[[int], None]]] = []
        self.camera = CameraFrames()
        s = self.server
        s.route("GET", "/api/camera.jpg", self._camera_jpeg)
        s.route("GET", "/api/log", self._log)
        s.route("POST", "/api/debug", self._debug)
        s.on_stream(self._stream_opened, self._stream_closed)

    # -- lifecycle ---------------------------------------------------------------------------
    def start(self) -> WebApp:
        self.server.start()
        return self

    def close(self) -> None:
        self.server.close()

    def url(self, page: str = "/viewer") -> str:
        return self.server.url(page)

    def add_stream_hook(self, opened: StreamHook, closed: Callable[[int], None]) -> None:
        """``opened(stream_id, request)`` returns extra first events for that stream."""
        self._stream_hooks.append((opened, closed))

    # -- the folding context (any thread) -----------------------------------------------------
    def publish(self, kind: str, doc: Any, *, latch: bool = True) -> None:
        """Send ``doc`` as event ``kind`` to every page; a latched kind is also sent to every
        page that connects later (the latest of each kind)."""
        text = sse_event(kind, doc)
        if latch:
            with self._lock:
                # re-inserted so that a page connecting later gets them in the order they
                # happened (a prompt after the proposal it asks about)
                self._latched.pop(kind, None)
                self._latched[kind] = text
        self.server.broadcast(text)

    def show(self, update: OperatorUpdate) -> None:
        """An operator update, as the pages show it."""
        if isinstance(update, CameraImageUpdate):
            self.publish("camera", self.camera.put(update.image_rgb))
            return
        event = update_event(update)
        if event is not None:
            self.publish(*event)

    def note_decision(self, decision: Decision) -> None:
        doc = decision_event(decision)
        with self._lock:
            self._decisions.append(doc)
        self.publish("decision", doc, latch=False)

    def set_tally(self, doc: dict[str, Any]) -> None:
        self.publish("tally", doc)

    # -- the tree viewer (pushed by the run) --------------------------------------------------
    def set_tree(self, structure: dict[str, Any]) -> None:
        with self._lock:
            self._tree = structure
            self._records = []
        self.publish("tree", structure)

    def add_record(self, record: dict[str, Any]) -> None:
        """One tick record (status changes, feedback, blackboard writes) for the timeline."""
        with self._lock:
            record = {**record, "n": len(self._records)}
            if len(self._records) < MAX_RECORDS:
                self._records.append(record)
        self.server.broadcast(lambda: sse_event("record", record))

    def load_recording(self, structure: dict[str, Any], records: list[dict[str, Any]]) -> None:
        """A finished run's log (``foldtree viewer``)."""
        with self._lock:
            self._tree = structure
            self._records = list(records)
            self._live = False

    def set_debug_handler(self, handler: DebugHandler | None) -> None:
        self._debug_handler = handler

    def set_debug_state(self, doc: dict[str, Any]) -> None:
        self.publish("debug", doc)

    # -- routes (loop thread) ----------------------------------------------------------------
    def _camera_jpeg(self, request: Request) -> Response:
        data = self.camera.jpeg()
        if data is None:
            return Response.error(404, "no camera image yet")
        return Response(200, data, "image/jpeg", {"Cache-Control": "no-store"})

    def _log(self, request: Request) -> Response:
        with self._lock:
            doc = {
                "live": self._live,
                "tree": self._tree,
                "records": list(self._records),
                "decisions": list(self._decisions),
            }
        return Response.json(doc)

    def _debug(self, request: Request) -> Response:
        handler = self._debug_handler
        if handler is None:
            return Response.error(409, "this run has no debugger (a recorded run, or not --viewer)")
        return Response.json(handler(request.json()))

    def _stream_opened(self, stream_id: int, request: Request) -> list[str]:
        extra: list[str] = []
        for opened, _ in self._stream_hooks:
            extra += list(opened(stream_id, request))
        with self._lock:
            first = list(self._latched.values())
            first.append(sse_event("decisions", list(self._decisions)))
        return [*first, *extra]

    def _stream_closed(self, stream_id: int) -> None:
        for _, closed in self._stream_hooks:
            closed(stream_id)
