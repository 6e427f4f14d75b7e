"""Fixtures for the behaviour leaves' tests: a fake clock, a channel that remembers what was
shown, and a dry-run workcell with a garment on the table."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from baxter.dry_run_backend import DryRunBackend
from behaviours.workflow_state import GarmentJob
from skeleton.garment_classes import GarmentClass
from tests.behaviours.leaf_rig import FakeClock, ShowingChannel

#: The garment every leaf test folds: a short sleeve top whose skeleton the pipeline extracts
#: cleanly (seed 1 is the tree rig's first garment too).
JOB = GarmentJob(
    index=0, item="item", repeat=0, garment_class=GarmentClass.SHORT_SLEEVE_TOP, seed=1
)


@pytest.fixture
def fake_clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def channel() -> ShowingChannel:
    return ShowingChannel()


@pytest.fixture
def dry_run() -> Iterator[DryRunBackend]:
    """The dry-run backend with :data:`JOB`'s garment laid on the table."""
    backend = DryRunBackend()
    backend.lay_garment(JOB)
    yield backend
    backend.close()
