"""Render the Algorithm 1 tree as text (always available), Graphviz dot, or SVG.

SVG needs Graphviz's ``dot`` program (pydot calls it); without it the error says so and
suggests ``--format dot`` (which any Graphviz viewer, or https://dreampuf.github.io/GraphvizOnline,
turns into a picture).
"""

from __future__ import annotations

import shutil

import py_trees

from skeleton.errors import FoldtreeError, InputError
from trees.algorithm1 import create_root


def render_tree(fmt: str, root: py_trees.behaviour.Behaviour | None = None) -> str:
    """The tree (default: :func:`create_root` with no infrastructure) as ``ascii``, ``dot``
    or ``svg`` text."""
    tree = root if root is not None else create_root()
    if fmt == "ascii":
        return py_trees.display.ascii_tree(tree)
    if fmt == "unicode":
        return py_trees.display.unicode_tree(tree)
    if fmt in ("dot", "svg"):
        graph = py_trees.display.dot_tree(tree, with_blackboard_variables=False)
        if fmt == "dot":
            return str(graph.to_string())
        if shutil.which("dot") is None:
            raise FoldtreeError(
                "SVG needs Graphviz's 'dot' program, which is not installed (apt install "
                "graphviz); use --format dot and render it elsewhere, or --format ascii"
            )
        svg = graph.create(format="svg")
        return svg.decode("utf-8") if isinstance(svg, bytes) else str(svg)
    raise InputError(f"unknown tree format {fmt!r}; valid: ascii, dot, svg")
