"""Breakpoints, stepping and forced results: a held node does not run until released, a running
node is never interrupted, STOP still works while paused, and forcing takes the other branch."""

from __future__ import annotations

from typing import Any

import py_trees
import pytest
from py_trees.common import Status

from plans.dialogue import Decision, DecisionKind
from plans.operators.oracle import OracleOperator
from plans.plan import load_plan
from skeleton.errors import InputError
from tests.trees.tree_rig import PLANS, make_rig
from trees.run_watch import WORKFLOW_NODE
from trees.tree_debugger import TreeDebugger, protected_ids


class Counting(py_trees.behaviour.Behaviour):
    """SUCCESS after ``ticks`` updates; counts its ``initialise`` calls."""

    def __init__(self, name: str, ticks: int = 1) -> None:
        super().__init__(name)
        self.ticks = ticks
        self.started = 0
        self._left = 0

    def initialise(self) -> None:
        self.started += 1
        self._left = self.ticks

    def update(self) -> Status:
        self._left -= 1
        return Status.SUCCESS if self._left <= 0 else Status.RUNNING


def small_tree() -> tuple[py_trees.trees.BehaviourTree, dict[str, Any]]:
    nodes = {"a": Counting("a"), "b": Counting("b", ticks=3), "c": Counting("c")}
    root = py_trees.composites.Sequence("root", memory=True, children=list(nodes.values()))
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    return tree, nodes


def test_a_breakpoint_holds_the_node_before_it_starts_until_continue() -> None:
    tree, n = small_tree()
    states: list[dict[str, Any]] = []
    dbg = TreeDebugger(tree, protected=[0], on_change=states.append)
    dbg.set_breakpoint(dbg.ids_named("c")[0])
    for _ in range(10):
        tree.tick()
    assert dbg.paused and dbg.held_name == "c"
    assert n["c"].started == 0 and n["c"].status == Status.RUNNING  # held, never run
    assert tree.root.status == Status.RUNNING
    assert states[-1]["note"] == "paused before 'c'"
    dbg.command({"op": "continue"})
    tree.tick()
    assert n["c"].started == 1 and tree.root.status == Status.SUCCESS
    assert not dbg.paused


def test_a_pause_never_interrupts_a_running_node_and_step_goes_node_by_node() -> None:
    tree, n = small_tree()
    dbg = TreeDebugger(tree, protected=[0])
    tree.tick()  # a done, b running (1 of 3)
    dbg.command({"op": "pause"})
    tree.tick()
    assert not dbg.paused and "'b' is running and is not interrupted" in dbg.state()["note"]
    tree.tick()  # b finishes; c is about to start: held
    assert n["b"].status == Status.SUCCESS and dbg.held_name == "c"
    dbg.command({"op": "step"})
    tree.tick()
    assert n["c"].started == 1 and tree.root.status == Status.SUCCESS


def test_a_forced_result_replaces_the_run_once_and_only_where_allowed() -> None:
    tree, n = small_tree()
    dbg = TreeDebugger(tree, protected=[0], allow_forcing=True)
    dbg.force(dbg.ids_named("b")[0], "FAILURE")
    tree.tick()
    assert n["b"].started == 0 and n["b"].status == Status.FAILURE
    assert n["b"].feedback_message == "forced FAILURE by the debugger"
    assert tree.root.status == Status.FAILURE and n["c"].started == 0
    tree.tick()  # once: the next run of b is real
    assert n["b"].started == 1
    strict = TreeDebugger(small_tree()[0], protected=[0])
    with pytest.raises(PermissionError, match="dry-run"):
        strict.force(1, "FAILURE")


def test_bad_commands_and_protected_nodes_are_refused() -> None:
    tree, _ = small_tree()
    dbg = TreeDebugger(tree, protected=[0])
    with pytest.raises(InputError, match="no node named 'd'"):
        dbg.ids_named("d")
    with pytest.raises(InputError, match="cannot be held"):
        dbg.ids_named("root")
    for cmd, fragment in (
        ({"op": "jump"}, "unknown debugger command"),
        ({"op": "break", "node": 99}, "node id 0..3"),
        ({"op": "break", "node": 0}, "runs every tick"),
        ({"op": "force", "node": 1, "status": "RUNNING"}, "SUCCESS, FAILURE or null"),
    ):
        with pytest.raises((InputError, PermissionError), match=fragment):
            TreeDebugger(tree, protected=[0], allow_forcing=True).command(cmd)


def test_stop_still_preempts_algorithm_1_while_it_is_paused() -> None:
    plan = load_plan(PLANS / "short_sleeve_top_2step.json")
    rig = make_rig(operator=OracleOperator(plan))
    dbg = TreeDebugger(rig.tree, protected=protected_ids(rig.root, WORKFLOW_NODE))
    for node in dbg.ids_named("Accept or reset proposal"):
        dbg.set_breakpoint(node)
    rig.tick_until(lambda: dbg.paused)
    assert dbg.held_name == "Accept or reset proposal"
    names = {n.name for n in rig.root.iterate()}
    protected = {dbg._nodes[i].name for i in dbg.state()["protected"]}
    assert (
        protected
        == {
            "Foldtree",
            "Operator inbox",
            "Stop or fold",
            "Operator stop",
            "STOP requested?",
            "Halt robot",
        }
        and protected < names
    )
    rig.channel.submit(Decision(kind=DecisionKind.STOP, seq=1000))
    assert rig.run_to_end() == Status.SUCCESS  # the stop branch ran and ended the run
    assert py_trees.blackboard.Blackboard.get("/foldtree/stop_requested") is True
    assert not dbg.paused  # the held node was preempted
