"""A dependency-free SVG picture of a py_trees tree (an indented outline, like a file tree).

Why this exists: ``pydot`` only writes dot text; turning it into SVG needs Graphviz's ``dot``
program, which a pip-only machine does not have. Researchers still want a picture of the tree
they are running, so :func:`tree_to_svg` lays the tree out itself: every behaviour is a box
(coloured and shaped like py_trees' own dot rendering: sequences orange boxes, selectors cyan
octagons, parallels gold parallelograms, decorators white and leaves grey rounded boxes), one
row per behaviour in tree order, each child indented under its parent and joined to it by an
elbow edge. Why an outline and not Graphviz's top-down layers: the Algorithm 1 tree is deep
and bushy, and its layered drawing is 4313 px wide, unreadable when fitted to a screen; the
outline is about 560 x 830 px, so at fit size on a 1366 x 768 laptop its labels stay about
10 px tall. :func:`trees.tree_render.render_tree` keeps Graphviz's output when ``dot`` is
installed and falls back to this one otherwise.

Coordinates are SVG user units (px), x to the right, y down.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from xml.sax.saxutils import escape, quoteattr

import py_trees
from py_trees import composites, decorators

#: Approximate advance of one character at :data:`FONT_SIZE_PX` (sans-serif) [px].
CHAR_WIDTH_PX = 6.6
FONT_SIZE_PX = 11
BOX_HEIGHT_PX = 18.0
BOX_PAD_PX = 8.0
ROW_PX = 22.0
INDENT_PX = 20.0
MARGIN_PX = 10.0


@dataclass
class _Box:
    """One behaviour's box: its label, style and (after layout) its left edge and top [px]."""

    label: str
    kind: str
    fill: str
    width_px: float
    children: list[_Box] = field(default_factory=list)
    x_px: float = 0.0
    y_px: float = 0.0


def _style(node: py_trees.behaviour.Behaviour) -> tuple[str, str, str]:
    """(kind, fill colour, label prefix) in the spirit of py_trees' dot rendering."""
    if isinstance(node, composites.Selector):
        return "selector", "cyan", "?"
    if isinstance(node, composites.Sequence):
        return "sequence", "orange", "\u2192"  # arrow
    if isinstance(node, composites.Parallel):
        return "parallel", "gold", "\u21c9"  # paired arrows
    if isinstance(node, decorators.Decorator):
        return "decorator", "ghostwhite", "\u25c7"  # diamond
    return "behaviour", "lightgray", ""


def _label(node: py_trees.behaviour.Behaviour, prefix: str) -> str:
    memory = getattr(node, "memory", None)
    mark = " (memory)" if memory is True else ""
    return f"{prefix} {node.name}{mark}".strip()


def _build(node: py_trees.behaviour.Behaviour) -> _Box:
    kind, fill, prefix = _style(node)
    label = _label(node, prefix)
    box = _Box(label, kind, fill, len(label) * CHAR_WIDTH_PX + 2 * BOX_PAD_PX)
    box.children = [_build(child) for child in node.children]
    return box


def _place(box: _Box, depth: int, row: int) -> int:
    """Put ``box`` on row ``row`` at indentation ``depth`` and its subtree on the rows below;
    returns the next free row."""
    box.x_px = MARGIN_PX + depth * INDENT_PX
    box.y_px = MARGIN_PX + row * ROW_PX
    row += 1
    for child in box.children:
        row = _place(child, depth + 1, row)
    return row


def _walk(box: _Box) -> list[_Box]:
    out = [box]
    for c in box.children:
        out += _walk(c)
    return out


def _shape(box: _Box) -> str:
    """The box outline as one SVG element (rect or polygon)."""
    w, h = box.width_px, BOX_HEIGHT_PX
    x0, y0 = box.x_px, box.y_px
    style = f'fill="{box.fill}" stroke="black" stroke-width="1"'
    if box.kind == "selector":
        c = 5.0
        pts = [
            (x0 + c, y0),
            (x0 + w - c, y0),
            (x0 + w, y0 + c),
            (x0 + w, y0 + h - c),
            (x0 + w - c, y0 + h),
            (x0 + c, y0 + h),
            (x0, y0 + h - c),
            (x0, y0 + c),
        ]
        return f'<polygon points="{_points(pts)}" {style}/>'
    if box.kind == "parallel":
        s = 6.0
        pts = [(x0 + s, y0), (x0 + w, y0), (x0 + w - s, y0 + h), (x0, y0 + h)]
        return f'<polygon points="{_points(pts)}" {style}/>'
    radius = 8.0 if box.kind in ("behaviour", "decorator") else 0.0
    return (
        f'<rect x="{x0:.1f}" y="{y0:.1f}" width="{w:.1f}" height="{h:.1f}" '
        f'rx="{radius:.0f}" ry="{radius:.0f}" {style}/>'
    )


def _points(pts: list[tuple[float, float]]) -> str:
    return " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)


def tree_to_svg(root: py_trees.behaviour.Behaviour, *, title: str = "") -> str:
    """The tree under ``root`` as a standalone SVG document.

    Parameters
    ----------
    root:
        Any py_trees behaviour; its ``children`` (composites and decorators) are drawn below it.
    title:
        Text of the SVG ``<title>`` (default: the root's name).

    Returns
    -------
    str
        UTF-8 SVG text with one ``<g class="node">`` per behaviour (a shape and a ``<text>``
        holding the behaviour's label) and one ``<polyline class="edge">`` per parent-child
        link.
    """
    top = _build(root)
    rows = _place(top, 0, 0)
    boxes = _walk(top)
    width = max(b.x_px + b.width_px for b in boxes) + MARGIN_PX
    height = rows * ROW_PX - (ROW_PX - BOX_HEIGHT_PX) + 2 * MARGIN_PX
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.1f} {height:.1f}" font-family="sans-serif" '
        f'font-size="{FONT_SIZE_PX}">',
        f"<title>{escape(title or root.name)}</title>",
        '<rect width="100%" height="100%" fill="white"/>',
    ]
    for b in boxes:
        for c in b.children:
            x = b.x_px + INDENT_PX / 2.0
            y = c.y_px + BOX_HEIGHT_PX / 2.0
            out.append(
                f'<polyline class="edge" points="{x:.1f},{b.y_px + BOX_HEIGHT_PX:.1f} '
                f'{x:.1f},{y:.1f} {c.x_px:.1f},{y:.1f}" fill="none" stroke="#555"/>'
            )
    for b in boxes:
        out.append(f'<g class="node" data-kind={quoteattr(b.kind)}>')
        out.append(_shape(b))
        baseline_px = b.y_px + BOX_HEIGHT_PX / 2 + FONT_SIZE_PX * 0.35
        out.append(
            f'<text x="{b.x_px + BOX_PAD_PX:.1f}" y="{baseline_px:.1f}">{escape(b.label)}</text>'
        )
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"
