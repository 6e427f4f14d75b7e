"""The run's bookkeeping leaves: start the run, lay each garment, count errors, close garments.

Why leaves rather than runner code: Table I's counts are part of Algorithm 1 ("Proposal error",
"Representation error"), so they appear in the tree where the paper puts them, render with it,
and are tested by ticking it.

The garment "is placed in front of the robot" by a :class:`~baxter.backend.GarmentStage`: in
simulation it lays a generated garment and returns where its parts really are; on a real robot
a person lays it and the stage returns ``None``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Literal

import py_trees
from py_trees.common import Status

from baxter.backend import GarmentStage
from behaviours import blackboard_keys as K
from behaviours.operator_channel import OperatorChannel
from behaviours.worker import WorkerBehaviour, get_or, register_keys
from behaviours.workflow_state import GarmentJob, GarmentOutcome, GarmentTally
from plans.dialogue import GroundTruthUpdate, PromptUpdate, WaitingFor
from skeleton.errors import FoldtreeError

if TYPE_CHECKING:
    from plans.plan import FoldingPlan

_log = logging.getLogger(__name__)

Clock = Callable[[], float]


class InitialiseRun(py_trees.behaviour.Behaviour):
    """Puts the plan and the garments of the run on the blackboard (once per run).

    Writes: ``PLAN``, ``PLAN_STEPS``, ``GARMENT_JOBS``, ``RESULTS``.
    """

    def __init__(
        self,
        name: str = "Load plan and garments",
        *,
        plan: FoldingPlan | None,
        jobs: Sequence[GarmentJob],
    ) -> None:
        super().__init__(name=name)
        self._plan = plan
        self._jobs = list(jobs)
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(self.blackboard, writes=(K.PLAN, K.PLAN_STEPS, K.GARMENT_JOBS, K.RESULTS))

    def setup(self, **kwargs: Any) -> None:
        if self._plan is None:
            raise FoldtreeError("the tree needs a folding plan to replicate")
        if not self._plan.actions:
            raise FoldtreeError(f"plan {self._plan.name!r} has no actions; nothing to replicate")

    def update(self) -> Status:
        if self._plan is None:
            self.feedback_message = "no plan"
            return Status.FAILURE
        self.blackboard.set(K.PLAN, self._plan)
        self.blackboard.set(K.PLAN_STEPS, list(range(len(self._plan.actions))))
        self.blackboard.set(K.GARMENT_JOBS, list(self._jobs))
        self.blackboard.set(K.RESULTS, [])
        self.feedback_message = f"{len(self._plan.actions)}-step plan, {len(self._jobs)} garment(s)"
        return Status.SUCCESS


class LayGarment(WorkerBehaviour):
    """Garment is placed in front of the robot (and, in simulation, its ground truth shown).

    Reads: ``CURRENT_JOB``, ``PLAN``. Writes: ``TALLY`` (fresh), ``GROUND_TRUTH``, and resets
    the per-garment keys (``SKELETON``, images, verdicts).
    """

    def __init__(
        self,
        name: str = "Garment is placed in front of robot",
        *,
        stage: GarmentStage | None,
        channel: OperatorChannel | None,
        clock: Clock,
    ) -> None:
        super().__init__(name=name)
        self._stage = stage
        self._channel = channel
        self._clock = clock
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(
            self.blackboard,
            reads=(K.CURRENT_JOB, K.PLAN),
            writes=(
                K.TALLY,
                K.GROUND_TRUTH,
                K.SKELETON,
                K.SKELETON_ERROR,
                K.BEFORE_IMAGE,
                K.AFTER_IMAGE,
                K.REPRESENTATION_ACCEPTED,
                K.PROPOSAL_ACCEPTED,
                K.CURRENT_ACTION,
                K.NEW_PLAN_ACTIONS,
                K.STEP,
            ),
        )

    def setup(self, **kwargs: Any) -> None:
        if self._stage is None:
            raise FoldtreeError(f"{self.name!r} needs a garment stage")
        super().setup(**kwargs)

    def start_work(self) -> Callable[[], Any]:
        stage = self._stage
        if stage is None:
            raise FoldtreeError(f"{self.name!r} has no garment stage")
        job: GarmentJob = self.blackboard.get(K.CURRENT_JOB)
        plan = self.blackboard.get(K.PLAN)
        self.blackboard.set(K.TALLY, GarmentTally(job, len(plan.actions), self._clock()))
        for key in (K.GROUND_TRUTH, K.SKELETON, K.BEFORE_IMAGE, K.AFTER_IMAGE, K.CURRENT_ACTION):
            self.blackboard.set(key, None)
        for key in (K.REPRESENTATION_ACCEPTED, K.PROPOSAL_ACCEPTED):
            self.blackboard.set(key, None)
        self.blackboard.set(K.SKELETON_ERROR, "")
        self.blackboard.set(K.NEW_PLAN_ACTIONS, [])
        self.blackboard.set(K.STEP, 0)
        if self._channel is not None:
            self._channel.publish(
                PromptUpdate(
                    garment_index=job.index,
                    step=0,
                    waiting_for=WaitingFor.NOTHING,
                    message=f"laying garment {job.item!r} (repeat {job.repeat + 1})",
                )
            )
        return lambda: stage.lay_garment(job)

    def poll_running(self) -> str:
        return "laying the garment"

    def on_done(self, result: Any) -> Status:
        job: GarmentJob = self.blackboard.get(K.CURRENT_JOB)
        truth = (
            None
            if result is None
            else {str(k): (float(v[0]), float(v[1])) for k, v in result.items()}
        )
        self.blackboard.set(K.GROUND_TRUTH, truth)
        if truth is not None and self._channel is not None:
            self._channel.publish(
                GroundTruthUpdate(
                    garment_index=job.index,
                    garment_class=job.garment_class.value,
                    points_xy=truth,
                )
            )
        self.feedback_message = f"garment {job.index} ({job.item}, repeat {job.repeat + 1}) laid"
        return Status.SUCCESS


class CountError(py_trees.behaviour.Behaviour):
    """Counts a user intervention of the paper's kinds; always SUCCESS.

    Writes: ``TALLY``.
    """

    def __init__(self, name: str, *, kind: Literal["representation", "proposal"]) -> None:
        super().__init__(name=name)
        if kind not in ("representation", "proposal"):
            raise FoldtreeError(f"error kind {kind!r} is not 'representation' or 'proposal'")
        self._kind = kind
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(self.blackboard, writes=(K.TALLY,))

    def update(self) -> Status:
        tally: GarmentTally | None = get_or(self.blackboard, K.TALLY, None)
        if tally is None:
            self.feedback_message = "no garment is being folded"
            return Status.FAILURE
        if self._kind == "representation":
            tally.representation_accepted = False
            self.feedback_message = "representation error counted"
        else:
            tally.proposal_errors += 1
            self.feedback_message = f"proposal error counted ({tally.proposal_errors})"
        return Status.SUCCESS


GarmentDoneFn = Callable[[GarmentOutcome], None]


class FinishGarment(py_trees.behaviour.Behaviour):
    """Closes the garment: builds its :class:`GarmentOutcome`, hands it to ``on_done`` (which
    must return quickly: the runner queues file writes) and appends it to ``RESULTS`` without
    its images and skeleton (:meth:`GarmentOutcome.without_images`: a run of hundreds of
    garments would otherwise keep two camera images of each).

    Reads: ``TALLY``, ``BEFORE_IMAGE``, ``AFTER_IMAGE``, ``REPRESENTATION_ACCEPTED``,
    ``SKELETON``.
    Writes: ``RESULTS``.
    """

    def __init__(
        self,
        name: str = "Record garment outcome",
        *,
        clock: Clock,
        on_done: GarmentDoneFn | None = None,
    ) -> None:
        super().__init__(name=name)
        self._clock = clock
        self._on_done = on_done
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(
            self.blackboard,
            reads=(K.TALLY, K.BEFORE_IMAGE, K.AFTER_IMAGE, K.REPRESENTATION_ACCEPTED, K.SKELETON),
            writes=(K.RESULTS,),
        )

    def update(self) -> Status:
        tally: GarmentTally | None = get_or(self.blackboard, K.TALLY, None)
        if tally is None:
            self.feedback_message = "no garment is being folded"
            return Status.FAILURE
        accepted = bool(get_or(self.blackboard, K.REPRESENTATION_ACCEPTED, False))
        if tally.representation_accepted is None:
            tally.representation_accepted = accepted
        outcome = GarmentOutcome(
            job=tally.job,
            plan_steps=tally.plan_steps,
            representation_accepted=bool(tally.representation_accepted),
            proposal_errors=tally.proposal_errors,
            executed=tuple(tally.executed),
            duration_s=self._clock() - tally.started_s,
            skeleton_error=tally.skeleton_error,
            new_plan=tuple(tally.new_plan),
            skeleton=get_or(self.blackboard, K.SKELETON, None),
            before_image=get_or(self.blackboard, K.BEFORE_IMAGE, None),
            after_image=get_or(self.blackboard, K.AFTER_IMAGE, None),
        )
        results = get_or(self.blackboard, K.RESULTS, None)
        if results is None:
            results = []
            self.blackboard.set(K.RESULTS, results)
        results.append(outcome.without_images())
        if self._on_done is not None:
            self._on_done(outcome)
        self.feedback_message = (
            f"garment {tally.job.index}: representation "
            f"{'accepted' if outcome.representation_accepted else 'rejected'}, "
            f"{outcome.proposals_correct}/{outcome.plan_steps} proposals correct"
        )
        return Status.SUCCESS


class FinishRun(py_trees.behaviour.Behaviour):
    """Tells the operator that the run is over."""

    def __init__(self, name: str = "Run complete", *, channel: OperatorChannel | None) -> None:
        super().__init__(name=name)
        self._channel = channel
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(self.blackboard, reads=(K.RESULTS,))

    def update(self) -> Status:
        n = len(get_or(self.blackboard, K.RESULTS, []))
        if self._channel is not None:
            self._channel.publish(
                PromptUpdate(
                    garment_index=max(0, n - 1),
                    step=0,
                    waiting_for=WaitingFor.NOTHING,
                    message=f"run complete: {n} garment(s) folded",
                )
            )
        self.feedback_message = f"run complete: {n} garment(s)"
        return Status.SUCCESS
