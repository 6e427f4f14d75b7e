"""The simulated headset drives real operator models through a real TCP bridge."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from plans.dialogue import (
    Decision,
    DecisionKind,
    OperatorUpdate,
    PromptUpdate,
    ProposalUpdate,
    SkeletonUpdate,
    WaitingFor,
)
from plans.operators.base import OperatorModel
from plans.operators.factory import make_operator
from plans.operators.replay import read_decisions
from skeleton.graph import GarmentFrame, SkeletonEdge, SkeletonGraph, SkeletonNode
from vr_bridge import headset_interface as hi
from vr_bridge.embedded import HeadsetChannel, open_headset_channel
from vr_bridge.headset_sim import HeadsetConnectionError, HeadsetSimulator

WAIT_S = 5.0
REPO = Path(__file__).resolve().parents[2]


def wait_until(pred: Callable[[], bool], timeout_s: float = WAIT_S) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached")
        time.sleep(0.002)


def collect(ch: HeadsetChannel, n: int) -> list[Decision]:
    out: list[Decision] = []

    def got() -> bool:
        d = ch.poll()
        if d is not None:
            out.append(d)
        return len(out) >= n

    wait_until(got)
    return out


def skeleton_update(garment_index: int) -> SkeletonUpdate:
    nodes = (SkeletonNode(0, (10.0, 10.0), "end"), SkeletonNode(1, (50.0, 10.0), "end"))
    graph = SkeletonGraph(
        image_size=(64, 48),
        nodes=nodes,
        edges=(SkeletonEdge.from_path(0, 1, [(10, 10), (50, 10)]),),
        mask_area_px=900,
        frame=GarmentFrame((30.0, 10.0), 0.0, 30.0),
    )
    return SkeletonUpdate(garment_index, graph)


def proposal_update(garment_index: int, step: int) -> ProposalUpdate:
    return ProposalUpdate(garment_index, step, 0, 1, (10.0, 10.0), (50.0, 10.0), 0.1, 0.9)


def show(ch: HeadsetChannel, prompt: PromptUpdate) -> None:
    """Publish what a tree publishes before a prompt, then the prompt."""
    ch.publish(skeleton_update(prompt.garment_index))
    if prompt.waiting_for is WaitingFor.PROPOSAL_DECISION:
        ch.publish(proposal_update(prompt.garment_index, prompt.step))
    ch.publish(prompt)


@pytest.fixture
def replay_file(tmp_path: Path) -> Path:
    decisions = [
        Decision(DecisionKind.MOVE_NODE, seq=0, node_id=2, xy=(10.0, 20.0)),
        Decision(DecisionKind.ACCEPT_REPRESENTATION, seq=1),
        Decision(DecisionKind.PROPOSE_ACTION, seq=2),
        Decision(DecisionKind.SEND_ACTION_TO_ROBOT, seq=3),
    ]
    path = tmp_path / "session.jsonl"
    path.write_text("".join(json.dumps(d.to_json_dict()) + "\n" for d in decisions))
    return path


@pytest.fixture
def running_sim(replay_file: Path) -> Iterator[tuple[HeadsetChannel, HeadsetSimulator]]:
    ch = open_headset_channel(port=0)
    sim = HeadsetSimulator(make_operator(f"replay:{replay_file}"), port=ch.port)
    stop = threading.Event()
    thread = threading.Thread(target=sim.run, kwargs={"stop": stop}, daemon=True)
    thread.start()
    yield ch, sim
    stop.set()
    thread.join(WAIT_S)
    ch.close()


def test_replay_operator_answers_prompts_over_tcp_in_recorded_order(
    running_sim: tuple[HeadsetChannel, HeadsetSimulator],
) -> None:
    ch, sim = running_sim
    wait_until(ch.is_connected)
    show(ch, PromptUpdate(0, 0, WaitingFor.REPRESENTATION))
    first = collect(ch, 2)
    assert [d.kind for d in first] == [DecisionKind.MOVE_NODE, DecisionKind.ACCEPT_REPRESENTATION]
    assert first[0].node_id == 2 and first[0].xy == (10.0, 20.0)
    show(ch, PromptUpdate(0, 0, WaitingFor.PROPOSE_REQUEST))
    rest = collect(ch, 1)
    show(ch, PromptUpdate(0, 0, WaitingFor.PROPOSAL_DECISION))
    rest += collect(ch, 1)
    assert [d.kind for d in rest] == [
        DecisionKind.PROPOSE_ACTION,
        DecisionKind.SEND_ACTION_TO_ROBOT,
    ]
    assert [d.seq for d in first + rest] == [0, 1, 2, 3]
    assert sim.errors == []


def test_headset_sim_reconnects_after_the_bridge_restarts(replay_file: Path) -> None:
    ch = open_headset_channel(port=0)
    port = ch.port
    sim = HeadsetSimulator(make_operator(f"replay:{replay_file}"), port=port, backoff_s=(0.02, 0.1))
    stop = threading.Event()
    thread = threading.Thread(target=sim.run, kwargs={"stop": stop}, daemon=True)
    thread.start()
    try:
        show(ch, PromptUpdate(0, 0, WaitingFor.REPRESENTATION))
        assert [d.seq for d in collect(ch, 2)] == [0, 1]
        ch.close()
        ch = open_headset_channel(port=port)  # the engine restarted on the same port
        show(ch, PromptUpdate(0, 0, WaitingFor.PROPOSE_REQUEST))
        (d,) = collect(ch, 1)
        assert d.kind is DecisionKind.PROPOSE_ACTION and d.seq == 2
        assert sim.connects >= 2
    finally:
        stop.set()
        thread.join(WAIT_S)
        ch.close()


def test_decision_made_while_disconnected_is_resent_once_after_reconnect(
    replay_file: Path,
) -> None:
    model = make_operator(f"replay:{replay_file}")
    with open_headset_channel(port=0) as ch:
        sim = HeadsetSimulator(model, port=ch.port)
        sim.connect()
        wait_until(lambda: (sim.pump(0.01), sim._base is not None)[1])
        sim.client.close()  # the link drops
        model.send(Decision(DecisionKind.STOP, seq=model.next_seq()))
        with pytest.raises(HeadsetConnectionError):
            sim.pump(0.01)
        sim.connect()
        deadline = time.monotonic() + WAIT_S
        got: list[Decision] = []
        while time.monotonic() < deadline and not got:
            sim.pump(0.01)
            d = ch.poll()
            if d is not None:
                got.append(d)
        assert [d.kind for d in got] == [DecisionKind.STOP]
        for _ in range(5):
            sim.pump(0.01)
        assert ch.poll() is None
        sim.client.close()


def test_regression_stale_next_seq_on_a_live_link_does_not_resend_a_decision(
    replay_file: Path,
) -> None:
    """A ``next_seq`` the bridge sent before a decision reached it acknowledges less than was
    sent; re-sending on it (rather than only after a reconnect) would send the decision twice."""
    from std_msgs.msg import UInt64

    model = make_operator(f"replay:{replay_file}")
    with open_headset_channel(port=0) as ch:
        sim = HeadsetSimulator(model, port=ch.port)
        sim.connect()
        wait_until(lambda: (sim.pump(0.01), sim._base is not None)[1])
        sent_before = ch.server.stats().frames_sent.get(hi.NEXT_SEQ_TOPIC, 0)
        ch.server.publish(hi.NEXT_SEQ_TOPIC, hi.serialize(UInt64(data=0)))  # in flight...
        wait_until(lambda: ch.server.stats().frames_sent.get(hi.NEXT_SEQ_TOPIC, 0) > sent_before)
        model.send(Decision(DecisionKind.STOP, seq=model.next_seq()))  # ...when this is sent
        wait_until(lambda: (sim.pump(0.01), ch.poll())[1] is not None)
        for _ in range(5):
            sim.pump(0.01)
        assert sim.decisions_sent == 1
        assert sim.decisions_resent == 0
        assert ch.duplicates_dropped == 0
        sim.client.close()


def test_headset_sim_answers_the_bridge_ping(
    running_sim: tuple[HeadsetChannel, HeadsetSimulator],
) -> None:
    ch, _ = running_sim
    wait_until(ch.is_connected)
    wait_until(
        lambda: any(hi.PING_SERVICE in r["unity_services"] for r in ch.server.registrations())
    )
    assert ch.ping_headset(timeout_s=2.0) == "foldtree headset-sim"


def test_secret_protected_bridge_accepts_the_sim_with_the_right_secret(
    replay_file: Path,
) -> None:
    with open_headset_channel(port=0, secret="pw") as ch:
        sim = HeadsetSimulator(make_operator(f"replay:{replay_file}"), port=ch.port, secret="pw")
        sim.connect()
        wait_until(lambda: (sim.pump(0.01), ch.is_connected())[1])
        show(ch, PromptUpdate(0, 0, WaitingFor.REPRESENTATION))
        got: list[Decision] = []
        deadline = time.monotonic() + WAIT_S
        while len(got) < 2 and time.monotonic() < deadline:
            sim.pump(0.01)
            d = ch.poll()
            if d is not None:
                got.append(d)
        assert [d.kind for d in got] == [DecisionKind.MOVE_NODE, DecisionKind.ACCEPT_REPRESENTATION]
        sim.client.close()


def test_cli_headset_sim_runs_until_the_bridge_goes_away(replay_file: Path) -> None:
    ch = open_headset_channel(port=0)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "trees.cli",
            "headset-sim",
            "--port",
            str(ch.port),
            "--operator",
            f"replay:{replay_file}",
            "--no-camera",
            "--give-up-after",
            "0.3",
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        show(ch, PromptUpdate(0, 0, WaitingFor.REPRESENTATION))
        assert [d.kind for d in collect(ch, 2)][-1] is DecisionKind.ACCEPT_REPRESENTATION
    finally:
        ch.close()
    _, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err
    assert "decisions sent" in err


def test_regression_cli_headset_sim_that_never_reaches_a_bridge_fails_naming_the_address(
    replay_file: Path,
) -> None:
    """A wrong --port must fail (exit 1) naming the address, not exit 0 having sent nothing."""
    import socket

    with socket.socket() as s:  # bound, never listening, kept for the test: refuses connects
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        proc = subprocess.run(
            [
                *(sys.executable, "-m", "trees.cli", "headset-sim", "--port", str(port)),
                *("--operator", f"replay:{replay_file}", "--give-up-after", "0.2"),
            ],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=30,
        )
    assert proc.returncode == 1, proc.stderr
    assert f"no bridge reachable at 127.0.0.1:{port}" in proc.stderr


def test_headset_topics_subscribed_by_the_sim_are_all_in_the_interface() -> None:
    from vr_bridge.headset_sim import _SUBSCRIBE_ORDER

    assert set(_SUBSCRIBE_ORDER) == {
        t.name for t in hi.headset_topics(hi.Direction.BRIDGE_TO_HEADSET)
    }
    assert _SUBSCRIBE_ORDER[-1] == hi.PROMPT_TOPIC


class OrderRecorder(OperatorModel):
    """A model that only records what it is shown, in order."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: list[OperatorUpdate] = []

    def on_update(self, update: OperatorUpdate) -> None:
        self.seen.append(update)


