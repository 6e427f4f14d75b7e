"""A real cell's garments are laid by a person: the tree waits (RUNNING, never blocking the
tick) in "Operator confirms garment placed" and captures only after the confirmation, which
comes from the operator (headset), Enter on the terminal, or at once (a fake camera)."""

from __future__ import annotations

import io
import os
import time
from collections.abc import Iterator

import py_trees
import pytest
from py_trees.common import Status

from baxter.dry_run_backend import DryRunBackend
from behaviours.operator_channel import InProcessChannel
from behaviours.workflow_state import GarmentJob
from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptUpdate, WaitingFor
from plans.operators.factory import make_operator
from plans.plan import load_plan
from skeleton.garment_classes import GarmentClass
from tests.behaviours.leaf_rig import FakeClock
from tests.trees.tree_rig import PLANS
from trees.algorithm1 import create_root
from trees.decision_recorder import RecordingChannel
from trees.placement import PlacementConfirmer, with_placement


class CountingDryRun(DryRunBackend):
    """The dry run, counting its captures."""

    captures = 0

    def capture_image(self):  # type: ignore[no-untyped-def]
        self.captures += 1
        return super().capture_image()


class Rig:
    def __init__(self, mode: str, stdin: io.TextIOBase | None = None) -> None:
        plan = load_plan(PLANS / "short_sleeve_top_2step.json")
        self.operator = make_operator("oracle", plan=plan)
        self.published: list[OperatorUpdate] = []

        def on_update(update: OperatorUpdate) -> None:
            self.published.append(update)
            self.operator.on_update(update)

        self.inner = InProcessChannel(on_update=on_update)
        self.operator.attach(self.inner.submit)
        self.delivered: list[Decision] = []
        self.err = io.StringIO()
        outer = (
            with_placement(self.inner, mode)
            if stdin is None
            else PlacementConfirmer(self.inner, mode=mode, stdin=stdin, stderr=self.err)  # type: ignore[arg-type]
        )
        channel = RecordingChannel(outer, on_decision=self.delivered.append)
        self.backend = CountingDryRun()
        jobs = [
            GarmentJob(
                index=0,
                item="garment1",
                repeat=0,
                garment_class=GarmentClass.SHORT_SLEEVE_TOP,
                seed=1,
            )
        ]
        self.clock = FakeClock()
        root = create_root(
            plan=plan,
            jobs=jobs,
            channel=channel,
            backend=self.backend,
            stage=self.backend,
            clock=self.clock,
            confirm_placement=True,
        )
        self.tree = py_trees.trees.BehaviourTree(root)
        self.tree.setup(timeout=10.0)

    def tick_until(self, done, timeout_s: float = 60.0) -> None:  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + timeout_s
        while not done():
            assert time.monotonic() < deadline, self.tree.tip().feedback_message  # type: ignore[union-attr]
            self.operator.tick(self.clock())
            self.tree.tick()
            time.sleep(0.001)

    def placement_prompts(self) -> list[PromptUpdate]:
        return [
            u
            for u in self.published
            if isinstance(u, PromptUpdate) and u.waiting_for is WaitingFor.GARMENT_PLACED
        ]


@pytest.fixture
def pipe() -> Iterator[tuple[io.TextIOBase, io.TextIOBase]]:
    r, w = os.pipe()
    with os.fdopen(r, "r") as reader, os.fdopen(w, "w") as writer:
        yield reader, writer  # type: ignore[misc]


def test_the_tree_captures_only_after_enter_confirms_the_garment(
    pipe: tuple[io.TextIOBase, io.TextIOBase],
) -> None:
    reader, writer = pipe
    rig = Rig("enter", stdin=reader)
    rig.tick_until(lambda: bool(rig.placement_prompts()))
    for _ in range(50):  # the person takes their time: the tree keeps ticking, RUNNING
        rig.tree.tick()
    assert rig.tree.root.status is Status.RUNNING
    assert rig.tree.tip().name == "Operator confirms garment placed"  # type: ignore[union-attr]
    assert rig.backend.captures == 0
    assert "lay garment 'garment1' (repeat 1) flat on the table" in rig.err.getvalue()
    assert "press Enter" in rig.err.getvalue()
    writer.write("\n")
    writer.flush()
    rig.tick_until(lambda: rig.tree.root.status is Status.SUCCESS)
    assert rig.backend.captures == 2  # before and after
    kinds = [d.kind for d in rig.delivered]
    assert kinds[0] is DecisionKind.GARMENT_PLACED
    assert rig.delivered[0].prompt_id == rig.placement_prompts()[0].prompt_id
    rig.tree.shutdown()


def test_auto_confirms_at_once_and_the_operator_mode_waits_for_the_operator() -> None:
    rig = Rig("auto")
    rig.tick_until(lambda: rig.tree.root.status is Status.SUCCESS)
    assert rig.delivered[0].kind is DecisionKind.GARMENT_PLACED
    rig.tree.shutdown()
    rig = Rig("operator")  # the oracle does not lay garments: nothing confirms
    rig.tick_until(lambda: bool(rig.placement_prompts()))
    for _ in range(50):
        rig.tree.tick()
    assert rig.backend.captures == 0
    # a headset's answer: the decision naming the prompt
    prompt = rig.placement_prompts()[-1]
    wrong = Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=100, prompt_id=prompt.prompt_id)
    rig.inner.submit(wrong, sender="headset")
    for _ in range(5):
        rig.tree.tick()
    assert rig.backend.captures == 0  # not an answer to this prompt
    rig.inner.submit(
        Decision(DecisionKind.GARMENT_PLACED, seq=101, prompt_id=prompt.prompt_id), sender="headset"
    )
    rig.tick_until(lambda: rig.backend.captures >= 1)
    rig.tree.shutdown()
