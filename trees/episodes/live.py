"""``--ros``: the recorded messages, published live on ROS 2 as they are recorded.

Why the same bytes: the recorder serializes each message once (CDR, as on the wire), and
``rclpy`` publishes serialized bytes as they are, so RViz2 or Foxglove watching a run see
exactly what the episode file will hold. Latched topics (``/robot_description``,
``/tf_static``) are transient local, so a viewer started later still gets them. In simulation
``/clock`` carries the simulated time (viewers set ``use_sim_time``).

A topic whose message package is not importable here is skipped with one warning: ``/tf`` and
``/tf_static`` need ``tf2_msgs``, which has no PyPI wheel; with a sourced ROS 2 install it is
there, and without it ``robot_state_publisher`` makes ``/tf`` from ``/robot_description`` and
``/joint_states``.
"""

from __future__ import annotations

import importlib
import logging
from typing import Any

from skeleton.errors import FoldtreeError
from trees.episodes.cdr import CdrWriter
from trees.episodes.topics import Topic

_log = logging.getLogger(__name__)

#: /clock is published at most this often [s of the clock].
CLOCK_PERIOD_NS = 10_000_000


def message_class(type_name: str) -> Any | None:
    """The rclpy class of ``pkg/Type``, ``None`` when its package is not installed."""
    pkg, name = type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError):
        return None


class LivePublisher:
    """Publishes ``(topic, log_time_ns, payload)`` on a node of its own (see the module
    docstring); use it as a recorder sink."""

    def __init__(self, *, simulated_clock: bool, node_name: str = "foldtree_live") -> None:
        from baxter.ros_node import RosNodeThread

        self._ros = RosNodeThread(node_name)
        self._publishers: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._clock_pub: Any = None
        self._last_clock_ns = -CLOCK_PERIOD_NS
        if simulated_clock:
            clock_type = message_class("rosgraph_msgs/Clock")
            if clock_type is not None:
                self._clock_pub = self._ros.node.create_publisher(clock_type, "/clock", 10)
        self.published = 0

    def _publisher(self, topic: Topic) -> Any | None:
        pub = self._publishers.get(topic.name)
        if pub is not None or topic.name in self._skipped:
            return pub
        cls = message_class(topic.type)
        if cls is None:
            self._skipped.add(topic.name)
            _log.warning(
                "--ros: %s is not published (no Python package for %s here)", topic.name, topic.type
            )
            return None
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        qos = QoSProfile(depth=10)
        if topic.latched:
            qos = QoSProfile(
                depth=1,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
                reliability=ReliabilityPolicy.RELIABLE,
            )
        pub = self._ros.node.create_publisher(cls, topic.name, qos)
        self._publishers[topic.name] = pub
        return pub

    def __call__(self, topic: Topic, log_time_ns: int, payload: bytes) -> None:
        if self._ros.closed:
            return
        pub = self._publisher(topic)
        if pub is None:
            return
        try:
            pub.publish(payload)
            self.published += 1
            if self._clock_pub is not None and log_time_ns - self._last_clock_ns >= CLOCK_PERIOD_NS:
                w = CdrWriter()
                w.time(log_time_ns)
                self._clock_pub.publish(w.getvalue())
                self._last_clock_ns = log_time_ns
        except Exception as exc:  # rclpy raises its own errors once the context is gone
            raise FoldtreeError(f"--ros: could not publish on {topic.name}: {exc}") from exc

    def close(self) -> None:
        self._ros.close()
