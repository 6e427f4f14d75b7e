"""Leaves that wait for the operator's decisions without ever blocking the tick.

How a wait works: ``initialise()`` publishes a :class:`PromptUpdate` saying what the tree waits
for; every ``update()`` consumes the decisions the :class:`~behaviours.operator_inbox.OperatorInbox`
queued on the blackboard, in arrival order, until one answers the prompt (SUCCESS, the verdict on
the blackboard). Decisions that belong to a later wait (the operator pressed "Propose Action"
while the representation was shown, which accepts it) are left in the queue for that wait;
decisions that make no sense now are dropped with a warning in the feedback and refused to their
sender (:meth:`~behaviours.operator_channel.OperatorChannel.refuse`).

Every prompt carries an id; a wait accepts only decisions that name its prompt (a reminder
keeps the id). So a decision made before a prompt was shown (a double tap of Propose and Send
while the previous fold still runs, a re-send from another run) never answers it. A decision
that answers one wait and belongs to the next is carried over with its prompt id cleared.
Points are checked against the image before any action is built from them.

Timeouts use the injected clock, count only while an operator is connected ("paused: operator
disconnected" otherwise, and the queue is left untouched, so a disconnect neither loses nor
repeats a decision), and follow a :class:`TimeoutPolicy`: fail, re-prompt, or take a default
decision. STOP never reaches a wait: the inbox raises the stop flag and the stop branch preempts.
"""

from __future__ import annotations

import enum
import logging
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Literal

import numpy as np
import py_trees
from py_trees.common import Status

from baxter.backend import LIFT_HEIGHT_RANGE_TEXT, lift_height_in_range
from behaviours import blackboard_keys as K
from behaviours.operator_channel import OperatorChannel
from behaviours.path_preview import PathPreviewer
from behaviours.perception import apply_move_node
from behaviours.worker import get_or, register_keys
from behaviours.workflow_state import ActionSource, ShownAction
from plans.dialogue import Decision, DecisionKind, PromptUpdate, SkeletonUpdate, WaitingFor
from plans.plan import DEFAULT_LIFT_HEIGHT_M
from skeleton.errors import FoldtreeError, InputError
from skeleton.graph import SkeletonGraph

_log = logging.getLogger(__name__)

Clock = Callable[[], float]
TimeoutAction = Literal["fail", "retry_prompt", "default"]


@dataclass(frozen=True)
class TimeoutPolicy:
    """What a wait does when the operator does not answer.

    ``timeout_s`` [s of connected time] ``None`` waits forever. ``on_timeout``: ``"fail"``
    (the wait fails and with it the run), ``"retry_prompt"`` (prompt again, up to
    ``max_prompts`` prompts in all, then fail; ``None`` = forever), ``"default"`` (act as if the
    operator had sent ``default_decision``).
    """

    timeout_s: float | None = None
    on_timeout: TimeoutAction = "retry_prompt"
    default_decision: DecisionKind | None = None
    max_prompts: int | None = None

    def __post_init__(self) -> None:
        if self.timeout_s is not None and not (
            math.isfinite(self.timeout_s) and self.timeout_s > 0
        ):
            raise InputError(
                f"timeout_s must be a positive number of seconds, got {self.timeout_s!r}"
            )
        if self.on_timeout not in ("fail", "retry_prompt", "default"):
            raise InputError(
                f"on_timeout {self.on_timeout!r} is not one of: fail, retry_prompt, default"
            )
        if self.on_timeout == "default" and self.default_decision is None:
            raise InputError("on_timeout='default' needs a default_decision")
        if self.max_prompts is not None and self.max_prompts < 1:
            raise InputError(f"max_prompts must be >= 1, got {self.max_prompts!r}")


class Handling(enum.Enum):
    """What a wait did with one decision."""

    CONSUMED = "consumed"  # used (e.g. a node moved); keep waiting
    DONE = "done"  # consumed and it answers the prompt
    DEFER_DONE = "defer_done"  # answers the prompt but belongs to the next wait: leave it queued
    IGNORED = "ignored"  # makes no sense now: dropped with a warning


