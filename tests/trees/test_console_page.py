"""The operator console in a real browser: a scripted person folds a dry-run garment through
every branch of Algorithm 1, and each run's report and ``decisions.jsonl`` equal those of the
same run driven by the equivalent scripted operator (a replay of the decisions the person
meant to make). A second browser is view only."""

from __future__ import annotations

import contextlib
import io
import json
import threading
import urllib.request
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
import pytest

from baxter.backend import FoldRequest
from baxter.dry_run_backend import DryRunBackend
from baxter.fold_preview import gripper_path
from plans.dialogue import Decision, DecisionKind
from plans.operators.replay import read_decisions
from plans.plan import load_plan
from skeleton.garment_classes import GarmentClass
from tests.trees.web_run import PLAN2
from tests.vr_bridge.browser import new_browser, quit_browser, screenshot, wait_for
from trees.garment_items import default_items
from trees.run import run_main_job
from trees.run_options import RunOptions, RunSummary
from trees.run_watch import WatchOptions

pytestmark = pytest.mark.slow

PLAN = load_plan(PLAN2)


Person = Callable[[str], None]


def _options(out_dir: Path, **kw: Any) -> RunOptions:
    return RunOptions(
        garment_class=GarmentClass.SHORT_SLEEVE_TOP,
        plan=PLAN,
        out_dir=out_dir,
        items=default_items(1),
        backend="dry-run",
        **kw,
    )


def console_run(out_dir: Path, person: Person, *, time_scale: float = 0.0) -> RunSummary:
    """``foldtree run --operator console --backend dry-run`` (port 0), with ``person(url)``
    acting in its own thread. The run stays in this thread (py_trees' setup uses signals);
    a person that fails presses STOP on the way out, so the run ends and the failure shows."""
    py_trees.blackboard.Blackboard.clear()
    backend = DryRunBackend(time_scale=time_scale)
    failure: list[BaseException] = []
    threads: list[threading.Thread] = []

    def act(url: str) -> None:
        try:
            person(url)
        except BaseException as exc:
            failure.append(exc)
            request = urllib.request.Request(
                url.replace("/console", "/api/console/decision"),
                data=json.dumps({"kind": "stop"}).encode(),
                headers={"Content-Type": "application/json"},
            )
            with contextlib.suppress(OSError):
                urllib.request.urlopen(request, timeout=5).close()

    def ready(app: Any) -> None:
        thread = threading.Thread(target=act, args=(app.url("/console"),), daemon=True)
        threads.append(thread)
        thread.start()

    options = _options(
        out_dir, operator=None, watch=WatchOptions(console=True, port=0, on_web_ready=ready)
    )
    try:
        summary = run_main_job(options, err=io.StringIO(), backend=backend, stage=backend)
    finally:
        backend.close()
        for thread in threads:
            thread.join(30)
    if failure:
        raise failure[0]
    return summary


def scripted_run(out_dir: Path, decisions: list[Decision]) -> RunSummary:
    """The same run with the equivalent scripted operator (a replay of ``decisions``)."""
    py_trees.blackboard.Blackboard.clear()
    out_dir.mkdir(parents=True)
    script = out_dir.parent / f"{out_dir.name}_script.jsonl"
    script.write_text("".join(json.dumps(d.to_json_dict()) + "\n" for d in decisions))
    backend = DryRunBackend()
    try:
        return run_main_job(
            _options(out_dir, operator=f"replay:{script}"),
            err=io.StringIO(),
            backend=backend,
            stage=backend,
        )
    finally:
        backend.close()


def d(kind: DecisionKind, **fields: Any) -> Decision:
    return Decision(kind=kind, seq=0, **fields)


def assert_same_run(person: Path, scripted: Path) -> None:
    assert (person / "report.csv").read_text() == (scripted / "report.csv").read_text()
    # the decisions, not the settings line: it names the operator, console or replay
    assert read_decisions(person / "decisions.jsonl") == read_decisions(
        scripted / "decisions.jsonl"
    )
    a, b = (json.loads((p / "run.json").read_text()) for p in (person, scripted))
    for key in ("status", "garments_finished", "garment_stopped", "decisions_recorded"):
        assert a[key] == b[key], key


