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
show. They are asked for, and sent back, :data:`FRAMES_PER_MESSAGE` at a time: every message
is a system call on the simulation's thread, which hands the interpreter lock to whichever
thread of the run wants it (the tree's tick, the episode shipper) and waits to get it back;
at one message per frame those waits came to ~0.45 s of a 17 s garment. At most
:data:`MAX_IN_FLIGHT` are outstanding: a slower renderer makes the simulation
wait rather than drop frames (an episode's camera rate is part of the dataset). The simulation
waits for all of them (:meth:`StreamMirror.drain`) before each capture, so that an episode's
frames are reported before the capture that ends it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import sys
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Any

import numpy as np

from baxter.child_process import (
    become_helper,
    import_quietly,
    reap_in_background,
    spawn_module,
)
from baxter.sim_scene import SimulationError

if TYPE_CHECKING:
    from baxter.cloth import Cloth
    from baxter.sim_scene import SceneConfig, SimScene

_log = logging.getLogger(__name__)

#: Frames asked for and not yet back before the simulation waits for the oldest: enough to
#: ride out a burst of fast physics steps (a frame is due every 0.1 s of simulated time, and
#: takes the renderer ~7 ms); few enough that the requests (4-6 kB each, with the cloth's
#: nodes) never fill the socket (~200 kB) while the renderer waits for us to take its frames.
MAX_IN_FLIGHT = 8
#: Frames per request message and per reply (see the module docstring); a divisor of
#: :data:`MAX_IN_FLIGHT`. Frames reach a live view up to ``MAX_IN_FLIGHT +
#: FRAMES_PER_MESSAGE - 1`` frames late; recorded stamps are those of the state shown.
FRAMES_PER_MESSAGE = 4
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


@dataclass(frozen=True)
class _FrameRequest:
    """One frame asked for, not yet sent: the state it shows, stamped."""

    stamp_s: float
    joint_positions: list[float]
    nodes: np.ndarray | None
    size_px: tuple[int, int] | None


class StreamMirror:
    """The renderer process of one simulated workcell (see the module docstring).

    ``on_frame(stamp_s, image)`` is called with each frame, in order, on the simulation's
    thread: requests are sent :data:`FRAMES_PER_MESSAGE` at a time; sending finds
    :data:`MAX_IN_FLIGHT` frames out takes every message of frames that is back (waiting for
    one at least), and :meth:`drain` sends what is held and waits for the rest. So frames are
    handed over in bursts, up to ~a second of simulated time late to a live view (a recording
    is stamped with the time each frame shows).

    No thread of ours talks to the process: a helper thread woken per frame takes the
    interpreter lock from the simulation, which must then wait for it after its next physics
    step; and the simulation's own system calls are few (a send and a receive per
    :data:`FRAMES_PER_MESSAGE` frames). The requests in flight (4-6 kB a frame) always fit in
    the socket, so a request never blocks on a renderer that waits for us to take its frames.
    """

    def __init__(
        self, config: SceneConfig, *, on_frame: FrameCallback, urdf_path: str | None = None
    ) -> None:
        try:
            self._proc, self._conn = spawn_module("baxter.stream_mirror")
        except OSError as exc:
            raise SimulationError(f"could not start the stream renderer: {exc}") from exc
        self._on_frame = on_frame
        self._unsent: list[_FrameRequest] = []  # held until a message's worth is due
        self._in_flight: deque[list[float]] = deque()  # per message sent: its frames' stamps
        self._failure = ""
        self._cloth_id: int | None = None
        self._send(("init", config, urdf_path))

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    @property
    def pid(self) -> int:
        return self._proc.pid

    @property
    def failure(self) -> str:
        """Why the renderer failed ("" while it works, as far as the last exchange saw)."""
        return self._failure

    def show(self, cloth: Cloth | None, table_rgba: tuple[float, float, float, float]) -> None:
        """Make the copy's garment and table those of the scene (sent only when they change)."""
        cloth_id = None if cloth is None else id(cloth)
        if cloth_id != self._cloth_id:
            self.drain()  # a look (a mesh and a texture) may not fit beside frames not taken
            self._cloth_id = cloth_id
            self._send(("look", None if cloth is None else ClothLook.of(cloth), table_rgba))

    def request(
        self,
        stamp_s: float,
        joint_positions: list[float],
        cloth_nodes: np.ndarray | None,
        size_px: tuple[int, int] | None,
    ) -> None:
        """Ask for the frame of this state (sent with the next :data:`FRAMES_PER_MESSAGE`);
        waits only when :data:`MAX_IN_FLIGHT` are out.

        Raises :class:`~baxter.sim_scene.SimulationError` once the renderer has failed."""
        self._raise_if_failed()
        nodes = None if cloth_nodes is None else np.ascontiguousarray(cloth_nodes, dtype=float)
        self._unsent.append(_FrameRequest(stamp_s, joint_positions, nodes, size_px))
        if len(self._unsent) >= FRAMES_PER_MESSAGE:
            self._send_frames()

    @property
    def frames_out(self) -> int:
        """Frames asked for and not yet handed to ``on_frame`` (sent or not)."""
        return len(self._unsent) + sum(len(stamps) for stamps in self._in_flight)

    def drain(self) -> None:
        """Wait until every frame asked for has been handed to ``on_frame``."""
        self._send_frames()
        self._take(wait_for=len(self._in_flight))

    def _send_frames(self) -> None:
        """Send the held requests as one message (first making room, see MAX_IN_FLIGHT)."""
        if not self._unsent:
            return
        if self.frames_out > MAX_IN_FLIGHT:
            self._take(wait_for=1)
        requests, self._unsent = self._unsent, []
        self._send(("frames", [(r.joint_positions, r.nodes, r.size_px) for r in requests]))
        self._in_flight.append([r.stamp_s for r in requests])

    def close(self) -> None:
        """Stop the renderer (frames not back yet are dropped); it exits on its own, its exit
        is waited for in the background (:func:`~baxter.child_process.reap_in_background`)."""
        if not self._failure:
            with contextlib.suppress(OSError, ValueError):
                self._conn.send(("close",))
        self._conn.close()
        reap_in_background(self._proc)

    def _send(self, message: tuple[Any, ...]) -> None:
        self._raise_if_failed()
        try:
            self._conn.send(message)
        except (OSError, ValueError) as exc:
            self._fail(f"the process is gone ({exc})")
            self._raise_if_failed()

    def _take(self, *, wait_for: int) -> None:
        """Hand over the frames that are back, waiting until ``wait_for`` messages of them
        have come."""
        self._raise_if_failed()
        taken = 0
        while self._in_flight:
            enough = taken >= wait_for  # then only the frames already back are taken
            try:
                if not self._conn.poll(0.0 if enough else REPLY_TIMEOUT_S):
                    if enough:
                        return
                    self._fail(f"sent no frame for {REPLY_TIMEOUT_S:.0f} s")
                    break
                reply = self._conn.recv()
            except (EOFError, OSError) as exc:
                self._fail(f"the process is gone ({type(exc).__name__})")
                break
            if reply[0] == "error":
                self._fail(str(reply[1]))
                break
            for stamp_s, image in zip(self._in_flight.popleft(), reply[1], strict=True):
                self._on_frame(stamp_s, image)
            taken += 1
        self._raise_if_failed()

    def _raise_if_failed(self) -> None:
        if self._failure:
            raise SimulationError(f"the stream renderer failed: {self._failure}")

    def _fail(self, reason: str) -> None:
        if not self._failure:
            self._failure = reason
            lost = self.frames_out
            self._in_flight.clear()
            self._unsent.clear()
            if lost:
                _log.warning("stream renderer: %s; %d frame(s) lost", reason, lost)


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
                conn.send(("frames", reply))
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
        if message[0] == "frames":
            conn.send(("error", reason))


class _SceneCopy:
    """The renderer process's scene: the garment rebuilt on each ``look``, posed per frame."""

    def __init__(self, scene: SimScene) -> None:
        self.scene = scene
        self.cloth: Cloth | None = None

    def handle(self, message: tuple[Any, ...]) -> list[np.ndarray] | None:
        if message[0] == "look":
            self._look(message[1], message[2])
            return None
        images = []
        for joint_positions, nodes, size_px in message[1]:
            self._pose(joint_positions, nodes)
            images.append(self.scene.render(size_px=size_px))
        return images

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
    become_helper()
    import_quietly("pybullet")
    _serve(Connection(int(sys.argv[1])))