def check_lift_height(decision: Decision, lift_height_m: float) -> float:
    """``lift_height_m`` if it lies in the one lift-height range, else :class:`InputError`."""
    if not lift_height_in_range(lift_height_m):
        raise InputError(
            f"{decision.kind.value} (seq {decision.seq}): lift_height_m {lift_height_m!r} is "
            f"not in {LIFT_HEIGHT_RANGE_TEXT}"
        )
    return lift_height_m


def check_image_point(
    decision: Decision, xy: tuple[float, float], image_size: tuple[int, int] | None, what: str
) -> tuple[float, float]:
    """``xy`` [px] if it lies on the ``(width, height)`` image, else :class:`InputError`.

    Why here: a point far off the image becomes a table point kilometres away, and planning a
    fold to it would allocate and compute without bound."""
    if image_size is None:
        raise InputError(
            f"{decision.kind.value} (seq {decision.seq}): there is no image to place {what} on yet"
        )
    w, h = image_size
    x, y = float(xy[0]), float(xy[1])
    if not (math.isfinite(x) and math.isfinite(y) and 0 <= x < w and 0 <= y < h):
        raise InputError(
            f"{decision.kind.value} (seq {decision.seq}): {what} {xy} is outside the {w}x{h} image"
        )
    return (x, y)


def action_from_decision(
    decision: Decision,
    skeleton: SkeletonGraph | None,
    *,
    step: int,
    source: ActionSource,
    default_lift_height_m: float,
    image_size: tuple[int, int] | None = None,
) -> ShownAction:
    """The action an operator defined (DEFINE_ACTION); xy overrides the node position.

    ``image_size`` (width, height) [px] bounds the points; default: the skeleton's image."""
    if image_size is None and skeleton is not None:
        image_size = skeleton.image_size

    def point(node: int | None, xy: tuple[float, float] | None, what: str) -> tuple[float, float]:
        if xy is not None:
            return check_image_point(decision, xy, image_size, f"{what}_xy")
        if node is None:
            raise InputError(
                f"define_action (seq {decision.seq}) gives neither {what}_node nor {what}_xy"
            )
        if skeleton is None or not 0 <= node < len(skeleton.nodes):
            n = 0 if skeleton is None else len(skeleton.nodes)
            raise InputError(
                f"define_action (seq {decision.seq}): {what}_node {node} is not a skeleton node "
                f"(there are {n}); give {what}_xy instead"
            )
        return skeleton.node(node).xy

    lift = decision.lift_height_m
    return ShownAction(
        step=step,
        pick_node=decision.pick_node,
        place_node=decision.place_node,
        pick_xy=point(decision.pick_node, decision.pick_xy, "pick"),
        place_xy=point(decision.place_node, decision.place_xy, "place"),
        lift_height_m=default_lift_height_m if lift is None else check_lift_height(decision, lift),
        confidence=1.0,
        source=source,
    )


