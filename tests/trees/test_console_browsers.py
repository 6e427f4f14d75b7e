"""The operator console beyond desktop Chromium: a whole garment folded from Firefox, and from
a tablet (Chromium emulating a 1024 x 768 touch screen, fingers instead of a mouse). Each run
must equal the run of the equivalent scripted operator, as on desktop Chromium
(``test_console_page.py``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from plans.dialogue import DecisionKind
from plans.operators.replay import read_decisions
from tests.trees.test_console_page import (
    assert_planned_path_shown,
    assert_same_run,
    console_run,
    d,
    scripted_run,
    shown_proposal,
    start,
    wait_prompt,
)
from tests.vr_bridge.browser import new_browser, quit_browser, screenshot, wait_for
from tests.vr_bridge.firefox import FirefoxPage

pytestmark = pytest.mark.slow

ACCEPT_ALL = [d(DecisionKind.ACCEPT_REPRESENTATION)] + [
    d(DecisionKind.PROPOSE_ACTION),
    d(DecisionKind.SEND_ACTION_TO_ROBOT),
] * 2


def _wait_enabled(driver: Any, button: str) -> None:
    wait_for(
        lambda: driver.execute_script(f"return !document.getElementById('{button}').disabled"),
        what=f"the {button} button to be enabled",
    )


def test_a_garment_folded_from_firefox_matches_the_scripted_run(tmp_path: Path) -> None:
    page = FirefoxPage()
    try:

        def person(url: str) -> None:
            start(page, url)
            assert "Firefox" in page.user_agent
            page.press("a")  # the keyboard shortcut, as on Chromium
            for step in (0, 1):
                wait_prompt(page, step, "propose_request")
                _wait_enabled(page, "propose")
                page.click("propose")
                wait_prompt(page, step, "proposal_decision")
                proposal = shown_proposal(page)
                if step == 0:
                    assert_planned_path_shown(page, proposal)
                    screenshot(page, "console_firefox.png")
                _wait_enabled(page, "send")
                page.click("send")

        summary = console_run(tmp_path / "person", person)
    finally:
        page.quit()
    assert summary.status == "completed"
    scripted = scripted_run(tmp_path / "scripted", ACCEPT_ALL)
    assert scripted.status == "completed"
    assert_same_run(tmp_path / "person", tmp_path / "scripted")


def _tap(driver: Any, element_id: str) -> None:
    from selenium.webdriver.common.actions import interaction
    from selenium.webdriver.common.actions.action_builder import ActionBuilder
    from selenium.webdriver.common.actions.pointer_input import PointerInput

    element = driver.find_element("id", element_id)
    finger = PointerInput(interaction.POINTER_TOUCH, "finger")
    actions = ActionBuilder(driver, mouse=finger)
    actions.pointer_action.move_to(element).pointer_down().pointer_up()
    actions.perform()


def _touch_drag(driver: Any, node_id: int, dx: int, dy: int) -> None:
    from selenium.webdriver.common.actions import interaction
    from selenium.webdriver.common.actions.action_builder import ActionBuilder
    from selenium.webdriver.common.actions.pointer_input import PointerInput

    from tests.trees.test_console_page import node_offset

    canvas = driver.find_element("id", "scene")
    x, y = node_offset(driver, node_id)
    finger = PointerInput(interaction.POINTER_TOUCH, "finger")
    actions = ActionBuilder(driver, mouse=finger)
    actions.pointer_action.move_to(canvas, x, y).pointer_down()
    for k in (1, 2, 3, 4):
        actions.pointer_action.move_to(canvas, x + dx * k // 4, y + dy * k // 4)
    actions.pointer_action.pointer_up()
    actions.perform()


def test_a_garment_folded_on_a_tablet_by_touch_matches_the_scripted_run(tmp_path: Path) -> None:
    tablet = new_browser(width=1024, height=768, touch=True)  # a tablet held landscape
    try:

        def person(url: str) -> None:
            start(tablet, url)
            fits = tablet.execute_script(
                "const d = document.documentElement, s = document.getElementById('stop');"
                "const r = s.getBoundingClientRect();"
                "return [d.scrollWidth <= d.clientWidth, r.top >= 0 && r.bottom <= innerHeight,"
                " matchMedia('(pointer: coarse)').matches];"
            )
            assert fits == [True, True, True], "no sideways scrolling, STOP in view, touch"
            before = tablet.execute_script("return consoleUI.scene.skeleton.nodes[5]")
            _touch_drag(tablet, 5, 24, 16)
            wait_for(
                lambda: (
                    tablet.execute_script("return consoleUI.scene.skeleton.nodes[5].x")
                    != before["x"]
                ),
                what="the node dragged by a finger to move",
            )
            _tap(tablet, "accept")
            for step in (0, 1):
                wait_prompt(tablet, step, "propose_request")
                _tap(tablet, "propose")
                wait_prompt(tablet, step, "proposal_decision")
                proposal = shown_proposal(tablet)
                _wait_enabled(tablet, "send")
                if step == 0:
                    assert_planned_path_shown(tablet, proposal)
                    screenshot(tablet, "console_tablet.png")
                _tap(tablet, "send")

        summary = console_run(tmp_path / "person", person)
    finally:
        quit_browser(tablet)
    assert summary.status == "completed"
    first = read_decisions(tmp_path / "person" / "decisions.jsonl")[0].to_json_dict()
    assert first["kind"] == "move_node" and first["node_id"] == 5
    scripted = scripted_run(
        tmp_path / "scripted",
        [d(DecisionKind.MOVE_NODE, node_id=5, xy=tuple(first["xy"])), *ACCEPT_ALL],
    )
    assert scripted.status == "completed"
    assert_same_run(tmp_path / "person", tmp_path / "scripted")
