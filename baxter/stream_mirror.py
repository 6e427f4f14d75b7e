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
wait rather than drop frames (an episode's camera rate is part of the dataset).
"""

from __future__ import annotations

import contextlib
import dataclasses
import socket
import subprocess
import sys
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Any

import numpy as np

from baxter.sim_scene import SimulationError

if TYPE_CHECKING:
    from baxter.cloth import Cloth
    from baxter.sim_scene import SceneConfig, SimScene

#: Frames asked for and not yet back before the simulation waits for the oldest.
MAX_IN_FLIGHT = 4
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


class StreamMirror:
    """The renderer process of one simulated workcell (see the module docstring)."""

    def __init__(self, config: SceneConfig, *, urdf_path: str | None = None) -> None:
        # A fresh interpreter (``python -m baxter.stream_mirror``), not multiprocessing's
        # spawn, which re-runs the parent's main script (an unguarded script would run twice),
        # nor fork, which would copy a process holding a physics client and threads.
        ours, theirs = socket.socketpair()
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "baxter.stream_mirror", str(theirs.fileno())],
                pass_fds=[theirs.fileno()],
                stdin=subprocess.DEVNULL,
            )
        except OSError as exc:
            ours.close()
            raise SimulationError(f"could not start the stream renderer: {exc}") from exc
        finally:
            theirs.close()
        self._conn = Connection(ours.detach())
        self._in_flight: deque[float] = deque()
        self._ready: list[tuple[float, np.ndarray]] = []
        self._cloth_id: int | None = None
        self._send(("init", config, urdf_path))

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    def show(self, cloth: Cloth | None, table_rgba: tuple[float, float, float, float]) -> None:
        """Make the copy's garment and table those of the scene (sent only when they change)."""
        cloth_id = None if cloth is None else id(cloth)
        if cloth_id != self._cloth_id:
            self._cloth_id = cloth_id
            self._send(("look", None if cloth is None else ClothLook.of(cloth), table_rgba))

    def request(
        self,
        stamp_s: float,
        joint_positions: list[float],
        cloth_nodes: np.ndarray | None,
        size_px: tuple[int, int] | None,
    ) -> None:
        """Ask for the frame of this state; waits only when :data:`MAX_IN_FLIGHT` are out."""
        while len(self._in_flight) >= MAX_IN_FLIGHT:
            self._receive_one()
        nodes = None if cloth_nodes is None else np.ascontiguousarray(cloth_nodes, dtype=float)
        self._send(("frame", joint_positions, nodes, size_px))
        self._in_flight.append(stamp_s)

    def collect(self, *, wait: bool = False) -> list[tuple[float, np.ndarray]]:
        """The frames back so far as ``(stamp_s, image)``, oldest first; ``wait``: all of
        those asked for."""
        while self._in_flight and (wait or self._conn.poll()):
            self._receive_one()
        done, self._ready = self._ready, []
        return done

    def close(self) -> None:
        """Stop the renderer (frames not collected are dropped)."""
        with contextlib.suppress(OSError, ValueError):
            self._conn.send(("close",))
        try:
            self._proc.wait(5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(5.0)
        self._conn.close()

    def _send(self, message: tuple[Any, ...]) -> None:
        try:
            self._conn.send(message)
        except (OSError, ValueError) as exc:
            raise SimulationError(f"the stream renderer process is gone: {exc}") from exc

    def _receive_one(self) -> None:
        if not self._conn.poll(REPLY_TIMEOUT_S):
            raise SimulationError(f"the stream renderer sent no frame for {REPLY_TIMEOUT_S:.0f} s")
        try:
            reply = self._conn.recv()
        except (EOFError, OSError) as exc:
            raise SimulationError(f"the stream renderer process is gone: {exc}") from exc
        if reply[0] == "error":
            raise SimulationError(f"the stream renderer failed: {reply[1]}")
        self._ready.append((self._in_flight.popleft(), reply[1]))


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
    _serve(Connection(int(sys.argv[1])))
