"""The QoS of the headset topics, and the ROS 2 node both ends of the headset link run on.

The QoS is shared by both ends (the relay and the tree's ROS channel) so they always match: state
topics (and the tree's session) are reliable and transient-local with depth 1 (a late joiner
gets the current state); decisions and refusals reliable and *volatile* (no transport may replay
a decision to a tree that was not running when it was made) with a history deeper than the
relay's documented burst (:data:`DECISION_DEPTH`); camera frames reliable, volatile, depth 2.

:class:`RosNodeThread` (a node with its own ``rclpy.Context`` and spin thread) lives in
:mod:`baxter.ros_node`, since the robot side needs it too and may not import this package; it
is re-exported here for the bridge's modules and tests.
"""

from __future__ import annotations

from typing import Any

from baxter.ros_node import RosNodeThread
from vr_bridge import headset_interface as hi

__all__ = ["DECISION_DEPTH", "RELAY_LEASE_S", "RosNodeThread", "qos_for"]


#: How long the tree keeps believing in a headset after the relay went silent [s].
RELAY_LEASE_S = 2.0
#: History of the decision topics: more than a headset connection's burst allowance
#: (``ServerConfig.decision_burst``, 64), so a burst the bridge accepts is never overwritten.
DECISION_DEPTH = 256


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
    if hi.is_decision_topic(topic) or topic == hi.REFUSALS_TOPIC:
        return QoSProfile(
            depth=DECISION_DEPTH,
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
    depth = 1
    return QoSProfile(
        depth=depth,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
