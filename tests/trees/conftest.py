"""Fixtures for the tree's tests: a fake clock and rigs that tick the Algorithm 1 tree by hand
(shut down after the test, also when it fails)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest

from tests.behaviours.leaf_rig import FakeClock
from tests.trees.tree_rig import Rig, make_rig


@pytest.fixture
def fake_clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def tree_rig() -> Iterator[Callable[..., Rig]]:
    """``tree_rig(**kwargs)`` builds a :class:`~tests.trees.tree_rig.Rig` (see
    :func:`~tests.trees.tree_rig.make_rig` for the arguments); every rig made is shut down at
    the end of the test."""
    made: list[Rig] = []

    def build(**kwargs: Any) -> Rig:
        rig = make_rig(**kwargs)
        made.append(rig)
        return rig

    yield build
    for rig in made:
        rig.tree.shutdown()
