"""The QoS of the headset topics, and the ROS 2 node both ends of the headset link run on.

The QoS is shared by both ends (the relay and the tree's ROS channel) so they always match: state
topics are reliable and transient-local with depth 1 (a late joiner gets the current state),
decisions reliable and transient-local with a deep history (a tree that starts after the relay
still gets them; seq dedupes), camera frames reliable, volatile, depth 2.

:class:`RosNodeThread` (a node with its own ``rclpy.Context`` and spin thread) lives in
:mod:`baxter.ros_node`, since the robot side needs it too and may not import this package; it
is re-exported here for the bridge's modules and tests.
"""

from __future__ import annotations

from typing import Any

from baxter.ros_node import RosNodeThread
from vr_bridge import headset_interface as hi

__all__ = ["RELAY_LEASE_S", "RosNodeThread", "qos_for"]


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