def test_prompt_is_held_until_the_state_it_refers_to_arrived() -> None:
    model = OrderRecorder()
    with open_headset_channel(port=0) as ch:
        sim = HeadsetSimulator(model, port=ch.port, subscribe_camera=False)
        sim.connect()
        wait_until(lambda: (sim.pump(0.01), ch.is_connected())[1])
        ch.publish(PromptUpdate(4, 1, WaitingFor.PROPOSAL_DECISION))  # overtakes its state
        ch.publish(skeleton_update(4))
        ch.publish(proposal_update(4, 1))
        wait_until(
            lambda: (sim.pump(0.01), any(isinstance(u, PromptUpdate) for u in model.seen))[1]
        )
        kinds = [type(u).__name__ for u in model.seen]
        assert kinds.index("PromptUpdate") > kinds.index("ProposalUpdate")
        assert kinds.index("PromptUpdate") > kinds.index("SkeletonUpdate")
        sim.client.close()


def test_prompt_whose_state_never_comes_is_released_after_the_hold_time() -> None:
    model = OrderRecorder()
    now = [0.0]
    with open_headset_channel(port=0) as ch:
        sim = HeadsetSimulator(
            model, port=ch.port, subscribe_camera=False, prompt_hold_s=1.0, clock=lambda: now[0]
        )
        sim.connect()
        ch.publish(PromptUpdate(9, 0, WaitingFor.REPRESENTATION))
        wait_until(lambda: (sim.pump(0.01), sim._held_prompt is not None)[1])
        assert not any(isinstance(u, PromptUpdate) for u in model.seen)
        now[0] = 1.5
        sim.pump(0.0)
        assert isinstance(model.seen[-1], PromptUpdate)
        sim.client.close()


