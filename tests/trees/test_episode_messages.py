"""The templated encoders (joint states, /tf) against the independent ``mcap_ros2`` decoder.

A template keeps the bytes of the first message and overwrites the stamp and the values: these
tests encode several different messages from one template and decode each, so a field that
stayed from an earlier message, or an offset one field off, shows as a wrong value.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from mcap_ros2._dynamic import generate_dynamic

from trees.episodes import messages as msg
from trees.episodes.topics import ros_type, schema_text

NAMES = ("left_s0", "left_s1", "r_gripper_l_finger_joint", "x")


def _decode(type_name: str, payload: bytes) -> Any:
    decoders = generate_dynamic(ros_type(type_name), schema_text(type_name))
    return decoders[ros_type(type_name)](payload)


@pytest.mark.parametrize("frame_id", ["", "base"])
def test_a_joint_state_template_encodes_each_sample_s_own_stamp_and_values(frame_id: str) -> None:
    template = msg.JointStateTemplate(NAMES, frame_id)
    rng = np.random.default_rng(3)
    for stamp_ns in (0, 1_500_000_001, 7_000_000_000_123):
        positions, velocities = rng.normal(size=4), rng.normal(size=4)
        m = _decode("sensor_msgs/JointState", template.encode(stamp_ns, positions, velocities))
        assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == stamp_ns
        assert m.header.frame_id == frame_id
        assert tuple(m.name) == NAMES
        np.testing.assert_array_equal(m.position, positions)
        np.testing.assert_array_equal(m.velocity, velocities)
        assert list(m.effort) == []


def test_a_joint_state_of_the_wrong_length_is_refused() -> None:
    template = msg.JointStateTemplate(NAMES)
    with pytest.raises(ValueError, match="4 joints got 3 positions"):
        template.encode(0, np.zeros(3), np.zeros(4))


def test_a_tf_template_encodes_every_frame_s_stamp_and_pose() -> None:
    frames = [("base", "torso"), ("torso", "left_upper_shoulder_long_name"), ("a", "b")]
    template = msg.TfTemplate(frames)
    rng = np.random.default_rng(5)
    for stamp_ns in (12, 3_000_000_007):
        poses = [tuple(rng.normal(size=7)) for _ in frames]
        m = _decode("tf2_msgs/TFMessage", template.encode(stamp_ns, poses))
        got = m.transforms
        assert [(t.header.frame_id, t.child_frame_id) for t in got] == frames
        for t, pose in zip(got, poses, strict=True):
            assert t.header.stamp.sec * 1_000_000_000 + t.header.stamp.nanosec == stamp_ns
            tr, q = t.transform.translation, t.transform.rotation
            assert (tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w) == pose


def test_tf_message_and_joint_state_functions_match_their_templates() -> None:
    t = msg.Transform("base", "torso", (0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 1.0))
    assert msg.tf_message(5, [t]) == msg.TfTemplate([("base", "torso")]).encode(
        5, [(0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0)]
    )
    p, v = np.arange(4.0), -np.arange(4.0)
    assert msg.joint_state(9, NAMES, p, v) == msg.JointStateTemplate(NAMES).encode(9, p, v)
