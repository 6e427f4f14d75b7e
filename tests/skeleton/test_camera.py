"""CameraModel: pixels on the table <-> world points for the robot."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from skeleton.camera import CameraModel, look_at
from skeleton.errors import InputError


@given(x=st.floats(0, 639), y=st.floats(0, 479), table=st.floats(-0.3, 0.2))
def test_pixel_to_table_inverts_projection(x: float, y: float, table: float) -> None:
    cam = CameraModel.overhead(table_height_m=table)
    p = cam.pixel_to_table((x, y))
    assert p[2] == pytest.approx(table)
    assert np.allclose(cam.world_to_pixel(p), (x, y), atol=1e-6)


def test_overhead_camera_shows_far_side_up_and_robot_left_on_the_left() -> None:
    cam = CameraModel.overhead()
    cx, cy = cam.world_to_pixel((0.75, 0.0, 0.0))
    assert (cx, cy) == pytest.approx((cam.cx, cam.cy))
    far = cam.world_to_pixel((0.95, 0.0, 0.0))
    left = cam.world_to_pixel((0.75, 0.2, 0.0))
    assert far[1] < cy  # further from the robot = higher in the image
    assert left[0] < cx  # robot's left (+y) = image left


def test_look_at_rejects_up_parallel_to_view() -> None:
    with pytest.raises(InputError, match="parallel"):
        look_at((0, 0, 1), (0, 0, 0), (0, 0, 1))


def test_pose_must_be_homogeneous() -> None:
    with pytest.raises(InputError, match="4x4"):
        CameraModel(640, 480, 500, 500, 320, 240, np.zeros((3, 3)))


def test_point_behind_camera_is_an_error() -> None:
    cam = CameraModel.overhead()
    with pytest.raises(InputError, match="behind"):
        cam.world_to_pixel((0.75, 0.0, 3.0))
