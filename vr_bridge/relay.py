"""Relay mode: ``foldtree bridge`` joins a headset (TCP) to the foldtree ROS 2 topics.

Why: headset, tree and robot can run on different machines; the tree then uses
:class:`vr_bridge.ros_channel.RosOperatorChannel`. The relay forwards exactly the headset
interface (nothing else can be published through it), validates every decision before it
reaches ROS 2, forwards the display topics as raw CDR (no re-serialization), announces
``/foldtree/headset/connected`` and offers the headset's ping as a ROS 2 service.
"""

from __future__ import annotations

import concurrent.futures
import functools
import logging
from typing import Any

from baxter.ros_node import RosNodeThread
from skeleton.errors import InputError
from vr_bridge import headset_interface as hi
from vr_bridge.ros_node import qos_for
from vr_bridge.server import BridgeError, BridgeServer, ServerConfig

log = logging.getLogger(__name__)


class BridgeRelay:
    """A ROS 2 node plus a :class:`BridgeServer`; :meth:`close` shuts both down."""

    def __init__(
        self,
        config: ServerConfig | None = None,
        *,
        node_name: str = "foldtree_bridge",
        domain_id: int | None = None,
    ) -> None:
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
        from std_msgs.msg import Bool
        from std_srvs.srv import Trigger

        self.config = config or ServerConfig()
        self._ros = RosNodeThread(node_name, domain_id=domain_id, threads=3)
        node = self._ros.node
        # forwarding runs in one group so messages keep their order; the ping (which waits
        # for the headset) and the resend client run beside it
        forward = MutuallyExclusiveCallbackGroup()
        group = ReentrantCallbackGroup()
        self._pubs: dict[str, Any] = {
            topic: node.create_publisher(hi.topic_message_class(topic), topic, qos_for(topic))
            for topic in hi.DECISION_TOPICS.values()
        }
        self._connected_pub = node.create_publisher(
            Bool, hi.HEADSET_CONNECTED_TOPIC, qos_for(hi.HEADSET_CONNECTED_TOPIC)
        )
        self._connected_pub.publish(Bool(data=False))
        self._resend_client = node.create_client(
            Trigger, hi.RESEND_STATE_SERVICE, callback_group=group
        )
        self._server = BridgeServer(
            self.config,
            on_message=self._to_ros,
            service_handlers={hi.RESEND_STATE_SERVICE: self._forward_resend},
            on_clients_changed=self._on_clients_changed,
        )
        self._subs = [
            node.create_subscription(
                hi.topic_message_class(spec.name),
                spec.name,
                functools.partial(self._to_headset, spec.name),
                qos_for(spec.name),
                raw=True,
                callback_group=forward,
            )
            for spec in hi.headset_topics(hi.Direction.BRIDGE_TO_HEADSET)
        ]
        self._ping = node.create_service(
            Trigger, hi.PING_SERVICE, self._on_ping, callback_group=group
        )
        try:
            self._server.start()
        except BridgeError:
            self._ros.close()
            raise

    @property
    def port(self) -> int:
        return self._server.port

    @property
    def server(self) -> BridgeServer:
        return self._server

    def close(self) -> None:
        from std_msgs.msg import Bool

        self._server.close()
        self._connected_pub.publish(Bool(data=False))  # the tree pauses at once
        self._ros.close()

    def __enter__(self) -> BridgeRelay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- headset -> ROS 2 (server loop thread) ---------------------------------------------
    def _to_ros(self, client_id: int, topic: str, payload: bytes) -> None:
        hi.decision_from_frame(topic, payload)  # validates the fields; InputError -> __error
        self._pubs[topic].publish(payload)

    def _to_headset(self, topic: str, data: bytes) -> None:
        self._server.publish(topic, data)

    def _on_clients_changed(self, count: int) -> None:
        from std_msgs.msg import Bool

        self._connected_pub.publish(Bool(data=count > 0))

    def _forward_resend(self, client_id: int, request: bytes) -> concurrent.futures.Future[bytes]:
        from std_srvs.srv import Trigger

        out: concurrent.futures.Future[bytes] = concurrent.futures.Future()
        if not self._resend_client.service_is_ready():
            out.set_exception(
                BridgeError("the tree offers no /foldtree/resend_state (not running?)")
            )
            return out
        ros_future = self._resend_client.call_async(Trigger.Request())

        def done(f: Any) -> None:
            resp = f.result()
            if resp is None:
                out.set_exception(BridgeError("the tree's resend_state returned nothing"))
            else:
                out.set_result(hi.serialize(resp))

        ros_future.add_done_callback(done)
        return out

    # -- ROS 2 -> headset service (executor thread; may block) --------------------------------
    def _on_ping(self, request: Any, response: Any) -> Any:
        from std_srvs.srv import Trigger

        fut = self._server.call_unity_service(hi.PING_SERVICE, hi.serialize(request))
        try:
            data = fut.result(timeout=self.config.service_timeout_s + 1.0)
            answer = hi.deserialize(data, Trigger.Response)
            response.success, response.message = bool(answer.success), str(answer.message)
        except (BridgeError, InputError, concurrent.futures.TimeoutError) as exc:
            response.success, response.message = False, str(exc) or "timed out"
        return response
