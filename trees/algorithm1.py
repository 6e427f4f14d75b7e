"""Algorithm 1 of the paper ("Evaluation procedure of automatic execution") as a behaviour tree.

The tree, top down (``foldtree tree render`` draws it)::

    Foldtree (sequence, no memory: the inbox runs every tick)
    ├── Operator inbox                      channel -> blackboard; STOP raises the stop flag
    └── Stop or fold (selector, no memory: a STOP preempts the workflow at once)
        ├── Operator stop (sequence)        STOP requested? -> halt robot (brake, wait for rest)
        └── Algorithm 1 (sequence, memory)
            ├── Load plan and garments
            ├── For every garment (ForEach GARMENT_JOBS -> CURRENT_JOB)
            │   └── Fold garment (sequence, memory)
            │       ├── Garment is placed in front of robot
            │       ├── [a real cell: Operator confirms garment placed]   U: (waits)
            │       ├── Capture image, extract skeleton      R: displays skeleton representation
            │       ├── Accept or reject representation      U: (waits)
            │       ├── Representation accepted? (selector)
            │       │   ├── Automatic folding execution: accepted? -> for every action:
            │       │   │     adjust nodes + request proposal, robot proposes, accept or reset,
            │       │   │     [reset: proposal error, operator defines action], robot performs
            │       │   └── User intervention: rejected? -> representation error, operator
            │       │         defines new plan, robot performs every action of it
            │       ├── Capture after image
            │       └── Record garment outcome
            └── Run complete

Trees are functions: :func:`create_root` builds the tree from its parameters only, so it can be
rendered and tested without a robot; infrastructure (channel, backend, stage) is checked in
``setup()``.
"""

from __future__ import annotations

import dataclasses
import operator
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import py_trees
from py_trees.common import ComparisonExpression

from baxter.backend import ExecutionBackend, GarmentStage
from behaviours import blackboard_keys as K
from behaviours.bookkeeping import (
    CountError,
    FinishGarment,
    FinishRun,
    GarmentDoneFn,
    InitialiseRun,
    LayGarment,
)
from behaviours.motion import ExecuteFold
from behaviours.operator_channel import OperatorChannel
from behaviours.operator_inbox import HaltRobot, OperatorInbox
from behaviours.operator_waits import (
    TimeoutPolicy,
    WaitForGarmentPlaced,
    WaitForNewPlan,
    WaitForOperatorAction,
    WaitForProposalDecision,
    WaitForProposeRequest,
    WaitForRepresentation,
)
from behaviours.path_preview import PathPreviewer
from behaviours.perception import CaptureAndExtract, CaptureImage, ExtractFn
from behaviours.proposal import ProposeAction, ProposeFn
from behaviours.workflow_state import GarmentJob

if TYPE_CHECKING:
    from plans.plan import FoldingPlan

Clock = Callable[[], float]


@dataclass(frozen=True)
class WaitTimeouts:
    """The timeout policy of each kind of wait (default: re-prompt every 60 s, forever)."""

    representation: TimeoutPolicy = field(default_factory=lambda: TimeoutPolicy(60.0))
    propose_request: TimeoutPolicy = field(default_factory=lambda: TimeoutPolicy(60.0))
    proposal_decision: TimeoutPolicy = field(default_factory=lambda: TimeoutPolicy(60.0))
    operator_action: TimeoutPolicy = field(default_factory=lambda: TimeoutPolicy(120.0))
    new_plan: TimeoutPolicy = field(default_factory=lambda: TimeoutPolicy(300.0))

    @staticmethod
    def uniform(policy: TimeoutPolicy) -> WaitTimeouts:
        return WaitTimeouts(policy, policy, policy, policy, policy)

    def with_prompt_budget(self, max_prompts: int) -> WaitTimeouts:
        """These timeouts, with every wait that prompts again forever giving up after
        ``max_prompts`` prompts (and with it the run)."""

        def budget(policy: TimeoutPolicy) -> TimeoutPolicy:
            if policy.on_timeout != "retry_prompt" or policy.max_prompts is not None:
                return policy
            return dataclasses.replace(policy, max_prompts=max_prompts)

        return WaitTimeouts(
            *(budget(getattr(self, f.name)) for f in dataclasses.fields(self))  # in field order
        )