# -- the scripted person -------------------------------------------------------------------
def wait_prompt(driver: Any, step: int, waiting_for: str) -> None:
    want = f"0:{step}:{waiting_for}"
    wait_for(
        lambda: (
            driver.execute_script("return document.body.dataset.prompt") == want
            and driver.execute_script("return document.body.dataset.control") == "yes"
        ),
        what=f"the prompt {want}",
    )


def key(driver: Any, keys: str) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    ActionChains(driver).send_keys(keys).perform()


def node_offset(driver: Any, node_id: int) -> tuple[int, int]:
    """Where the page draws node ``node_id``, from the canvas centre [screen px] (Selenium's
    offsets are from an element's centre)."""
    dx, dy = driver.execute_script(
        "const xy = consoleUI.scene.nodeClientXY(arguments[0]);"
        "const r = document.getElementById('scene').getBoundingClientRect();"
        "return [xy[0] - (r.left + r.width / 2), xy[1] - (r.top + r.height / 2)];",
        node_id,
    )
    return round(dx), round(dy)


def click_node(driver: Any, node_id: int) -> None:
    """Click on skeleton node ``node_id`` where the page draws it."""
    from selenium.webdriver.common.action_chains import ActionChains

    canvas = driver.find_element("id", "scene")
    ActionChains(driver).move_to_element_with_offset(
        canvas, *node_offset(driver, node_id)
    ).click().perform()


def drag_node(driver: Any, node_id: int, dx: int, dy: int) -> None:
    """Drag skeleton node ``node_id`` by (dx, dy) screen pixels."""
    from selenium.webdriver.common.action_chains import ActionChains

    canvas = driver.find_element("id", "scene")
    chain = ActionChains(driver).move_to_element_with_offset(canvas, *node_offset(driver, node_id))
    chain.click_and_hold().move_by_offset(dx // 2, dy // 2).move_by_offset(
        dx - dx // 2, dy - dy // 2
    )
    chain.release().perform()


def set_lift(driver: Any, lift_m: float) -> None:
    driver.execute_script(
        "const s = document.getElementById('lift'); s.value = String(arguments[0]);"
        "s.dispatchEvent(new Event('input'));",
        lift_m,
    )


def shown_proposal(driver: Any) -> dict[str, Any]:
    return wait_for(
        lambda: driver.execute_script("return consoleUI.scene.proposal"), what="the proposal"
    )


def assert_planned_path_shown(driver: Any, proposal: dict[str, Any]) -> None:
    """The side view draws the planner's path of the proposal: the path the page got is the
    one an independent plan of the same action, from the parked arms, gives."""
    wait_for(
        lambda: (
            driver.execute_script("return document.getElementById('side-view').dataset.path")
            == "planned"
        ),
        what="the planned path in the side view",
    )
    shown = driver.execute_script("return consoleUI.scene.shownPath()")
    backend = DryRunBackend()
    cam = backend.camera()
    request = FoldRequest(
        p_world_pick=cam.pixel_to_table(tuple(proposal["pick_xy"])),
        p_world_place=cam.pixel_to_table(tuple(proposal["place_xy"])),
        lift_height_m=proposal["lift_height_m"],
    )
    path = gripper_path(backend.plan_fold(request), backend.model)
    expected = np.array([cam.world_to_pixel(p) for p in path.p_world_m])
    np.testing.assert_allclose(np.array(shown["path_xy"]), expected, atol=0.06)
    heights = path.p_world_m[:, 2] - cam.table_height_m
    np.testing.assert_allclose(np.array(shown["height_m"]), heights, atol=6e-5)


def start(driver: Any, url: str) -> None:
    driver.get(url)
    wait_prompt(driver, 0, "representation")
    wait_for(
        lambda: driver.execute_script(
            "return !!(consoleUI.scene.skeleton && consoleUI.scene.image)"
        ),
        what="the camera image and skeleton",
    )