class OperatorWait(py_trees.behaviour.Behaviour):
    """Base of the waiting leaves (see the module docstring).

    Reads: ``OPERATOR_CONNECTED``, ``CURRENT_JOB``, ``STEP``, ``PLAN``. Writes:
    ``PENDING_DECISIONS`` (consumes), ``SKELETON`` (MOVE_NODE), plus each subclass's verdict.
    """

    waiting_for: ClassVar[WaitingFor]
    default_message: ClassVar[str] = ""
    #: whether the wait shows an action to send, with its trajectory preview
    previews_action: ClassVar[bool] = False

    def __init__(
        self,
        name: str,
        *,
        channel: OperatorChannel | None,
        clock: Clock,
        timeout: TimeoutPolicy | None = None,
        message: str = "",
        previewer: PathPreviewer | None = None,
    ) -> None:
        super().__init__(name=name)
        self._channel = channel
        self._previewer = previewer if self.previews_action else None
        self._clock = clock
        self._policy = timeout or TimeoutPolicy()
        self._message = message or self.default_message
        self.blackboard = self.attach_blackboard_client(name=name)
        register_keys(
            self.blackboard,
            reads=(K.OPERATOR_CONNECTED, K.CURRENT_JOB, K.STEP, K.PLAN, K.CAMERA_IMAGE),
            writes=(K.PENDING_DECISIONS, K.SKELETON, K.CURRENT_ACTION),
        )
        self._elapsed_s = 0.0
        self._last_s = 0.0
        self._prompts = 0
        self._prompt_id = 0
        self._skip_reason = ""
        self.decisions_handled = 0

    @property
    def policy(self) -> TimeoutPolicy:
        return self._policy

    # -- lifecycle ----------------------------------------------------------------------------
    def setup(self, **kwargs: Any) -> None:
        if self._channel is None:
            raise FoldtreeError(f"{self.name!r} needs an operator channel")

    def initialise(self) -> None:
        self._elapsed_s = 0.0
        self._last_s = self._clock()
        self._prompts = 0
        self._prompt_id = self._channel.new_prompt_id() if self._channel is not None else 0
        self._skip_reason = self.on_start()

    def update(self) -> Status:
        try:
            return self._update()
        except Exception as exc:  # a bug must end the run with a reason, not crash the tick
            _log.exception("%s failed", self.name)
            self.feedback_message = f"failed: unexpected {type(exc).__name__}: {exc}"
            return Status.FAILURE

    def _update(self) -> Status:
        if self._skip_reason:
            self.feedback_message = self._skip_reason
            return Status.SUCCESS
        self._preview()
        pending: deque[Decision] = get_or(self.blackboard, K.PENDING_DECISIONS, deque())
        notes: list[str] = []
        if self._prompts == 0:
            # A decision carried over from the previous wait may answer this one at once:
            # then no prompt is shown (an operator must never see a prompt already answered).
            if self._consume(pending, notes, carried_only=True):
                return Status.SUCCESS
            self._prompt()
        now = self._clock()
        dt = max(0.0, now - self._last_s)
        self._last_s = now
        if not get_or(self.blackboard, K.OPERATOR_CONNECTED, True):
            self.feedback_message = (
                f"paused: operator disconnected (waiting for {self.waiting_for})"
            )
            return Status.RUNNING
        self._elapsed_s += dt
        if self._consume(pending, notes, carried_only=False):
            return Status.SUCCESS
        timeout = self._policy.timeout_s
        if timeout is not None and self._elapsed_s >= timeout:
            return self._on_timeout()
        limit = "" if timeout is None else f" ({self._elapsed_s:.1f}/{timeout:.1f} s)"
        self.feedback_message = f"waiting for {self.waiting_for}{limit}" + "".join(
            f"; {n}" for n in notes
        )
        return Status.RUNNING

    def _consume(self, pending: deque[Decision], notes: list[str], *, carried_only: bool) -> bool:
        """Handle queued decisions in order; ``True`` (feedback set) once one answers the
        prompt. ``carried_only`` stops at the first decision the tree did not carry over."""
        while pending and not (carried_only and pending[0].prompt_id is not None):
            decision = pending[0]
            handling = self._handle_safely(decision, notes)
            if handling is Handling.DEFER_DONE:
                pending[0] = replace(decision, prompt_id=None)  # carried to the next wait
            else:
                pending.popleft()
            if handling is not Handling.IGNORED:
                self.decisions_handled += 1
            if handling in (Handling.DONE, Handling.DEFER_DONE):
                self.feedback_message = self.verdict() + "".join(f"; {n}" for n in notes)
                return True
        return False

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.feedback_message = "interrupted"

    def shutdown(self) -> None:
        if self._previewer is not None:
            self._previewer.close()

    def _preview(self) -> None:
        """Ask for the preview of the action shown when it changed; publish a ready one."""
        previewer = self._previewer
        if previewer is None:
            return
        action: ShownAction | None = get_or(self.blackboard, K.CURRENT_ACTION, None)
        if action is not None:
            previewer.show(self.garment_index, action)
        update = previewer.poll()
        if update is not None and self._channel is not None:
            self._channel.publish(update)

    # -- helpers ------------------------------------------------------------------------------
    @property
    def prompt_id(self) -> int:
        """The id of the prompt this wait showed (decisions must name it)."""
        return self._prompt_id

    def _handle_safely(self, decision: Decision, notes: list[str]) -> Handling:
        """Handle ``decision``; one that does not answer this prompt, or that makes no sense
        now, is refused to its sender with the reason and noted in the feedback."""
        if decision.prompt_id is not None and decision.prompt_id != self._prompt_id:
            reason = (
                f"answers prompt {decision.prompt_id}, not the prompt shown now "
                f"({self._prompt_id}, {self.waiting_for}): nothing was done"
            )
            return self._ignore(decision, reason, notes)
        try:
            handling = self.handle(decision)
        except InputError as exc:
            return self._ignore(decision, str(exc), notes)
        if handling is Handling.IGNORED:
            return self._ignore(
                decision, f"makes no sense while waiting for {self.waiting_for}", notes
            )
        return handling

    def _ignore(self, decision: Decision, reason: str, notes: list[str]) -> Handling:
        notes.append(f"ignored {decision.kind} (seq {decision.seq}): {reason}")
        _log.warning("%s: ignored %s (seq %d): %s", self.name, decision.kind, decision.seq, reason)
        if self._channel is not None and decision.seq >= 0:
            self._channel.refuse(decision, f"{decision.kind.value} seq {decision.seq} {reason}")
        return Handling.IGNORED

    def _on_timeout(self) -> Status:
        policy = self._policy
        what = f"no answer for {self.waiting_for} within {policy.timeout_s:.1f} s"
        if policy.on_timeout == "fail":
            self.feedback_message = f"timed out: {what}"
            return Status.FAILURE
        if policy.on_timeout == "default" and policy.default_decision is not None:
            synthetic = Decision(kind=policy.default_decision, seq=-1, prompt_id=None)
            notes: list[str] = []
            handling = self._handle_safely(synthetic, notes)
            if handling in (Handling.DONE, Handling.DEFER_DONE):
                self.feedback_message = (
                    f"timed out, default {policy.default_decision}: " + self.verdict()
                )
                return Status.SUCCESS
            self.feedback_message = (
                f"timed out and the default {policy.default_decision} does not answer "
                f"{self.waiting_for}" + "".join(f"; {n}" for n in notes)
            )
            return Status.FAILURE
        if policy.max_prompts is not None and self._prompts >= policy.max_prompts:
            self.feedback_message = f"timed out after {self._prompts} prompts: {what}"
            return Status.FAILURE
        self._elapsed_s = 0.0
        self._prompt(reminder=True)
        self.feedback_message = f"{what}: prompted again ({self._prompts})"
        return Status.RUNNING

    def _prompt(self, *, reminder: bool = False) -> None:
        self._prompts += 1
        if self._channel is None:
            return
        message = self.prompt_message() + (" (reminder)" if reminder else "")
        self._channel.publish(
            PromptUpdate(
                garment_index=self.garment_index,
                step=self.step,
                waiting_for=self.waiting_for,
                message=message,
                prompt_id=self._prompt_id,
                attempt=self._prompts - 1,
            )
        )

    def prompt_again(self) -> None:
        """Ask again from the start (the operator discarded what it had given so far): a new
        prompt, which operators answer anew, with the full timeout."""
        self._elapsed_s = 0.0
        self._prompt()

    @property
    def garment_index(self) -> int:
        job = get_or(self.blackboard, K.CURRENT_JOB, None)
        return 0 if job is None else int(job.index)

    @property
    def step(self) -> int:
        return int(get_or(self.blackboard, K.STEP, 0))

    @property
    def skeleton(self) -> SkeletonGraph | None:
        skeleton: SkeletonGraph | None = get_or(self.blackboard, K.SKELETON, None)
        return skeleton

    @property
    def image_size(self) -> tuple[int, int] | None:
        """(width, height) [px] of the image the operator places points on."""
        skeleton = self.skeleton
        if skeleton is not None:
            return skeleton.image_size
        image = get_or(self.blackboard, K.CAMERA_IMAGE, None)
        if isinstance(image, np.ndarray) and image.ndim >= 2:
            return (int(image.shape[1]), int(image.shape[0]))
        return None

    def define_action(self, decision: Decision, *, step: int, source: ActionSource) -> None:
        """Show the action ``decision`` defines for ``step`` (default lift: the plan's)."""
        self.show_action(
            action_from_decision(
                decision,
                self.skeleton,
                step=step,
                source=source,
                default_lift_height_m=self.plan_lift_height_m(step),
                image_size=self.image_size,
            )
        )

    def set_lift(self, decision: Decision, action: ShownAction | None) -> Handling:
        """SET_LIFT_HEIGHT on the action shown."""
        if action is None or decision.lift_height_m is None:
            raise InputError(
                f"set_lift_height (seq {decision.seq}) needs an action shown and lift_height_m"
            )
        lift = check_lift_height(decision, decision.lift_height_m)
        self.show_action(replace(action, lift_height_m=lift))
        return Handling.CONSUMED

    def move_node(self, decision: Decision) -> Handling:
        skeleton = self.skeleton
        if skeleton is None:
            raise InputError("there is no skeleton to move a node of")
        moved = apply_move_node(skeleton, decision)
        self.blackboard.set(K.SKELETON, moved)
        if self._channel is not None:
            self._channel.publish(SkeletonUpdate(garment_index=self.garment_index, skeleton=moved))
        return Handling.CONSUMED

    def plan_lift_height_m(self, step: int) -> float:
        plan = get_or(self.blackboard, K.PLAN, None)
        if plan is not None and 0 <= step < len(plan.actions):
            return float(plan.actions[step].lift_height_m)
        return DEFAULT_LIFT_HEIGHT_M

    def show_action(self, action: ShownAction | None) -> None:
        self.blackboard.set(K.CURRENT_ACTION, action)
        if action is not None and self._channel is not None:
            self._channel.publish(action.to_update(self.garment_index))

    # -- for subclasses -----------------------------------------------------------------------
    def prompt_message(self) -> str:
        """The text of the prompt (what the operator should do now)."""
        return self._message

    def on_start(self) -> str:
        """Reset the verdict; return a non-empty reason to finish at once without prompting."""
        return ""

    def handle(self, decision: Decision) -> Handling:
        raise NotImplementedError

    def verdict(self) -> str:
        return "answered"


