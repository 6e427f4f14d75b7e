"""Relay mode, tree side: the tree reaches its operator over ROS 2.

:class:`RosOperatorChannel` publishes what the headset shows on the headset interface's topics
and takes decisions from its decision topics, the same table the TCP bridge uses, so
``foldtree bridge`` (the relay) on another machine joins the headset to it. The relay announces
``/foldtree/headset/connected``; on every reconnect this channel re-publishes the latest update
of each kind.

Runs: the channel announces a random session id on ``/foldtree/operator/session``; the relay
numbers the decisions it forwards per session and stamps the session on them, and a decision
of another session is refused (STOP excepted). Refusals go back on
``/foldtree/operator/refusals`` for the relay to pass to the headset.

Why a reorder buffer: each decision kind has its own topic, and DDS orders messages per topic
only, so "move node (seq 4)" may arrive after "accept (seq 5)". Handing seq 5 to the inbox first
would make it drop seq 4 as a re-send. Decisions are therefore released in seq order; a gap
(a seq that never arrives) is given up after ``gap_timeout_s`` and the waiting decisions are
released in order. At most :data:`MAX_EARLY` decisions wait; more are refused.
"""

from __future__ import annotations

import functools
import json
import logging
import secrets
import threading
import time
from collections.abc import Callable
from typing import Any

from baxter.ros_node import RosNodeThread
from behaviours.operator_channel import BufferedChannel
from plans.dialogue import Decision, DecisionKind, OperatorUpdate
from skeleton.errors import FoldtreeError, InputError
from vr_bridge import headset_interface as hi
from vr_bridge.decision_codec import decision_and_session_of_payload
from vr_bridge.outbox import CAMERA_DEPTH, CoalescingOutbox
from vr_bridge.ros_node import qos_for

log = logging.getLogger(__name__)

#: Decisions that may wait for a missing lower seq.
MAX_EARLY = 256


