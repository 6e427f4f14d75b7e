"""Relay mode: ``foldtree bridge`` joins a headset (TCP) to the foldtree ROS 2 topics.

Why: headset, tree and robot can run on different machines; the tree then uses
:class:`vr_bridge.ros_channel.RosOperatorChannel`. The relay forwards exactly the headset
interface (nothing else can be published through it), forwards the display topics as raw CDR
(no re-serialization), announces ``/foldtree/headset/connected`` and offers the headset's ping
as a ROS 2 service.

Decisions are the relay's business until they reach ROS 2: it validates each one, de-duplicates
it per headset connection (or declared client id) and acknowledges it with that connection's
``next_seq``, then publishes a freshly serialized record numbered in the tree's run: the tree
announces its session on ``/foldtree/operator/session``, and the relay stamps that
``session_id``, its own ``relay_id`` and its own contiguous ``seq`` (from 0 in each session) on
what it forwards, so a decision is never delivered to a run it was not made in, and a relay
restarted during a run starts a sequence of its own. What the tree refuses comes back on
``/foldtree/operator/refusals`` and reaches the headset that sent it as ``__error``.
"""

from __future__ import annotations

import concurrent.futures
import functools
import itertools
import json
import logging
import secrets
import threading
from collections import OrderedDict
from dataclasses import replace
from typing import Any

from baxter.ros_node import RosNodeThread
from behaviours.operator_channel import DecisionInbox, resend_refusal
from plans.dialogue import DecisionKind
from skeleton.errors import InputError
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p
from vr_bridge.decision_codec import RelayStamp, decision_payload
from vr_bridge.embedded import client_key, declare_client
from vr_bridge.record_cdr import uint64_payload
from vr_bridge.ros_node import qos_for
from vr_bridge.server import BridgeError, BridgeServer, ServerConfig

#: Forwarded decisions whose sender the relay remembers (for the tree's refusals).
_REMEMBERED = 1024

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
        self._lock = threading.Lock()
        self._inbox = DecisionInbox()  # per-sender seq dedupe; nothing is queued in it
        self._declared: dict[int, str] = {}
        self._session: int | None = None
        #: This relay's id: a tree orders the decisions of each relay by their own seq.
        self.relay_id = secrets.randbits(52) | 1
        self._ros_seq = itertools.count()
        self._senders: OrderedDict[int, tuple[int, int]] = OrderedDict()  # seq -> (conn, seq)
        self.forwarded = 0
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
            if spec.name != hi.NEXT_SEQ_TOPIC  # acknowledgements are the relay's own
        ]
        self._subs += self._session_subscriptions(node, forward)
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
    def session_id(self) -> int | None:
        """The tree session decisions are forwarded for (``None`` before a tree announced one)."""
        with self._lock:
            return self._session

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

    def _session_subscriptions(self, node: Any, group: Any) -> list[Any]:
        from std_msgs.msg import String, UInt64

        return [
            node.create_subscription(
                UInt64,
                hi.SESSION_TOPIC,
                self._on_session,
                qos_for(hi.SESSION_TOPIC),
                callback_group=group,
            ),
            node.create_subscription(
                String,
                hi.REFUSALS_TOPIC,
                self._on_refusal,
                qos_for(hi.REFUSALS_TOPIC),
                callback_group=group,
            ),
        ]

    # -- headset -> ROS 2 (server loop thread) ---------------------------------------------
    def _to_ros(self, client_id: int, topic: str, payload: bytes) -> None:
        if topic == hi.CLIENT_TOPIC:
            declare_client(self._declared, client_id, payload)
            self._send_next_seq(client_id)
            return
        decision = hi.decision_from_frame(topic, payload)  # InputError -> __error
        if self._pubs[topic].get_subscription_count() == 0 and self.session_id is not None:
            # volatile topics: published now it would be lost; not acknowledged, so the
            # headset sends it again
            raise InputError(
                f"{decision.kind.value} seq {decision.seq}: the tree does not listen on {topic} "
                "yet; not accepted, send it again"
            )
        sender = client_key(client_id, self._declared)
        fresh = self._inbox.admit(decision, sender)
        self._send_next_seq(client_id)
        if not fresh:
            raise InputError(resend_refusal(decision, self._inbox.next_seq(sender)))
        with self._lock:
            session = self._session
            if session is None and decision.kind is not DecisionKind.STOP:
                raise InputError(
                    f"{decision.kind.value} seq {decision.seq}: no tree is running (no "
                    f"{hi.SESSION_TOPIC} seen); start `foldtree run --headset-relay`"
                )
            ros_seq = next(self._ros_seq)
            self._senders[ros_seq] = (client_id, decision.seq)
            while len(self._senders) > _REMEMBERED:
                self._senders.popitem(last=False)
        stamp = RelayStamp(session, self.relay_id)
        self._pubs[topic].publish(decision_payload(replace(decision, seq=ros_seq), stamp=stamp))
        self.forwarded += 1
        if decision.kind is DecisionKind.STOP:
            self._server.tell(client_id, p.LOG, f"stop: received (seq {decision.seq})")

    def _send_next_seq(self, client_id: int) -> None:
        next_seq = self._inbox.next_seq(client_key(client_id, self._declared))
        self._server.send_to(client_id, hi.NEXT_SEQ_TOPIC, uint64_payload(next_seq))

    def _on_session(self, msg: Any) -> None:
        session = int(msg.data)
        with self._lock:
            if session == self._session:
                return
            self._session = session
            self._ros_seq = itertools.count()
            self._senders.clear()
        log.info("the tree's session is %d: forwarding decisions for it", session)

    def _on_refusal(self, msg: Any) -> None:
        try:
            doc = json.loads(msg.data)
            session, seq, reason = int(doc["session_id"]), int(doc["seq"]), str(doc["reason"])
        except (ValueError, KeyError, TypeError) as exc:
            log.warning("ignored a malformed refusal from the tree: %s", exc)
            return
        with self._lock:
            sender = self._senders.get(seq) if session == self._session else None
        if sender is not None:
            client_id, headset_seq = sender
            self._server.tell(
                client_id, p.ERROR, f"{reason} (your seq {headset_seq}, relayed as seq {seq})"
            )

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
