"""Render the Algorithm 1 tree as text (always available), Graphviz dot, or SVG.

SVG comes from Graphviz's ``dot`` program (through pydot) when it is installed, because its
layout is the best; on a pip-only machine without ``dot`` the built-in renderer
(:mod:`trees.tree_svg`, a top-down layered layout) draws it instead, so ``--format svg`` always
gives a picture.
"""

from __future__ import annotations

import shutil
from typing import Any, Literal

import py_trees

from skeleton.errors import FoldtreeError, InputError
from trees.algorithm1 import create_root

SvgEngine = Literal["auto", "graphviz", "builtin"]


def _quoted(name: str) -> str:
    if len(name) >= 2 and name.startswith('"') and name.endswith('"'):
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def quote_dot_names(graph: Any) -> None:
    """Quote every node name and edge end of a pydot graph (and its subgraphs).

    Why: py_trees names dot nodes after the behaviours, and pydot leaves a name such as
    ``Accepted: send to robot`` unquoted, which Graphviz reads as node ``Accepted``, port
    ``" send to robot"`` (it warns and draws edges to the wrong node).
    """
    for node in graph.get_nodes():
        name = node.get_name()
        if name in ("node", "edge", "graph"):
            continue
        port = node.obj_dict.get("port")  # pydot split "a: b" into name "a", port ": b"
        if port and not name.startswith('"'):
            name += port
            node.obj_dict["port"] = None
        node.set_name(_quoted(name))
    for edge in graph.get_edges():
        src, dst = edge.obj_dict["points"]
        edge.obj_dict["points"] = (_quoted(str(src)), _quoted(str(dst)))
    for sub in graph.get_subgraphs():
        quote_dot_names(sub)


def render_tree(
    fmt: str,
    root: py_trees.behaviour.Behaviour | None = None,
    *,
    svg_engine: SvgEngine = "auto",
) -> str:
    """The tree (default: :func:`create_root` with no infrastructure) as ``ascii``, ``dot``
    or ``svg`` text.

    ``svg_engine`` picks who draws SVG: ``"auto"`` Graphviz when its ``dot`` program is on the
    PATH, else the built-in layout; ``"graphviz"`` insists on Graphviz (error without it);
    ``"builtin"`` always uses :func:`trees.tree_svg.tree_to_svg`.
    """
    if svg_engine not in ("auto", "graphviz", "builtin"):
        raise InputError(f"unknown SVG engine {svg_engine!r}; valid: auto, graphviz, builtin")
    tree = root if root is not None else create_root()
    if fmt == "ascii":
        return py_trees.display.ascii_tree(tree)
    if fmt == "unicode":
        return py_trees.display.unicode_tree(tree)
    if fmt == "svg" and (
        svg_engine == "builtin" or (svg_engine == "auto" and shutil.which("dot") is None)
    ):
        from trees.tree_svg import tree_to_svg

        return tree_to_svg(tree)
    if fmt in ("dot", "svg"):
        graph = py_trees.display.dot_tree(tree, with_blackboard_variables=False)
        quote_dot_names(graph)
        if fmt == "dot":
            return str(graph.to_string())
        if shutil.which("dot") is None:
            raise FoldtreeError(
                "SVG through Graphviz needs its 'dot' program, which is not installed (apt "
                "install graphviz); the built-in SVG renderer needs nothing"
            )
        svg = graph.create(format="svg")
        return svg.decode("utf-8") if isinstance(svg, bytes) else str(svg)
    raise InputError(f"unknown tree format {fmt!r}; valid: ascii, dot, svg")
