"""The link frames published on /tf: the URDF's chain composed, equal to the arm model's FK."""

from __future__ import annotations

import numpy as np
import pytest

from baxter.link_frames import LinkTransform, default_link_frames
from baxter.model import default_model


def _matrix(tf: LinkTransform) -> np.ndarray:
    x, y, z, w = tf.q
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = tf.t
    return T


def _chain(transforms: list[LinkTransform], root: str, link: str) -> np.ndarray:
    """``T_root_link`` from parent -> child transforms, walking up from ``link``."""
    by_child = {tf.child: tf for tf in transforms}
    T = np.eye(4)
    while link != root:
        tf = by_child[link]
        T = _matrix(tf) @ T
        link = tf.parent
    return T


@pytest.mark.parametrize("arm", ["left", "right"])
def test_the_tf_chain_to_the_hand_equals_the_arm_models_forward_kinematics(arm: str) -> None:
    # two independent computations of the same URDF: the viewer's frames (quaternions, every
    # link) and the IK's serial chain (matrices); they agree to rounding (1e-9 m, 1e-9 rad)
    frames, model = default_link_frames(), default_model().arm(arm)  # type: ignore[arg-type]
    rng = np.random.default_rng(3)
    static = frames.static_transforms()
    for _ in range(20):
        q = rng.uniform(model.q_min, model.q_max)
        moving = frames.moving_transforms(dict(zip(model.joint_names, q.tolist(), strict=True)))
        T = _chain(static + moving, frames.root_link, f"{arm}_hand")
        np.testing.assert_allclose(T, model.fk(q, "hand"), atol=1e-9)


def test_a_finger_slides_along_its_axis_between_its_limits() -> None:
    frames = default_link_frames()
    finger = next(j for j in frames.moving if j.type == "prismatic")
    for value in (finger.lower, 0.5 * (finger.lower + finger.upper), finger.upper):
        moving = frames.moving_transforms({finger.name: value})
        (tf,) = [t for t in moving if t.child == finger.child]
        expected = finger.T_parent_origin.copy()
        expected[:3, 3] += finger.T_parent_origin[:3, :3] @ (finger.axis * value)
        np.testing.assert_allclose(_matrix(tf), expected, atol=1e-12)


def test_every_moving_transform_has_a_unit_quaternion() -> None:
    frames = default_link_frames()
    positions = {name: 0.7 for name in frames.moving_joint_names}
    for tf in frames.moving_transforms(positions):
        assert np.linalg.norm(tf.q) == pytest.approx(1.0, abs=1e-12), tf.child
