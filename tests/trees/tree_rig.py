"""A small rig for ticking the Algorithm 1 tree by hand: a fake clock, an in-process channel
that remembers what the tree published, the dry-run backend and a plan from ``plans/``.

Tests get rigs from the ``tree_rig`` fixture (``tests/trees/conftest.py``), which shuts them
down afterwards."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees
from py_trees.common import Access, Status

from baxter.dry_run_backend import DryRunBackend
from behaviours import blackboard_keys as K
from behaviours.operator_channel import InProcessChannel
from behaviours.workflow_state import GarmentJob, GarmentOutcome
from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptUpdate
from plans.operators.base import OperatorModel
from plans.plan import FoldingPlan, load_plan
from skeleton.garment_classes import GarmentClass
from tests.behaviours.leaf_rig import FakeClock
from trees.algorithm1 import WaitTimeouts, create_root
from trees.decision_recorder import RecordingChannel

PLANS = Path(__file__).resolve().parents[2] / "plans"


def d(kind: DecisionKind, **fields: object) -> Decision:
    """A decision template for a replay script (the replay re-stamps seq)."""
    return Decision(kind=kind, seq=0, **fields)  # type: ignore[arg-type]


@dataclass
class Rig:
    tree: py_trees.trees.BehaviourTree
    channel: InProcessChannel
    clock: FakeClock
    backend: Any
    plan: FoldingPlan
    operator: OperatorModel | None
    published: list[OperatorUpdate] = field(default_factory=list)
    #: every finished garment as the runner gets it (with its images)
    finished: list[GarmentOutcome] = field(default_factory=list)
    #: like the runner: the operator model decides when the link is up (noisy disconnects)
    follow_operator_link: bool = False

    @property
    def root(self) -> py_trees.behaviour.Behaviour:
        return self.tree.root

    def prompts(self) -> list[PromptUpdate]:
        return [u for u in self.published if isinstance(u, PromptUpdate)]

    def tick(self) -> None:
        if self.operator is not None:
            self.operator.tick(self.clock())
            if self.follow_operator_link:
                self.channel.set_connected(self.operator.wants_connection)
        self.tree.tick()

    def tick_until(
        self, done: Callable[[], bool], *, timeout_s: float = 30.0, advance_s: float = 0.0
    ) -> None:
        """Tick (yielding to worker threads between ticks) until ``done()``."""
        deadline = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > deadline:
                tip = self.tree.tip()
                raise AssertionError(
                    f"condition not reached; tip {tip.name if tip else None!r}: "
                    f"{tip.feedback_message if tip else ''}"
                )
            self.tick()
            self.clock.advance(advance_s)
            time.sleep(0.001)

    def run_to_end(self, **kwargs: float) -> Status:
        self.tick_until(lambda: self.root.status in (Status.SUCCESS, Status.FAILURE), **kwargs)
        return self.root.status

    def results(self) -> list[GarmentOutcome]:
        """The finished garments, read through a blackboard client as a behaviour would."""
        client = py_trees.blackboard.Client(name="rig")
        client.register_key(key=K.RESULTS, access=Access.READ)
        return list(client.get(K.RESULTS) or []) if client.exists(K.RESULTS) else []


def make_rig(
    *,
    operator: OperatorModel | None,
    plan_file: str = "short_sleeve_top_2step.json",
    garment_class: GarmentClass = GarmentClass.SHORT_SLEEVE_TOP,
    garments: int = 1,
    seeds: Sequence[int] = (1, 2, 3),
    timeouts: WaitTimeouts | None = None,
    backend: Any = None,
    stage: Any = None,
    delivered: list[Decision] | None = None,
) -> Rig:
    """``delivered`` (if given) collects every decision the tree consumes, in order."""
    plan = load_plan(PLANS / plan_file)
    clock = FakeClock()
    published: list[OperatorUpdate] = []

    def on_update(update: OperatorUpdate) -> None:
        published.append(update)
        if operator is not None:
            operator.on_update(update)

    channel = InProcessChannel(on_update=on_update)
    if operator is not None:
        operator.attach(channel.submit)
    be = backend or DryRunBackend()
    tree_channel = (
        channel if delivered is None else RecordingChannel(channel, on_decision=delivered.append)
    )
    jobs = [
        GarmentJob(index=i, item="item", repeat=i, garment_class=garment_class, seed=seeds[i])
        for i in range(garments)
    ]
    finished: list[GarmentOutcome] = []
    root = create_root(
        plan=plan,
        jobs=jobs,
        channel=tree_channel,
        backend=be,
        stage=stage if stage is not None else be,
        clock=clock,
        timeouts=timeouts,
        on_garment_done=finished.append,
    )
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(timeout=10.0)
    return Rig(tree, channel, clock, be, plan, operator, published, finished)
