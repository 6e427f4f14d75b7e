"""The pages' web server on a real loopback socket: pages, JSON routes, event streams, the
token off loopback, and slow or vanished browsers dropped without slowing the sender."""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator

import pytest

from plans.dialogue import PromptUpdate, WaitingFor
from tests.vr_bridge.browser import wait_for
from tests.vr_bridge.web_client import EventStream, request
from vr_bridge.web.app import STATIC_DIR, WebApp
from vr_bridge.web.http_server import Response, WebServer, WebServerError, is_loopback, sse_event


@pytest.fixture
def app() -> Iterator[WebApp]:
    web = WebApp(port=0).start()
    try:
        yield web
    finally:
        web.close()


def base(app: WebApp) -> str:
    return f"http://127.0.0.1:{app.server.port}"


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("127.0.0.2", True),
        ("::1", True),
        ("localhost", True),
        ("0.0.0.0", False),
        ("::", False),
        ("192.168.1.20", False),
        ("lab-pc", False),
    ],
)
def test_only_loopback_addresses_count_as_loopback(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback
    # a server bound elsewhere than loopback needs a token (constructed only, never bound)
    server = WebServer(host=host, port=0, static_dir=STATIC_DIR)
    assert (server.token is None) is loopback


def test_pages_and_assets_are_served_and_unknown_paths_are_404(app: WebApp) -> None:
    for path, fragment in (
        ("/viewer", b"tree viewer"),
        ("/console", b"operator console"),
        ("/static/common.js", b"SceneView"),
        ("/", b"Tree viewer"),
    ):
        status, body, _ = request(base(app) + path)
        assert status == 200 and fragment in body, path
    assert request(base(app) + "/static/../app.py")[0] == 404
    assert request(base(app) + "/nothing")[0] == 404
    assert request(base(app) + "/api/camera.jpg")[0] == 404  # no frame yet
    status, body, _ = request(base(app) + "/api/debug", {"op": "pause"})
    assert status == 409 and "no debugger" in body["error"]


def test_a_stream_gets_the_latest_of_each_kind_in_the_order_they_happened(app: WebApp) -> None:
    app.show(PromptUpdate(garment_index=0, step=0, waiting_for=WaitingFor.REPRESENTATION))
    app.set_tally({"garments_done": 0})
    app.show(PromptUpdate(garment_index=0, step=1, waiting_for=WaitingFor.PROPOSE_REQUEST))
    stream = EventStream(app.server.port)
    try:
        first = stream.events_until("decisions")
        assert [k for k, _ in first] == ["tally", "prompt", "decisions"]
        assert first[1][1]["waiting_for"] == "propose_request"
        app.publish("run", {"status": "completed"})
        assert stream.next_event() == ("run", {"status": "completed"})
    finally:
        stream.close()


def test_a_browser_that_goes_away_is_forgotten_at_once(app: WebApp) -> None:
    stream = EventStream(app.server.port)
    wait_for(lambda: app.server.stream_count == 1, what="the stream")
    stream.close()
    wait_for(lambda: app.server.stream_count == 0, what="the closed stream to be dropped")


def test_a_browser_that_stops_reading_is_dropped_and_never_slows_the_sender() -> None:
    app = WebApp(port=0)
    app.server._depth = 8
    app.server._drain_timeout_s = 0.3
    app.start()
    try:
        stalled = EventStream(app.server.port, read=False)  # connects, never reads
        stalled.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        wait_for(lambda: app.server.stream_count == 1, what="the stream")
        payload = {"blob": "x" * 200_000}
        slowest = 0.0
        for _ in range(60):
            t0 = time.perf_counter()
            app.publish("big", payload, latch=False)
            slowest = max(slowest, time.perf_counter() - t0)
            if app.server.streams_dropped:
                break
        wait_for(lambda: app.server.streams_dropped == 1, what="the stalled stream dropped")
        assert app.server.stream_count == 0
        assert slowest < 0.1  # the sender only queues: it never waited out the 0.3 s drain
        stalled.close()
    finally:
        app.close()


def test_off_loopback_every_request_needs_the_token() -> None:
    # bound to loopback (tests never bind elsewhere) but configured as if it were not
    app = WebApp(port=0, require_token=True).start()
    try:
        token = app.server.token
        assert token and app.url("/console").endswith(f"/console?token={token}")
        url = base(app)
        assert request(url + "/console")[0] == 403
        assert request(url + "/console?token=wrong")[0] == 403
        assert request(url + "/api/console/decision", {"kind": "stop"})[0] == 403
        assert request(url + "/api/log")[0] == 403
        assert EventStream(app.server.port).status == 403
        status, _, head = request(url + f"/console?token={token}")
        assert status == 200
        cookie = head["Set-Cookie"].split(";")[0]
        assert request(url + "/api/log", headers={"Cookie": cookie})[0] == 200  # the page's
        assert request(url + "/api/log", headers={"X-Foldtree-Token": token})[0] == 200
        assert EventStream(app.server.port, f"token={token}&role=viewer&client=a").status == 200
    finally:
        app.close()


def test_a_port_in_use_is_a_clear_error() -> None:
    app = WebApp(port=0).start()
    try:
        with pytest.raises(WebServerError, match="give another port"):
            WebApp(port=app.server.port).start()
    finally:
        app.close()


def test_bad_requests_are_answered_not_fatal(app: WebApp) -> None:
    app.server.route("POST", "/api/echo", lambda r: Response.json(r.json()))
    app.server.route("GET", "/api/boom", lambda r: 1 / 0)  # type: ignore[arg-type,return-value]
    url = base(app)
    assert request(url + "/api/echo", {"a": 1})[:2] == (200, {"a": 1})
    req = urllib_post(url + "/api/echo", b"not json")
    assert req == 400
    assert request(url + "/api/boom")[0] == 500
    assert request(url + "/api/echo")[0] == 405  # GET on a POST route
    with socket.create_connection(("127.0.0.1", app.server.port), timeout=5) as s:
        s.sendall(b"NONSENSE\r\n\r\n")
        assert b"400" in s.recv(1000).split(b"\r\n")[0]
    assert request(url + "/viewer")[0] == 200  # still serving
    assert sse_event("k", {"a": 1}) == 'event: k\ndata: {"a":1}\n\n'


def urllib_post(url: str, body: bytes) -> int:
    import urllib.error
    import urllib.request

    req = urllib.request.Request(url, data=body, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=5) as res:
            return int(res.status)
    except urllib.error.HTTPError as exc:
        return int(exc.code)
