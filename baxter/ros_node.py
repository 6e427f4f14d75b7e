"""A ROS 2 node with its own ``rclpy.Context`` and an executor spinning in a daemon thread.

Why its own context: the robot backend, the fake robot, the trajectory streamer, the headset
relay and the tree's ROS channel may all live in one process (tests, a single-machine setup)
next to other ROS users; a private context means neither ``rclpy.init`` nor ``rclpy.shutdown``
of one part touches the others, and each part shuts down cleanly on its own.

Why a daemon thread: subscription and timer callbacks run there, so the owner's methods (called
from a behaviour-tree worker thread) may block waiting for a message without starving the
executor, and a forgotten ``close()`` cannot keep the interpreter alive.

It lives in :mod:`baxter` (not :mod:`vr_bridge`, which re-exports it) because the robot side
needs it and may not import the headset side.
"""

from __future__ import annotations

import logging
import threading

from skeleton.errors import FoldtreeError

log = logging.getLogger(__name__)

__all__ = ["RosNodeThread"]


class RosNodeThread:
    """Owns a context, one node on it and an executor spinning that node in a daemon thread.

    Create publishers, subscriptions, timers and services on :attr:`node` after construction:
    the executor is already spinning and rclpy wakes it for every new entity.

    Parameters
    ----------
    node_name:
        The ROS node name (also names the spin thread, ``ros-<node_name>``).
    domain_id:
        ``ROS_DOMAIN_ID`` of the private context; ``None`` takes the environment's.
    threads:
        1 uses rclpy's single-threaded executor (lowest latency per callback); more threads a
        multi-threaded one, for nodes whose callbacks may block (the relay's ping forwards to
        the headset and waits for its answer).

    Attributes
    ----------
    context, node, executor:
        The rclpy objects; valid until :meth:`close`.

    Raises
    ------
    FoldtreeError
        rclpy could not be initialised or the node not created (e.g. an invalid node name);
        nothing is left running then.
    """

    def __init__(self, node_name: str, *, domain_id: int | None = None, threads: int = 1) -> None:
        import rclpy
        from rclpy.executors import Executor, MultiThreadedExecutor, SingleThreadedExecutor

        self._closed = False
        self.context = rclpy.Context()
        try:
            rclpy.init(context=self.context, domain_id=domain_id)
        except Exception as exc:  # rclpy raises RCLError/RuntimeError/ValueError
            raise FoldtreeError(f"cannot initialise ROS 2 for node {node_name!r}: {exc}") from exc
        try:
            self.node = rclpy.create_node(node_name, context=self.context)
        except Exception as exc:  # e.g. rclpy's InvalidNodeNameException
            self.context.try_shutdown()
            raise FoldtreeError(f"cannot create the ROS 2 node {node_name!r}: {exc}") from exc
        self.executor: Executor = (
            SingleThreadedExecutor(context=self.context)
            if threads <= 1
            else MultiThreadedExecutor(num_threads=threads, context=self.context)
        )
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=f"ros-{node_name}", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # the context was shut down under a running callback
            if self.context.ok():
                log.exception("ROS executor of %s stopped", self.node.get_name())

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has been called."""
        return self._closed

    def close(self) -> None:
        """Stop spinning, destroy the node and shut the context down (idempotent).

        Waits up to 2 s for running callbacks and up to 5 s for the spin thread, so a callback
        stuck in user code delays shutdown but cannot hang it.
        """
        if self._closed:
            return
        self._closed = True
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=5.0)
        self.node.destroy_node()
        self.context.try_shutdown()

    def __enter__(self) -> RosNodeThread:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