class FlakyHeadset(OrderRecorder):
    """A model whose operator takes the headset off while ``away`` is set."""

    def __init__(self) -> None:
        super().__init__()
        self.away = threading.Event()

    @property
    def wants_connection(self) -> bool:
        return not self.away.is_set()


def test_model_disconnect_pauses_the_channel_and_reconnect_resends_the_state() -> None:
    model = FlakyHeadset()
    with open_headset_channel(port=0) as ch:
        sim = HeadsetSimulator(model, port=ch.port, subscribe_camera=False, backoff_s=(0.01, 0.05))
        stop = threading.Event()
        thread = threading.Thread(target=sim.run, kwargs={"stop": stop}, daemon=True)
        thread.start()
        try:
            wait_until(ch.is_connected)
            model.away.set()
            wait_until(lambda: not ch.is_connected())
            show(ch, PromptUpdate(1, 0, WaitingFor.REPRESENTATION, "while away"))
            assert ch.flush()
            assert not any(isinstance(u, PromptUpdate) for u in model.seen)
            model.away.clear()
            wait_until(ch.is_connected)
            wait_until(lambda: any(isinstance(u, PromptUpdate) for u in model.seen))
            prompt = next(u for u in model.seen if isinstance(u, PromptUpdate))
            assert prompt.message == "while away" and sim.connects == 2
        finally:
            stop.set()
            thread.join(WAIT_S)