# -- the branches ----------------------------------------------------------------------------
def test_moving_a_node_and_accepting_everything_matches_the_scripted_run_one_page_controls(
    browser: Any, tmp_path: Path
) -> None:
    def person(url: str) -> None:
        start(browser, url)
        other = new_browser()
        try:
            other.get(url)
            wait_for(
                lambda: (
                    "view-only"
                    in str(other.find_element("tag name", "body").get_attribute("class"))
                ),
                what="the second page to say view only",
            )
            assert "View only" in other.find_element("id", "view-only").text
            assert not other.find_element("id", "accept").is_enabled()
            refused = other.execute_async_script(
                "const done = arguments[0];"
                "Foldtree.post('/api/console/decision',"
                " {client: 'intruder', kind: 'accept_representation'})"
                ".then(r => done(r.status));"
            )
            assert refused == 403
            screenshot(other, "console_view_only.png")
        finally:
            quit_browser(other)
        before = browser.execute_script("return consoleUI.scene.skeleton.nodes[5]")
        scale = browser.execute_script("return consoleUI.scene.scale")
        drag_node(browser, 5, 20, 12)
        moved = wait_for(
            lambda: (
                (n := browser.execute_script("return consoleUI.scene.skeleton.nodes[5]"))
                and n["x"] != before["x"]
                and n
            ),
            what="the dragged node to move",
        )
        assert moved["x"] - before["x"] == pytest.approx(20 / scale, abs=1.5 / scale)
        assert moved["y"] - before["y"] == pytest.approx(12 / scale, abs=1.5 / scale)
        key(browser, "a")
        for step in (0, 1):
            wait_prompt(browser, step, "propose_request")
            key(browser, "p")
            wait_prompt(browser, step, "proposal_decision")
            proposal = shown_proposal(browser)
            if step == 0:
                assert_planned_path_shown(browser, proposal)
                screenshot(browser, "console_proposal.png")
            key(browser, "\n")

    summary = console_run(tmp_path / "person", person)
    assert summary.status == "completed"
    first = read_decisions(tmp_path / "person" / "decisions.jsonl")[0].to_json_dict()
    assert first["kind"] == "move_node" and first["node_id"] == 5
    scripted = scripted_run(
        tmp_path / "scripted",
        [d(DecisionKind.MOVE_NODE, node_id=5, xy=tuple(first["xy"]))]
        + [d(DecisionKind.ACCEPT_REPRESENTATION)]
        + [d(DecisionKind.PROPOSE_ACTION), d(DecisionKind.SEND_ACTION_TO_ROBOT)] * 2,
    )
    assert scripted.status == "completed"
    assert_same_run(tmp_path / "person", tmp_path / "scripted")


def test_a_reset_proposal_defined_by_clicks_with_a_new_lift_height_matches_the_scripted_run(
    browser: Any, tmp_path: Path
) -> None:
    chosen: list[int] = []

    def person(url: str) -> None:
        start(browser, url)
        key(browser, "a")
        wait_prompt(browser, 0, "propose_request")
        key(browser, "p")
        wait_prompt(browser, 0, "proposal_decision")
        proposal = shown_proposal(browser)
        pick, place = proposal["pick_node"], proposal["place_node"]
        chosen[:] = [pick, place]
        key(browser, "x")
        wait_prompt(browser, 0, "operator_action")
        set_lift(browser, 0.15)
        click_node(browser, pick)
        click_node(browser, place)
        defined = wait_for(
            lambda: (
                (p := browser.execute_script("return consoleUI.scene.proposal"))
                and p["source"] == "operator"
                and p
            ),
            what="the defined action",
        )
        assert (defined["pick_node"], defined["place_node"]) == (pick, place)
        assert defined["lift_height_m"] == pytest.approx(0.15)
        screenshot(browser, "console_defined.png")
        key(browser, "\n")
        wait_prompt(browser, 1, "propose_request")
        key(browser, "p")
        wait_prompt(browser, 1, "proposal_decision")
        shown_proposal(browser)
        key(browser, "\n")

    summary = console_run(tmp_path / "person", person)
    assert summary.status == "completed"
    pick, place = chosen
    define = d(DecisionKind.DEFINE_ACTION, pick_node=pick, place_node=place, lift_height_m=0.15)
    scripted_run(
        tmp_path / "scripted",
        [
            d(DecisionKind.ACCEPT_REPRESENTATION),
            d(DecisionKind.PROPOSE_ACTION),
            d(DecisionKind.RESET_ACTION),
            define,
            d(DecisionKind.SEND_ACTION_TO_ROBOT),
            d(DecisionKind.PROPOSE_ACTION),
            d(DecisionKind.SEND_ACTION_TO_ROBOT),
        ],
    )
    assert_same_run(tmp_path / "person", tmp_path / "scripted")
    row = (tmp_path / "person" / "report.csv").read_text().splitlines()[1].split(",")
    assert row[6:8] == ["1", "2"]  # one of two proposals correct: the reset one is an error


