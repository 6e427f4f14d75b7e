"""R: proposes the current action of the plan on the current (operator-adjusted) skeleton.

Why a worker: node matching (graph structure + garment-frame geometry) is cheap on tidy
skeletons but grows with spurs; the tick keeps polling the operator meanwhile. A representation
mismatch is not a failure: the robot has nothing credible to show, ``CURRENT_ACTION`` is
``None`` and the proposal wait records a proposal error so the operator defines the action.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from py_trees.common import Status

from behaviours import blackboard_keys as K
from behaviours.operator_channel import OperatorChannel
from behaviours.worker import WorkerBehaviour, get_or, register_keys
from behaviours.workflow_state import ShownAction
from skeleton.errors import FoldtreeError
from skeleton.graph import SkeletonGraph

if TYPE_CHECKING:
    from plans.plan import FoldingPlan

_log = logging.getLogger(__name__)

#: propose(plan, skeleton, step) -> ShownAction | None (None: nothing credible, with a reason)
ProposeFn = Callable[["FoldingPlan", SkeletonGraph, int], tuple[ShownAction | None, str]]


def default_propose(
    plan: FoldingPlan, skeleton: SkeletonGraph, step: int
) -> tuple[ShownAction | None, str]:
    """``plans.proposal.propose_action`` as a :class:`ShownAction` (or ``None`` and why)."""
    from plans.proposal import ProposalError, propose_action

    try:
        proposed = propose_action(plan, skeleton, step)
    except ProposalError as exc:
        return None, str(exc)
    return (
        ShownAction(
            step=step,
            pick_node=proposed.pick_node,
            place_node=proposed.place_node,
            pick_xy=proposed.pick_xy,
            place_xy=proposed.place_xy,
            lift_height_m=proposed.lift_height_m,
            confidence=proposed.confidence,
            source="proposal",
        ),
        "",
    )


class ProposeAction(WorkerBehaviour):
    """R: proposes plan action ``STEP`` and shows it (ProposalUpdate).

    Reads: ``PLAN``, ``SKELETON``, ``STEP``, ``CURRENT_JOB``. Writes: ``CURRENT_ACTION``,
    ``TALLY`` (proposals shown).
    """

    def __init__(
        self,
        name: str = "Robot proposes action",
        *,
        channel: OperatorChannel | None,
        propose: ProposeFn | None = None,
    ) -> None:
        super().__init__(name=name)
        self._channel = channel
        self._propose = propose or default_propose
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(
            self.blackboard,
            reads=(K.PLAN, K.SKELETON, K.STEP, K.CURRENT_JOB),
            writes=(K.CURRENT_ACTION, K.TALLY),
        )

    def setup(self, **kwargs: Any) -> None:
        if self._channel is None:
            raise FoldtreeError(f"{self.name!r} needs an operator channel")
        super().setup(**kwargs)

    def start_work(self) -> Callable[[], Any]:
        plan = self.blackboard.get(K.PLAN)
        skeleton = get_or(self.blackboard, K.SKELETON, None)
        step = int(self.blackboard.get(K.STEP))
        propose = self._propose
        self.blackboard.set(K.CURRENT_ACTION, None)

        def work() -> tuple[ShownAction | None, str]:
            if skeleton is None:
                return None, "there is no skeleton"
            return propose(plan, skeleton, step)

        return work

    def poll_running(self) -> str:
        return "proposing the action"

    def on_done(self, result: Any) -> Status:
        action, reason = result
        job = self.blackboard.get(K.CURRENT_JOB)
        self.blackboard.set(K.CURRENT_ACTION, action)
        tally = get_or(self.blackboard, K.TALLY, None)
        if tally is not None:
            tally.proposals_shown += 1
        if action is None:
            _log.info("garment %d: no proposal: %s", job.index, reason)
            self.feedback_message = f"no credible proposal: {reason}"
            return Status.SUCCESS
        if self._channel is not None:
            self._channel.publish(action.to_update(job.index))
        self.feedback_message = (
            f"proposed step {action.step}: node {action.pick_node} -> {action.place_node} "
            f"(confidence {action.confidence:.2f})"
        )
        return Status.SUCCESS
