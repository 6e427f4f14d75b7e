"""The tree viewer in a real browser (headless Chromium): a live dry run seen as it proceeds
and paused at a breakpoint, a recorded run scrubbed to a tick, a forced failure and the branch
the tree then takes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.trees.web_run import WebRun
from tests.vr_bridge.browser import screenshot, wait_for
from trees.recorded_viewer import serve_recording
from trees.tree_log import read_tree_log, statuses_at

pytestmark = pytest.mark.slow

GREEN = "#66bb6a"
ORANGE = "#f6b73c"
RED = "#ef5350"


def node(driver: Any, name: str) -> Any:
    return driver.find_element("css selector", f'g.node[data-name="{name}"]')


def fill(driver: Any, name: str) -> str:
    return str(node(driver, name).find_element("css selector", "rect").get_attribute("fill"))


def statuses(driver: Any) -> dict[int, str]:
    got = driver.execute_script(
        "return Array.from(document.querySelectorAll('g.node'),"
        " g => [+g.dataset.id, g.dataset.status])"
    )
    return {int(i): str(s) for i, s in got}


def test_live_run_pauses_at_a_breakpoint_and_its_nodes_change_colour_as_it_continues(
    browser: Any, tmp_path: Path
) -> None:
    run = WebRun(
        tmp_path / "live",
        "--viewer",
        "--viewer-port",
        "0",
        "--break-at",
        "Accept or reject representation",
    )
    try:
        browser.get(run.url("viewer"))
        wait_for(lambda: browser.find_element("id", "mode").text == "paused", what="the pause")
        held = node(browser, "Accept or reject representation")
        assert "held" in str(held.get_attribute("class"))
        # the wait never started: no prompt, so the oracle made no decision
        assert browser.find_elements("css selector", "#decisions li") == []
        assert "Accept or reject representation" in browser.find_element("id", "debug-note").text
        # the page may show the pause before the last snapshot's colours (separate events)
        wait_for(
            lambda: fill(browser, "Capture image, extract skeleton") == GREEN,
            what="the finished capture to be green",
        )
        assert fill(browser, "Accept or reject representation") == ORANGE
        screenshot(browser, "viewer_paused.png")

        browser.find_element("id", "continue").click()
        wait_for(
            lambda: fill(browser, "Accept or reject representation") == GREEN,
            what="the representation wait to turn green",
        )
        wait_for(lambda: fill(browser, "Run complete") == GREEN, what="the run to complete")
        kinds = [
            li.text.split()[0] for li in browser.find_elements("css selector", "#decisions li")
        ]
        assert kinds[0] == "accept_representation" and "send_action_to_robot" in kinds
        assert run.wait() == 0
    finally:
        run.close()

    # the same run, recorded: scrub to the tick where the first proposal was being made
    structure, records = read_tree_log(tmp_path / "live")
    proposes = next(n["id"] for n in structure["nodes"] if n["name"] == "Robot proposes action")
    tick = next(
        r["tick"]
        for r in records
        if r["type"] == "tick" and r.get("s", {}).get(str(proposes)) == "RUNNING"
    )
    app = serve_recording(tmp_path / "live", port=0)
    try:
        browser.get(app.url("/viewer"))
        wait_for(
            lambda: browser.find_element("id", "mode").text == "recording", what="the recording"
        )
        box = browser.find_element("id", "tick-input")
        box.clear()
        box.send_keys(str(tick), "\n")
        expected = statuses_at(structure, records, tick)
        wait_for(
            lambda: statuses(browser) == dict(enumerate(expected)),
            what=f"the statuses of tick {tick}",
        )
        assert expected[proposes] == "RUNNING"
        assert fill(browser, "Robot proposes action") == ORANGE
        screenshot(browser, "viewer_recorded.png")
        # and scrubbing to the end shows the finished run
        browser.execute_script(
            "const s = document.getElementById('scrub'); s.value = s.max; "
            "s.dispatchEvent(new Event('input'));"
        )
        last = max(r["tick"] for r in records)
        wait_for(
            lambda: statuses(browser) == dict(enumerate(statuses_at(structure, records, last))),
            what="the final statuses",
        )
    finally:
        app.close()


def test_a_failure_forced_from_the_page_sends_the_tree_down_its_other_branch(
    browser: Any, tmp_path: Path
) -> None:
    run = WebRun(
        tmp_path / "forced",
        "--viewer",
        "--viewer-port",
        "0",
        "--break-at",
        "Accept or reset proposal",
    )
    try:
        browser.get(run.url("viewer"))
        wait_for(lambda: browser.find_element("id", "mode").text == "paused", what="the pause")
        node(browser, "Robot performs action").click()
        wait_for(lambda: browser.find_element("id", "force-fail").is_enabled(), what="force button")
        browser.find_element("id", "force-fail").click()
        wait_for(
            lambda: "forced FAILURE" in node(browser, "Robot performs action").text,
            what="the forced mark",
        )
        browser.find_element("id", "continue").click()
        wait_for(lambda: fill(browser, "Robot performs action") == RED, what="the forced failure")
        # the verdict selector tried its other branch, whose condition then failed
        wait_for(lambda: fill(browser, "Representation rejected?") == RED, what="the other branch")
        assert fill(browser, "Foldtree") == RED
        screenshot(browser, "viewer_forced.png")
        assert run.wait() == 1
    finally:
        run.close()
    doc = json.loads((tmp_path / "forced" / "run.json").read_text())
    assert doc["status"] == "failed"
    assert doc["message"].startswith("Robot performs action: forced FAILURE")
