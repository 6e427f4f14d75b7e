"""Renders a simulated run's stream frames in a second process, beside the physics.

Why: an episode records the overhead camera at 10 Hz of simulated time during every motion,
and TinyRenderer's cost grows with the pixels (about 9 ms for a 160 x 120 frame here). The
simulation runs several times faster than real time, so rendering those frames on the
simulation's own thread made a recorded run ~30 % slower than an unrecorded one. PyBullet
holds the interpreter lock while it renders, so a thread would not help; a process does: it
keeps a copy of the scene (the robot, the table, the garment's mesh, never stepped), and for
each frame it is sent the robot's joint positions and the cloth's node positions, sets them
(``resetJointState``, ``resetMeshData``) and renders on the machine's other core. The frames
are the same view of the same state, so the images match the in-process render.

Frames come back in the order they were asked for, stamped with the simulated time they
show. At most :data:`MAX_IN_FLIGHT` are outstanding: a slower renderer makes the simulation
wait rather than drop frames (an episode's camera rate is part of the dataset). The simulation
waits for all of them (:meth:`StreamMirror.drain`) before each capture, so that an episode's
frames are reported before the capture that ends it.
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import subprocess
import sys
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Any

import numpy as np

from baxter.child_process import ignore_terminal_signals, spawn_module
from baxter.sim_scene import SimulationError

if TYPE_CHECKING:
    from baxter.cloth import Cloth
    from baxter.sim_scene import SceneConfig, SimScene

_log = logging.getLogger(__name__)

#: Frames asked for and not yet back before the simulation waits for the oldest: enough to
#: ride out a burst of fast physics steps; few enough that the requests (~4 kB each) never
#: fill the socket while the renderer waits for the parent to take its frames.
MAX_IN_FLIGHT = 16
#: How long the simulation waits for the renderer's start or a frame before giving up [s].
REPLY_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class ClothLook:
    """What the renderer needs to draw a garment: its mesh and pose (loaded as the same soft
    body, so the node order matches) and its colour and texture."""

    mesh: Any  # baxter.cloth.ClothMesh
    T_world_garment: np.ndarray
    params: Any  # baxter.cloth.ClothParams
    rgba: tuple[float, float, float, float]
    texture_rgb: np.ndarray | None

    @classmethod
    def of(cls, cloth: Cloth) -> ClothLook:
        return cls(cloth.mesh, cloth.T_world_garment, cloth.params, cloth.rgba, cloth.texture_rgb)


FrameCallback = Callable[[float, np.ndarray], None]


class StreamMirror:
    """The renderer process of one simulated workcell (see the module docstring).

    ``on_frame(stamp_s, image)`` is called with each frame, in order, on the mirror's receiving
    thread. Two threads of ours talk to the process, so that the simulation's thread never
    makes a system call for a frame: a blocking call lets go of the interpreter lock, and
    taking it back behind a busy thread (the episode writer) cost up to 5 ms a frame.
    """

    def __init__(
        self, config: SceneConfig, *, on_frame: FrameCallback, urdf_path: str | None = None
    ) -> None:
        try:
            self._proc, self._conn = spawn_module("baxter.stream_mirror")
        except OSError as exc:
            raise SimulationError(f"could not start the stream renderer: {exc}") from exc
        self._on_frame = on_frame
        self._outbox: queue.SimpleQueue[tuple[Any, ...] | None] = queue.SimpleQueue()
        self._state = threading.Condition()
        self._in_flight: deque[float] = deque()  # stamps of the frames asked for, in order
        self._failure = ""
        self._cloth_id: int | None = None
        self._outbox.put(("init", config, urdf_path))
        self._threads = [
            threading.Thread(target=self._send_all, name="stream renderer out", daemon=True),
            threading.Thread(target=self._receive_all, name="stream renderer in", daemon=True),
        ]
        for thread in self._threads:
            thread.start()

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    @property
    def pid(self) -> int:
        return self._proc.pid

    @property
    def failure(self) -> str:
        """Why the renderer failed ("" while it works)."""
        with self._state:
            return self._failure

    def show(self, cloth: Cloth | None, table_rgba: tuple[float, float, float, float]) -> None:
        """Make the copy's garment and table those of the scene (sent only when they change)."""
        cloth_id = None if cloth is None else id(cloth)
        if cloth_id != self._cloth_id:
            self._cloth_id = cloth_id
            self._outbox.put(("look", None if cloth is None else ClothLook.of(cloth), table_rgba))

    def request(
        self,
        stamp_s: float,
        joint_positions: list[float],
        cloth_nodes: np.ndarray | None,
        size_px: tuple[int, int] | None,
    ) -> None:
        """Ask for the frame of this state; waits only when :data:`MAX_IN_FLIGHT` are out.

        Raises :class:`~baxter.sim_scene.SimulationError` once the renderer has failed."""
        with self._state:
            if not self._state.wait_for(
                lambda: len(self._in_flight) < MAX_IN_FLIGHT or bool(self._failure),
                REPLY_TIMEOUT_S,
            ):
                self._fail(f"sent no frame for {REPLY_TIMEOUT_S:.0f} s")
            if self._failure:
                raise SimulationError(f"the stream renderer failed: {self._failure}")
            self._in_flight.append(stamp_s)
        nodes = None if cloth_nodes is None else np.ascontiguousarray(cloth_nodes, dtype=float)
        self._outbox.put(("frame", joint_positions, nodes, size_px))

    def drain(self) -> None:
        """Wait until every frame asked for has been handed to ``on_frame``."""
        with self._state:
            if not self._state.wait_for(
                lambda: not self._in_flight or bool(self._failure), REPLY_TIMEOUT_S
            ):
                self._fail(f"sent no frame for {REPLY_TIMEOUT_S:.0f} s")
            if self._failure:
                raise SimulationError(f"the stream renderer failed: {self._failure}")

    def close(self) -> None:
        """Stop the renderer (frames not back yet are dropped)."""
        self._outbox.put(None)
        try:
            self._proc.wait(5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(5.0)
        for thread in self._threads:
            thread.join(5.0)
        self._conn.close()

    def _fail(self, reason: str) -> None:
        with self._state:
            if not self._failure:
                self._failure = reason
                lost = len(self._in_flight)
                self._in_flight.clear()
                if lost:
                    _log.warning("stream renderer: %s; %d frame(s) lost", reason, lost)
            self._state.notify_all()

    def _send_all(self) -> None:
        while True:
            message = self._outbox.get()
            try:
                self._conn.send(message if message is not None else ("close",))
            except (OSError, ValueError) as exc:
                self._fail(f"the process is gone ({exc})")
                return
            if message is None:
                return

    def _receive_all(self) -> None:
        while True:
            try:
                reply = self._conn.recv()
            except (EOFError, OSError) as exc:
                self._fail(f"the process is gone ({type(exc).__name__})")
                return
            if reply[0] == "error":
                self._fail(str(reply[1]))
                continue
            with self._state:
                if not self._in_flight:
                    continue  # a frame of before a failure
                stamp_s = self._in_flight[0]
            try:
                self._on_frame(stamp_s, reply[1])
            finally:
                with self._state:
                    if self._in_flight:
                        self._in_flight.popleft()
                    self._state.notify_all()


def _serve(conn: Connection) -> None:
    """The renderer process: a never-stepped copy of the scene, posed and rendered on request.
    Ends on ``close`` or when the parent's end of the socket closes (the parent died)."""
    from baxter.sim_scene import SimScene

    try:
        _, config, urdf_path = conn.recv()
    except (EOFError, OSError):
        return
    try:
        scene = SimScene(config, urdf_path=urdf_path)
    except Exception as exc:  # reported with the first reply the parent waits for
        _fail_all(conn, f"could not build the scene copy: {exc}")
        return
    copy = _SceneCopy(scene)
    try:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                return
            if message[0] == "close":
                return
            try:
                reply = copy.handle(message)
            except Exception as exc:
                conn.send(("error", f"{type(exc).__name__}: {exc}"))
                continue
            if reply is not None:
                conn.send(("frame", reply))
    finally:
        scene.close()


def _fail_all(conn: Connection, reason: str) -> None:
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message[0] == "close":
            return
        if message[0] == "frame":
            conn.send(("error", reason))


class _SceneCopy:
    """The renderer process's scene: the garment rebuilt on each ``look``, posed per frame."""

    def __init__(self, scene: SimScene) -> None:
        self.scene = scene
        self.cloth: Cloth | None = None

    def handle(self, message: tuple[Any, ...]) -> np.ndarray | None:
        if message[0] == "look":
            self._look(message[1], message[2])
            return None
        _, joint_positions, nodes, size_px = message
        self._pose(joint_positions, nodes)
        return self.scene.render(size_px=size_px)

    def _look(self, look: ClothLook | None, table_rgba: tuple[float, float, float, float]) -> None:
        from baxter.cloth import Cloth

        if self.cloth is not None:
            self.cloth.remove()
            self.cloth = None
        if table_rgba != self.scene.table_rgba:
            self.scene.set_table_colour(table_rgba)
        if look is not None:
            self.cloth = Cloth(
                self.scene.client_id,
                look.mesh,
                T_world_garment=look.T_world_garment,
                params=dataclasses.replace(look.params, self_collision=False),
                rgba=look.rgba,
                texture_rgb=look.texture_rgb,
            )
        self.scene.disable_collisions()  # nothing here is simulated

    def _pose(self, joint_positions: list[float], nodes: np.ndarray | None) -> None:
        self.scene.pose_robot(joint_positions)
        if self.cloth is not None and nodes is not None:
            self.cloth.set_node_positions(nodes)
            self.scene.sync_soft_body_visuals()


if __name__ == "__main__":
    ignore_terminal_signals()
    _serve(Connection(int(sys.argv[1])))