def _is(name: str, key: str, value: object) -> py_trees.behaviour.Behaviour:
    return py_trees.behaviours.CheckBlackboardVariableValue(
        name=name, check=ComparisonExpression(variable=key, value=value, operator=operator.eq)
    )


def create_root(
    *,
    plan: FoldingPlan | None = None,
    jobs: Sequence[GarmentJob] = (),
    channel: OperatorChannel | None = None,
    backend: ExecutionBackend | None = None,
    stage: GarmentStage | None = None,
    clock: Clock = time.monotonic,
    timeouts: WaitTimeouts | None = None,
    extract: ExtractFn | None = None,
    propose: ProposeFn | None = None,
    on_garment_done: GarmentDoneFn | None = None,
    confirm_placement: bool = False,
    placement_timeout: TimeoutPolicy | None = None,
) -> py_trees.behaviour.Behaviour:
    """The Algorithm 1 tree.

    Parameters
    ----------
    plan
        The exemplary folding plan to replicate on every garment.
    jobs
        The garments, in order (``GarmentJob.index`` is the ``garment_index`` of updates).
    channel
        The operator channel (in-process, headset, ...).
    backend
        Executes folds and captures images (PyBullet, dry run, real Baxter).
    stage
        Lays each garment in front of the robot (and reports simulated ground truth).
    clock
        Monotonic seconds for timeouts; inject a fake clock in tests.
    timeouts
        The timeout policy of every wait.
    extract, propose
        Override the skeleton pipeline / the proposal matcher (defaults: the real ones).
    on_garment_done
        Called (in the tick, must be quick) with each finished garment's outcome.
    confirm_placement
        A person lays the garments (a real cell): after laying, wait for the operator's
        "garment placed" before capturing, with ``placement_timeout`` (default: no timeout,
        a person takes the time it takes).
    """
    parts = _Parts(
        channel=channel,
        backend=backend,
        clock=clock,
        timeouts=timeouts or WaitTimeouts(),
        extract=extract,
        propose=propose,
        previewer=None if backend is None else PathPreviewer(backend),
    )
    algorithm = py_trees.composites.Sequence(
        name="Algorithm 1",
        memory=True,
        children=[
            InitialiseRun(plan=plan, jobs=jobs),
            py_trees.decorators.ForEach(
                name="For every garment",
                child=_fold_garment(
                    parts,
                    stage=stage,
                    on_garment_done=on_garment_done,
                    placement=(placement_timeout or TimeoutPolicy()) if confirm_placement else None,
                ),
                source_key=K.GARMENT_JOBS,
                target_key=K.CURRENT_JOB,
            ),
            FinishRun(channel=channel),
        ],
    )
    stop = py_trees.composites.Sequence(
        name="Operator stop",
        memory=False,
        children=[
            _is("STOP requested?", K.STOP_REQUESTED, True),
            HaltRobot(channel=channel, clock=clock),
        ],
    )
    return py_trees.composites.Sequence(
        name="Foldtree",
        memory=False,
        children=[
            OperatorInbox(channel=channel),
            py_trees.composites.Selector(
                name="Stop or fold", memory=False, children=[stop, algorithm]
            ),
        ],
    )


@dataclass(frozen=True)
class _Parts:
    """What the leaves of the subtrees below are built with."""

    channel: OperatorChannel | None
    backend: ExecutionBackend | None
    clock: Clock
    timeouts: WaitTimeouts
    extract: ExtractFn | None
    propose: ProposeFn | None
    previewer: PathPreviewer | None = None