class WaitForRepresentation(OperatorWait):
    """U: accepts or rejects the skeleton representation (moving nodes meanwhile).

    "Propose Action" also accepts it (the decision stays queued for the next wait). Without a
    skeleton (extraction failed) the representation is rejected at once.

    Writes: ``REPRESENTATION_ACCEPTED``.
    """

    waiting_for = WaitingFor.REPRESENTATION
    default_message = "accept or reject the skeleton (move nodes if needed)"

    def __init__(self, name: str = "Accept or reject representation", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        register_keys(
            self.blackboard, writes=(K.REPRESENTATION_ACCEPTED,), reads=(K.SKELETON_ERROR,)
        )

    def on_start(self) -> str:
        self.blackboard.set(K.REPRESENTATION_ACCEPTED, None)
        if self.skeleton is None:
            self.blackboard.set(K.REPRESENTATION_ACCEPTED, False)
            error = get_or(self.blackboard, K.SKELETON_ERROR, "")
            return f"rejected: no skeleton ({error or 'extraction failed'})"
        return ""

    def handle(self, decision: Decision) -> Handling:
        kind = decision.kind
        if kind is DecisionKind.MOVE_NODE:
            return self.move_node(decision)
        if kind is DecisionKind.ACCEPT_REPRESENTATION:
            self.blackboard.set(K.REPRESENTATION_ACCEPTED, True)
            return Handling.DONE
        if kind is DecisionKind.REJECT_REPRESENTATION:
            self.blackboard.set(K.REPRESENTATION_ACCEPTED, False)
            return Handling.DONE
        if kind is DecisionKind.PROPOSE_ACTION:
            self.blackboard.set(K.REPRESENTATION_ACCEPTED, True)
            return Handling.DEFER_DONE
        return Handling.IGNORED

    def verdict(self) -> str:
        accepted = get_or(self.blackboard, K.REPRESENTATION_ACCEPTED, None)
        return "representation accepted" if accepted else "representation rejected"


class WaitForGarmentPlaced(OperatorWait):
    """U: a person lays the garment on the table and confirms it ("garment placed").

    Why a wait: on a real cell nothing in the tree knows when the garment lies flat and the
    person's hands are out of the camera's view; the camera captures only after this answer.
    Decisions other than GARMENT_PLACED are refused (there is no skeleton to edit yet).
    """

    waiting_for = WaitingFor.GARMENT_PLACED
    default_message = "lay the garment flat on the table, step back, then confirm"

    def __init__(self, name: str = "Operator confirms garment placed", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)

    def prompt_message(self) -> str:
        job = get_or(self.blackboard, K.CURRENT_JOB, None)
        if job is None:
            return self._message
        return f"lay garment {job.item!r} (repeat {job.repeat + 1}) flat on the table, then confirm"

    def handle(self, decision: Decision) -> Handling:
        if decision.kind is DecisionKind.GARMENT_PLACED:
            return Handling.DONE
        return Handling.IGNORED

    def verdict(self) -> str:
        return "garment placed"


class WaitForProposeRequest(OperatorWait):
    """U: adjusts node positions (if needed) and presses "Propose Action"."""

    waiting_for = WaitingFor.PROPOSE_REQUEST
    default_message = "adjust nodes if needed, then press Propose Action"

    def __init__(self, name: str = "Adjust nodes, request proposal", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)

    def handle(self, decision: Decision) -> Handling:
        if decision.kind is DecisionKind.MOVE_NODE:
            return self.move_node(decision)
        if decision.kind is DecisionKind.PROPOSE_ACTION:
            return Handling.DONE
        return Handling.IGNORED

    def verdict(self) -> str:
        return "proposal requested"


class WaitForProposalDecision(OperatorWait):
    """U: sends the proposed action to the robot, or resets it (a proposal error).

    A lift-height change keeps the proposal (the pick and place were right); DEFINE_ACTION
    implies a reset and stays queued for :class:`WaitForOperatorAction`. With nothing to show
    (no credible proposal) the proposal is rejected at once.

    Reads/writes: ``CURRENT_ACTION``. Writes: ``PROPOSAL_ACCEPTED``.
    """

    waiting_for = WaitingFor.PROPOSAL_DECISION
    default_message = "send the proposed action to the robot, or reset it"
    previews_action = True

    def __init__(self, name: str = "Accept or reset proposal", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        register_keys(self.blackboard, writes=(K.PROPOSAL_ACCEPTED,))

    def on_start(self) -> str:
        self.blackboard.set(K.PROPOSAL_ACCEPTED, None)
        if get_or(self.blackboard, K.CURRENT_ACTION, None) is None:
            self.blackboard.set(K.PROPOSAL_ACCEPTED, False)
            return "rejected: the robot has no proposal for this step"
        return ""

    def handle(self, decision: Decision) -> Handling:
        kind = decision.kind
        action: ShownAction | None = get_or(self.blackboard, K.CURRENT_ACTION, None)
        if kind is DecisionKind.SEND_ACTION_TO_ROBOT:
            self.blackboard.set(K.PROPOSAL_ACCEPTED, True)
            return Handling.DONE
        if kind is DecisionKind.RESET_ACTION:
            self.blackboard.set(K.PROPOSAL_ACCEPTED, False)
            return Handling.DONE
        if kind is DecisionKind.DEFINE_ACTION:
            self.blackboard.set(K.PROPOSAL_ACCEPTED, False)
            return Handling.DEFER_DONE
        if kind is DecisionKind.SET_LIFT_HEIGHT and action is not None:
            return self.set_lift(decision, action)
        if kind is DecisionKind.MOVE_NODE:
            return self.move_node(decision)  # for later steps; the shown action keeps its points
        return Handling.IGNORED

    def verdict(self) -> str:
        accepted = get_or(self.blackboard, K.PROPOSAL_ACCEPTED, None)
        return "proposal accepted" if accepted else "proposal rejected"


class WaitForOperatorAction(OperatorWait):
    """U: defines the folding action (pick, place, height) and sends it to the robot.

    Writes: ``CURRENT_ACTION`` (the operator's action, ``source="operator"``).
    """

    waiting_for = WaitingFor.OPERATOR_ACTION
    default_message = "define the action (pick, place, height), then send it to the robot"
    previews_action = True

    def __init__(self, name: str = "Operator defines action", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)

    def on_start(self) -> str:
        self.blackboard.set(K.CURRENT_ACTION, None)
        return ""

    def handle(self, decision: Decision) -> Handling:
        kind = decision.kind
        action: ShownAction | None = get_or(self.blackboard, K.CURRENT_ACTION, None)
        if kind is DecisionKind.DEFINE_ACTION:
            self.define_action(decision, step=self.step, source="operator")
            return Handling.CONSUMED
        if kind is DecisionKind.SET_LIFT_HEIGHT:
            return self.set_lift(decision, action)
        if kind is DecisionKind.RESET_ACTION:
            self.blackboard.set(K.CURRENT_ACTION, None)
            self.prompt_again()  # the operator defines the action anew
            return Handling.CONSUMED
        if kind is DecisionKind.MOVE_NODE:
            return self.move_node(decision)
        if kind is DecisionKind.SEND_ACTION_TO_ROBOT:
            if action is None:
                raise InputError("send_action_to_robot before an action was defined")
            return Handling.DONE
        return Handling.IGNORED

    def verdict(self) -> str:
        return "operator action sent to the robot"


class WaitForNewPlan(OperatorWait):
    """U: adjusts the representation and defines a new folding plan (representation error).

    DEFINE_ACTION (+ SET_LIFT_HEIGHT) drafts an action, ADD_ACTION_TO_PLAN appends it, SAVE_PLAN
    ends the wait once the plan has at least one action.

    Writes: ``NEW_PLAN_ACTIONS``, ``CURRENT_ACTION`` (the draft).
    """

    waiting_for = WaitingFor.NEW_PLAN
    default_message = "adjust the skeleton, define actions and add them to the plan, then save it"

    def __init__(self, name: str = "Operator defines new plan", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        register_keys(
            self.blackboard, writes=(K.NEW_PLAN_ACTIONS, K.TALLY), reads=(K.SKELETON_ERROR,)
        )

    def prompt_message(self) -> str:
        if self.skeleton is None:
            error = get_or(self.blackboard, K.SKELETON_ERROR, "") or "extraction failed"
            return (
                f"no skeleton ({error}): define each action by its pick and place points on "
                "the camera image, add it to the plan, then save the plan"
            )
        return super().prompt_message()

    def on_start(self) -> str:
        self.blackboard.set(K.NEW_PLAN_ACTIONS, [])
        self.blackboard.set(K.CURRENT_ACTION, None)
        return ""

    def handle(self, decision: Decision) -> Handling:
        kind = decision.kind
        actions: list[ShownAction] = self.blackboard.get(K.NEW_PLAN_ACTIONS)
        draft: ShownAction | None = get_or(self.blackboard, K.CURRENT_ACTION, None)
        if kind is DecisionKind.MOVE_NODE:
            return self.move_node(decision)
        if kind is DecisionKind.DEFINE_ACTION:
            self.define_action(decision, step=len(actions), source="new_plan")
            return Handling.CONSUMED
        if kind is DecisionKind.SET_LIFT_HEIGHT:
            return self.set_lift(decision, draft)
        if kind is DecisionKind.RESET_ACTION:
            self.blackboard.set(K.CURRENT_ACTION, None)
            return Handling.CONSUMED
        if kind is DecisionKind.ADD_ACTION_TO_PLAN:
            if draft is None:
                raise InputError("add_action_to_plan before an action was defined")
            actions.append(replace(draft, step=len(actions)))
            self.blackboard.set(K.CURRENT_ACTION, None)
            return Handling.CONSUMED
        if kind is DecisionKind.SAVE_PLAN:
            if not actions:
                raise InputError("save_plan with no actions in the plan; add at least one")
            tally = get_or(self.blackboard, K.TALLY, None)
            if tally is not None:
                tally.new_plan = list(actions)
            return Handling.DONE
        return Handling.IGNORED

    def verdict(self) -> str:
        n = len(get_or(self.blackboard, K.NEW_PLAN_ACTIONS, []))
        return f"new plan saved with {n} action(s)"
