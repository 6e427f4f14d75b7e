"""Collision checks of planned motions against Baxter's body, the other arm and the table.

Real PyBullet distance queries on our URDF's collision shapes; motions are straight lines in
joint space between IK solutions, so the tests do not depend on the planner's timing.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest

from baxter.arm_fallback import plan_fold_either_arm
from baxter.backend import FoldRequest
from baxter.collision import (
    CollisionChecker,
    CollisionError,
    CollisionOptions,
    check_motion,
    link_label,
)
from baxter.errors import IKError
from baxter.kinematics import ik_top_down
from baxter.model import default_model
from baxter.sim_scene import park_q
from baxter.trajectory import PlanOptions, plan_fold

MODEL = default_model()
TABLE_Z = -0.2
Q0 = np.concatenate([park_q("left"), park_q("right")])
#: Left arm, fingers pointing down 3 cm in front of the torso's face, 10 cm right of the
#: centre: its forearm is 4 cm inside the torso (the IK knows only joint limits).
INTO_TORSO = np.array([0.05, -0.1, 0.0])


@pytest.fixture(scope="module")
def checker() -> Iterator[CollisionChecker]:
    with CollisionChecker() as chk:
        yield chk


def _line(q_a: np.ndarray, q_b: np.ndarray, n: int = 200) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return (1 - s) * q_a + s * q_b


def test_a_motion_into_the_torso_is_caught_where_it_starts_to_touch(
    checker: CollisionChecker,
) -> None:
    q_in = ik_top_down(MODEL.left, INTO_TORSO, park_q("left"))
    motion = _line(park_q("left"), q_in)
    hit = checker.first_contact("left", motion, q_other=park_q("right"), table_height_m=None)
    assert hit is not None and hit.obstacle in ("torso", "head")
    assert 0 < hit.sample < len(motion) - 1
    assert hit.distance_m < CollisionOptions().body_clearance_m
    # The sample before it keeps the clearance (the advancement skipped nothing).
    before = checker.first_contact(
        "left", motion[: hit.sample], q_other=park_q("right"), table_height_m=None
    )
    assert before is None


def test_advancement_agrees_with_querying_every_sample(checker: CollisionChecker) -> None:
    rng = np.random.default_rng(3)
    arm = MODEL.left
    found = 0
    for _ in range(6):
        q_a = rng.uniform(arm.q_min, arm.q_max)
        q_b = rng.uniform(arm.q_min, arm.q_max)
        motion = _line(q_a, q_b, 120)
        right = park_q("right")
        fast = checker.first_contact("left", motion, q_other=right, table_height_m=TABLE_Z)
        slow = checker.first_contact(
            "left", motion, q_other=right, table_height_m=TABLE_Z, exhaustive=True
        )
        assert (fast is None) == (slow is None)
        if fast is not None and slow is not None:
            found += 1
            assert fast.sample == slow.sample
    assert found >= 1  # the random motions include colliding ones


def test_the_table_counts_only_when_given_and_fingers_may_touch_it(
    checker: CollisionChecker,
) -> None:
    # Down to the table plane: the finger tips reach it, the hand stays above.
    q_on = ik_top_down(MODEL.left, np.array([0.6, 0.2, TABLE_Z]), park_q("left"))
    motion = _line(park_q("left"), q_on)
    right = park_q("right")
    assert checker.first_contact("left", motion, q_other=right, table_height_m=TABLE_Z) is None
    # With the table 12 cm higher the same motion pushes the wrist through it.
    hit = checker.first_contact("left", motion, q_other=right, table_height_m=TABLE_Z + 0.12)
    assert hit is not None and hit.obstacle == "table"
    assert "finger" not in hit.link
    assert checker.first_contact("left", motion, q_other=right, table_height_m=None) is None


def test_the_standing_arm_is_an_obstacle(checker: CollisionChecker) -> None:
    # The right arm parked where the left arm's path to the right side of the table passes.
    target = np.array([0.45, -0.25, TABLE_Z + 0.1])
    q_left = ik_top_down(MODEL.left, target, park_q("left"))
    q_right = ik_top_down(MODEL.right, target + np.array([0.0, 0.0, 0.05]), park_q("right"))
    motion = _line(park_q("left"), q_left)
    hit = checker.first_contact("left", motion, q_other=q_right, table_height_m=None)
    assert hit is not None and hit.obstacle.startswith(("right_", "r_gripper"))
    # Unknown other arm (a (7,) joint state): not checked.
    assert checker.first_contact("left", motion, q_other=None, table_height_m=None) is None


def test_a_start_inside_the_clearance_may_leave_but_not_come_back(
    checker: CollisionChecker,
) -> None:
    q_in = ik_top_down(MODEL.left, INTO_TORSO, park_q("left"))
    leaving = _line(q_in, park_q("left"))
    assert checker.first_contact("left", leaving, q_other=None, table_height_m=None) is None
    back = np.vstack([leaving, leaving[::-1]])
    hit = checker.first_contact("left", back, q_other=None, table_height_m=None)
    assert hit is not None and hit.sample > len(leaving)
    assert hit.obstacle in ("torso", "head")


def test_the_error_says_which_link_hits_what_and_when() -> None:
    q_in = ik_top_down(MODEL.left, INTO_TORSO, park_q("left"))
    motion = _line(park_q("left"), q_in)
    times = np.linspace(0.0, 2.0, len(motion))
    with pytest.raises(CollisionError, match=r"the left arm's .* the (torso|head) at t = ") as e:
        check_motion("left", motion, q_other=None, table_height_m=None, times_s=times)
    assert isinstance(e.value, IKError)  # the planner's fallback treats it as unreachable
    assert "other arm" in str(e.value)


def test_link_labels_read_as_words() -> None:
    assert link_label("left_upper_elbow_visual", "left") == "upper elbow cover"
    assert link_label("l_gripper_r_finger_tip", "left") == "gripper r finger tip"
    assert link_label("right_wrist") == "the wrist of the right arm"
    assert link_label("torso") == "the torso"


# Near the robot's centre line the left arm's wrist passes within a centimetre of the torso on
# its way to the pre-grasp point (the right arm cannot reach this fold at all).
CLOSE_TO_BODY = FoldRequest((0.1, -0.1, TABLE_Z), (0.25, -0.1, TABLE_Z), 0.1, arm="left")
# Here the left arm's raised elbow brushes the head; the right arm makes it with room to spare.
ELBOW_AT_HEAD = FoldRequest((0.3, -0.1, TABLE_Z), (0.45, -0.1, TABLE_Z), 0.1, arm="left")


def test_plan_fold_refuses_a_motion_that_grazes_the_torso() -> None:
    with pytest.raises(CollisionError, match="torso"):
        plan_fold(CLOSE_TO_BODY, Q0, model=MODEL)
    # Without the check the same request plans (what the planner did before).
    unchecked = PlanOptions(collision=None)
    assert plan_fold(CLOSE_TO_BODY, Q0, model=MODEL, options=unchecked).arm == "left"


def test_the_fallback_gives_a_colliding_fold_to_the_other_arm() -> None:
    with pytest.raises(CollisionError, match="head"):
        plan_fold(ELBOW_AT_HEAD, Q0, model=MODEL)
    plan = plan_fold_either_arm(replace(ELBOW_AT_HEAD, arm=None), Q0, model=MODEL)
    assert plan.arm == "right"
    with CollisionChecker() as chk:
        hit = chk.first_contact(
            "right",
            plan.trajectory.positions,
            q_other=park_q("left"),
            table_height_m=TABLE_Z,
            exhaustive=True,
        )
    assert hit is None
