"""Every branch of Algorithm 1, driven by scripted (replayed) operators, ticked by hand with an
injected clock, on the dry-run backend (real rendering, real skeleton, real motion planning)."""

from __future__ import annotations

import threading
from collections.abc import Callable

import py_trees
import pytest
from py_trees.common import Status

from baxter.backend import FoldRequest, FoldResult, ProgressCallback
from baxter.dry_run_backend import DryRunBackend
from behaviours import blackboard_keys as K
from behaviours.operator_channel import InProcessChannel
from behaviours.operator_waits import TimeoutPolicy
from plans.dialogue import (
    Decision,
    DecisionKind,
    ProgressUpdate,
    ProposalUpdate,
    SkeletonUpdate,
    TreeStatusUpdate,
    WaitingFor,
)
from plans.operators.replay import ReplayOperator
from skeleton.errors import FoldtreeError
from tests.behaviours.leaf_rig import FakeClock
from tests.trees.tree_rig import Rig, d
from trees.algorithm1 import WaitTimeouts, create_root
from trees.tree_monitor import TreeMonitor

A = DecisionKind

ALL_ACCEPTED = [
    d(A.ACCEPT_REPRESENTATION),
    d(A.PROPOSE_ACTION),
    d(A.SEND_ACTION_TO_ROBOT),
    d(A.PROPOSE_ACTION),
    d(A.SEND_ACTION_TO_ROBOT),
]


RigFactory = Callable[..., Rig]


def test_all_accepted_replicates_every_action_without_intervention(tree_rig: RigFactory) -> None:
    rig = tree_rig(operator=ReplayOperator(ALL_ACCEPTED))
    assert rig.run_to_end() == Status.SUCCESS
    (outcome,) = rig.results()
    assert outcome.representation_accepted
    assert outcome.proposal_errors == 0
    assert outcome.proposals_correct == 2
    assert [e.action.source for e in outcome.executed] == ["proposal", "proposal"]
    assert [e.action.step for e in outcome.executed] == [0, 1]
    assert outcome.before_image is None  # the run keeps the counts, the files get the images
    (written,) = rig.finished
    assert written == outcome
    assert written.before_image is not None and written.after_image is not None
    waits = [p.waiting_for for p in rig.prompts() if p.waiting_for is not WaitingFor.NOTHING]
    assert waits == [
        WaitingFor.REPRESENTATION,
        WaitingFor.PROPOSE_REQUEST,
        WaitingFor.PROPOSAL_DECISION,
        WaitingFor.PROPOSE_REQUEST,
        WaitingFor.PROPOSAL_DECISION,
    ]
    assert any(isinstance(u, SkeletonUpdate) for u in rig.published)
    assert sum(isinstance(u, ProposalUpdate) for u in rig.published) == 2
    assert any(isinstance(u, ProgressUpdate) and u.phase == "done" for u in rig.published)


def test_reset_proposal_is_a_proposal_error_and_the_operator_action_is_executed(
    tree_rig: RigFactory,
) -> None:
    script = [
        d(A.ACCEPT_REPRESENTATION),
        d(A.PROPOSE_ACTION),
        d(A.RESET_ACTION),
        d(A.DEFINE_ACTION, pick_node=1, place_node=3, pick_xy=(300.0, 200.0)),
        d(A.SET_LIFT_HEIGHT, lift_height_m=0.15),
        d(A.SEND_ACTION_TO_ROBOT),
        d(A.PROPOSE_ACTION),
        d(A.SEND_ACTION_TO_ROBOT),
    ]
    rig = tree_rig(operator=ReplayOperator(script))
    assert rig.run_to_end() == Status.SUCCESS
    (outcome,) = rig.results()
    assert outcome.representation_accepted
    assert outcome.proposal_errors == 1
    assert outcome.proposals_correct == 1
    first, second = outcome.executed
    assert first.action.source == "operator"
    assert first.action.pick_xy == (300.0, 200.0)  # the off-node point overrides node 1
    assert first.action.lift_height_m == pytest.approx(0.15)
    assert second.action.source == "proposal"
    waits = [p.waiting_for for p in rig.prompts() if p.waiting_for is not WaitingFor.NOTHING]
    assert WaitingFor.OPERATOR_ACTION in waits


