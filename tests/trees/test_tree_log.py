"""The tree log: one record per tick with a change (statuses, feedback, blackboard writes with
their writer), written atomically, read back, and replayed to any tick; the compact display."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import py_trees
import pytest

from plans.operators.oracle import OracleOperator
from plans.operators.replay import read_decisions
from plans.plan import load_plan
from skeleton.errors import InputError, SchemaError
from skeleton.garment_classes import GarmentClass
from tests.trees.tree_rig import PLANS, make_rig
from tests.trees.web_run import PLAN2
from trees.garment_items import default_items
from trees.run import run_main_job
from trees.run_options import RunOptions
from trees.tree_compact import CompactTreeLines
from trees.tree_log import (
    LOG_NAME,
    TreeLog,
    TreeLogWriter,
    read_tree_log,
    statuses_at,
    summarise,
)


def test_records_hold_only_what_changed_and_replay_to_the_tree_of_any_tick(
    tmp_path: Path,
) -> None:
    plan = load_plan(PLANS / "short_sleeve_top_2step.json")
    rig = make_rig(operator=OracleOperator(plan))
    records: list[dict] = []
    log = TreeLog(rig.tree, sinks=[records.append])
    lines: list[str] = []
    CompactTreeLines(rig.tree, lines.append)
    truth: dict[int, list[str]] = {}
    nodes = [n for n in _preorder(rig.root)]

    def remember(tree: py_trees.trees.BehaviourTree) -> None:
        truth[tree.count] = [n.status.value for n in nodes]

    rig.tree.add_post_tick_handler(remember)
    rig.run_to_end()
    ticks = [r for r in records if r["type"] == "tick"]
    assert 10 < len(ticks) < rig.tree.count  # quiet ticks make no record
    for tick in (ticks[0]["tick"], ticks[len(ticks) // 2]["tick"], rig.tree.count - 1):
        assert statuses_at(log.structure, records, tick) == truth[tick]
    writes = {k: v for r in ticks for k, v in r.get("bb", {}).items()}
    assert writes["/foldtree/skeleton"]["by"] == "Capture image, extract skeleton"
    assert "nodes" in writes["/foldtree/skeleton"]["v"]
    assert writes["/foldtree/camera_image"]["v"] == "array (480, 640, 3) uint8"
    # compact mode: one short line per change of the tip, ending at the last leaf
    assert len(lines) < 60 and lines[-1].endswith("[SUCCESS] run complete: 1 garment(s)")
    assert all(line.count("\n") == 0 for line in lines)


def _preorder(root: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    out = [root]
    for c in root.children:
        out += _preorder(c)
    return out


def test_the_log_file_is_atomic_and_reads_back(tmp_path: Path) -> None:
    structure = {"type": "tree", "nodes": [{"id": 0, "name": "root", "children": []}]}
    writer = TreeLogWriter(tmp_path / LOG_NAME, structure)
    writer.write({"type": "tick", "tick": 0, "t": 0.0, "tip": 0, "s": {"0": "RUNNING"}})
    writer.flush()
    assert not (tmp_path / LOG_NAME).exists()  # streamed to .partial until closed
    assert read_tree_log(tmp_path)[1][0]["s"] == {"0": "RUNNING"}  # a run still going
    writer.close()
    assert read_tree_log(tmp_path / LOG_NAME) == (
        structure,
        [{"type": "tick", "tick": 0, "t": 0.0, "tip": 0, "s": {"0": "RUNNING"}}],
    )
    # a crash cut the last line: the rest still reads
    path = tmp_path / LOG_NAME
    path.write_text(path.read_text() + '{"type": "tick", "ti')
    assert len(read_tree_log(path)[1]) == 1


@pytest.mark.parametrize(
    ("text", "error", "fragment"),
    [
        (None, InputError, "holds no tree_log.jsonl"),
        ('{"type": "tick", "tick": 0}\n', SchemaError, "first line must be the tree"),
        ('{"type": "tree", "nodes": []}\n[1, 2]\n{}\n', SchemaError, ":2: not a tree log"),
        ('{"type": "tree"\n{"type": "tick"}\n', SchemaError, ":1: not valid JSON"),
    ],
)
def test_bad_logs_name_the_file_and_line(
    tmp_path: Path, text: str | None, error: type, fragment: str
) -> None:
    if text is not None:
        (tmp_path / LOG_NAME).write_text(text)
    with pytest.raises(error, match=fragment):
        read_tree_log(tmp_path)


def test_values_are_summarised_cheaply() -> None:
    assert summarise(np.zeros((4, 5, 3), np.uint8)) == "array (4, 5, 3) uint8"
    assert summarise([1, 2, 3]) == "list of 3"
    assert summarise("x" * 500).endswith("\u2026") and len(summarise("x" * 500)) == 100
    assert summarise(True) == "True"


def test_every_run_writes_its_tree_log(tmp_path: Path) -> None:
    summary = run_main_job(
        RunOptions(
            garment_class=GarmentClass.SHORT_SLEEVE_TOP,
            plan=load_plan(PLAN2),
            out_dir=tmp_path,
            items=default_items(1),
            backend="dry-run",
        ),
        err=io.StringIO(),
    )
    assert summary.status == "completed"
    structure, records = read_tree_log(tmp_path)
    names = [n["name"] for n in structure["nodes"]]
    assert names[0] == "Foldtree" and "Robot performs action" in names
    kinds = [r["kind"] for r in records if r["type"] == "ctx"]
    assert kinds.count("decision") == len(read_decisions(tmp_path / "decisions.jsonl"))
    assert {"prompt", "skeleton", "proposal", "progress", "tally"} <= set(kinds)
    last = statuses_at(structure, records, max(r["tick"] for r in records))
    assert last[0] == "SUCCESS"
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "completed"
