"""Folding plans: values, JSON round trips, atomic saving and validated loading."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plans.plan import (
    SCHEMA,
    FoldAction,
    FoldingPlan,
    PlanError,
    load_plan,
    plan_to_json,
    save_plan,
)
from skeleton.errors import InputError, SchemaError
from skeleton.garment_classes import GarmentClass
from tests.plans.plan_testdata import shirt

PLANS_DIR = Path(__file__).resolve().parents[2] / "plans"


def _plan(**kwargs: Any) -> FoldingPlan:
    actions = kwargs.pop(
        "actions",
        (
            FoldAction(1, 3, 0.12),
            FoldAction(2, 3, 0.08, pick_offset_uv=(0.05, -0.02), arm="right"),
        ),
    )
    return FoldingPlan.create(
        GarmentClass.SHORT_SLEEVE_TOP,
        shirt(),
        actions,
        name="sleeves in",
        now_utc=datetime(2026, 12, 13, 5, 0, 0, tzinfo=UTC),
    )


def _doc(**overrides: Any) -> dict[str, Any]:
    doc = _plan().to_json_dict()
    doc.update(overrides)
    return doc


def _write(tmp_path: Path, doc: object, name: str = "plan.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def test_plan_round_trips_through_json_file(tmp_path: Path) -> None:
    plan = _plan()
    path = save_plan(plan, tmp_path / "plan.json")
    loaded = load_plan(path)
    assert loaded == plan
    assert json.loads(path.read_text())["schema"] == SCHEMA
    assert loaded.created_utc == "2026-12-13T05:00:00Z"
    assert loaded.actions[1].pick_offset_uv == (0.05, -0.02)
    assert loaded.actions[1].arm == "right"


def test_action_defaults_fill_in_when_fields_are_omitted(tmp_path: Path) -> None:
    doc = _doc(actions=[{"pick_node": 1, "place_node": 3}])
    plan = load_plan(_write(tmp_path, doc))
    assert plan.actions == (FoldAction(1, 3),)
    assert plan.actions[0].lift_height_m == pytest.approx(0.10)


def test_with_action_appends_and_used_nodes_lists_them() -> None:
    plan = _plan(actions=()).with_action(FoldAction(4, 0)).with_action(FoldAction(1, 3))
    assert [a.pick_node for a in plan.actions] == [4, 1]
    assert plan.used_nodes() == (0, 1, 3, 4)


def test_saved_plan_is_readable_by_others_not_private_like_a_temp_file(tmp_path: Path) -> None:
    path = save_plan(_plan(), tmp_path / "plan.json")
    assert path.stat().st_mode & 0o777 == 0o644
    path.chmod(0o600)
    save_plan(_plan(), path)  # an existing file keeps its permissions
    assert path.stat().st_mode & 0o777 == 0o600


def test_save_replaces_an_existing_plan(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    save_plan(_plan(), path)
    newer = _plan(actions=(FoldAction(4, 0, 0.2),))
    save_plan(newer, path)
    assert load_plan(path) == newer
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_crash_during_save_leaves_old_plan_intact_and_no_temp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "plan.json"
    old = _plan()
    save_plan(old, path)
    before = path.read_bytes()

    def crash(src: object, dst: object) -> None:
        raise OSError("simulated power cut")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="simulated power cut"):
        save_plan(_plan(actions=(FoldAction(4, 0),)), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_crash_while_writing_leaves_no_half_written_plan(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "plan.json"

    def crash(fd: int) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", crash)
    with pytest.raises(OSError, match="disk full"):
        save_plan(_plan(), path)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"schema": "foldtree.plan/0"}, r"schema = 'foldtree.plan/0' is not 'foldtree.plan/1'"),
        ({"garment_class": "hat"}, r"garment_class = 'hat' is not one of"),
        ({"actions": "fold it"}, r"actions = 'fold it' must be a list"),
        ({"actions": [{"pick_node": 1}]}, r"actions\[0\] is missing the field 'place_node'"),
        (
            {"actions": [{"pick_node": "1", "place_node": 3}]},
            r"actions\[0\]\.pick_node = '1' must be an integer",
        ),
        (
            {"actions": [{"pick_node": 1, "place_node": 3}, {"pick_node": 9, "place_node": 3}]},
            r"actions\[1\]\.pick_node = 9 is not a node of the reference skeleton \(nodes 0\.\.4\)",
        ),
        (
            {"actions": [{"pick_node": 1, "place_node": 3, "lift_height_m": -0.1}]},
            r"actions\[0\]\.lift_height_m = -0\.1 must be in \(0, 0\.5\] m",
        ),
        (
            {"actions": [{"pick_node": 1, "place_node": 3, "lift_height_m": 2}]},
            r"actions\[0\]\.lift_height_m = 2 must be in",
        ),
        (
            {"actions": [{"pick_node": 1, "place_node": 3, "pick_offset_uv": [0.1]}]},
            r"actions\[0\]\.pick_offset_uv = \[0\.1\] must be a pair",
        ),
        (
            {"actions": [{"pick_node": 1, "place_node": 3, "arm": "middle"}]},
            r"actions\[0\]\.arm = 'middle' must be one of",
        ),
        (
            {"actions": [{"pick_node": 1, "place_node": 3, "pik_node": 2}]},
            r"actions\[0\] has unknown field\(s\) \['pik_node'\]",
        ),
        ({"created_utc": "yesterday"}, r"created_utc = 'yesterday' is not an ISO-8601"),
        ({"reference": {"schema": "foldtree.skeleton/1"}}, r"reference: .*missing the field"),
    ],
)
def test_bad_plan_is_rejected_naming_file_field_and_value(
    tmp_path: Path, overrides: dict[str, Any], expected: str
) -> None:
    path = _write(tmp_path, _doc(**overrides))
    with pytest.raises(PlanError, match=expected) as info:
        load_plan(path)
    assert str(info.value).startswith(f"{path}: ")
    assert isinstance(info.value, SchemaError) and isinstance(info.value, InputError)


def test_missing_top_level_field_is_named(tmp_path: Path) -> None:
    doc = _doc()
    del doc["reference"]
    with pytest.raises(PlanError, match=r"missing the field 'reference'"):
        load_plan(_write(tmp_path, doc))


def test_unreadable_and_non_json_plan_files_are_rejected(tmp_path: Path) -> None:
    with pytest.raises(PlanError, match="no such plan file"):
        load_plan(tmp_path / "absent.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": ')
    with pytest.raises(PlanError, match=r"bad.json: not valid JSON \(line 1"):
        load_plan(bad)
    with pytest.raises(PlanError, match="must be a JSON object"):
        load_plan(_write(tmp_path, [1, 2]))


def test_reference_of_another_class_is_rejected() -> None:
    with pytest.raises(PlanError, match=r"reference\.garment_class = 'short_sleeve_top' differs"):
        FoldingPlan(GarmentClass.TROUSERS, shirt(), (FoldAction(1, 3),))


def test_action_that_does_not_move_the_cloth_is_rejected() -> None:
    with pytest.raises(PlanError, match="would not move the cloth"):
        FoldAction(2, 2)
    FoldAction(2, 2, pick_offset_uv=(0.0, 0.1))  # same node, different points: fine


def test_every_example_plan_loads_and_matches_its_class() -> None:
    paths = sorted(PLANS_DIR.glob("*.json"))
    assert len(paths) >= 6, f"expected the example plans in {PLANS_DIR}"
    seen = set()
    for p in paths:
        plan = load_plan(p)
        assert plan.actions, p
        assert p.stem.startswith(plan.garment_class.value), p
        assert plan.reference.garment_class == plan.garment_class
        seen.add(plan.garment_class)
    assert seen == set(GarmentClass)


finite_uv = st.tuples(st.floats(-1.0, 1.0, allow_nan=False), st.floats(-1.0, 1.0, allow_nan=False))


@st.composite
def fold_actions(draw: st.DrawFn) -> FoldAction:
    pick = draw(st.integers(0, 4))
    place = draw(st.integers(0, 4).filter(lambda n: n != pick))
    return FoldAction(
        pick,
        place,
        draw(st.floats(1e-3, 0.5, allow_nan=False)),
        pick_offset_uv=draw(finite_uv),
        place_offset_uv=draw(finite_uv),
        arm=draw(st.sampled_from([None, "left", "right"])),
    )


@settings(max_examples=40, deadline=None)
@given(actions=st.lists(fold_actions(), max_size=5))
def test_any_valid_plan_round_trips_exactly_through_json(actions: list[FoldAction]) -> None:
    plan = _plan(actions=tuple(actions))
    assert FoldingPlan.from_json_dict(json.loads(plan_to_json(plan))) == plan


def test_example_plan_script_regenerates_the_committed_plans(tmp_path: Path) -> None:
    # Runs plans/make_examples.py as a user would; the reference skeletons may differ from the
    # committed ones after skeleton changes, but the plans' classes and actions may not.
    script = PLANS_DIR / "make_examples.py"
    r = subprocess.run(
        [sys.executable, str(script), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    made = sorted(p.name for p in tmp_path.glob("*.json"))
    assert made == sorted(p.name for p in PLANS_DIR.glob("*.json"))
    for name in made:
        fresh, committed = load_plan(tmp_path / name), load_plan(PLANS_DIR / name)
        assert fresh.garment_class == committed.garment_class
        assert fresh.actions == committed.actions