def test_rejected_representation_is_a_representation_error_and_the_new_plan_is_executed(
    tree_rig: RigFactory,
) -> None:
    script = [
        d(A.MOVE_NODE, node_id=0, xy=(320.0, 100.0)),
        d(A.REJECT_REPRESENTATION),
        d(A.DEFINE_ACTION, pick_node=1, place_node=3),
        d(A.ADD_ACTION_TO_PLAN),
        d(A.DEFINE_ACTION, pick_node=2, place_node=3, lift_height_m=0.2),
        d(A.ADD_ACTION_TO_PLAN),
        d(A.DEFINE_ACTION, pick_node=4, place_node=0),  # drafted but never added
        d(A.SAVE_PLAN),
    ]
    rig = tree_rig(operator=ReplayOperator(script))
    assert rig.run_to_end() == Status.SUCCESS
    (outcome,) = rig.results()
    assert not outcome.representation_accepted
    assert outcome.proposals_correct == 0  # every proposal of the repetition counts as wrong
    assert [e.action.source for e in outcome.executed] == ["new_plan", "new_plan"]
    assert [e.action.pick_node for e in outcome.executed] == [1, 2]
    assert outcome.executed[1].action.lift_height_m == pytest.approx(0.2)
    moved = [u for u in rig.published if isinstance(u, SkeletonUpdate)][-1]
    assert moved.skeleton.node(0).xy == (320.0, 100.0)
    waits = [p.waiting_for for p in rig.prompts() if p.waiting_for is not WaitingFor.NOTHING]
    assert waits == [WaitingFor.REPRESENTATION, WaitingFor.NEW_PLAN]


def test_propose_pressed_while_the_skeleton_is_shown_accepts_it_and_is_kept(
    tree_rig: RigFactory,
) -> None:
    script = [
        d(A.SEND_ACTION_TO_ROBOT),  # nonsense now: ignored with a warning
        d(A.PROPOSE_ACTION),  # accepts the representation and asks for the proposal
        d(A.SEND_ACTION_TO_ROBOT),
        d(A.PROPOSE_ACTION),
        d(A.SEND_ACTION_TO_ROBOT),
    ]
    rig = tree_rig(operator=ReplayOperator(script))
    # the replay sends the first two on the representation prompt (PROPOSE answers it)
    assert rig.run_to_end() == Status.SUCCESS
    (outcome,) = rig.results()
    assert outcome.representation_accepted and outcome.proposal_errors == 0
    assert len(outcome.executed) == 2


def test_stop_during_a_fold_brakes_the_robot_and_halts_the_run(tree_rig: RigFactory) -> None:
    slow = DryRunBackend(time_scale=0.2)  # ~1.5 s per fold, so STOP lands mid-motion
    rig = tree_rig(operator=ReplayOperator(ALL_ACCEPTED * 2), garments=2, backend=slow)
    rig.tick_until(
        lambda: any(
            isinstance(u, ProgressUpdate) and u.phase not in ("planning",) for u in rig.published
        )
    )
    future = py_trees.blackboard.Blackboard.get(K.MOTION_FUTURE)
    assert not future.done()
    rig.channel.submit(Decision(kind=A.STOP, seq=10_000))
    assert rig.run_to_end() == Status.SUCCESS
    assert py_trees.blackboard.Blackboard.get(K.STOP_REQUESTED) is True
    assert future.done()
    fold = future.result()
    assert not fold.completed  # braked before the end of the trajectory
    assert fold.duration_s < 7.0
    assert rig.results() == []  # the first garment never finished, the second never started
    assert rig.tree.tip().name == "Halt robot"
    # the braked fold belongs to the interrupted garment's record
    tally = py_trees.blackboard.Blackboard.get(K.TALLY)
    (braked,) = tally.executed
    assert not braked.completed and "stopped by the operator" in braked.error


