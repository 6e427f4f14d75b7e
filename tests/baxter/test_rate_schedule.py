"""A report schedule keeps its rate on a clock stepped faster and unevenly."""

from __future__ import annotations

import numpy as np
import pytest

from baxter.rate_schedule import RateSchedule
from skeleton.errors import InputError


def _due_stamps(schedule: RateSchedule, stamps: np.ndarray) -> np.ndarray:
    return np.array([t for t in stamps if schedule.due(float(t))])


def test_physics_steps_at_240_hz_give_reports_at_100_hz() -> None:
    steps = np.arange(1, 2401) / 240.0  # 10 s of physics steps
    due = _due_stamps(RateSchedule(100.0), steps)
    assert abs(due.size - 1000) <= 1
    # each report at the first step at or after its slot: never more than one step late,
    # so the gaps are whole steps and no gap exceeds a period plus a step
    assert np.max(np.diff(due)) <= 0.01 + 1 / 240 + 1e-9
    assert np.min(np.diff(due)) >= 1 / 240 - 1e-9


def test_a_late_report_does_not_push_the_later_ones() -> None:
    schedule = RateSchedule(10.0)
    assert schedule.due(0.0)
    assert schedule.due(0.13)  # 30 ms late
    assert not schedule.due(0.19)
    assert schedule.due(0.2)  # its slot, not 0.23


def test_after_a_pause_longer_than_a_period_the_schedule_restarts_from_then() -> None:
    schedule = RateSchedule(10.0)
    assert schedule.due(0.0)
    assert schedule.due(5.0)  # between motions nothing was asked for
    assert not schedule.due(5.05)  # not a burst of the 49 missed slots
    assert schedule.due(5.1)


def test_no_rate_is_never_due_and_a_new_rate_starts_at_once() -> None:
    schedule = RateSchedule(None)
    assert not any(schedule.due(t) for t in np.linspace(0, 10, 50))
    schedule.set_rate(1.0)
    assert schedule.due(10.0)


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan"), float("inf")])
def test_a_rate_that_is_not_positive_and_finite_is_refused_naming_the_report(rate: float) -> None:
    with pytest.raises(InputError, match="joint state rate must be > 0 Hz"):
        RateSchedule(rate, what="joint state")
