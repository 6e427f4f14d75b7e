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