def test_halt_robot_gives_up_with_a_message_when_the_robot_never_reports_rest() -> None:
    # the stop branch must not wait forever for a robot that never reports rest
    import concurrent.futures

    from behaviours.operator_inbox import HaltRobot

    clock = FakeClock()
    halt = HaltRobot(channel=InProcessChannel(), clock=clock, brake_timeout_s=5.0)
    never_at_rest: concurrent.futures.Future[object] = concurrent.futures.Future()
    py_trees.blackboard.Blackboard.set(K.MOTION_FUTURE, never_at_rest)
    halt.tick_once()
    assert halt.status == Status.RUNNING and "braking" in halt.feedback_message
    clock.advance(4.9)
    halt.tick_once()
    assert halt.status == Status.RUNNING
    clock.advance(0.2)
    halt.tick_once()
    # SUCCESS so that the stop selector never falls through to folding; the runner fails the run
    assert halt.status == Status.SUCCESS
    failure = py_trees.blackboard.Blackboard.get(K.HALT_FAILURE)
    assert failure == halt.feedback_message
    assert "did not report rest within 5 s" in failure


class _BrakelessBackend(DryRunBackend):
    """Fault injection: a backend that ignores the stop event (its folds always run out)."""

    def execute_fold(
        self, request: FoldRequest, *, progress: ProgressCallback, stop: threading.Event
    ) -> FoldResult:
        return super().execute_fold(request, progress=progress, stop=threading.Event())


def test_a_robot_that_never_brakes_ends_the_run_instead_of_resuming_the_fold(
    tree_rig: RigFactory,
) -> None:
    deaf = _BrakelessBackend(time_scale=0.2)
    rig = tree_rig(operator=ReplayOperator(ALL_ACCEPTED * 2), garments=2, backend=deaf)
    rig.tick_until(lambda: any(isinstance(u, ProgressUpdate) for u in rig.published))
    future = py_trees.blackboard.Blackboard.get(K.MOTION_FUTURE)
    rig.channel.submit(Decision(kind=A.STOP, seq=10_000))
    rig.tick()
    rig.tick()
    assert not future.done()
    rig.clock.advance(31.0)  # past the stop branch's 30 s brake timeout
    rig.tick()
    assert rig.root.status == Status.SUCCESS  # the run ended; the selector did not fall through
    assert "did not report rest" in py_trees.blackboard.Blackboard.get(K.HALT_FAILURE)
    assert py_trees.blackboard.Blackboard.get(K.MOTION_FUTURE) is future  # no new fold began


def _silent_rig(tree_rig: RigFactory, policy: TimeoutPolicy) -> Rig:
    return tree_rig(operator=None, timeouts=WaitTimeouts.uniform(policy))


def _wait_for_prompt(rig: Rig, waiting_for: WaitingFor) -> None:
    rig.tick_until(lambda: any(p.waiting_for is waiting_for for p in rig.prompts()))


def test_timeout_with_fail_policy_fails_the_run_with_a_clear_message(tree_rig: RigFactory) -> None:
    rig = _silent_rig(tree_rig, TimeoutPolicy(5.0, on_timeout="fail"))
    _wait_for_prompt(rig, WaitingFor.REPRESENTATION)
    rig.clock.advance(4.0)
    rig.tick()
    assert rig.root.status == Status.RUNNING
    rig.clock.advance(1.5)
    rig.tick()
    assert rig.root.status == Status.FAILURE
    assert "timed out" in rig.tree.tip().feedback_message


def test_timeout_with_retry_policy_prompts_again_then_gives_up(tree_rig: RigFactory) -> None:
    rig = _silent_rig(tree_rig, TimeoutPolicy(5.0, on_timeout="retry_prompt", max_prompts=3))
    _wait_for_prompt(rig, WaitingFor.REPRESENTATION)
    for _ in range(2):
        rig.clock.advance(5.0)
        rig.tick()
        assert rig.root.status == Status.RUNNING
    reps = [p for p in rig.prompts() if p.waiting_for is WaitingFor.REPRESENTATION]
    assert len(reps) == 3 and reps[-1].message.endswith("(reminder)")
    rig.clock.advance(5.0)
    rig.tick()
    assert rig.root.status == Status.FAILURE


