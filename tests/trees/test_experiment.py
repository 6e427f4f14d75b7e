"""``foldtree experiment table1`` (the paper's Table I in simulation), rehearsed in the dry run
with one repetition so the whole command runs in the suite."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from trees.cli import main
from trees.report import PAPER_TABLE1


def test_table1_prints_every_item_beside_the_papers_numbers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "t1"
    argv = ["experiment", "table1", "--out", str(out), "--backend", "dry-run", "--repeats", "1"]
    assert main(argv) == 0
    said = capsys.readouterr()
    assert "Paper: representation" in said.out
    assert "| 25/30 (83%) | 69/84 (82%) |" in said.out  # the paper's totals beside ours
    assert "/10 (" in said.out and "/28 (" in said.out  # ours: 10 repetitions, 28 proposals
    assert "[4/4] trousers_2step" in said.err  # progress per configuration
    rows = list(csv.DictReader((out / "report.csv").open()))
    got = {(r["garment_class"], int(r["plan_steps"]), r["item"]) for r in rows}
    assert got == set(PAPER_TABLE1)
    for r in rows:
        assert r["repetitions"] == "1"
        paper = PAPER_TABLE1[(r["garment_class"], int(r["plan_steps"]), r["item"])]
        assert (r["paper_representation"], r["paper_proposal"]) == paper
    for name in ("short_sleeve_top_2step", "short_sleeve_top_4step", "trousers_2step"):
        assert (out / name / "report.md").is_file()


def test_table1_with_bad_repeats_exits_2_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["experiment", "table1", "--out", str(tmp_path / "t"), "--backend", "dry-run"]
    assert main([*argv, "--repeats", "0"]) == 2
    err = capsys.readouterr().err
    assert "--repeats must be >= 1" in err and "[1/4]" not in err
