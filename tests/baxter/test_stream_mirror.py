"""The stream renderer process: its frames show the simulation's state, in order, and a run
goes on rendering in-process when the renderer dies."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from baxter.backend import CameraFrame, TelemetryEvent
from baxter.sim_backend import PyBulletBackend
from baxter.stream_mirror import FRAMES_PER_MESSAGE, MAX_IN_FLIGHT, StreamMirror

SIZE = (160, 120)


@pytest.fixture(scope="module")
def backend() -> Iterator[PyBulletBackend]:
    b = PyBulletBackend()
    b.reset_garment("short_sleeve_top", np.random.default_rng(4))
    yield b
    b.close()


class Mirror(StreamMirror):
    """A renderer whose frames are kept, in the order they are handed over."""

    def __init__(self, backend: PyBulletBackend) -> None:
        self.frames: list[tuple[float, np.ndarray]] = []
        super().__init__(
            backend.scene.config,
            on_frame=lambda stamp, image: self.frames.append((stamp, image)),
            urdf_path=backend.scene.urdf_path,
        )

    def taken(self) -> list[tuple[float, np.ndarray]]:
        self.drain()
        done, self.frames = self.frames, []
        return done


@pytest.fixture
def mirror(backend: PyBulletBackend) -> Iterator[Mirror]:
    m = Mirror(backend)
    yield m
    m.close()


def _mirrored(mirror: Mirror, backend: PyBulletBackend, stamp_s: float) -> np.ndarray:
    scene, cloth = backend.scene, backend.cloth
    assert cloth is not None
    mirror.show(cloth, scene.table_rgba)
    mirror.request(stamp_s, scene.robot_joint_positions(), cloth.node_positions(), SIZE)
    [(stamp, image)] = mirror.taken()
    assert stamp == stamp_s
    return image


def _diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(int) - b.astype(int)).mean())


def test_a_mirrored_frame_shows_the_same_robot_pose_and_cloth_as_the_simulation(
    backend: PyBulletBackend, mirror: Mirror
) -> None:
    scene, cloth = backend.scene, backend.cloth
    assert cloth is not None
    first = _mirrored(mirror, backend, 0.5)
    assert _diff(first, scene.render(size_px=SIZE)) < 1.0

    rest = cloth.node_positions()
    moved = rest.copy()
    moved[: len(moved) // 2, 0] += 0.12  # half the garment slid 12 cm: a visible change
    cloth.set_node_positions(moved)
    q = scene.arm_q("left")
    scene.set_arm_state("left", q + np.array([0.6, 0.3, 0.0, 0.4, 0.0, 0.3, 0.0]))
    scene.step(1)  # the simulation's renderer, too, shows moved nodes after a step
    try:
        second = _mirrored(mirror, backend, 0.6)
        assert _diff(second, first) > 2.0  # the copy followed the change ...
        assert _diff(second, scene.render(size_px=SIZE)) < 1.0  # ... to the same image
    finally:
        cloth.set_node_positions(rest)
        scene.set_arm_state("left", q)
        scene.step(1)


def test_frames_come_back_in_the_order_asked_with_their_stamps(
    backend: PyBulletBackend, mirror: Mirror
) -> None:
    scene, cloth = backend.scene, backend.cloth
    assert cloth is not None
    mirror.show(cloth, scene.table_rgba)
    stamps = [0.1 * k for k in range(2 * MAX_IN_FLIGHT + 1)]
    for s in stamps:  # more than MAX_IN_FLIGHT: the later requests wait for earlier frames
        mirror.request(s, scene.robot_joint_positions(), cloth.node_positions(), SIZE)
    got = mirror.taken()
    assert [stamp for stamp, _ in got] == stamps
    assert all(image.shape == (120, 160, 3) for _, image in got)


def test_the_renderer_ends_on_close_and_when_its_parent_s_end_closes(
    backend: PyBulletBackend,
) -> None:
    first = Mirror(backend)
    first.close()  # returns at once; the renderer exits on its own
    deadline = time.monotonic() + 30.0
    while first.alive:
        assert time.monotonic() < deadline, "the renderer did not end on close"
        time.sleep(0.05)
    # as when the parent dies (kill -9): its end of the socket closes with it
    script = (
        "import sys, time\n"
        "from baxter.sim_scene import SceneConfig\n"
        "from baxter.stream_mirror import StreamMirror\n"
        "m = StreamMirror(SceneConfig(), on_frame=lambda s, i: None)\n"
        "print(m.pid, flush=True)\n"
        "time.sleep(600)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None
        child = int(parent.stdout.readline())
        parent.kill()
        parent.wait(30.0)
        deadline = time.monotonic() + 30.0
        while _running(child):
            assert time.monotonic() < deadline, "the renderer outlived its parent"
            time.sleep(0.05)
    finally:
        parent.kill()


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"  # a zombie has exited (its parent, init, reaps it)


def test_a_run_goes_on_rendering_in_the_simulation_when_the_renderer_dies() -> None:
    b = PyBulletBackend()
    try:
        b.reset_garment("skirt", np.random.default_rng(1))
        frames: list[CameraFrame] = []

        def keep(event: TelemetryEvent) -> None:
            if isinstance(event, CameraFrame) and event.kind == "stream":
                frames.append(event)

        b.telemetry.subscribe(keep)
        b.telemetry.request_camera(10.0, scale=0.25)
        b.capture_image()  # starts the renderer before the first motion
        mirror = b.reporter.mirror
        assert mirror is not None and mirror.alive
        os.kill(mirror.pid, signal.SIGKILL)
        deadline = time.monotonic() + 30.0
        while mirror.alive:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        reporter, arm, v = b.reporter, "left", np.zeros(7)
        # a second of steps at 240 Hz: 10 frames due; the first message of them finds the
        # renderer gone (its frames are lost), the later ones are rendered here
        for _ in range(240):
            b.scene.sim_time_s += b.scene.dt_s
            reporter.stepped(arm, v)
        assert reporter.mirror is None
        assert len(frames) >= 10 - FRAMES_PER_MESSAGE - 1
        b.capture_image()
        assert all(f.image_rgb.shape == (120, 160, 3) for f in frames)
    finally:
        b.close()


def test_the_renderer_does_not_print_pybullet_s_banner_into_the_run_s_output(
    backend: PyBulletBackend, capfd: pytest.CaptureFixture[str]
) -> None:
    """PyBullet's C module prints its build banner on import (to standard error); from the
    renderer the run's terminal would show it again, mid-run. This process imported PyBullet
    long ago, so a banner now can only be the renderer's."""
    capfd.readouterr()
    mirror = Mirror(backend)
    try:
        _mirrored(mirror, backend, 0.5)  # the renderer has imported PyBullet and rendered
    finally:
        mirror.close()
    deadline = time.monotonic() + 30.0
    while mirror.alive:  # its exit flushes what it printed (a pipe or file is block-buffered)
        assert time.monotonic() < deadline, "the renderer did not end on close"
        time.sleep(0.05)
    out, err = capfd.readouterr()
    assert "pybullet build time" not in out + err