def test_timeout_with_default_policy_takes_the_default_decision(tree_rig: RigFactory) -> None:
    policy = TimeoutPolicy(
        2.0, on_timeout="default", default_decision=DecisionKind.ACCEPT_REPRESENTATION
    )
    rig = _silent_rig(tree_rig, policy)
    _wait_for_prompt(rig, WaitingFor.REPRESENTATION)
    rig.clock.advance(2.5)
    _wait_for_prompt(rig, WaitingFor.PROPOSE_REQUEST)  # the representation was accepted
    assert py_trees.blackboard.Blackboard.get(K.REPRESENTATION_ACCEPTED) is True


def test_timeouts_are_suspended_while_the_operator_is_disconnected(tree_rig: RigFactory) -> None:
    rig = _silent_rig(tree_rig, TimeoutPolicy(5.0, on_timeout="fail"))
    _wait_for_prompt(rig, WaitingFor.REPRESENTATION)
    rig.channel.set_connected(False)
    rig.tick()
    rig.clock.advance(60.0)
    rig.tick()
    assert rig.root.status == Status.RUNNING
    assert rig.tree.tip().feedback_message.startswith("paused: operator disconnected")
    rig.channel.set_connected(True)
    rig.tick()
    rig.clock.advance(4.0)
    rig.tick()
    assert rig.root.status == Status.RUNNING  # 4 s of connected time < 5 s
    rig.clock.advance(1.5)
    rig.tick()
    assert rig.root.status == Status.FAILURE


def test_disconnect_and_reconnect_neither_loses_nor_repeats_a_decision(
    tree_rig: RigFactory,
) -> None:
    delivered: list[Decision] = []
    rig = tree_rig(operator=ReplayOperator(ALL_ACCEPTED), delivered=delivered)
    _wait_for_prompt(rig, WaitingFor.PROPOSE_REQUEST)
    rig.channel.set_connected(False)  # the headset drops out right after prompting
    rig.tick_until(lambda: len(delivered) >= 2)  # PROPOSE_ACTION was queued before the drop
    for _ in range(20):
        rig.tick()
    tip = rig.tree.tip()
    assert tip.name == "Adjust nodes, request proposal"
    assert tip.feedback_message.startswith("paused: operator disconnected")
    assert py_trees.blackboard.Blackboard.get(K.PENDING_DECISIONS)  # kept, not consumed
    rig.channel.set_connected(True)  # re-sends the latest updates, including the prompt
    assert rig.run_to_end() == Status.SUCCESS
    assert [x.kind for x in delivered] == [x.kind for x in ALL_ACCEPTED]
    assert len({x.seq for x in delivered}) == len(delivered)
    (outcome,) = rig.results()
    assert outcome.proposal_errors == 0 and len(outcome.executed) == 2


def test_a_disconnect_during_a_fold_lets_the_fold_finish_and_pauses_the_next_wait(
    tree_rig: RigFactory,
) -> None:
    # decided behaviour (docs/tree.md): the link dropping is not a STOP
    slow = DryRunBackend(time_scale=0.2)
    rig = tree_rig(operator=ReplayOperator(ALL_ACCEPTED), backend=slow)
    rig.tick_until(lambda: any(isinstance(u, ProgressUpdate) for u in rig.published))
    future = py_trees.blackboard.Blackboard.get(K.MOTION_FUTURE)
    rig.channel.set_connected(False)
    rig.tick_until(future.done)
    assert future.result().completed  # not braked
    for _ in range(20):
        rig.tick()
    tip = rig.tree.tip()
    assert tip is not None and tip.name == "Adjust nodes, request proposal"
    assert tip.feedback_message.startswith("paused: operator disconnected")
    rig.channel.set_connected(True)
    assert rig.run_to_end() == Status.SUCCESS
    (outcome,) = rig.results()
    assert [e.completed for e in outcome.executed] == [True, True]