class RosOperatorChannel(BufferedChannel):
    """An :class:`OperatorChannel` over ROS 2 topics (see the module docstring)."""

    def __init__(
        self,
        *,
        node_name: str = "foldtree_operator_channel",
        domain_id: int | None = None,
        jpeg_quality: int = 85,
        gap_timeout_s: float = 0.5,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        from std_msgs.msg import Bool, String, UInt64
        from std_srvs.srv import Trigger

        super().__init__()
        self.session_id = secrets.randbits(52) | 1
        self._jpeg_quality = jpeg_quality
        self.duplicates_dropped = 0
        self.gaps_skipped = 0
        self._gap_timeout_s = gap_timeout_s
        self._clock = clock
        self._order_lock = threading.Lock()
        self._early: dict[int, tuple[Decision, float]] = {}  # seq -> (decision, arrival time)
        self._relay: int | None = None  # whose sequence the decisions count in
        self._ros = RosNodeThread(node_name, domain_id=domain_id)
        node = self._ros.node
        self._pubs: dict[str, Any] = {}
        for spec in hi.headset_topics(hi.Direction.BRIDGE_TO_HEADSET):
            if spec.name == hi.NEXT_SEQ_TOPIC:
                continue  # the relay acknowledges each headset connection itself
            cls = hi.message_class(spec.message_name)
            self._pubs[spec.name] = node.create_publisher(cls, spec.name, qos_for(spec.name))
        self._refusals = node.create_publisher(
            String, hi.REFUSALS_TOPIC, qos_for(hi.REFUSALS_TOPIC)
        )
        self._session_pub = node.create_publisher(
            UInt64, hi.SESSION_TOPIC, qos_for(hi.SESSION_TOPIC)
        )
        self._session_pub.publish(UInt64(data=self.session_id))
        self._subs = [
            node.create_subscription(
                hi.topic_message_class(topic),
                topic,
                functools.partial(self._on_decision, topic),
                qos_for(topic),
                raw=True,
            )
            for topic in hi.DECISION_TOPICS.values()
        ]
        from rclpy.event_handler import SubscriptionEventCallbacks

        self._subs.append(
            node.create_subscription(
                Bool,
                hi.HEADSET_CONNECTED_TOPIC,
                self._on_connected,
                qos_for(hi.HEADSET_CONNECTED_TOPIC),
                event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_relay_liveliness),
            )
        )
        self._resend = node.create_service(Trigger, hi.RESEND_STATE_SERVICE, self._on_resend)
        self._ping = node.create_client(Trigger, hi.PING_SERVICE)
        self._outbox = CoalescingOutbox(
            self._send_update, depth=CAMERA_DEPTH, name="ros-operator-outbox"
        )
        self._gap_timer = node.create_timer(min(0.05, gap_timeout_s / 4), self.release_overdue)

    # -- OperatorChannel ---------------------------------------------------------------------
    def publish(self, update: OperatorUpdate) -> None:
        self._record(update)
        self._outbox.put(update)

    def refuse(self, decision: Decision, reason: str) -> None:
        """Send the refusal to the relay, which tells the headset that sent ``decision``."""
        from std_msgs.msg import String

        log.info("refused %s (seq %d): %s", decision.kind.value, decision.seq, reason)
        doc = {"session_id": self.session_id, "seq": decision.seq, "reason": reason}
        self._refusals.publish(String(data=json.dumps(doc)))

    # -- extras ------------------------------------------------------------------------------
    def wait_connected(self, timeout_s: float) -> bool:
        return self._connected.wait(timeout_s)

    def flush(self, timeout_s: float = 5.0) -> bool:
        return self._outbox.flush(timeout_s)

    def ping_headset(self, *, timeout_s: float = 2.0) -> str:
        """Call the headset's ping through the relay (blocking; not for a tick)."""
        from std_srvs.srv import Trigger

        if not self._ping.wait_for_service(timeout_sec=timeout_s):
            raise FoldtreeError(
                f"no relay offers {hi.PING_SERVICE} (is `foldtree bridge` running?)"
            )
        fut = self._ping.call_async(Trigger.Request())
        done = threading.Event()
        fut.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout_s + 1.0):
            fut.cancel()
            raise FoldtreeError(f"{hi.PING_SERVICE} got no answer within {timeout_s} s")
        resp = fut.result()
        if resp is None or not resp.success:
            raise FoldtreeError(f"the headset ping failed: {getattr(resp, 'message', 'no reply')}")
        return str(resp.message)

    def close(self) -> None:
        self._outbox.close()
        self._ros.close()
        self._connected.clear()

    def __enter__(self) -> RosOperatorChannel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- callbacks (executor threads) ----------------------------------------------------
    def _on_decision(self, topic: str, payload: bytes) -> None:
        try:
            decision, stamp = decision_and_session_of_payload(topic, payload)
        except InputError as exc:  # ProtocolError included: bytes that are no record
            log.warning("ignored a bad decision on %s: %s", topic, exc)
            return
        stop = decision.kind is DecisionKind.STOP
        if stop:
            self._inbox.queue(decision)  # at once, whatever its seq or session
        if stop and stamp.session_id != self.session_id:
            return
        if stamp.session_id != self.session_id:
            self.refuse(
                decision,
                f"{decision.kind.value}: made for another run (session "
                f"{stamp.session_id}, this run is {self.session_id}): refused",
            )
            return
        with self._order_lock:
            self._follow_relay(stamp.relay_id)
            expected = self._inbox.next_seq(self._relay)
            if decision.seq < expected or decision.seq in self._early:
                self.duplicates_dropped += 0 if stop else 1
            elif decision.seq > expected:
                if len(self._early) >= MAX_EARLY and not stop:
                    self.refuse(decision, "too many decisions wait for a missing one: refused")
                else:
                    self._early[decision.seq] = (decision, self._clock())
            else:
                self._deliver(decision)
                self._release_contiguous()

    def _follow_relay(self, relay_id: int | None) -> None:
        """Decisions count in their relay's sequence; a new relay (restarted) starts a new
        one, and what still waited for the old relay is released in its order."""
        if relay_id == self._relay:
            return
        for seq in sorted(self._early):
            self._deliver(self._early.pop(seq)[0])
        self._relay = relay_id

    def _deliver(self, decision: Decision) -> None:
        if decision.kind is DecisionKind.STOP:
            self._inbox.admit(decision, self._relay)  # queued on arrival; its seq counts here
            return
        reason = self.accept(decision, self._relay)
        if reason is not None:
            self.refuse(decision, reason)

    def _release_contiguous(self) -> None:
        nxt = self._inbox.next_seq(self._relay)
        while nxt in self._early:
            self._deliver(self._early.pop(nxt)[0])
            nxt += 1

    def release_overdue(self) -> None:
        """Give up on a missing seq once the decisions after it waited ``gap_timeout_s``."""
        with self._order_lock:
            if not self._early:
                return
            oldest = min(t for _, t in self._early.values())
            if self._clock() - oldest < self._gap_timeout_s:
                return
            first = min(self._early)
            log.warning(
                "decisions %d..%d never arrived; releasing the later ones",
                self._inbox.next_seq(self._relay),
                first - 1,
            )
            self.gaps_skipped += 1
            self._deliver(self._early.pop(first)[0])
            self._release_contiguous()

    def _on_connected(self, msg: Any) -> None:
        if msg.data and not self._connected.is_set():
            self._connected.set()
            log.info("headset attached through the relay: re-sending the latest state")
            self._republish_latest()
        elif not msg.data:
            self._connected.clear()

    def _on_relay_liveliness(self, status: Any) -> None:
        if status.alive_count == 0 and self._connected.is_set():
            log.warning("the relay went silent: treating the headset as disconnected")
            self._connected.clear()

    def _on_resend(self, request: Any, response: Any) -> Any:
        n = self._republish_latest()
        response.success = True
        response.message = f"re-sent {n} updates"
        return response

    def _republish_latest(self) -> int:
        latest = self._latest.snapshot()
        for update in latest:
            self._outbox.put(update)
        return len(latest)

    def _send_update(self, update: OperatorUpdate) -> None:
        for topic, msg in hi.update_to_messages(update, jpeg_quality=self._jpeg_quality):
            self._pubs[topic].publish(msg)
