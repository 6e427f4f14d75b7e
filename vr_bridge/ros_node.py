"""A ROS 2 node with its own ``rclpy.Context`` and an executor in a daemon thread.

Why its own context: the relay and the tree's ROS channel may live in one process (tests, a
single-machine setup) next to other ROS users; a private context means neither ``rclpy.init``
nor ``rclpy.shutdown`` of one part touches the others, and shutdown is clean.

Also the QoS of the headset topics, shared by both ends so they always match: state topics are
reliable and transient-local with depth 1 (a late joiner gets the current state), decisions
reliable and transient-local with a deep history (a tree that starts after the relay still gets
them; seq dedupes), camera frames reliable, volatile, depth 2.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

from skeleton.errors import FoldtreeError
from vr_bridge import headset_interface as hi

log = logging.getLogger(__name__)


#: How long the tree keeps believing in a headset after the relay went silent [s].
RELAY_LEASE_S = 2.0


def qos_for(topic: str) -> Any:
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    if topic == hi.HEADSET_CONNECTED_TOPIC:
        # a lease, so that a relay that dies without saying "disconnected" is noticed
        return QoSProfile(
            depth=1,
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
            liveliness=LivelinessPolicy.AUTOMATIC,
            liveliness_lease_duration=Duration(seconds=RELAY_LEASE_S),
        )

    if topic == hi.CAMERA_TOPIC:
        return QoSProfile(
            depth=2,
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
    depth = 64 if hi.is_decision_topic(topic) else 1
    return QoSProfile(
        depth=depth,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


class RosNodeThread:
    """Owns context, node and an executor spinning in a daemon thread.

    ``threads=1`` uses rclpy's single-threaded executor (lowest latency per callback); more
    threads are for nodes whose callbacks may block (the relay's ping forwards to the headset).
    """

    def __init__(self, node_name: str, *, domain_id: int | None = None, threads: int = 1) -> None:
        import rclpy
        from rclpy.executors import Executor, MultiThreadedExecutor, SingleThreadedExecutor

        self.context = rclpy.Context()
        try:
            rclpy.init(context=self.context, domain_id=domain_id)
        except Exception as exc:  # rclpy raises RCLError/RuntimeError
            raise FoldtreeError(f"cannot initialise ROS 2 for node {node_name!r}: {exc}") from exc
        self.node = rclpy.create_node(node_name, context=self.context)
        self.executor: Executor = (
            SingleThreadedExecutor(context=self.context)
            if threads <= 1
            else MultiThreadedExecutor(num_threads=threads, context=self.context)
        )
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=f"ros-{node_name}", daemon=True)
        self._thread.start()
        self._closed = False

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # the context was shut down under a running callback
            if self.context.ok():
                log.exception("ROS executor of %s stopped", self.node.get_name())

    def close(self) -> None:
        """Stop spinning, destroy the node and shut the context down (idempotent)."""
        if self._closed:
            return
        self._closed = True
        import rclpy

        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=5.0)
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)
