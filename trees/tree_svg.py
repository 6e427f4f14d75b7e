"""A dependency-free SVG picture of a py_trees tree (top-down layered layout).

Why this exists: ``pydot`` only writes dot text; turning it into SVG needs Graphviz's ``dot``
program, which a pip-only machine does not have. Researchers still want a picture of the tree
they are running, so :func:`tree_to_svg` lays the tree out itself: every behaviour is a box
(coloured and shaped like py_trees' own dot rendering: sequences orange boxes, selectors cyan
octagons, parallels gold parallelograms, decorators white and leaves grey rounded boxes), one
layer per depth, parents centred over their children, edges from each parent's bottom to its
children's tops. :func:`trees.tree_render.render_tree` keeps Graphviz's output when ``dot`` is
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
BOX_HEIGHT_PX = 26.0
BOX_PAD_PX = 10.0
H_GAP_PX = 12.0
LAYER_GAP_PX = 34.0
MARGIN_PX = 10.0


@dataclass
class _Box:
    """One behaviour's box: its label, style and (after layout) its centre and width [px]."""

    label: str
    kind: str
    fill: str
    width_px: float
    children: list[_Box] = field(default_factory=list)
    subtree_width_px: float = 0.0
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


def _measure(box: _Box) -> float:
    """Subtree width: the box itself or its children side by side, whichever is wider."""
    children = sum(_measure(c) for c in box.children) + H_GAP_PX * max(0, len(box.children) - 1)
    box.subtree_width_px = max(box.width_px + H_GAP_PX, children)
    return box.subtree_width_px


def _place(box: _Box, left_px: float, depth: int) -> None:
    """Centre ``box`` in its subtree's span and its children's row under it."""
    box.x_px = left_px + box.subtree_width_px / 2.0
    box.y_px = MARGIN_PX + depth * (BOX_HEIGHT_PX + LAYER_GAP_PX) + BOX_HEIGHT_PX / 2.0
    if not box.children:
        return
    span = sum(c.subtree_width_px for c in box.children) + H_GAP_PX * (len(box.children) - 1)
    cursor = left_px + (box.subtree_width_px - span) / 2.0
    for child in box.children:
        _place(child, cursor, depth + 1)
        cursor += child.subtree_width_px + H_GAP_PX


def _walk(box: _Box) -> list[_Box]:
    out = [box]
    for c in box.children:
        out += _walk(c)
    return out


def _shape(box: _Box) -> str:
    """The box outline as one SVG element (rect or polygon)."""
    w, h = box.width_px, BOX_HEIGHT_PX
    x0, y0 = box.x_px - w / 2.0, box.y_px - h / 2.0
    style = f'fill="{box.fill}" stroke="black" stroke-width="1"'
    if box.kind == "selector":
        c = 7.0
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
        s = 8.0
        pts = [(x0 + s, y0), (x0 + w, y0), (x0 + w - s, y0 + h), (x0, y0 + h)]
        return f'<polygon points="{_points(pts)}" {style}/>'
    radius = 12.0 if box.kind in ("behaviour", "decorator") else 0.0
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
        holding the behaviour's label) and one ``<line class="edge">`` per parent-child link.
    """
    top = _build(root)
    _measure(top)
    _place(top, MARGIN_PX, 0)
    boxes = _walk(top)
    depth = max(
        round((b.y_px - MARGIN_PX - BOX_HEIGHT_PX / 2) / (BOX_HEIGHT_PX + LAYER_GAP_PX))
        for b in boxes
    )
    width = top.subtree_width_px + 2 * MARGIN_PX
    height = (depth + 1) * (BOX_HEIGHT_PX + LAYER_GAP_PX) - LAYER_GAP_PX + 2 * MARGIN_PX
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
            out.append(
                f'<line class="edge" x1="{b.x_px:.1f}" y1="{b.y_px + BOX_HEIGHT_PX / 2:.1f}" '
                f'x2="{c.x_px:.1f}" y2="{c.y_px - BOX_HEIGHT_PX / 2:.1f}" stroke="#555"/>'
            )
    for b in boxes:
        out.append(f'<g class="node" data-kind={quoteattr(b.kind)}>')
        out.append(_shape(b))
        out.append(
            f'<text x="{b.x_px:.1f}" y="{b.y_px + FONT_SIZE_PX * 0.35:.1f}" '
            f'text-anchor="middle">{escape(b.label)}</text>'
        )
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"
