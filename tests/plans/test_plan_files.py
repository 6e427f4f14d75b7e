"""A plan's time stamp, its text layout, and where its atomic save puts the temporary file."""

from __future__ import annotations

import os
import re
import time
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import pytest

from plans.plan import FoldAction, FoldingPlan, plan_to_json, save_plan
from skeleton.garment_classes import GarmentClass
from tests.plans.plan_testdata import shirt

STAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ$")
ACTION = FoldAction(1, 3, 0.12)


@pytest.fixture
def local_time_not_utc(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The process's local time zone 5:30 h east of UTC, so a local time cannot pass as UTC."""
    monkeypatch.setenv("TZ", "IST-05:30")
    time.tzset()
    yield
    monkeypatch.undo()
    time.tzset()


def test_a_new_plan_is_stamped_now_in_utc_to_the_second(local_time_not_utc: None) -> None:
    before = datetime.now(UTC).replace(microsecond=0)
    plan = FoldingPlan.create(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (ACTION,))
    after = datetime.now(UTC)
    assert STAMP.match(plan.created_utc), plan.created_utc
    stamped = datetime.fromisoformat(plan.created_utc)
    assert before <= stamped <= after
    assert plan.name == ""


def test_a_given_time_is_stamped_as_the_same_instant_in_utc(local_time_not_utc: None) -> None:
    noon_east = datetime(2026, 12, 13, 10, 0, 0, 123456, tzinfo=timezone(timedelta(hours=5)))
    plan = FoldingPlan.create(
        GarmentClass.SHORT_SLEEVE_TOP, shirt(), [ACTION], name="sleeves", now_utc=noon_east
    )
    assert plan.created_utc == "2026-12-13T05:00:00Z"
    assert plan.name == "sleeves" and plan.actions == (ACTION,)


def test_adding_an_action_keeps_the_plans_name_and_stamp() -> None:
    plan = FoldingPlan.create(
        GarmentClass.SHORT_SLEEVE_TOP,
        shirt(),
        (),
        name="draft",
        now_utc=datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC),
    )
    grown = plan.with_action(ACTION)
    assert (grown.name, grown.created_utc, grown.actions) == (
        "draft",
        "2026-01-02T03:04:05Z",
        (ACTION,),
    )


def _text_lines(plan: FoldingPlan) -> list[str]:
    return plan_to_json(plan).splitlines()


def test_the_plan_text_has_one_line_per_field_and_per_action() -> None:
    two = FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (ACTION, FoldAction(2, 3)), name="n")
    lines = _text_lines(two)
    assert lines[0] == "{" and lines[-1] == "}"
    assert lines[1:4] == [' "schema": "foldtree.plan/1",', ' "name": "n",', ' "created_utc": "",']
    start = lines.index(' "actions": [')
    assert lines[start + 1].startswith('  {"pick_node": 1, "place_node": 3,')
    assert lines[start + 1].endswith("},")
    assert lines[start + 2].startswith('  {"pick_node": 2,') and lines[start + 3] == " ],"
    assert lines[start + 4].startswith(' "reference": {') and len(lines) == start + 6


def test_a_plan_without_actions_writes_an_empty_list() -> None:
    empty = FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), ())
    assert ' "actions": [],' in _text_lines(empty)


def test_the_temporary_file_is_a_hidden_sibling_so_the_rename_is_atomic(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "plans" / "sleeves.json"
    target.parent.mkdir()
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # not where the plan goes
    renamed: list[tuple[Path, Path]] = []
    real_replace = os.replace

    def recording_replace(src: str, dst: Path) -> None:
        renamed.append((Path(src), Path(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", recording_replace)
    plan = FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (ACTION,))
    assert save_plan(plan, target) == target
    ((src, dst),) = renamed
    assert dst == target
    assert src.parent == target.parent
    assert src.name.startswith(".sleeves.json.") and src.name.endswith(".tmp")
    assert sorted(p.name for p in target.parent.iterdir()) == ["sleeves.json"]
    assert list(elsewhere.iterdir()) == []


def test_a_plan_saved_by_bare_name_goes_to_the_working_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    plan = FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (ACTION,))
    save_plan(plan, "bare.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bare.json"]
    assert (tmp_path / "bare.json").read_text(encoding="utf-8") == plan_to_json(plan)


def test_the_content_hash_names_what_the_plan_does_not_what_it_is_called() -> None:
    base = FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (ACTION,), name="a")
    digest = base.content_sha256()
    assert re.fullmatch(r"[0-9a-f]{64}", digest)
    renamed = FoldingPlan(
        GarmentClass.SHORT_SLEEVE_TOP,
        shirt(),
        (ACTION,),
        name="b",
        created_utc="2026-01-02T03:04:05Z",
    )
    assert renamed.content_sha256() == digest
    others = [
        FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (FoldAction(1, 3, 0.2),)),
        FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (ACTION, ACTION)),
        FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(size_px=210.0), (ACTION,)),
        FoldingPlan(GarmentClass.LONG_SLEEVE_TOP, shirt(garment_class=None), (ACTION,)),
    ]
    assert len({digest, *(p.content_sha256() for p in others)}) == 5


def test_the_content_hash_survives_saving_and_loading(tmp_path: Path) -> None:
    from plans.plan import load_plan

    plan = FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (ACTION,), name="a")
    assert load_plan(save_plan(plan, tmp_path / "p.json")).content_sha256() == (
        plan.content_sha256()
    )


def test_the_content_hash_of_a_plan_does_not_change_between_versions() -> None:
    # `--resume` compares this digest with the one an earlier run wrote into run.json: a new
    # version that hashed the same plan differently would refuse every resume. The plan's
    # JSON is the same on every machine by construction (the pixel coordinates of an unturned
    # frame are IEEE sums and products, correctly rounded everywhere; no trigonometry, no BLAS).
    plan = FoldingPlan(GarmentClass.SHORT_SLEEVE_TOP, shirt(), (ACTION,), name="a")
    assert plan.content_sha256() == (
        "23639647c57e4f7454b2437c5f275a5c721599771978c0730e72ed00acb0ab19"
    )
