"""Table-I counting: a rejected representation makes its repetition's proposals wrong."""

from __future__ import annotations

from pathlib import Path

from behaviours.workflow_state import GarmentJob, GarmentOutcome
from skeleton.garment_classes import GarmentClass
from trees.report import item_rows, render_markdown, write_report


def _outcome(index: int, item: str, *, accepted: bool, errors: int) -> GarmentOutcome:
    job = GarmentJob(index=index, item=item, repeat=index % 3, garment_class=GarmentClass.TROUSERS)
    return GarmentOutcome(
        job=job,
        plan_steps=2,
        representation_accepted=accepted,
        proposal_errors=errors,
        executed=(),
        duration_s=1.0,
    )


def test_rows_count_like_table_1_and_sit_beside_the_papers_numbers(tmp_path: Path) -> None:
    outcomes = [
        _outcome(0, "pois", accepted=True, errors=0),
        _outcome(1, "pois", accepted=False, errors=0),  # representation error: 0 of 2 right
        _outcome(2, "pois", accepted=True, errors=1),
        _outcome(3, "white", accepted=True, errors=0),
    ]
    pois, white = item_rows(outcomes, plan="trousers_2step", plan_steps=2)
    assert (pois.representation, pois.proposal) == ("2/3", "3/6")
    assert (white.representation, white.proposal) == ("1/1", "2/2")
    assert pois.paper() == ("1/3", "2/6")
    md = render_markdown([pois, white], title="t", with_paper=True)
    assert "| 3/4 (75%) | 5/8 (62%) |" in md
    assert "| 4/6 (67%) | 8/12 (67%) |" in md  # the paper's totals for these two items
    md_path, csv_path = write_report(tmp_path, [pois, white], title="t")
    assert md_path.read_text().startswith("# t")
    assert csv_path.read_text().splitlines()[1].startswith("trousers,trousers_2step,2,pois,3,2,3,6")


def test_execution_failures_have_their_own_column_and_never_count_as_executed() -> None:
    from behaviours.workflow_state import ExecutedAction, ShownAction

    shown = ShownAction(0, 3, 4, (10.0, 20.0), (30.0, 40.0), 0.12)
    folds = (
        ExecutedAction(shown, completed=True, arm="left"),
        ExecutedAction(shown, completed=True, arm="left", failure="nothing grasped: 0.2 m"),
        ExecutedAction(shown, completed=False, failure="could not be planned: IKError"),
        ExecutedAction(shown, completed=False, error="stopped by the operator"),
    )
    job = GarmentJob(index=0, item="pois", repeat=0, garment_class=GarmentClass.TROUSERS)
    outcome = GarmentOutcome(job, 2, True, 0, folds, 1.0)
    (row,) = item_rows([outcome], plan="trousers_2step", plan_steps=2)
    assert (row.executed_ok, row.executed_total, row.execution_failures) == (1, 4, 2)
    md = render_markdown([row], title="t")
    assert "| Folds executed | Execution failures |" in md
    assert "| 1/4 | 2 |" in md
    assert "| 1/4 | 2 |" in md.split("**total**")[1]  # and in the total


def test_an_operator_plan_that_does_not_fit_the_plan_format_does_not_abort_the_run(
    tmp_path: Path,
) -> None:
    # an off-node point more than one garment size from every node (a rejected, badly framed
    # skeleton) does not fit the plan format; the writer must record that and go on
    import json

    from behaviours.workflow_state import ShownAction
    from tests.plans.plan_testdata import shirt
    from trees.run_files import write_garment

    skeleton = shirt(size_px=40.0)  # a skeleton far too small for the garment
    far = ShownAction(
        step=0,
        pick_node=1,
        place_node=None,
        pick_xy=skeleton.node(1).xy,
        place_xy=(600.0, 20.0),
        lift_height_m=0.1,
        source="new_plan",
    )
    job = GarmentJob(index=7, item="small", repeat=2, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    outcome = GarmentOutcome(
        job=job,
        plan_steps=1,
        representation_accepted=False,
        proposal_errors=0,
        executed=(),
        duration_s=1.0,
        new_plan=(far,),
        skeleton=skeleton,
    )
    folder = write_garment(tmp_path, outcome)
    doc = json.loads((folder / "result.json").read_text())
    assert "garment sizes" in doc["new_plan_error"]
    assert doc["new_plan"][0]["place"]["xy"] == [600.0, 20.0]  # the operator's action is kept
    assert not (folder / "new_plan.json").exists()


def test_a_garment_outcome_reads_back_from_its_result_json() -> None:
    # --resume counts the garments an earlier run finished from their result.json files
    import json
    from dataclasses import replace

    from behaviours.workflow_state import ExecutedAction, ShownAction

    job = GarmentJob(
        index=4,
        item="pois",
        repeat=1,
        garment_class=GarmentClass.TROUSERS,
        seed=400_016,
        size_scale=0.95,
        colour_rgb=(200, 30, 60),
        pattern="dots",
        rotation_deg=-12.5,
    )
    shown = ShownAction(0, 3, None, (10.5, 20.25), (30.0, 40.0), 0.12, 0.8, "operator")
    outcome = GarmentOutcome(
        job=job,
        plan_steps=2,
        representation_accepted=True,
        proposal_errors=1,
        executed=(
            ExecutedAction(shown, True, "left", 4.5, 6.25, ""),
            ExecutedAction(shown, True, "left", 4.5, 6.25, "x", failure="nothing grasped: x"),
        ),
        duration_s=12.5,
        new_plan=(replace(shown, source="new_plan"),),
        stopped=True,
    )
    doc = json.loads(json.dumps(outcome.to_json_dict()))
    back = GarmentOutcome.from_json_dict(doc)
    assert back == outcome
    assert back.to_json_dict() == outcome.to_json_dict()
    assert GarmentJob.from_json_dict(
        GarmentJob(index=0, item="a", repeat=0, garment_class=GarmentClass.SKIRT).to_json_dict()
    ) == (GarmentJob(index=0, item="a", repeat=0, garment_class=GarmentClass.SKIRT))


def test_a_fold_far_from_its_ideal_is_a_failure_counted_in_its_own_column() -> None:
    from behaviours.workflow_state import ExecutedAction, ShownAction

    shown = ShownAction(0, 3, 4, (10.0, 20.0), (30.0, 40.0), 0.12)
    poor = ExecutedAction(
        shown, completed=True, arm="left", failure="folded far from the ideal fold", fold_iou=0.6
    )
    good = ExecutedAction(shown, completed=True, arm="left", fold_iou=0.93)
    assert ExecutedAction.from_json_dict(poor.to_json_dict()) == poor  # result.json round trip
    assert poor.to_json_dict()["fold_iou"] == 0.6
    job = GarmentJob(index=0, item="pois", repeat=0, garment_class=GarmentClass.TROUSERS)
    (row,) = item_rows([GarmentOutcome(job, 2, True, 0, (good, poor), 1.0)], plan="p", plan_steps=2)
    assert (row.executed_ok, row.execution_failures, row.poor_folds) == (1, 1, 1)
    md = render_markdown([row], title="t")
    assert "| Execution failures | Far from the ideal fold |" in md
    assert "| 1/2 | 1 | 1 |" in md