def test_every_garment_is_folded_and_counted_separately(tree_rig: RigFactory) -> None:
    script = [
        *ALL_ACCEPTED,
        d(A.REJECT_REPRESENTATION),
        d(A.DEFINE_ACTION, pick_node=1, place_node=3),
        d(A.ADD_ACTION_TO_PLAN),
        d(A.SAVE_PLAN),
    ]
    rig = tree_rig(operator=ReplayOperator(script), garments=2)
    assert rig.run_to_end() == Status.SUCCESS
    first, second = rig.results()
    assert (first.job.index, second.job.index) == (0, 1)
    assert first.representation_accepted and not second.representation_accepted
    assert len(second.executed) == 1


def test_tree_monitor_publishes_tree_status_and_keeps_snapshots(tree_rig: RigFactory) -> None:
    rig = tree_rig(operator=ReplayOperator(ALL_ACCEPTED))
    monitor = TreeMonitor(rig.tree, channel=rig.channel, history=10_000)
    printed: list[str] = []
    monitor.add_change_listener(printed.append)
    assert rig.run_to_end() == Status.SUCCESS
    statuses = [u for u in rig.published if isinstance(u, TreeStatusUpdate)]
    assert statuses and statuses[-1].status == "SUCCESS"
    assert "Algorithm 1" in statuses[0].ascii
    assert printed and len(printed) <= len(statuses)
    snap = monitor.latest()
    assert snap is not None and snap.root_status == "SUCCESS"
    assert snap.statuses["Foldtree/Operator inbox"] == "SUCCESS"
    assert len(monitor.snapshots) == rig.tree.count


def test_tree_builds_without_infrastructure_but_setup_names_what_is_missing() -> None:
    root = create_root()
    assert "For every garment" in py_trees.display.ascii_tree(root)
    tree = py_trees.trees.BehaviourTree(root)
    with pytest.raises(FoldtreeError, match="needs"):
        tree.setup(timeout=5.0)
    tree.shutdown()


@pytest.mark.sim
def test_stop_during_a_simulated_fold_brakes_baxter_and_halts_the_run(tree_rig: RigFactory) -> None:
    from baxter.sim_backend import PyBulletBackend, SimOptions

    # Played at the real robot's pace, as a headset operator would see it: otherwise a loaded
    # machine could finish the whole fold between two ticks, before the STOP is read.
    sim = PyBulletBackend(SimOptions(max_realtime_factor=1.0))
    try:
        rig = tree_rig(operator=ReplayOperator(ALL_ACCEPTED), backend=sim, stage=sim)
        rig.tick_until(
            lambda: any(
                isinstance(u, ProgressUpdate) and u.phase in ("descend", "grasp", "lift")
                for u in rig.published
            ),
            timeout_s=60.0,
        )
        future = py_trees.blackboard.Blackboard.get(K.MOTION_FUTURE)
        rig.channel.submit(Decision(kind=A.STOP, seq=10_000))
        assert rig.run_to_end(timeout_s=60.0) == Status.SUCCESS
        fold = future.result()
        assert not fold.completed
        assert sim.last_plan is not None and fold.duration_s < sim.last_plan.duration_s
        assert rig.tree.tip().feedback_message == "stopped by the operator: robot at rest"
    finally:
        sim.close()  # the rigs fixture shuts the tree down afterwards


def test_noisy_operator_with_delays_and_disconnects_still_completes_every_garment(
    tree_rig: RigFactory,
) -> None:
    from plans.operators.factory import make_operator
    from plans.plan import load_plan
    from tests.trees.tree_rig import PLANS

    op = make_operator(
        "noisy:mistake=0,delay=0.2-0.6,disconnect=0.5,disconnect_s=0.5-1.5",
        plan=load_plan(PLANS / "short_sleeve_top_2step.json"),
        rng_seed=7,
    )
    delivered: list[Decision] = []
    rig = tree_rig(operator=op, garments=2, delivered=delivered)
    rig.follow_operator_link = True
    assert rig.run_to_end(advance_s=0.05, timeout_s=60.0) == Status.SUCCESS
    assert op.disconnects > 0  # the link really dropped
    seqs = [x.seq for x in delivered]
    assert seqs == sorted(set(seqs))  # each decision exactly once, in order
    first, second = rig.results()
    for outcome in (first, second):  # accepted or redefined, every plan step was executed
        assert len(outcome.executed) == 2
