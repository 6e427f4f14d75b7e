"""``foldtree run --show-tree=compact``: one line per change, the tip and its ancestors only.

Why: the full unicode tree on every change is 40 lines a time (540 lines for one dry-run
garment); what a person follows is where the tree is: the path from the root to the tip, with
the tip's status and feedback, e.g. ``tick 12: Foldtree > Stop or fold > Algorithm 1 > ... >
Accept or reject representation [RUNNING] waiting for representation``.
"""

from __future__ import annotations

from collections.abc import Callable

import py_trees


def tip_path(tree: py_trees.trees.BehaviourTree) -> tuple[str, str, str]:
    """``(path from the root to the tip, the tip's status, its feedback)``."""
    tip = tree.tip()
    if tip is None:
        return ("", tree.root.status.value, "")
    names = []
    node: py_trees.behaviour.Behaviour | None = tip
    while node is not None:
        names.append(node.name)
        node = node.parent
    return (" > ".join(reversed(names)), tip.status.value, tip.feedback_message)


class CompactTreeLines:
    """Calls ``line(text)`` after every tick in which the tip or its status changed (a mere
    feedback change, such as motion progress, is not a change)."""

    def __init__(self, tree: py_trees.trees.BehaviourTree, line: Callable[[str], None]) -> None:
        self._line = line
        self._last: tuple[str, str] | None = None
        self.lines = 0
        tree.add_post_tick_handler(self._after_tick)

    def _after_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        path, status, feedback = tip_path(tree)
        if (path, status) == self._last:
            return
        self._last = (path, status)
        self.lines += 1
        text = f"tick {tree.count}: {path} [{status}]"
        self._line(f"{text} {feedback}" if feedback else text)
