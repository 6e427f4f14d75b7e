"""The camera sources of a cell: a ROS 2 topic of Image or CompressedImage frames (at what
rate), a folder of photos, the PyBullet camera, and undistortion keeping the intrinsics."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from baxter.camera_source import (
    FolderSource,
    PyBulletSource,
    RosImageSource,
    Undistorted,
    open_camera_source,
)
from baxter.cell import CameraCell, Cell
from baxter.errors import BackendError
from skeleton.errors import InputError


def _pattern(h: int = 48, w: int = 64) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([x * 4 % 256, y * 5 % 256, (x + y) % 256], axis=2).astype(np.uint8)


@pytest.mark.ros
@pytest.mark.parametrize("message", ["Image", "CompressedImage"])
def test_ros_topic_frames_arrive_decoded_and_at_their_rate(message: str) -> None:
    from baxter.ros_fake_robot import FakeCamera

    topic = f"/camera_source_test/{message.lower()}"
    image = _pattern()
    with FakeCamera(topic, message=message, rate_hz=20.0) as camera:
        camera.show(image)
        source = RosImageSource(topic, message=message, timeout_s=5.0)
        try:
            assert source.wait_frames(12, timeout_s=10.0) >= 12
            got = source.capture()
            rate = source.rate_hz()
        finally:
            source.close()
    assert got.shape == image.shape and got.dtype == np.uint8
    if message == "Image":
        np.testing.assert_array_equal(got, image)
    else:  # JPEG at quality 95
        assert float(np.mean(np.abs(got.astype(int) - image))) < 6.0
    assert 10.0 < rate < 30.0


@pytest.mark.ros
def test_ros_topic_without_frames_names_the_topic() -> None:
    source = RosImageSource("/camera_source_test/nobody", timeout_s=0.3)
    try:
        with pytest.raises(
            BackendError, match=r"no sensor_msgs/Image on '/camera_source_test/nobody'"
        ):
            source.capture()
    finally:
        source.close()


def test_folder_gives_its_photos_in_name_order_then_again(tmp_path: Path) -> None:
    for i, name in enumerate(["b.png", "a.jpg", "c.PNG"]):
        img = np.full((20, 30, 3), 40 * (i + 1), np.uint8)
        cv2.imwrite(str(tmp_path / name), img)
    (tmp_path / "notes.txt").write_text("not a photo")
    source = FolderSource(tmp_path)
    levels = [int(source.capture()[0, 0, 0]) for _ in range(4)]
    assert levels[0] == pytest.approx(80, abs=3)  # a.jpg
    assert levels[1:3] == [40, 120]  # b.png, c.PNG
    assert levels[3] == levels[0]
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match="holds no photos"):
        FolderSource(empty)
    with pytest.raises(InputError, match="is not a folder"):
        FolderSource(tmp_path / "missing")


@pytest.mark.sim
def test_pybullet_source_renders_the_texture_where_the_cell_says(tmp_path: Path) -> None:
    texture = np.zeros((100, 100, 3), np.uint8)
    texture[:] = (250, 20, 20)
    cell = replace(Cell(), camera=replace(CameraCell(), source="pybullet", texture=Path("t.png")))
    cell = replace(cell, path=tmp_path / "cell.toml")
    cv2.imwrite(str(tmp_path / "t.png"), texture[:, :, ::-1])
    source = open_camera_source(cell)
    try:
        image = source.capture()
    finally:
        source.close()
    model = cell.camera_model()
    cx, cy = model.world_to_pixel((*cell.camera.texture_centre_xy_m, model.table_height_m))
    assert tuple(image[round(cy), round(cx)]) == (250, 20, 20)
    assert tuple(image[5, 5]) != (250, 20, 20)  # the table around it
    assert isinstance(source, PyBulletSource)


def test_undistorted_images_follow_the_pinhole_model() -> None:
    cam = replace(
        CameraCell(),
        width=64,
        height=48,
        fx=60.0,
        fy=60.0,
        cx=31.5,
        cy=23.5,
        distortion=(-0.3, 0.1, 0.0, 0.0, 0.0),
    )
    # a dot at a known undistorted pixel, drawn where the lens would put it
    target = np.array([[[52.0, 40.0]]])
    ray = cv2.undistortPoints(target, cam.K, np.zeros(5))
    distorted = cv2.projectPoints(
        np.array([[ray[0, 0, 0], ray[0, 0, 1], 1.0]]),
        np.zeros(3),
        np.zeros(3),
        cam.K,
        np.array(cam.distortion),
    )[0][0, 0]
    image = np.zeros((48, 64, 3), np.uint8)
    cv2.circle(image, (round(distorted[0]), round(distorted[1])), 1, (255, 255, 255), -1)

    class One:
        def capture(self) -> np.ndarray:
            return image

        def close(self) -> None:
            return None

    fixed = Undistorted(One(), cam).capture()
    ys, xs = np.nonzero(fixed[:, :, 0] > 60)
    assert abs(xs.mean() - 52.0) < 1.5 and abs(ys.mean() - 40.0) < 1.5
    wrong = replace(cam, width=80)
    with pytest.raises(BackendError, match="sends 64x48 images but the cell file says 80x48"):
        Undistorted(One(), wrong).capture()
