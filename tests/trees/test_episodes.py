"""Recorded episodes read back with the ``mcap_ros2`` decoder: a dry run and a PyBullet run,
every topic with its type, one clock, message counts against the fold durations, the URDF,
joint states equal to the executed trajectories, and ``--no-record``."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from baxter.link_frames import default_link_frames
from tests.trees.episode_checks import (
    by_topic,
    check_types,
    json_docs,
    max_deviation_from_trajectories,
    stamp_s,
    trajectories,
)
from trees.cli import main

PLANS = Path(__file__).resolve().parents[2] / "plans"
PLAN2 = str(PLANS / "short_sleeve_top_2step.json")
SKIRT = str(PLANS / "skirt_1step.json")

EVERY_EPISODE = {
    "/camera/image/compressed",
    "/camera/camera_info",
    "/skeleton/markers",
    "/skeleton/json",
    "/proposal/markers",
    "/proposal/json",
    "/operator/prompt",
    "/operator/decision",
    "/foldtree/step_outcome",
    "/foldtree/progress",
    "/foldtree/episode",
    "/joint_states",
    "/joint_trajectory",
    "/joint_trajectory/info",
    "/gripper/events",
    "/tf",
    "/tf_static",
    "/robot_description",
    "/ground_truth/markers",
    "/ground_truth/json",
    "/tree/status",
}


@pytest.fixture(scope="module")
def dry_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("episodes") / "dry"
    argv = ["run", "--class", "short_sleeve_top", "--plan", PLAN2, "--out", str(out)]
    assert main([*argv, "--backend", "dry-run", "--garments", "2"]) == 0
    return out


def test_a_dry_run_records_one_complete_episode_per_garment(dry_run: Path) -> None:
    files = sorted((dry_run / "episodes").iterdir())
    assert [f.name for f in files] == ["episode_0000.mcap", "episode_0001.mcap"]
    for path in files:
        messages = by_topic(path)
        assert set(messages) >= EVERY_EPISODE, EVERY_EPISODE - set(messages)
        check_types(messages)
        begin, end = json_docs(messages, "/foldtree/episode")
        assert begin["event"] == "begin" and end["event"] == "end" and not end["stopped"]
        assert end["outcome"]["job"]["index"] == begin["job"]["index"]
        assert len(end["outcome"]["executed"]) == 2
        for action in end["outcome"]["executed"]:
            assert len(action["pick"]["world"]) == 3 and len(action["place"]["world"]) == 3


def test_every_stamp_is_on_the_one_clock_and_log_times_never_decrease(dry_run: Path) -> None:
    for path in sorted((dry_run / "episodes").iterdir()):
        messages = by_topic(path)
        log_times = [d.log_time_ns for items in messages.values() for d in items]
        ordered = [d.log_time_ns for d in _in_file_order(path)]
        assert ordered == sorted(ordered)
        lo, hi = min(log_times) / 1e9, max(log_times) / 1e9
        # the dry run's clock is its simulated time: a few tens of seconds, not the wall clock
        assert hi < 1e4
        for topic in ("/joint_states", "/camera/image/compressed", "/skeleton/markers"):
            for d in messages[topic]:
                stamped = stamp_s(
                    d.message if topic != "/skeleton/markers" else d.message.markers[0]
                )
                assert lo - 1e-6 <= stamped <= hi + 1e-6
                assert abs(stamped - d.log_time_ns / 1e9) < 0.05


def _in_file_order(path: Path) -> list:
    from trees.episodes.reader import decoded_messages

    return list(decoded_messages(path))


def test_message_counts_follow_the_fold_durations(dry_run: Path) -> None:
    for path in sorted((dry_run / "episodes").iterdir()):
        messages = by_topic(path)
        infos = json_docs(messages, "/joint_trajectory/info")
        fold_s = sum(i["duration_s"] for i in infos)
        samples = sum(len(d.message.points) for d in messages["/joint_trajectory"])
        # a joint state per trajectory sample (the dry run's control rate, 100 Hz), plus the
        # robot at rest at each capture and at the episode's start
        assert samples <= len(messages["/joint_states"]) <= samples + 4
        stream = messages["/camera/image/compressed"]
        captures = 2  # before and after
        assert abs((len(stream) - captures) - 10.0 * fold_s) <= len(infos) + 1
        # /tf at 30 Hz of the clock
        assert abs(len(messages["/tf"]) - 30.0 * fold_s) <= 2 * len(infos) + 3
        folds = [i for i in infos if i["kind"] == "fold"]  # the others park the arm
        assert folds and len(messages["/gripper/events"]) == 2 * len(folds)  # close, open


def test_the_robot_description_is_our_urdf_and_names_every_joint_state(dry_run: Path) -> None:
    messages = by_topic(sorted((dry_run / "episodes").iterdir())[0])
    (description,) = messages["/robot_description"]
    urdf = ET.fromstring(description.message.data)
    assert urdf.tag == "robot"
    joints = {j.get("name") for j in urdf.iter("joint")}
    names = set(messages["/joint_states"][0].message.name)
    assert names <= joints and len(names) == 19
    static = {t.child_frame_id for t in messages["/tf_static"][0].message.transforms}
    assert {"table", "overhead_camera"} <= static
    moving = {t.child_frame_id for t in messages["/tf"][-1].message.transforms}
    assert moving == {j.child for j in default_link_frames().moving}


def test_joint_states_equal_the_recorded_trajectory_at_their_time(dry_run: Path) -> None:
    for path in sorted((dry_run / "episodes").iterdir()):
        checked, worst = max_deviation_from_trajectories(by_topic(path))
        assert checked > 500
        # a micro-radian: far below what a joint encoder resolves, far above the rounding of
        # stamps that are the clock's start plus a sample's time (measured 1.5e-9 rad)
        assert worst < 1e-6


def test_step_outcomes_and_decisions_carry_their_prompt(dry_run: Path) -> None:
    messages = by_topic(sorted((dry_run / "episodes").iterdir())[0])
    outcomes = json_docs(messages, "/foldtree/step_outcome")
    assert [o["outcome"] for o in outcomes] == ["accepted_unchanged", "accepted_unchanged"]
    assert [o["step"] for o in outcomes] == [0, 1]
    decisions = json_docs(messages, "/operator/decision")
    assert decisions[0]["decision"]["kind"] == "accept_representation"
    assert decisions[0]["prompt"]["waiting_for"] == "representation"
    statuses = json_docs(messages, "/tree/status")
    assert statuses[0]["statuses"]["Foldtree"] == "RUNNING"


def test_no_record_writes_no_episodes(tmp_path: Path) -> None:
    out = tmp_path / "off"
    argv = ["run", "--class", "short_sleeve_top", "--plan", PLAN2, "--out", str(out)]
    assert main([*argv, "--backend", "dry-run", "--no-record"]) == 0
    assert (out / "report.md").exists() and not (out / "episodes").exists()


@pytest.mark.sim
@pytest.mark.slow
def test_a_pybullet_run_records_sim_time_ground_truth_and_the_executed_motion(
    tmp_path: Path,
) -> None:
    out = tmp_path / "sim"
    argv = ["run", "--class", "skirt", "--plan", SKIRT, "--out", str(out)]
    assert main(argv) == 0
    (path,) = sorted((out / "episodes").iterdir())
    messages = by_topic(path)
    assert EVERY_EPISODE | {"/ground_truth/cloth", "/grasp/results"} <= set(messages)
    check_types(messages)
    kinds = [i["kind"] for i in json_docs(messages, "/joint_trajectory/info")]
    assert kinds == ["fold", "move"]  # the fold, then the arm parks
    infos = json_docs(messages, "/joint_trajectory/info")
    moving_s = sum(i["duration_s"] for i in infos)
    # joint states at the control rate while the arm moves (the physics steps at 240 Hz),
    # each motion's last one whether due or not; 3 more at the captures
    from baxter.backend import JOINT_STATE_RATE_HZ

    n_moving = len(messages["/joint_states"]) - 3
    assert abs(n_moving - moving_s * JOINT_STATE_RATE_HZ) <= len(infos) + 3
    checked, worst = max_deviation_from_trajectories(messages)
    # stamps are whole nanoseconds and a 1/240 s step is not: ~1e-9 rad of rounding
    assert checked >= n_moving - 2 and worst < 1e-8
    # the recording ends each motion where the arm ended it, not up to 10 ms before
    from baxter.sim_scene import SceneConfig

    stamps = np.array([stamp_s(d.message) for d in messages["/joint_states"]])
    for start, traj in trajectories(messages):
        end = start + traj.duration_s
        assert np.min(np.abs(stamps - end)) <= SceneConfig().physics_dt_s + 1e-6
    (grasp,) = json_docs(messages, "/grasp/results")
    assert grasp["grasped_vertices"] > 0
    clouds = messages["/ground_truth/cloth"]
    assert len(clouds) == 2 and clouds[0].message.width > 100  # before and after
    truth = [d for d in json_docs(messages, "/ground_truth/json") if d["source"] == "capture"]
    assert len(truth[0]["parts_world"]) >= 2  # the skirt's semantic points, in the world frame
    images = messages["/camera/image/compressed"]
    assert len(images) >= 10.0 * moving_s - 2
    meta = json.loads(messages["/foldtree/episode"][-1].message.data)
    assert meta["outcome"]["executed"][0]["completed"]
