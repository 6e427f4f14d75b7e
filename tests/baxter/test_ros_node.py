"""RosNodeThread: a node with a private context and spin thread (real rclpy over loopback)."""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable

import pytest

pytest.importorskip("rclpy")

from baxter.ros_node import RosNodeThread
from skeleton.errors import FoldtreeError

pytestmark = pytest.mark.ros


def _topic() -> str:
    # unique per call: leftover or parallel nodes on the domain cannot interfere
    return f"/test_ros_node_{uuid.uuid4().hex[:12]}"


def _ros_threads(node_name: str) -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == f"ros-{node_name}"]


def _wait_for(condition: Callable[[], bool], *, timeout_s: float = 5.0) -> bool:
    """Poll ``condition`` (discovery has no event to wait on) until true or ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        threading.Event().wait(0.01)
    return True


def test_two_nodes_with_private_contexts_exchange_messages_and_close_independently() -> None:
    from std_msgs.msg import String

    topic = _topic()
    received: list[str] = []
    got = threading.Event()
    listener = RosNodeThread("test_listener")
    talker = RosNodeThread("test_talker")
    try:
        assert listener.context is not talker.context
        listener.node.create_subscription(
            String, topic, lambda m: (received.append(m.data), got.set()), 10
        )
        pub = talker.node.create_publisher(String, topic, 10)
        assert _wait_for(lambda: pub.get_subscription_count() > 0)

        # The publisher can see the subscription before the subscription has matched the
        # publisher (DDS discovery runs both ways): a first message may be lost, so it is
        # published until one arrives.
        def delivered() -> bool:
            pub.publish(String(data="hello"))
            return got.wait(0.05)

        assert _wait_for(delivered), "the listener's spin thread never delivered the message"
        assert received and set(received) == {"hello"}

        talker.close()
        assert not talker.context.ok()
        assert listener.context.ok(), "closing one node shut another one's context down"
    finally:
        talker.close()
        listener.close()


def test_close_is_idempotent_and_ends_the_spin_thread() -> None:
    ros = RosNodeThread("test_close_twice")
    assert _ros_threads("test_close_twice")
    assert not ros.closed
    ros.close()
    ros.close()
    assert ros.closed
    assert not ros.context.ok()
    assert not _ros_threads("test_close_twice")


def test_context_manager_closes_the_node() -> None:
    with RosNodeThread("test_with_block") as ros:
        assert ros.context.ok()
    assert ros.closed and not ros.context.ok()


def test_an_invalid_node_name_is_a_foldtree_error_naming_it_and_leaves_no_thread() -> None:
    with pytest.raises(FoldtreeError, match="bad-name!"):
        RosNodeThread("bad-name!")
    assert not _ros_threads("bad-name!")


def test_several_threads_let_a_blocking_callback_wait_for_another_one() -> None:
    # The relay's case: one callback blocks (waiting for the headset) while others must run.
    # With one thread this would deadlock; with two, the second callback releases the first.
    from rclpy.callback_groups import ReentrantCallbackGroup
    from std_msgs.msg import String

    blocker_topic, release_topic = _topic(), _topic()
    blocking = threading.Event()
    released = threading.Event()
    finished = threading.Event()

    def block(_msg: object) -> None:
        blocking.set()
        if released.wait(5.0):
            finished.set()

    with RosNodeThread("test_two_threads", threads=2) as ros, RosNodeThread("test_src") as src:
        group = ReentrantCallbackGroup()
        ros.node.create_subscription(String, blocker_topic, block, 10, callback_group=group)
        ros.node.create_subscription(
            String, release_topic, lambda _m: released.set(), 10, callback_group=group
        )
        pub_block = src.node.create_publisher(String, blocker_topic, 10)
        pub_release = src.node.create_publisher(String, release_topic, 10)
        assert _wait_for(
            lambda: (
                pub_block.get_subscription_count() > 0 and pub_release.get_subscription_count() > 0
            )
        )
        pub_block.publish(String(data="block"))
        assert blocking.wait(5.0)
        pub_release.publish(String(data="release"))
        assert finished.wait(5.0), "the second callback did not run beside the blocked one"


def test_vr_bridge_re_exports_the_same_class() -> None:
    from vr_bridge import ros_node as vr_ros_node

    assert vr_ros_node.RosNodeThread is RosNodeThread
