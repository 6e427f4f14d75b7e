"""The noisy operator: an oracle that errs, hesitates and drops its connection.

Why: a real user is neither instant nor infallible, and a headset loses Wi-Fi. The noisy operator
exercises every robustness path of the tree (timeouts, pauses, resumes, a wrong acceptance)
in unattended runs. Everything random comes from the injected ``rng`` and everything timed from
``tick(now_s)``, so a run is reproducible and tests never sleep.

Mistakes flip the oracle's verdicts: accept a representation it should reject (and vice versa),
send a wrong proposal to the robot or reset a right one. Decisions are released in order (their
due times never decrease), so ``seq`` stays strictly increasing; while disconnected nothing is
released and released decisions are never re-sent.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from plans.dialogue import Decision, DecisionKind, OperatorUpdate, PromptUpdate, WaitingFor
from plans.operators.base import OperatorModel
from plans.operators.oracle import OracleOperator
from skeleton.errors import InputError

_log = logging.getLogger(__name__)

_FLIPS: dict[DecisionKind, DecisionKind] = {
    DecisionKind.ACCEPT_REPRESENTATION: DecisionKind.REJECT_REPRESENTATION,
    DecisionKind.REJECT_REPRESENTATION: DecisionKind.ACCEPT_REPRESENTATION,
    DecisionKind.SEND_ACTION_TO_ROBOT: DecisionKind.RESET_ACTION,
    DecisionKind.RESET_ACTION: DecisionKind.SEND_ACTION_TO_ROBOT,
}

#: The prompts whose answer is a verdict a mistake flips; the send that ends defining an action
#: is no verdict (flipped to a reset it would only discard the operator's own action).
_VERDICTS = frozenset({WaitingFor.REPRESENTATION, WaitingFor.PROPOSAL_DECISION})


@dataclass(frozen=True)
class NoiseProfile:
    """How the noisy operator misbehaves.

    ``mistake_rate`` is the probability of flipping a verdict (representation, proposal);
    ``delay_s`` the (min, max) response delay [s]; ``disconnect_rate_per_s`` the rate of a
    Poisson process starting disconnects, each lasting uniformly ``disconnect_s`` [s].
    """

    mistake_rate: float = 0.1
    delay_s: tuple[float, float] = (0.0, 0.0)
    disconnect_rate_per_s: float = 0.0
    disconnect_s: tuple[float, float] = (1.0, 3.0)

    def __post_init__(self) -> None:
        if not 0.0 <= self.mistake_rate <= 1.0:
            raise InputError(f"noisy operator: mistake rate {self.mistake_rate!r} is not in 0..1")
        for name in ("delay_s", "disconnect_s"):
            lo, hi = getattr(self, name)
            if not (0.0 <= lo <= hi and math.isfinite(hi)):
                raise InputError(f"noisy operator: {name} {(lo, hi)!r} must be 0 <= min <= max")
        if not self.disconnect_rate_per_s >= 0.0:
            raise InputError(
                f"noisy operator: disconnect rate {self.disconnect_rate_per_s!r} must be >= 0"
            )


class NoisyOperator(OperatorModel):
    """Perturbs an :class:`OracleOperator`'s answers (mistakes, delays, disconnects)."""

    def __init__(
        self, oracle: OracleOperator, *, profile: NoiseProfile, rng: np.random.Generator
    ) -> None:
        super().__init__()
        self._oracle = oracle
        self._profile = profile
        self._rng = rng
        self._now_s: float | None = None
        self._queue: deque[tuple[float, Decision]] = deque()
        self._last_due_s = -math.inf
        self._reconnect_at_s: float | None = None
        self.mistakes = 0
        self.disconnects = 0

    @property
    def profile(self) -> NoiseProfile:
        return self._profile

    @property
    def wants_connection(self) -> bool:
        return self._reconnect_at_s is None

    def on_update(self, update: OperatorUpdate) -> None:
        self._oracle.observe(update)
        if not (isinstance(update, PromptUpdate) and self._oracle.is_new_prompt(update)):
            return
        now = self._now_s if self._now_s is not None else 0.0
        lo, hi = self._profile.delay_s
        due = max(self._last_due_s, now + float(self._rng.uniform(lo, hi)))
        self._last_due_s = due
        for template in self._oracle.decide(update):
            decision = template
            flip = _FLIPS.get(template.kind) if update.waiting_for in _VERDICTS else None
            if flip is not None and self._rng.random() < self._profile.mistake_rate:
                decision = replace(template, kind=flip)
                self.mistakes += 1
                _log.info("noisy operator: mistake, %s instead of %s", flip, template.kind)
            self._queue.append((due, decision))
        if self._now_s is not None:
            self._release(self._now_s)

    def tick(self, now_s: float) -> None:
        previous = self._now_s
        self._now_s = now_s
        if self._reconnect_at_s is not None:
            if now_s >= self._reconnect_at_s:
                self._reconnect_at_s = None
                # decisions that fell due while offline go out in order, never before reconnect
                _log.info("noisy operator: reconnected at %.2f s", now_s)
        elif previous is not None and self._profile.disconnect_rate_per_s > 0:
            dt = max(0.0, now_s - previous)
            if self._rng.random() < 1.0 - math.exp(-self._profile.disconnect_rate_per_s * dt):
                lo, hi = self._profile.disconnect_s
                self._reconnect_at_s = now_s + float(self._rng.uniform(lo, hi))
                self.disconnects += 1
                _log.info("noisy operator: disconnected until %.2f s", self._reconnect_at_s)
        self._release(now_s)

    def _release(self, now_s: float) -> None:
        while self.wants_connection and self._queue and self._queue[0][0] <= now_s:
            _, template = self._queue.popleft()
            self.send(replace(template, seq=self.next_seq()))
