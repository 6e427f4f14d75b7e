"""``foldtree tree render``: the Algorithm 1 tree as text, dot and SVG (Graphviz or built in)."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import py_trees
import pytest

from skeleton.errors import FoldtreeError
from trees.algorithm1 import create_root
from trees.cli import main
from trees.tree_render import render_tree
from trees.tree_svg import tree_to_svg

SVG = "{http://www.w3.org/2000/svg}"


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


def _svg_boxes(svg_text: str) -> tuple[list[str], list[tuple[float, float, float, float]], int]:
    """Labels, bounding boxes (x0, y0, x1, y1) and edge count of a built-in SVG render."""
    root = ET.fromstring(svg_text)
    labels: list[str] = []
    boxes: list[tuple[float, float, float, float]] = []
    for g in root.iter(f"{SVG}g"):
        if g.get("class") != "node":
            continue
        text = g.find(f"{SVG}text")
        assert text is not None and text.text
        labels.append(text.text)
        shape = g.find(f"{SVG}rect")
        if shape is not None:
            x, y = float(shape.get("x", "0")), float(shape.get("y", "0"))
            w, h = float(shape.get("width", "0")), float(shape.get("height", "0"))
            boxes.append((x, y, x + w, y + h))
        else:
            poly = g.find(f"{SVG}polygon")
            assert poly is not None
            pts = [tuple(float(v) for v in p.split(",")) for p in poly.get("points", "").split()]
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            boxes.append((min(xs), min(ys), max(xs), max(ys)))
    edges = sum(1 for e in root.iter(f"{SVG}polyline") if e.get("class") == "edge")
    return labels, boxes, edges


def test_svg_render_without_graphviz_draws_every_behaviour_without_overlaps(
    tmp_path: Path,
) -> None:
    # a pip-only machine has no Graphviz 'dot' program: the built-in layout draws the SVG
    tree = create_root()
    names = [b.name for b in tree.iterate()]
    labels, boxes, edges = _svg_boxes(render_tree("svg", tree, svg_engine="builtin"))
    assert len(labels) == len(names)
    for name in names:
        assert any(label.endswith(name) or name in label for label in labels), name
    assert edges == len(names) - 1
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            overlap = a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
            assert not overlap, (a, b)


def test_svg_render_puts_children_below_their_parent_indented() -> None:
    seq = py_trees.composites.Sequence("Parent & <child>", memory=True)
    seq.add_children([py_trees.behaviours.Success("a"), py_trees.behaviours.Failure("b")])
    labels, boxes, edges = _svg_boxes(tree_to_svg(seq))
    assert "Parent & <child>" in labels[0]  # escaped in the file, intact once parsed
    assert edges == 2
    assert boxes[1][1] > boxes[0][3] and boxes[2][1] > boxes[1][3]  # rows in tree order
    assert boxes[1][0] > boxes[0][0] and boxes[2][0] == boxes[1][0]  # children indented


def test_builtin_svg_of_algorithm_1_is_readable_fitted_to_a_laptop_screen() -> None:
    # the layered drawing was 4313 x 706 px: fitted to 1366 x 768 its labels were 2 px tall
    root = ET.fromstring(render_tree("svg", create_root(), svg_engine="builtin"))
    width, height = float(root.get("width", "0")), float(root.get("height", "0"))
    scale = min(1366 / width, 768 / height)
    assert float(root.get("font-size", "0")) * scale >= 10.0, (width, height)


def test_dot_render_quotes_names_so_a_colon_is_not_a_port() -> None:
    import pydot

    text = render_tree("dot")
    assert '"Accepted: send to robot"' in text
    (graph,) = pydot.graph_from_dot_data(text)
    names: set[str] = set()

    def walk(g: pydot.Graph) -> None:
        for n in g.get_nodes():
            if n.get_name() not in ("node", "edge", "graph"):
                names.add(n.get_name().strip('"'))
        for e in g.get_edges():
            names.update((e.get_source().strip('"'), e.get_destination().strip('"')))
        for sub in g.get_subgraphs():
            walk(sub)

    walk(graph)
    behaviours = {b.name for b in create_root().iterate()}
    assert names == behaviours  # every edge end is a node: none was cut at a ':'


def test_svg_render_from_the_cli_always_writes_an_svg(tmp_path: Path) -> None:
    out = tmp_path / "tree.svg"
    assert main(["tree", "render", "--format", "svg", "--out", str(out)]) == 0
    root = ET.parse(out).getroot()
    assert root.tag == f"{SVG}svg"
    assert "Robot performs action" in out.read_text()


@pytest.mark.skipif(shutil.which("dot") is not None, reason="Graphviz is installed")
def test_svg_render_insisting_on_graphviz_without_it_says_so() -> None:
    with pytest.raises(FoldtreeError, match="Graphviz"):
        render_tree("svg", svg_engine="graphviz")


def test_ascii_render_to_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tree", "render"]) == 0
    assert "Foldtree" in capsys.readouterr().out


def test_render_to_an_unwritable_place_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # an unwritable --out is bad input (exit 2), not a traceback
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["tree", "render", "--out", str(blocker / "tree.txt")]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert main(["tree", "render", "--out", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
