"""The PyBullet scene: the rendered camera agrees with the camera model, the table top is the
camera's table plane, and the park pose keeps the arms out of the image."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from baxter.sim_scene import SceneConfig, SimScene, park_q
from skeleton.errors import InputError

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def scene() -> Iterator[SimScene]:
    s = SimScene()
    yield s
    s.close()


def _red_blob_centre(img: np.ndarray) -> tuple[float, float]:
    r, g, b = (img[..., k].astype(int) for k in range(3))
    mask = (r > 180) & (g < 60) & (b < 60)
    ys, xs = np.nonzero(mask)
    assert xs.size > 0, "marker not visible in the image"
    return float(xs.mean()), float(ys.mean())


@pytest.mark.parametrize(
    "p_world",
    [(0.68, 0.0, -0.2), (0.95, 0.35, -0.2), (0.45, -0.45, -0.2), (0.6, 0.2, 0.15)],
)
def test_marker_renders_where_the_camera_model_projects_it(
    scene: SimScene, p_world: tuple[float, float, float]
) -> None:
    marker = scene.add_marker(p_world, radius_m=0.008, rgba=(1, 0, 0, 1))
    try:
        img = scene.render()
    finally:
        scene.remove_body(marker)
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    x, y = _red_blob_centre(img)
    ex, ey = scene.camera.world_to_pixel(p_world)
    # Within a pixel (an off-axis sphere projects to an ellipse whose centroid shifts outwards).
    assert abs(x - ex) < 0.8 and abs(y - ey) < 0.8


def test_pixels_back_project_onto_the_rendered_table_plane(scene: SimScene) -> None:
    import pybullet as p

    aabb = p.getAABB(scene.table_id, physicsClientId=scene.client_id)
    assert aabb[1][2] == pytest.approx(scene.camera.table_height_m, abs=1e-6)
    # The image centre looks at the camera target on the table.
    centre = scene.camera.pixel_to_table((scene.camera.cx, scene.camera.cy))
    assert centre[:2] == pytest.approx(scene.config.camera_target_m, abs=1e-9)


def test_empty_table_fills_the_whole_image(scene: SimScene) -> None:
    img = scene.render().astype(float)
    table = np.array(scene.config.table_rgba[:3]) * 255
    # Flat lighting scales the colour evenly; no robot part or floor in view.
    ratio = img / table
    assert np.ptp(ratio.reshape(-1, 3), axis=0).max() < 0.05


def test_park_pose_keeps_both_arms_out_of_the_camera_view(scene: SimScene) -> None:
    import pybullet as p

    cam = scene.camera
    for arm in ("left", "right"):
        scene.set_arm_state(arm, park_q(arm))
    n = p.getNumJoints(scene.robot_id, physicsClientId=scene.client_id)
    for link in range(n):
        name = p.getJointInfo(scene.robot_id, link, physicsClientId=scene.client_id)[12].decode()
        if not name.startswith(("left_", "right_", "l_", "r_")) or "arm_mount" in name:
            continue
        pos = p.getLinkState(
            scene.robot_id, link, computeForwardKinematics=1, physicsClientId=scene.client_id
        )[4]
        x, y = cam.world_to_pixel(pos)
        assert not (0 <= x < cam.width and 0 <= y < cam.height), f"{name} visible at {x, y}"


def test_park_poses_mirror_each_other() -> None:
    left, right = park_q("left"), park_q("right")
    assert left[[1, 3, 5]] == pytest.approx(right[[1, 3, 5]])
    assert left[[0, 2, 4, 6]] == pytest.approx(-right[[0, 2, 4, 6]])


def test_two_scenes_run_in_separate_clients() -> None:
    with SimScene() as a, SimScene() as b:
        assert a.client_id != b.client_id
        a.close()
        b.step(2)  # b is unaffected by closing a
        assert b.sim_time_s == pytest.approx(2 * b.dt_s)


def test_unknown_link_lists_the_valid_ones(scene: SimScene) -> None:
    with pytest.raises(InputError, match="left_gripper"):
        scene.link_index("left_claw")


def test_bad_scene_config_is_rejected() -> None:
    with pytest.raises(InputError, match="physics_dt_s"):
        SceneConfig(physics_dt_s=0.5)
