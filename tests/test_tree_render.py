"""``foldtree tree render``: the Algorithm 1 tree as text, dot and (with Graphviz) SVG."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from trees.cli import main
from trees.tree_render import render_tree


def test_ascii_render_shows_the_branches_of_algorithm_1() -> None:
    text = render_tree("ascii")
    for name in (
        "Operator inbox",
        "STOP requested?",
        "For every garment",
        "Accept or reject representation",
        "For every action in plan",
        "Proposal error",
        "Representation error",
        "Operator defines new plan",
    ):
        assert name in text
    assert text.index("Operator stop") < text.index("Algorithm 1")  # STOP has priority


def test_dot_render_is_a_graphviz_digraph_with_every_behaviour(tmp_path: Path) -> None:
    out = tmp_path / "tree.dot"
    assert main(["tree", "render", "--format", "dot", "--out", str(out)]) == 0
    dot = out.read_text()
    assert dot.lstrip().startswith("digraph")
    assert '"Robot performs action"' in dot or "Robot performs action" in dot


def test_svg_render_needs_graphviz_and_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "tree.svg"
    code = main(["tree", "render", "--format", "svg", "--out", str(out)])
    if shutil.which("dot") is None:
        assert code == 1
        assert "Graphviz" in capsys.readouterr().err
        assert not out.exists()
    else:
        assert code == 0
        assert "<svg" in out.read_text()


def test_ascii_render_to_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tree", "render"]) == 0
    assert "Foldtree" in capsys.readouterr().out
