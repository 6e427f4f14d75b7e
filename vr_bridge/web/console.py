"""The operator console: a person in a browser is the tree's operator (``--operator console``).

Why a browser: a lab without the headset app can still fold by hand, through the same
:class:`~behaviours.operator_channel.OperatorChannel` as the headset, so decisions, counts and
recordings are identical whichever the operator uses.

Control: exactly one page controls at a time. The first console page that opens its event
stream takes control; the others are view-only and say so, and their decisions are refused
(403), except STOP, which any console page may send (stopping the robot is everybody's
right). When the controlling page goes away control is free ("Take control" on another page)
and :meth:`ConsoleChannel.is_connected` is false, so the tree's waits pause, exactly as when a
headset disconnects.

Decisions arrive as ``POST /api/console/decision`` with the decision's fields as JSON
(``kind``, ``node_id``, ``xy``, ``pick_node`` ... as in ``Decision.to_json_dict`` without
``seq``). The channel numbers them itself (strictly increasing, so the inbox's exactly-once
rule holds) and checks them before the tree sees them: known kind, node ids of the skeleton
shown, points inside the camera image, a lift height in the range every backend accepts
(``baxter.backend``).
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import replace
from typing import Any

from baxter.backend import LIFT_HEIGHT_RANGE_TEXT, lift_height_in_range
from behaviours.operator_channel import BufferedChannel
from plans.dialogue import Decision, DecisionKind, OperatorUpdate, SkeletonUpdate
from skeleton.errors import InputError
from vr_bridge.web.app import WebApp
from vr_bridge.web.http_server import Request, Response, sse_event

log = logging.getLogger(__name__)


class ConsoleChannel(BufferedChannel):
    """The tree's operator channel whose operator is the console page of ``app``."""

    def __init__(self, app: WebApp) -> None:
        super().__init__()
        self._app = app
        self._lock = threading.Lock()
        self._controller: str | None = None  # client id of the controlling page
        self._streams: dict[int, str] = {}  # console stream id -> client id
        self._next_seq = 0
        self._node_count: int | None = None
        self._image_size: tuple[int, int] | None = None
        self.refused = 0
        s = app.server
        s.route("POST", "/api/console/decision", self._on_decision)
        s.route("POST", "/api/console/claim", self._on_claim)
        app.add_stream_hook(self._stream_opened, self._stream_closed)

    # -- tree side -------------------------------------------------------------------------
    def publish(self, update: OperatorUpdate) -> None:
        self._record(update)
        if isinstance(update, SkeletonUpdate):
            with self._lock:
                self._node_count = len(update.skeleton.nodes)
                self._image_size = update.skeleton.image_size
        self._app.show(update)

    @property
    def controller(self) -> str | None:
        with self._lock:
            return self._controller

    def wait_connected(self, timeout_s: float) -> bool:
        """Block until a console page controls (tests and CLIs, never in a tick)."""
        return self._connected.wait(timeout_s)

    # -- page side (server loop thread) -----------------------------------------------------
    def _stream_opened(self, stream_id: int, request: Request) -> list[str]:
        if request.query.get("role") != "console":
            return []
        client = request.query.get("client", "")
        if not client:
            raise PermissionError("a console stream needs ?client=ID")
        with self._lock:
            self._streams[stream_id] = client
            if self._controller is None:
                self._controller = client
                self._connected.set()
                log.info("console client %s controls the run", client)
        self._announce_control()
        return []

    def _stream_closed(self, stream_id: int) -> None:
        with self._lock:
            client = self._streams.pop(stream_id, None)
            if client is None or client != self._controller:
                return
            if client in self._streams.values():
                return  # the same page has another stream open
            self._controller = None
            self._connected.clear()
            log.info("the controlling console page left: the tree's waits pause")
        self._announce_control()

    def _announce_control(self) -> None:
        with self._lock:
            streams = dict(self._streams)
            controller = self._controller
        for stream_id, client in streams.items():
            doc = {
                "you_control": client == controller,
                "controller_present": controller is not None,
            }
            self._app.server.send_to([stream_id], sse_event("control", doc))

    def _on_claim(self, request: Request) -> Response:
        client = str(request.json().get("client", ""))
        with self._lock:
            if client not in self._streams.values():
                raise PermissionError("open the console page (its event stream) before claiming")
            if self._controller not in (None, client):
                raise PermissionError("another console page controls the run (view only)")
            self._controller = client
            self._connected.set()
        self._announce_control()
        return Response.json({"ok": True, "you_control": True})

    def _on_decision(self, request: Request) -> Response:
        doc = request.json()
        client = str(doc.pop("client", ""))
        doc.pop("seq", None)
        prompt_id = doc.pop("prompt_id", None)
        kind = doc.get("kind")
        with self._lock:
            controls = client != "" and client == self._controller
            if not controls and kind != DecisionKind.STOP.value:
                self.refused += 1
                raise PermissionError(
                    "this page is view only: another console page controls the run"
                    if self._controller
                    else "this page does not control the run (press Take control)"
                )
            self.check(doc)
            decision = Decision.from_json_dict({**doc, "seq": self._next_seq})
            self._next_seq += 1
            # the page answers the prompt it names, or else the one shown now
            if isinstance(prompt_id, bool) or not isinstance(prompt_id, int | None):
                raise InputError(f"prompt_id must be an integer, got {prompt_id!r}")
            stamped = replace(
                decision, prompt_id=self.current_prompt_id if prompt_id is None else prompt_id
            )
            reason = self.accept(stamped, client)
            if reason is not None:
                self.refused += 1
                raise InputError(reason)
        log.debug("console decision %s seq %d", decision.kind, decision.seq)
        return Response.json({"ok": True, "seq": decision.seq})

    def check(self, doc: dict[str, Any]) -> None:
        """Refuse what the shown state cannot mean (:class:`InputError`, answered 400)."""
        for name in ("node_id", "pick_node", "place_node"):
            node = doc.get(name)
            if node is None:
                continue
            if isinstance(node, bool) or not isinstance(node, int):
                raise InputError(f"{name} must be an integer node id, got {node!r}")
            if self._node_count is not None and not 0 <= node < self._node_count:
                raise InputError(
                    f"{name} {node} is not a node of the skeleton shown (0..{self._node_count - 1})"
                )
        for name in ("xy", "pick_xy", "place_xy"):
            xy = doc.get(name)
            if xy is None:
                continue
            if not (
                isinstance(xy, list)
                and len(xy) == 2
                and all(isinstance(c, int | float) and math.isfinite(c) for c in xy)
            ):
                raise InputError(f"{name} must be [x, y] in image pixels, got {xy!r}")
            size = self._image_size
            if size is not None and not (0 <= xy[0] <= size[0] and 0 <= xy[1] <= size[1]):
                raise InputError(f"{name} {xy} is outside the {size[0]}x{size[1]} image")
        lift = doc.get("lift_height_m")
        if lift is not None and not (
            isinstance(lift, int | float)
            and not isinstance(lift, bool)
            and lift_height_in_range(float(lift))
        ):
            raise InputError(f"lift_height_m must be in {LIFT_HEIGHT_RANGE_TEXT}, got {lift!r}")


def open_console_channel(
    *, host: str = "127.0.0.1", port: int = 0, require_token: bool | None = None
) -> tuple[WebApp, ConsoleChannel]:
    """Start a web app on ``host:port`` with the console channel; the caller closes the app."""
    app = WebApp(host=host, port=port, require_token=require_token)
    channel = ConsoleChannel(app)
    app.start()
    return app, channel
