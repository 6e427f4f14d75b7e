"""When a periodic report is due on a clock that advances in uneven steps.

Why a schedule of its own: a backend reports joint states at the control rate and camera
frames at the stream rate, but is called at every physics step (PyBullet's 240 Hz) or every
trajectory sample. Reporting at each call would tie a recording's size and cost to the physics
step; the schedule keeps the asked-for rate instead, on whatever clock the backend keeps.
"""

from __future__ import annotations

import math

from skeleton.errors import InputError


class RateSchedule:
    """Whether a report is due at a stamp [s], for a rate [Hz] (``None``: never).

    The schedule keeps the rate: a late report does not push the ones after it, unless it fell
    a whole period behind (between motions, when nothing was asked), when it starts again
    from that stamp.
    """

    def __init__(self, rate_hz: float | None = None, *, what: str = "a report") -> None:
        self.what = what
        self.period_s: float | None = None
        self._next_s = -math.inf
        self.set_rate(rate_hz)

    def set_rate(self, rate_hz: float | None) -> None:
        """A new rate [Hz] (``None``: never due); the next stamp asked for is due."""
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
            raise InputError(f"{self.what} rate must be > 0 Hz, got {rate_hz!r}")
        self.period_s = None if rate_hz is None else 1.0 / rate_hz
        self._next_s = -math.inf

    def due(self, stamp_s: float) -> bool:
        """Whether a report is due at ``stamp_s`` (then the next one is one period on)."""
        period = self.period_s
        if period is None or stamp_s < self._next_s:
            return False
        behind = stamp_s - self._next_s > period
        self._next_s = stamp_s + period if behind else self._next_s + period
        return True