@pytest.mark.slow
def test_foldtree_run_headset_with_the_oracle_sim_runs_the_experiment_over_tcp(
    tmp_path: Path,
) -> None:
    import re

    plan = REPO / "plans" / "short_sleeve_top_2step.json"
    if not plan.is_file():
        pytest.skip(f"example plan {plan} not found")
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "trees.cli",
            "-v",  # the bridge logs the port the OS gave it (--port 0)
            "run",
            "--class",
            "short_sleeve_top",
            "--plan",
            str(plan),
            "--headset",
            "--port",
            "0",
            "--backend",
            "dry-run",
            "--out",
            str(out),
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    head: list[str] = []
    port = 0
    for line in proc.stderr:
        head.append(line)
        m = re.search(r"headset bridge listening on [\d.]+:(\d+)", line)
        if m:
            port = int(m.group(1))
            break
    assert port, "".join(head)
    sim = HeadsetSimulator(make_operator("oracle", plan=plan), port=port, subscribe_camera=False)
    stop = threading.Event()
    thread = threading.Thread(
        target=sim.run, kwargs={"stop": stop, "give_up_after_s": 30.0}, daemon=True
    )
    thread.start()
    try:
        stdout, err = proc.communicate(timeout=60)
    finally:
        stop.set()
        thread.join(WAIT_S)
    assert proc.returncode == 0, err
    assert "all garments folded" in stdout + err
    recorded = [d.to_json_dict() for d in read_decisions(out / "decisions.jsonl")]
    seqs = [d["seq"] for d in recorded]
    assert seqs == sorted(set(seqs)) and len(seqs) >= 3  # each decision exactly once
    assert sim.errors == []


def test_read_topic_keeps_the_frames_of_other_topics_for_later_reads() -> None:
    # The bridge sends the latched state of every topic back to back when a headset
    # subscribes; waiting for one topic must not drop the frames that came with it.
    from vr_bridge.headset_sim import HeadsetClient

    ch = open_headset_channel(port=0)
    c = HeadsetClient("127.0.0.1", ch.port)
    try:
        ch.publish(skeleton_update(0))
        ch.publish(PromptUpdate(0, 0, WaitingFor.REPRESENTATION))
        c.connect()
        c.subscribe(hi.SKELETON_GRAPH_TOPIC, "std_msgs/String")
        c.subscribe(hi.PROMPT_TOPIC, "std_msgs/String")
        prompt = c.read_topic(hi.PROMPT_TOPIC, WAIT_S)  # the later of the two latched frames
        assert prompt.destination == hi.PROMPT_TOPIC
        skeleton = c.read_topic(hi.SKELETON_GRAPH_TOPIC, WAIT_S)  # still there, not lost
        assert skeleton.destination == hi.SKELETON_GRAPH_TOPIC
        with pytest.raises(HeadsetConnectionError, match="nothing arrived"):
            c.read_topic(hi.PROMPT_TOPIC, 0.2)  # nothing new was published
    finally:
        c.close()
        ch.close()