def _fold_garment(
    parts: _Parts,
    *,
    stage: GarmentStage | None,
    on_garment_done: GarmentDoneFn | None,
    placement: TimeoutPolicy | None,
) -> py_trees.behaviour.Behaviour:
    """One garment: laid (and, by a person, confirmed: ``placement`` is that wait's policy),
    seen, judged by the operator, folded, recorded."""
    channel, backend, clock = parts.channel, parts.backend, parts.clock
    placed: list[py_trees.behaviour.Behaviour] = []
    if placement is not None:
        placed.append(WaitForGarmentPlaced(timeout=placement, channel=channel, clock=clock))
    return py_trees.composites.Sequence(
        name="Fold garment",
        memory=True,
        children=[
            LayGarment(stage=stage, channel=channel, clock=clock),
            *placed,
            CaptureAndExtract(backend=backend, channel=channel, clock=clock, extract=parts.extract),
            WaitForRepresentation(
                timeout=parts.timeouts.representation, channel=channel, clock=clock
            ),
            py_trees.composites.Selector(
                name="Representation verdict",
                memory=True,
                children=[_automatic_execution(parts), _user_intervention(parts)],
            ),
            CaptureImage(name="Capture after image", backend=backend, channel=channel, clock=clock),
            FinishGarment(clock=clock, on_done=on_garment_done),
        ],
    )


def _automatic_execution(parts: _Parts) -> py_trees.behaviour.Behaviour:
    """The representation was accepted: every action of the plan is proposed and performed."""
    return py_trees.composites.Sequence(
        name="Automatic folding execution",
        memory=True,
        children=[
            _is("Representation accepted?", K.REPRESENTATION_ACCEPTED, True),
            py_trees.decorators.ForEach(
                name="For every action in plan",
                child=_replicate_action(parts),
                source_key=K.PLAN_STEPS,
                target_key=K.STEP,
            ),
        ],
    )


def _replicate_action(parts: _Parts) -> py_trees.behaviour.Behaviour:
    """One plan action: proposed, accepted or redefined by the operator, performed."""
    channel, clock, t = parts.channel, parts.clock, parts.timeouts
    return py_trees.composites.Sequence(
        name="Replicate action",
        memory=True,
        children=[
            WaitForProposeRequest(timeout=t.propose_request, channel=channel, clock=clock),
            ProposeAction(channel=channel, propose=parts.propose),
            WaitForProposalDecision(
                timeout=t.proposal_decision, channel=channel, clock=clock, previewer=parts.previewer
            ),
            py_trees.composites.Selector(
                name="Proposal accepted?",
                memory=True,
                children=[
                    _is("Accepted: send to robot", K.PROPOSAL_ACCEPTED, True),
                    py_trees.composites.Sequence(
                        name="Rejected: user defines action",
                        memory=True,
                        children=[
                            _is("Rejected?", K.PROPOSAL_ACCEPTED, False),
                            CountError("Proposal error", kind="proposal"),
                            WaitForOperatorAction(
                                timeout=t.operator_action,
                                channel=channel,
                                clock=clock,
                                previewer=parts.previewer,
                            ),
                        ],
                    ),
                ],
            ),
            ExecuteFold(backend=parts.backend, channel=channel),
        ],
    )


def _user_intervention(parts: _Parts) -> py_trees.behaviour.Behaviour:
    """The representation was rejected: the operator defines a new plan, the robot performs it."""
    channel = parts.channel
    return py_trees.composites.Sequence(
        name="User intervention: new plan",
        memory=True,
        children=[
            _is("Representation rejected?", K.REPRESENTATION_ACCEPTED, False),
            CountError("Representation error", kind="representation"),
            WaitForNewPlan(timeout=parts.timeouts.new_plan, channel=channel, clock=parts.clock),
            py_trees.decorators.ForEach(
                name="For every action in new plan",
                child=ExecuteFold(
                    name="Robot performs new plan action", backend=parts.backend, channel=channel
                ),
                source_key=K.NEW_PLAN_ACTIONS,
                target_key=K.CURRENT_ACTION,
            ),
        ],
    )
