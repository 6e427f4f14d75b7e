"""The operator console's channel over real loopback HTTP: one controlling page, view-only
others (STOP allowed), control handed over, decisions numbered and checked against what is
shown, and the waits paused while no page controls."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from plans.dialogue import CameraImageUpdate, DecisionKind, SkeletonUpdate
from skeleton.garment_classes import GarmentClass
from skeleton.synthetic import generate_garment
from tests.vr_bridge.browser import wait_for
from tests.vr_bridge.web_client import EventStream, request
from vr_bridge.web.app import WebApp
from vr_bridge.web.console import ConsoleChannel, open_console_channel


@pytest.fixture
def console() -> Iterator[tuple[WebApp, ConsoleChannel]]:
    app, channel = open_console_channel(port=0)
    try:
        yield app, channel
    finally:
        app.close()


def post(app: WebApp, client: str, **doc: object) -> tuple[int, dict[str, object]]:
    status, body, _ = request(
        f"http://127.0.0.1:{app.server.port}/api/console/decision", {"client": client, **doc}
    )
    return status, body


def page(app: WebApp, client: str) -> EventStream:
    stream = EventStream(app.server.port, f"role=console&client={client}")
    return stream


def control_of(stream: EventStream) -> dict[str, object]:
    return dict(stream.events_until("control")[-1][1])


def test_the_first_page_controls_the_others_are_view_only_and_anyone_may_stop(
    console: tuple[WebApp, ConsoleChannel],
) -> None:
    app, channel = console
    assert not channel.is_connected()  # nobody there: the waits pause
    first = page(app, "first")
    second = page(app, "second")
    try:
        assert control_of(first) == {"you_control": True, "controller_present": True}
        assert control_of(second) == {"you_control": False, "controller_present": True}
        assert channel.is_connected() and channel.controller == "first"
        status, body = post(app, "second", kind="accept_representation")
        assert status == 403 and "view only" in str(body["error"])
        assert post(app, "first", kind="accept_representation") == (200, {"ok": True, "seq": 0})
        assert post(app, "second", kind="stop")[0] == 200  # stopping is everybody's right
        got = [channel.poll(), channel.poll(), channel.poll()]
        assert [(d.kind, d.seq) for d in got if d] == [
            (DecisionKind.ACCEPT_REPRESENTATION, 0),
            (DecisionKind.STOP, 1),
        ]
        assert got[2] is None

        first.close()  # the controlling page goes away
        wait_for(lambda: not channel.is_connected(), what="the waits to pause")
        assert control_of(second) == {"you_control": False, "controller_present": False}
        status, _, _ = request(
            f"http://127.0.0.1:{app.server.port}/api/console/claim", {"client": "second"}
        )
        assert status == 200 and channel.controller == "second" and channel.is_connected()
        assert post(app, "second", kind="propose_action")[1] == {"ok": True, "seq": 2}
        status, _, _ = request(
            f"http://127.0.0.1:{app.server.port}/api/console/claim", {"client": "nobody"}
        )
        assert status == 403  # no page, no control
    finally:
        first.close()
        second.close()


def test_decisions_are_checked_against_the_skeleton_and_image_shown(
    console: tuple[WebApp, ConsoleChannel],
) -> None:
    app, channel = console
    scene = generate_garment(GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(0))
    from skeleton.pipeline import extract_skeleton

    skeleton = extract_skeleton(scene.image_rgb)
    channel.publish(CameraImageUpdate(image_rgb=scene.image_rgb, stamp_s=0.0))
    channel.publish(SkeletonUpdate(garment_index=0, skeleton=skeleton))
    n = len(skeleton.nodes)
    w, h = skeleton.image_size
    stream = page(app, "me")
    try:
        control_of(stream)
        bad = [
            ({"kind": "move_node", "node_id": n, "xy": [10, 10]}, "not a node of the skeleton"),
            ({"kind": "move_node", "node_id": 0, "xy": [w + 5, 10]}, "outside the"),
            ({"kind": "move_node", "node_id": 0, "xy": [1, "a"]}, "must be [x, y]"),
            ({"kind": "define_action", "pick_node": 0, "place_node": True}, "integer node id"),
            ({"kind": "set_lift_height", "lift_height_m": 0.0}, "lift_height_m must be in"),
            ({"kind": "set_lift_height", "lift_height_m": 0.9}, "lift_height_m must be in"),
            ({"kind": "wave"}, "is not one of"),
        ]
        for doc, fragment in bad:
            status, body = post(app, "me", **doc)
            assert status == 400 and fragment in str(body["error"]), doc
        assert channel.poll() is None  # nothing refused reached the tree
        status, body = post(
            app,
            "me",
            kind="define_action",
            pick_node=0,
            place_xy=[w / 2, h / 2],
            lift_height_m=0.15,
            seq=99,  # a page cannot choose its seq
        )
        assert (status, body) == (200, {"ok": True, "seq": 0})
        decision = channel.poll()
        assert decision is not None and decision.seq == 0
        assert decision.place_xy == (w / 2, h / 2) and decision.lift_height_m == 0.15
        status, _, head = request(f"http://127.0.0.1:{app.server.port}/api/camera.jpg")
        assert status == 200 and head["Content-Type"] == "image/jpeg"
    finally:
        stream.close()
