"""The waiting leaves in-process: what each prompt does with each decision, and that a decision
only ever answers the prompt it names."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from behaviours import blackboard_keys as K
from behaviours.operator_channel import InProcessChannel
from behaviours.operator_waits import (
    Handling,
    OperatorWait,
    WaitForGarmentPlaced,
    WaitForNewPlan,
    WaitForOperatorAction,
    WaitForProposalDecision,
    WaitForProposeRequest,
    WaitForRepresentation,
)
from behaviours.workflow_state import ShownAction
from plans.dialogue import (
    Decision,
    DecisionKind,
    OperatorUpdate,
    PromptUpdate,
    ProposalUpdate,
    SkeletonUpdate,
    WaitingFor,
)
from skeleton.graph import SkeletonGraph
from tests.behaviours.graphs import small_skeleton

A = DecisionKind
#: A plan whose steps lift to different heights, so a default taken from the wrong step shows.
LIFTS_M = (0.05, 0.15, 0.25)


@dataclass
class Rig:
    """One wait on the blackboard, with an in-process channel that records what it shows and
    what it refuses."""

    wait: OperatorWait
    channel: InProcessChannel
    shown: list[OperatorUpdate]
    refused: list[tuple[Decision, str]]

    @property
    def pending(self) -> deque[Decision]:
        queue: deque[Decision] = py_trees.blackboard.Blackboard.get(K.PENDING_DECISIONS)
        return queue

    @property
    def prompt(self) -> PromptUpdate:
        return [u for u in self.shown if isinstance(u, PromptUpdate)][-1]

    def send(self, kind: DecisionKind, **fields: object) -> Decision:
        """A decision answering the prompt shown now, queued as the inbox would."""
        seq = len(self.refused) + len(self.shown) + len(self.pending) + 1000
        decision = Decision(kind, seq=seq, prompt_id=self.prompt.prompt_id, **fields)  # type: ignore[arg-type]
        self.pending.append(decision)
        return decision

    def tick(self) -> Status:
        self.wait.tick_once()
        return self.wait.status

    def get(self, key: str) -> object:
        return py_trees.blackboard.Blackboard.get(key)


def _rig(wait: OperatorWait, *, skeleton: SkeletonGraph | None = None, step: int = 0) -> Rig:
    shown: list[OperatorUpdate] = []
    refused: list[tuple[Decision, str]] = []

    class Recording(InProcessChannel):
        def refuse(self, decision: Decision, reason: str) -> None:
            refused.append((decision, reason))

    channel = Recording(on_update=shown.append)
    wait._channel = channel
    bb = py_trees.blackboard.Blackboard
    bb.set(K.PENDING_DECISIONS, deque())
    bb.set(K.OPERATOR_CONNECTED, True)
    bb.set(K.CURRENT_JOB, SimpleNamespace(index=3))
    bb.set(K.STEP, step)
    bb.set(K.PLAN, SimpleNamespace(actions=[SimpleNamespace(lift_height_m=h) for h in LIFTS_M]))
    bb.set(K.SKELETON, skeleton)
    bb.set(K.CAMERA_IMAGE, np.zeros((150, 200, 3), np.uint8))
    wait.setup()
    return Rig(wait, channel, shown, refused)


def _shown_action(step: int = 1) -> ShownAction:
    return ShownAction(
        step=step,
        pick_node=1,
        place_node=2,
        pick_xy=(40.0, 90.0),
        place_xy=(100.0, 90.0),
        lift_height_m=0.1,
        confidence=0.8,
    )


@pytest.fixture
def proposal_rig() -> Iterator[Rig]:
    rig = _rig(
        WaitForProposalDecision(channel=None, clock=lambda: 0.0), skeleton=small_skeleton(), step=1
    )
    py_trees.blackboard.Blackboard.set(K.CURRENT_ACTION, _shown_action())
    assert rig.tick() == Status.RUNNING  # shows its prompt
    yield rig


def test_proposal_prompt_set_lift_keeps_the_proposal_and_shows_the_new_height(
    proposal_rig: Rig,
) -> None:
    rig = proposal_rig
    rig.send(A.SET_LIFT_HEIGHT, lift_height_m=0.2)
    assert rig.tick() == Status.RUNNING
    action = rig.get(K.CURRENT_ACTION)
    assert isinstance(action, ShownAction) and action.lift_height_m == 0.2
    assert action.pick_node == 1 and action.place_node == 2  # the pick and place stay
    shown = [u for u in rig.shown if isinstance(u, ProposalUpdate)]
    assert shown[-1].lift_height_m == 0.2


def test_proposal_prompt_move_node_moves_the_skeleton_but_not_the_shown_action(
    proposal_rig: Rig,
) -> None:
    rig = proposal_rig
    rig.send(A.MOVE_NODE, node_id=1, xy=(50.0, 95.0))
    assert rig.tick() == Status.RUNNING
    skeleton = rig.get(K.SKELETON)
    assert isinstance(skeleton, SkeletonGraph) and skeleton.node(1).xy == (50.0, 95.0)
    action = rig.get(K.CURRENT_ACTION)
    assert isinstance(action, ShownAction) and action.pick_xy == (40.0, 90.0)


def test_proposal_prompt_define_rejects_the_proposal_and_carries_the_definition_over(
    proposal_rig: Rig,
) -> None:
    rig = proposal_rig
    rig.send(A.DEFINE_ACTION, pick_node=0, place_node=2)
    assert rig.tick() == Status.SUCCESS
    assert rig.get(K.PROPOSAL_ACCEPTED) is False
    (carried,) = rig.pending
    assert carried.kind is A.DEFINE_ACTION and carried.prompt_id is None  # for the next wait


def test_operator_action_takes_the_carried_definition_with_the_plan_lift_of_its_step(
    proposal_rig: Rig,
) -> None:
    rig = proposal_rig
    rig.send(A.DEFINE_ACTION, pick_node=0, place_node=2)
    assert rig.tick() == Status.SUCCESS
    carried = list(rig.pending)
    define = _rig(
        WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton(), step=1
    )
    define.pending.extend(carried)
    assert define.tick() == Status.RUNNING
    action = define.get(K.CURRENT_ACTION)
    assert isinstance(action, ShownAction)
    assert action.lift_height_m == LIFTS_M[1]  # step 1's lift, not step 0's or 2's
    assert (action.pick_xy, action.place_xy) == ((100.0, 50.0), (100.0, 90.0))
    define.send(A.SEND_ACTION_TO_ROBOT)
    assert define.tick() == Status.SUCCESS


def test_a_send_for_the_previous_prompt_never_approves_a_proposal_nobody_saw() -> None:
    """The double tap: Propose and Send pressed together on the propose prompt. The Send
    names the propose prompt, so the proposal shown afterwards is not approved by it."""
    propose = _rig(
        WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton()
    )
    assert propose.tick() == Status.RUNNING
    propose.send(A.PROPOSE_ACTION)
    stale_send = propose.send(A.SEND_ACTION_TO_ROBOT)
    assert propose.tick() == Status.SUCCESS
    left = list(propose.pending)
    assert left == [stale_send]

    decide = _rig(
        WaitForProposalDecision(channel=None, clock=lambda: 0.0), skeleton=small_skeleton()
    )
    py_trees.blackboard.Blackboard.set(K.CURRENT_ACTION, _shown_action(step=0))
    decide.pending.extend(left)
    assert decide.tick() == Status.RUNNING
    assert decide.get(K.PROPOSAL_ACCEPTED) is None  # not approved
    ((refused, reason),) = decide.refused
    assert refused.seq == stale_send.seq
    assert f"answers prompt {stale_send.prompt_id}" in reason and "nothing was done" in reason
    assert decide.prompt.prompt_id != stale_send.prompt_id


def test_a_decision_from_another_run_is_refused_even_if_it_would_answer() -> None:
    rig = _rig(WaitForRepresentation(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    other_run = InProcessChannel().new_prompt_id()
    rig.pending.append(Decision(A.ACCEPT_REPRESENTATION, seq=0, prompt_id=other_run))
    assert rig.tick() == Status.RUNNING
    assert rig.get(K.REPRESENTATION_ACCEPTED) is None and len(rig.refused) == 1


def test_a_reminder_keeps_the_prompt_id_so_an_answer_in_flight_still_counts() -> None:
    now = [0.0]
    from behaviours.operator_waits import TimeoutPolicy

    wait = WaitForRepresentation(
        channel=None, clock=lambda: now[0], timeout=TimeoutPolicy(timeout_s=1.0)
    )
    rig = _rig(wait, skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    first = rig.prompt
    now[0] = 2.0
    assert rig.tick() == Status.RUNNING  # prompted again
    assert rig.prompt.message.endswith("(reminder)") and rig.prompt.prompt_id == first.prompt_id
    rig.pending.append(Decision(A.ACCEPT_REPRESENTATION, seq=1, prompt_id=first.prompt_id))
    assert rig.tick() == Status.SUCCESS


def test_a_point_off_the_image_is_refused_before_any_action_is_built() -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_node=1, place_xy=(5e5, 10.0))
    rig.send(A.DEFINE_ACTION, pick_xy=(-1.0, 10.0), place_node=2)
    assert rig.tick() == Status.RUNNING
    assert rig.get(K.CURRENT_ACTION) is None
    reasons = [r for _, r in rig.refused]
    assert len(reasons) == 2 and all("outside the 200x150 image" in r for r in reasons)
    assert "place_xy (500000.0, 10.0) is outside" in reasons[0]  # names the point at fault
    assert "pick_xy (-1.0, 10.0) is outside" in reasons[1]


def test_a_definition_with_neither_a_node_nor_a_point_is_refused_saying_what_to_give() -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    define = rig.send(A.DEFINE_ACTION, pick_node=1)
    assert rig.tick() == Status.RUNNING
    assert rig.get(K.CURRENT_ACTION) is None
    assert rig.refused[-1][1].endswith(
        f"define_action (seq {define.seq}) gives neither place_node nor place_xy"
    )


def test_a_lift_height_out_of_range_is_refused() -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2, lift_height_m=0.9)
    assert rig.tick() == Status.RUNNING
    assert rig.get(K.CURRENT_ACTION) is None and "not in (0, 0.5] m" in rig.refused[0][1]


@pytest.fixture
def new_plan_rig() -> Rig:
    rig = _rig(WaitForNewPlan(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    return rig


def test_new_plan_defaults_each_step_to_its_own_lift_height(new_plan_rig: Rig) -> None:
    rig = new_plan_rig
    for step in range(3):
        rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
        rig.send(A.ADD_ACTION_TO_PLAN)
        assert rig.tick() == Status.RUNNING
        actions = rig.get(K.NEW_PLAN_ACTIONS)
        assert isinstance(actions, list) and len(actions) == step + 1
    assert [a.lift_height_m for a in actions] == list(LIFTS_M)
    assert [a.step for a in actions] == [0, 1, 2]


def test_new_plan_reset_discards_the_draft_and_set_lift_changes_it(new_plan_rig: Rig) -> None:
    rig = new_plan_rig
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    rig.send(A.RESET_ACTION)
    assert rig.tick() == Status.RUNNING
    assert rig.get(K.CURRENT_ACTION) is None
    rig.send(A.ADD_ACTION_TO_PLAN)  # nothing drafted: refused
    assert rig.tick() == Status.RUNNING
    assert (
        rig.get(K.NEW_PLAN_ACTIONS) == [] and "before an action was defined" in rig.refused[-1][1]
    )
    rig.send(A.DEFINE_ACTION, pick_node=0, place_node=2)
    rig.send(A.SET_LIFT_HEIGHT, lift_height_m=0.3)
    rig.send(A.ADD_ACTION_TO_PLAN)
    assert rig.tick() == Status.RUNNING
    (action,) = rig.get(K.NEW_PLAN_ACTIONS)  # type: ignore[misc]
    assert action.lift_height_m == 0.3 and action.source == "new_plan"


def test_new_plan_save_with_no_action_is_refused_and_keeps_waiting(new_plan_rig: Rig) -> None:
    rig = new_plan_rig
    rig.send(A.SAVE_PLAN)
    assert rig.tick() == Status.RUNNING
    assert "save_plan with no actions" in rig.refused[-1][1]
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    rig.send(A.ADD_ACTION_TO_PLAN)
    rig.send(A.SAVE_PLAN)
    tally = SimpleNamespace(new_plan=None)
    py_trees.blackboard.Blackboard.set(K.TALLY, tally)
    assert rig.tick() == Status.SUCCESS
    assert tally.new_plan is not None and len(tally.new_plan) == 1


def test_a_carried_decision_that_answers_at_once_shows_no_prompt() -> None:
    rig = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    rig.pending.append(replace(Decision(A.PROPOSE_ACTION, seq=4), prompt_id=None))
    assert rig.tick() == Status.SUCCESS
    assert not any(isinstance(u, PromptUpdate) for u in rig.shown)


def test_a_bug_in_a_wait_fails_the_wait_with_a_message_instead_of_crashing_the_tick(
    caplog: pytest.LogCaptureFixture,
) -> None:
    class Broken(WaitForProposeRequest):
        def handle(self, decision: Decision) -> object:  # type: ignore[override]
            raise RuntimeError("handler bug")

    rig = _rig(Broken(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.PROPOSE_ACTION)
    with caplog.at_level("ERROR", logger="behaviours.operator_waits"):
        assert rig.tick() == Status.FAILURE
    assert rig.wait.feedback_message == "failed: unexpected RuntimeError: handler bug"
    (record,) = caplog.records
    assert record.getMessage() == "Adjust nodes, request proposal failed"
    assert record.exc_info is not None  # with the traceback


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"timeout_s": 0.0}, "timeout_s must be a positive number of seconds, got 0.0"),
        ({"timeout_s": float("inf")}, "timeout_s must be a positive number of seconds, got inf"),
        ({"timeout_s": float("nan")}, "timeout_s must be a positive number of seconds, got nan"),
        ({"on_timeout": "wait"}, "on_timeout 'wait' is not one of: fail, retry_prompt, default"),
        ({"on_timeout": "default"}, "on_timeout='default' needs a default_decision"),
        ({"max_prompts": 0}, "max_prompts must be >= 1, got 0"),
    ],
)
def test_a_bad_timeout_policy_is_refused_naming_the_option(
    kwargs: dict[str, object], message: str
) -> None:
    from behaviours.operator_waits import TimeoutPolicy
    from skeleton.errors import InputError

    with pytest.raises(InputError) as info:
        TimeoutPolicy(**kwargs)  # type: ignore[arg-type]
    assert str(info.value) == message


@pytest.mark.parametrize(
    "kwargs",
    [
        {"timeout_s": 1e-3, "on_timeout": "fail"},
        {"on_timeout": "default", "default_decision": DecisionKind.ACCEPT_REPRESENTATION},
        {"on_timeout": "retry_prompt", "max_prompts": 1},
    ],
)
def test_good_timeout_policies_are_accepted(kwargs: dict[str, object]) -> None:
    from behaviours.operator_waits import TimeoutPolicy

    assert TimeoutPolicy(**kwargs).on_timeout == kwargs["on_timeout"]  # type: ignore[arg-type]


def _timed(policy_kwargs: dict[str, object]) -> tuple[Rig, list[float]]:
    from behaviours.operator_waits import TimeoutPolicy

    now = [10.0]
    wait = WaitForRepresentation(
        channel=None,
        clock=lambda: now[0],
        timeout=TimeoutPolicy(timeout_s=1.0, **policy_kwargs),  # type: ignore[arg-type]
    )
    rig = _rig(wait, skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    return rig, now


def test_on_timeout_fail_fails_the_wait_saying_what_it_waited_for() -> None:
    rig, now = _timed({"on_timeout": "fail"})
    now[0] = 10.99
    assert rig.tick() == Status.RUNNING
    now[0] = 11.0
    assert rig.tick() == Status.FAILURE
    assert rig.wait.feedback_message == "timed out: no answer for representation within 1.0 s"


def test_on_timeout_default_acts_as_the_default_decision() -> None:
    rig, now = _timed(
        {"on_timeout": "default", "default_decision": DecisionKind.ACCEPT_REPRESENTATION}
    )
    now[0] = 11.5
    assert rig.tick() == Status.SUCCESS
    assert rig.get(K.REPRESENTATION_ACCEPTED) is True and rig.refused == []
    assert rig.wait.feedback_message == (
        "timed out, default accept_representation: representation accepted"
    )


def test_a_default_that_does_not_answer_fails_the_wait() -> None:
    rig, now = _timed({"on_timeout": "default", "default_decision": DecisionKind.SAVE_PLAN})
    now[0] = 11.5
    assert rig.tick() == Status.FAILURE
    assert rig.wait.feedback_message.startswith(
        "timed out and the default save_plan does not answer representation"
    )
    assert rig.refused == []  # a synthetic decision has no sender to tell


def test_reminders_stop_after_max_prompts() -> None:
    rig, now = _timed({"on_timeout": "retry_prompt", "max_prompts": 2})
    now[0] = 11.0
    assert rig.tick() == Status.RUNNING
    assert (
        rig.wait.feedback_message == "no answer for representation within 1.0 s: prompted again (2)"
    )
    now[0] = 12.0
    assert rig.tick() == Status.FAILURE
    assert rig.wait.feedback_message == (
        "timed out after 2 prompts: no answer for representation within 1.0 s"
    )


def test_a_disconnected_operator_pauses_the_timeout() -> None:
    rig, now = _timed({"on_timeout": "fail"})
    py_trees.blackboard.Blackboard.set(K.OPERATOR_CONNECTED, False)
    now[0] = 20.0
    assert rig.tick() == Status.RUNNING
    assert rig.wait.feedback_message == "paused: operator disconnected (waiting for representation)"
    py_trees.blackboard.Blackboard.set(K.OPERATOR_CONNECTED, True)
    now[0] = 20.5
    assert rig.tick() == Status.RUNNING
    assert rig.wait.feedback_message == "waiting for representation (0.5/1.0 s)"


@pytest.mark.parametrize(
    ("lift_m", "ok"), [(0.5, True), (1e-6, True), (0.0, False), (0.5001, False)]
)
def test_the_lift_height_range_is_open_at_0_and_closed_at_the_maximum(
    lift_m: float, ok: bool
) -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2, lift_height_m=lift_m)
    assert rig.tick() == Status.RUNNING
    action = rig.get(K.CURRENT_ACTION)
    assert (isinstance(action, ShownAction) and action.lift_height_m == lift_m) is ok
    assert bool(rig.refused) is not ok


@pytest.mark.parametrize(
    ("xy", "ok"),
    [((0.0, 0.0), True), ((199.5, 149.5), True), ((200.0, 10.0), False), ((10.0, 150.0), False)],
)
def test_points_on_the_image_edge_are_in_and_beyond_it_out(
    xy: tuple[float, float], ok: bool
) -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_xy=xy, place_node=2)
    rig.tick()
    assert (rig.get(K.CURRENT_ACTION) is not None) is ok


@pytest.mark.parametrize(
    ("xy", "ok"), [((199.0, 149.0), True), ((150.0, 10.0), True), ((10.0, 160.0), False)]
)
def test_without_a_skeleton_points_are_bounded_by_the_camera_image(
    xy: tuple[float, float], ok: bool
) -> None:
    rig = _rig(WaitForNewPlan(channel=None, clock=lambda: 0.0), skeleton=None)  # camera 200x150
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_xy=xy, place_xy=(5.0, 5.0))
    rig.tick()
    assert (rig.get(K.CURRENT_ACTION) is not None) is ok


def test_action_from_decision_bounds_points_by_the_skeletons_image() -> None:
    from behaviours.operator_waits import action_from_decision
    from skeleton.errors import InputError

    d = Decision(A.DEFINE_ACTION, 3, pick_xy=(250.0, 10.0), place_node=2)
    with pytest.raises(InputError, match="outside the 200x150 image"):
        action_from_decision(
            d, small_skeleton(), step=0, source="operator", default_lift_height_m=0.1
        )
    with pytest.raises(InputError, match="pick_node 3 is not a skeleton node \\(there are 3\\)"):
        action_from_decision(
            Decision(A.DEFINE_ACTION, 4, pick_node=3, place_node=2),
            small_skeleton(),
            step=0,
            source="operator",
            default_lift_height_m=0.1,
        )
    with pytest.raises(InputError, match="\\(there are 0\\)"):
        action_from_decision(
            Decision(A.DEFINE_ACTION, 5, pick_node=0, place_node=2),
            None,
            step=0,
            source="operator",
            default_lift_height_m=0.1,
        )
    action = action_from_decision(
        Decision(A.DEFINE_ACTION, 6, pick_node=1, place_node=2),
        small_skeleton(),
        step=2,
        source="operator",
        default_lift_height_m=0.1,
    )
    assert (action.step, action.confidence, action.lift_height_m) == (2, 1.0, 0.1)


def test_a_step_beyond_the_plan_defaults_to_the_default_lift_height(new_plan_rig: Rig) -> None:
    from plans.plan import DEFAULT_LIFT_HEIGHT_M

    rig = new_plan_rig
    for _ in range(len(LIFTS_M) + 1):
        rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
        rig.send(A.ADD_ACTION_TO_PLAN)
    rig.tick()
    actions = rig.get(K.NEW_PLAN_ACTIONS)
    assert isinstance(actions, list) and actions[-1].lift_height_m == DEFAULT_LIFT_HEIGHT_M


def test_representation_verdicts() -> None:
    accept = _rig(WaitForRepresentation(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    accept.tick()
    accept.send(A.ACCEPT_REPRESENTATION)
    assert accept.tick() == Status.SUCCESS and accept.get(K.REPRESENTATION_ACCEPTED) is True
    assert accept.wait.feedback_message == "representation accepted"
    reject = _rig(WaitForRepresentation(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    reject.tick()
    reject.send(A.REJECT_REPRESENTATION)
    assert reject.tick() == Status.SUCCESS and reject.get(K.REPRESENTATION_ACCEPTED) is False
    assert reject.wait.feedback_message == "representation rejected"
    none = _rig(WaitForRepresentation(channel=None, clock=lambda: 0.0), skeleton=None)
    py_trees.blackboard.Blackboard.set(K.SKELETON_ERROR, "")
    assert none.tick() == Status.SUCCESS and none.get(K.REPRESENTATION_ACCEPTED) is False
    assert none.wait.feedback_message == "rejected: no skeleton (extraction failed)"
    assert not any(isinstance(u, PromptUpdate) for u in none.shown)


@pytest.mark.parametrize(
    ("error", "said"), [(None, "extraction failed"), ("no garment found", "no garment found")]
)
def test_a_representation_with_no_skeleton_is_rejected_naming_why(
    error: str | None, said: str
) -> None:
    rig = _rig(WaitForRepresentation(channel=None, clock=lambda: 0.0), skeleton=None)
    if error is None:
        py_trees.blackboard.Blackboard.unset(K.SKELETON_ERROR)
    else:
        py_trees.blackboard.Blackboard.set(K.SKELETON_ERROR, error)
    assert rig.tick() == Status.SUCCESS and rig.get(K.REPRESENTATION_ACCEPTED) is False
    assert rig.wait.feedback_message == f"rejected: no skeleton ({said})"


@pytest.mark.parametrize(
    ("kind", "accepted", "verdict"),
    [
        (A.SEND_ACTION_TO_ROBOT, True, "proposal accepted"),
        (A.RESET_ACTION, False, "proposal rejected"),
    ],
)
def test_proposal_verdicts(
    proposal_rig: Rig, kind: DecisionKind, accepted: bool, verdict: str
) -> None:
    proposal_rig.send(kind)
    assert proposal_rig.tick() == Status.SUCCESS
    assert proposal_rig.get(K.PROPOSAL_ACCEPTED) is accepted
    assert proposal_rig.wait.feedback_message == verdict
    assert proposal_rig.wait.decisions_handled == 1


def test_no_proposal_rejects_at_once_without_a_prompt() -> None:
    rig = _rig(WaitForProposalDecision(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    py_trees.blackboard.Blackboard.set(K.CURRENT_ACTION, None)
    assert rig.tick() == Status.SUCCESS
    assert rig.get(K.PROPOSAL_ACCEPTED) is False
    assert rig.wait.feedback_message == "rejected: the robot has no proposal for this step"
    assert rig.shown == []


def test_the_new_plan_prompt_says_how_to_work_without_a_skeleton() -> None:
    rig = _rig(WaitForNewPlan(channel=None, clock=lambda: 0.0), skeleton=None)
    py_trees.blackboard.Blackboard.set(K.SKELETON_ERROR, "")
    rig.tick()
    assert rig.prompt.message.startswith("no skeleton (extraction failed): define each action")
    assert rig.prompt.garment_index == 3 and rig.prompt.waiting_for.value == "new_plan"


def test_set_lift_needs_both_an_action_shown_and_a_height() -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    no_action = rig.send(A.SET_LIFT_HEIGHT, lift_height_m=0.2)  # nothing defined yet
    assert rig.tick() == Status.RUNNING
    assert rig.refused[-1] == (
        no_action,
        f"set_lift_height seq {no_action.seq} set_lift_height (seq {no_action.seq}) needs an "
        "action shown and lift_height_m",
    )
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    no_height = rig.send(A.SET_LIFT_HEIGHT)
    assert rig.tick() == Status.RUNNING
    assert rig.refused[-1][0] == no_height and "needs an action shown" in rig.refused[-1][1]
    action = rig.get(K.CURRENT_ACTION)
    assert isinstance(action, ShownAction) and action.lift_height_m == LIFTS_M[0]


def test_set_lift_out_of_range_on_a_proposal_is_refused_naming_the_decision(
    proposal_rig: Rig,
) -> None:
    rig = proposal_rig
    bad = rig.send(A.SET_LIFT_HEIGHT, lift_height_m=0.9)
    assert rig.tick() == Status.RUNNING
    assert rig.refused[-1][0] == bad
    assert (
        f"set_lift_height (seq {bad.seq}): lift_height_m 0.9 is not in (0, 0.5] m"
        in (rig.refused[-1][1])
    )
    action = rig.get(K.CURRENT_ACTION)
    assert isinstance(action, ShownAction) and action.lift_height_m == 0.1  # unchanged


def test_move_node_without_a_skeleton_is_refused_saying_so() -> None:
    rig = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=None)
    assert rig.tick() == Status.RUNNING
    move = rig.send(A.MOVE_NODE, node_id=0, xy=(1.0, 1.0))
    assert rig.tick() == Status.RUNNING
    assert rig.refused[-1] == (
        move,
        f"move_node seq {move.seq} there is no skeleton to move a node of",
    )


def test_move_node_shows_the_moved_skeleton_for_the_current_garment() -> None:
    rig = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.MOVE_NODE, node_id=1, xy=(50.0, 95.0))
    assert rig.tick() == Status.RUNNING
    (update,) = [u for u in rig.shown if isinstance(u, SkeletonUpdate)]
    assert update.garment_index == 3
    assert update.skeleton is rig.get(K.SKELETON)
    assert update.skeleton.node(1).xy == (50.0, 95.0)


def test_operator_action_and_new_plan_verdicts(new_plan_rig: Rig) -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    rig.tick()
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    rig.send(A.SEND_ACTION_TO_ROBOT)
    assert rig.tick() == Status.SUCCESS
    assert rig.wait.feedback_message == "operator action sent to the robot"
    plan = new_plan_rig
    for _ in range(2):
        plan.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
        plan.send(A.ADD_ACTION_TO_PLAN)
    plan.send(A.SAVE_PLAN)
    assert plan.tick() == Status.SUCCESS
    assert plan.wait.feedback_message == "new plan saved with 2 action(s)"


def test_a_reset_while_defining_gives_the_operator_the_full_timeout_anew() -> None:
    from behaviours.operator_waits import TimeoutPolicy

    now = [0.0]
    rig = _rig(
        WaitForOperatorAction(
            channel=None,
            clock=lambda: now[0],
            timeout=TimeoutPolicy(timeout_s=10.0, on_timeout="fail"),
        ),
        skeleton=small_skeleton(),
    )
    assert rig.tick() == Status.RUNNING
    now[0] = 9.0
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    rig.send(A.RESET_ACTION)
    assert rig.tick() == Status.RUNNING
    prompts = [u for u in rig.shown if isinstance(u, PromptUpdate)]
    assert [p.attempt for p in prompts] == [0, 1]  # asked anew, same prompt id
    assert prompts[0].prompt_id == prompts[1].prompt_id
    now[0] = 18.5  # 9.5 s since the reset: within a fresh 10 s
    assert rig.tick() == Status.RUNNING
    assert rig.wait.feedback_message == "waiting for operator_action (9.5/10.0 s)"
    now[0] = 19.0
    assert rig.tick() == Status.FAILURE


def test_propose_during_the_representation_prompt_accepts_it_and_stays_queued() -> None:
    rig = _rig(WaitForRepresentation(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.PROPOSE_ACTION)
    assert rig.tick() == Status.SUCCESS
    assert rig.get(K.REPRESENTATION_ACCEPTED) is True
    assert rig.wait.feedback_message == "representation accepted"
    (carried,) = rig.pending
    assert carried.kind is A.PROPOSE_ACTION and carried.prompt_id is None
    request = _rig(
        WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton()
    )
    request.pending.append(carried)
    assert request.tick() == Status.SUCCESS
    assert request.wait.feedback_message == "proposal requested"


def test_an_operators_action_names_its_nodes_step_and_source() -> None:
    rig = _rig(
        WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton(), step=1
    )
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    assert rig.tick() == Status.RUNNING
    action = rig.get(K.CURRENT_ACTION)
    assert isinstance(action, ShownAction)
    assert (action.pick_node, action.place_node, action.step) == (1, 2, 1)
    assert (action.source, action.confidence) == ("operator", 1.0)


def test_a_reset_discards_the_operators_action_so_send_is_refused() -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    rig.send(A.RESET_ACTION)
    send = rig.send(A.SEND_ACTION_TO_ROBOT)
    assert rig.tick() == Status.RUNNING
    assert rig.get(K.CURRENT_ACTION) is None
    assert rig.refused[-1] == (
        send,
        f"send_action_to_robot seq {send.seq} send_action_to_robot before an action was defined",
    )


def test_a_decision_that_makes_no_sense_is_noted_in_the_feedback_and_logged(
    caplog: pytest.LogCaptureFixture,
) -> None:
    import logging

    rig = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    odd = rig.send(A.SAVE_PLAN)
    with caplog.at_level(logging.WARNING, logger="behaviours.operator_waits"):
        assert rig.tick() == Status.RUNNING
    reason = "makes no sense while waiting for propose_request"
    assert rig.wait.feedback_message == (
        f"waiting for propose_request; ignored save_plan (seq {odd.seq}): {reason}"
    )
    assert [r.getMessage() for r in caplog.records] == [
        f"Adjust nodes, request proposal: ignored save_plan (seq {odd.seq}): {reason}"
    ]


def test_only_a_reminder_says_it_is_one() -> None:
    from behaviours.operator_waits import TimeoutPolicy

    now = [0.0]
    rig = _rig(
        WaitForProposeRequest(
            channel=None, clock=lambda: now[0], timeout=TimeoutPolicy(timeout_s=1.0)
        ),
        skeleton=small_skeleton(),
    )
    assert rig.tick() == Status.RUNNING
    now[0] = 1.0
    assert rig.tick() == Status.RUNNING
    messages = [u.message for u in rig.shown if isinstance(u, PromptUpdate)]
    assert messages == [
        "adjust nodes if needed, then press Propose Action",
        "adjust nodes if needed, then press Propose Action (reminder)",
    ]


def test_a_wait_given_no_message_shows_its_default_and_a_given_one_replaces_it() -> None:
    rig = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    rig.tick()
    assert rig.prompt.message == "adjust nodes if needed, then press Propose Action"
    own = _rig(
        WaitForProposeRequest(channel=None, clock=lambda: 0.0, message="press Propose"),
        skeleton=small_skeleton(),
    )
    own.tick()
    assert own.prompt.message == "press Propose"


def test_a_preempted_wait_says_it_was_interrupted() -> None:
    rig = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.wait.stop(Status.INVALID)
    assert rig.wait.feedback_message == "interrupted"


def test_default_wait_names_are_the_ones_docs_tree_md_and_break_at_use() -> None:
    names = [
        cls(channel=None, clock=lambda: 0.0).name
        for cls in (
            WaitForRepresentation,
            WaitForProposeRequest,
            WaitForProposalDecision,
            WaitForOperatorAction,
            WaitForNewPlan,
            WaitForGarmentPlaced,
        )
    ]
    assert names == [
        "Accept or reject representation",
        "Adjust nodes, request proposal",
        "Accept or reset proposal",
        "Operator defines action",
        "Operator defines new plan",
        "Operator confirms garment placed",
    ]


@pytest.mark.parametrize(
    ("error", "said"), [(None, "extraction failed"), ("no garment found", "no garment found")]
)
def test_the_new_plan_prompt_without_a_skeleton_names_why(error: str | None, said: str) -> None:
    rig = _rig(WaitForNewPlan(channel=None, clock=lambda: 0.0), skeleton=None)
    if error is None:
        py_trees.blackboard.Blackboard.unset(K.SKELETON_ERROR)
    else:
        py_trees.blackboard.Blackboard.set(K.SKELETON_ERROR, error)
    rig.tick()
    assert rig.prompt.message == (
        f"no skeleton ({said}): define each action by its pick and place points on the camera "
        "image, add it to the plan, then save the plan"
    )


def test_without_a_link_state_on_the_board_the_operator_counts_as_connected() -> None:
    rig = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    py_trees.blackboard.Blackboard.unset(K.OPERATOR_CONNECTED)
    assert rig.tick() == Status.RUNNING
    assert rig.wait.feedback_message == "waiting for propose_request"
    rig.send(A.PROPOSE_ACTION)
    assert rig.tick() == Status.SUCCESS


def test_the_garment_placed_prompt_names_the_garment_and_only_placed_answers_it() -> None:
    rig = _rig(WaitForGarmentPlaced(channel=None, clock=lambda: 0.0), skeleton=None)
    py_trees.blackboard.Blackboard.set(
        K.CURRENT_JOB, SimpleNamespace(index=3, item="tee", repeat=1)
    )
    assert rig.tick() == Status.RUNNING
    assert rig.prompt.message == "lay garment 'tee' (repeat 2) flat on the table, then confirm"
    assert rig.prompt.waiting_for is WaitingFor.GARMENT_PLACED
    accept = rig.send(A.ACCEPT_REPRESENTATION)  # no skeleton to judge yet
    assert rig.tick() == Status.RUNNING
    assert rig.refused[-1] == (
        accept,
        f"accept_representation seq {accept.seq} makes no sense while waiting for garment_placed",
    )
    rig.send(A.GARMENT_PLACED)
    assert rig.tick() == Status.SUCCESS
    assert rig.wait.feedback_message == "garment placed"


def test_without_a_job_the_garment_placed_prompt_is_its_message() -> None:
    given = _rig(
        WaitForGarmentPlaced(channel=None, clock=lambda: 0.0, message="lay it down"), skeleton=None
    )
    py_trees.blackboard.Blackboard.unset(K.CURRENT_JOB)
    given.tick()
    assert given.prompt.message == "lay it down"
    default = _rig(WaitForGarmentPlaced(channel=None, clock=lambda: 0.0), skeleton=None)
    py_trees.blackboard.Blackboard.unset(K.CURRENT_JOB)
    default.tick()
    assert default.prompt.message == "lay the garment flat on the table, step back, then confirm"


def test_a_wait_that_names_no_verdict_says_it_was_answered() -> None:
    class Bare(OperatorWait):
        waiting_for = WaitingFor.PROPOSE_REQUEST

        def handle(self, decision: Decision) -> Handling:
            return Handling.DONE

    rig = _rig(Bare("bare", channel=None, clock=lambda: 0.0), skeleton=None)
    assert rig.tick() == Status.RUNNING
    rig.send(A.PROPOSE_ACTION)
    assert rig.tick() == Status.SUCCESS
    assert rig.wait.feedback_message == "answered"


def test_shutting_a_wait_down_stops_its_preview_worker() -> None:
    from baxter.dry_run_backend import DryRunBackend
    from behaviours.path_preview import PathPreviewer

    plain = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    plain.tick()
    plain.wait.shutdown()  # nothing to stop: must not raise
    before = set(threading.enumerate())
    rig = _rig(
        WaitForProposalDecision(
            channel=None, clock=lambda: 0.0, previewer=PathPreviewer(DryRunBackend())
        ),
        skeleton=small_skeleton(),
    )
    py_trees.blackboard.Blackboard.set(K.CURRENT_ACTION, _shown_action())
    assert rig.tick() == Status.RUNNING  # asks for the preview: its worker starts
    workers = [t for t in set(threading.enumerate()) - before if t.name.startswith("path preview")]
    assert workers
    rig.wait.shutdown()
    deadline = time.monotonic() + 30.0
    while any(t.is_alive() for t in workers):
        assert time.monotonic() < deadline, "the preview worker outlived its wait"
        time.sleep(0.01)


def test_new_plan_move_node_moves_the_skeleton_the_actions_are_defined_on(
    new_plan_rig: Rig,
) -> None:
    rig = new_plan_rig
    rig.send(A.MOVE_NODE, node_id=1, xy=(50.0, 95.0))
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    assert rig.tick() == Status.RUNNING
    skeleton = rig.get(K.SKELETON)
    assert isinstance(skeleton, SkeletonGraph) and skeleton.node(1).xy == (50.0, 95.0)
    action = rig.get(K.CURRENT_ACTION)
    assert isinstance(action, ShownAction) and action.pick_xy == (50.0, 95.0)


def test_new_plan_refusals_tell_the_operator_exactly_what_is_missing(new_plan_rig: Rig) -> None:
    rig = new_plan_rig
    add = rig.send(A.ADD_ACTION_TO_PLAN)
    save = rig.send(A.SAVE_PLAN)
    assert rig.tick() == Status.RUNNING
    assert rig.refused == [
        (add, f"add_action_to_plan seq {add.seq} add_action_to_plan before an action was defined"),
        (
            save,
            f"save_plan seq {save.seq} save_plan with no actions in the plan; add at least one",
        ),
    ]


def test_a_point_with_no_image_to_place_it_on_is_refused_saying_so() -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=None)
    py_trees.blackboard.Blackboard.unset(K.CAMERA_IMAGE)
    assert rig.tick() == Status.RUNNING
    define = rig.send(A.DEFINE_ACTION, pick_xy=(10.0, 10.0), place_xy=(20.0, 20.0))
    assert rig.tick() == Status.RUNNING
    assert rig.get(K.CURRENT_ACTION) is None
    assert rig.refused[-1] == (
        define,
        f"define_action seq {define.seq} define_action (seq {define.seq}): there is no image to "
        "place pick_xy on yet",
    )


def test_each_reminder_gives_the_operator_the_full_timeout_anew() -> None:
    rig, now = _timed({"on_timeout": "retry_prompt", "max_prompts": 3})
    now[0] = 11.0
    assert rig.tick() == Status.RUNNING  # the first reminder
    now[0] = 11.99
    assert rig.tick() == Status.RUNNING
    assert rig.wait.feedback_message == "waiting for representation (1.0/1.0 s)"
    assert [u.attempt for u in rig.shown if isinstance(u, PromptUpdate)] == [0, 1]
    now[0] = 12.0
    assert rig.tick() == Status.RUNNING
    assert [u.attempt for u in rig.shown if isinstance(u, PromptUpdate)] == [0, 1, 2]


def test_a_re_prompting_wait_never_takes_a_default_decision_it_was_given() -> None:
    rig, now = _timed(
        {"on_timeout": "retry_prompt", "default_decision": DecisionKind.ACCEPT_REPRESENTATION}
    )
    now[0] = 11.0
    assert rig.tick() == Status.RUNNING
    assert rig.get(K.REPRESENTATION_ACCEPTED) is None
    assert rig.wait.feedback_message == (
        "no answer for representation within 1.0 s: prompted again (2)"
    )


@pytest.mark.parametrize(
    "make",
    [WaitForRepresentation, WaitForOperatorAction, WaitForNewPlan],
    ids=["representation", "operator-action", "new-plan"],
)
def test_every_wait_that_edits_the_skeleton_moves_the_node_asked_for(
    make: type[OperatorWait],
) -> None:
    rig = _rig(make(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.MOVE_NODE, node_id=2, xy=(120.0, 80.0))
    assert rig.tick() == Status.RUNNING
    skeleton = rig.get(K.SKELETON)
    assert isinstance(skeleton, SkeletonGraph) and skeleton.node(2).xy == (120.0, 80.0)
    assert rig.refused == []


def test_the_operator_changes_the_lift_of_the_action_they_defined() -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    rig.send(A.SET_LIFT_HEIGHT, lift_height_m=0.3)
    assert rig.tick() == Status.RUNNING
    action = rig.get(K.CURRENT_ACTION)
    assert isinstance(action, ShownAction) and action.lift_height_m == 0.3
    assert rig.refused == []


def test_a_shown_action_is_published_for_the_current_garment_and_none_clears_it() -> None:
    rig = _rig(WaitForOperatorAction(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    rig.send(A.DEFINE_ACTION, pick_node=1, place_node=2)
    assert rig.tick() == Status.RUNNING
    (update,) = [u for u in rig.shown if isinstance(u, ProposalUpdate)]
    assert update.garment_index == 3
    shown = len(rig.shown)
    rig.wait.show_action(None)
    assert rig.get(K.CURRENT_ACTION) is None and len(rig.shown) == shown  # nothing to show


def test_the_answer_s_feedback_lists_every_decision_dropped_before_it_and_counts_the_used() -> None:
    rig = _rig(
        WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton(), step=1
    )
    assert rig.tick() == Status.RUNNING
    assert (rig.prompt.step, rig.prompt.garment_index) == (1, 3)
    first = rig.send(A.SAVE_PLAN)
    second = rig.send(A.GARMENT_PLACED)
    rig.send(A.MOVE_NODE, node_id=1, xy=(50.0, 95.0))
    rig.send(A.MOVE_NODE, node_id=2, xy=(110.0, 95.0))
    rig.send(A.PROPOSE_ACTION)
    assert rig.tick() == Status.SUCCESS
    why = "makes no sense while waiting for propose_request"
    assert rig.wait.feedback_message == (
        f"proposal requested; ignored save_plan (seq {first.seq}): {why}; "
        f"ignored garment_placed (seq {second.seq}): {why}"
    )
    assert rig.wait.decisions_handled == 3  # two moves and the request; not the dropped


def test_a_wait_showing_an_action_publishes_its_preview_once_for_the_current_garment() -> None:
    from baxter.dry_run_backend import DryRunBackend
    from behaviours.path_preview import PathPreviewer
    from plans.dialogue import PathPreviewUpdate

    previewer = PathPreviewer(DryRunBackend())
    rig = _rig(
        WaitForProposalDecision(channel=None, clock=lambda: 0.0, previewer=previewer),
        skeleton=small_skeleton(),
        step=1,
    )
    action = _shown_action()
    py_trees.blackboard.Blackboard.set(K.CURRENT_ACTION, action)
    deadline = time.monotonic() + 60.0
    while not any(isinstance(u, PathPreviewUpdate) for u in rig.shown):
        assert time.monotonic() < deadline, "no preview published within 60 s"
        assert rig.tick() == Status.RUNNING
        time.sleep(0.01)  # the preview is planned in a worker, as between real ticks
    for _ in range(3):
        assert rig.tick() == Status.RUNNING  # nothing new to preview: nothing more published
    previews = [u for u in rig.shown if isinstance(u, PathPreviewUpdate)]
    assert all(u is not None for u in rig.shown)
    assert len(previews) == 1
    (preview,) = previews
    assert (preview.garment_index, preview.step) == (3, action.step)
    assert (preview.pick_xy, preview.place_xy) == (action.pick_xy, action.place_xy)
    rig.wait.shutdown()


def test_a_wait_without_an_operator_channel_is_refused_at_setup_naming_it() -> None:
    from skeleton.errors import FoldtreeError

    wait = WaitForProposeRequest(channel=None, clock=lambda: 0.0)
    with pytest.raises(FoldtreeError, match="'Adjust nodes, request proposal' needs an operator"):
        wait.setup()


def test_a_wait_prompts_on_the_channel_it_was_given() -> None:
    """The other tests give the rig's recording channel after construction; this one, the
    channel a tree gives the wait when it builds it."""
    shown: list[OperatorUpdate] = []
    wait = WaitForProposeRequest(channel=InProcessChannel(on_update=shown.append), clock=lambda: 0)
    wait.setup()
    wait.tick_once()
    assert wait.status == Status.RUNNING
    (prompt,) = shown
    assert isinstance(prompt, PromptUpdate) and prompt.waiting_for is WaitingFor.PROPOSE_REQUEST


def test_a_wait_that_shows_no_action_never_previews_one() -> None:
    from baxter.dry_run_backend import DryRunBackend
    from behaviours.path_preview import PathPreviewer

    previewer = PathPreviewer(DryRunBackend())
    rig = _rig(
        WaitForProposeRequest(channel=None, clock=lambda: 0.0, previewer=previewer),
        skeleton=small_skeleton(),
    )
    py_trees.blackboard.Blackboard.set(K.CURRENT_ACTION, _shown_action())
    assert rig.tick() == Status.RUNNING
    assert not previewer.planning and previewer.previews_planned == 0
    previewer.close()


def test_the_waiting_feedback_lists_every_decision_dropped_this_tick() -> None:
    rig = _rig(WaitForProposeRequest(channel=None, clock=lambda: 0.0), skeleton=small_skeleton())
    assert rig.tick() == Status.RUNNING
    first, second = rig.send(A.SAVE_PLAN), rig.send(A.GARMENT_PLACED)
    assert rig.tick() == Status.RUNNING
    why = "makes no sense while waiting for propose_request"
    assert rig.wait.feedback_message == (
        f"waiting for propose_request; ignored save_plan (seq {first.seq}): {why}; "
        f"ignored garment_placed (seq {second.seq}): {why}"
    )