def test_a_rejected_representation_and_a_new_plan_defined_by_clicks_match_the_scripted_run(
    browser: Any, tmp_path: Path
) -> None:
    actions = [(a.pick_node, a.place_node) for a in PLAN.actions]

    def person(url: str) -> None:
        start(browser, url)
        key(browser, "r")
        wait_prompt(browser, 0, "new_plan")
        for pick, place in actions:
            click_node(browser, pick)
            click_node(browser, place)
            wait_for(
                lambda: browser.find_element("id", "add").is_enabled(), what="the draft action"
            )
            key(browser, "d")
            wait_for(
                lambda: not browser.find_element("id", "add").is_enabled(), what="the draft added"
            )
        screenshot(browser, "console_new_plan.png")
        key(browser, "v")

    summary = console_run(tmp_path / "person", person)
    assert summary.status == "completed"
    script = [d(DecisionKind.REJECT_REPRESENTATION)]
    for pick, place in actions:
        script += [
            d(DecisionKind.DEFINE_ACTION, pick_node=pick, place_node=place, lift_height_m=0.1),
            d(DecisionKind.ADD_ACTION_TO_PLAN),
        ]
    scripted_run(tmp_path / "scripted", [*script, d(DecisionKind.SAVE_PLAN)])
    assert_same_run(tmp_path / "person", tmp_path / "scripted")
    row = (tmp_path / "person" / "report.csv").read_text().splitlines()[1].split(",")
    assert row[5:8] == ["0", "0", "2"]  # a representation error: no proposal counts


def test_stop_mid_fold_brakes_the_robot_and_matches_the_scripted_run(
    browser: Any, tmp_path: Path
) -> None:
    def person(url: str) -> None:
        start(browser, url)
        key(browser, "a")
        wait_prompt(browser, 0, "propose_request")
        key(browser, "p")
        wait_prompt(browser, 0, "proposal_decision")
        shown_proposal(browser)
        key(browser, "\n")
        wait_for(
            lambda: (
                browser.execute_script("return +document.getElementById('progress').value") > 0.05
            ),
            what="the fold under way",
        )
        screenshot(browser, "console_folding.png")
        key(browser, " ")

    summary = console_run(tmp_path / "person", person, time_scale=0.5)
    assert summary.status == "stopped"
    assert "after 0 completed fold(s)" in summary.message
    result = next((tmp_path / "person" / "garments").glob("*/result.json"))
    executed = json.loads(result.read_text())["executed"]
    assert len(executed) == 1 and not executed[0]["completed"]  # braked mid-fold
    scripted_run(
        tmp_path / "scripted",
        [
            d(DecisionKind.ACCEPT_REPRESENTATION),
            d(DecisionKind.PROPOSE_ACTION),
            d(DecisionKind.SEND_ACTION_TO_ROBOT),
            d(DecisionKind.STOP),
        ],
    )
    assert_same_run(tmp_path / "person", tmp_path / "scripted")
