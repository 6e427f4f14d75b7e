"""The simulated headset: a TCP client of the bridge protocol that behaves like the Unity app
(ROS-TCP-Connector 0.7) and lets a scripted operator model press the buttons.

Why: ``foldtree run --headset`` plus ``foldtree headset-sim --operator oracle`` runs the whole
experiment through real TCP, the same bytes a Quest 2 would exchange with the bridge, so the
bridge's robustness (reconnects, re-sent decisions, latched state) is exercised end to end.

Like Unity, :class:`HeadsetClient` null-terminates the destination and the JSON of what it sends,
sends a keepalive on connect and after a second of silence, and numbers its service requests
from 101. :class:`HeadsetSimulator` reconnects with exponential backoff when the bridge goes away
and re-sends every decision the bridge has not acknowledged (``/foldtree/operator/next_seq``).
"""

from __future__ import annotations

import itertools
import logging
import select
import socket
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from behaviours.operator_channel import RESEND_REFUSAL
from plans.dialogue import (
    Decision,
    GroundTruthUpdate,
    OperatorUpdate,
    PromptUpdate,
    ProposalUpdate,
    SkeletonUpdate,
    WaitingFor,
)
from plans.operators.base import OperatorModel
from skeleton.errors import FoldtreeError, InputError
from vr_bridge import headset_interface as hi
from vr_bridge import protocol as p

log = logging.getLogger(__name__)

APP_NAME = "foldtree headset-sim"


class HeadsetConnectionError(FoldtreeError):
    """The bridge is unreachable, refused us, or closed the connection."""


@dataclass(frozen=True)
class IncomingRequest:
    """A service request the bridge sent to the headset (``__unity_service``)."""

    srv_id: int
    service: str
    payload: bytes


class HeadsetClient:
    """A blocking, single-threaded client of the ROS-TCP protocol that speaks like Unity."""

    def __init__(
        self,
        host: str,
        port: int,
        *,
        secret: str | None = None,
        connect_timeout_s: float = 2.0,
        keepalive_interval_s: float = 1.0,
        max_frame_bytes: int = 16 << 20,
    ) -> None:
        self.host = host
        self.port = port
        self.secret = secret
        self._connect_timeout_s = connect_timeout_s
        self._keepalive_interval_s = keepalive_interval_s
        self._max_frame_bytes = max_frame_bytes
        self._sock: socket.socket | None = None
        self._decoder = p.FrameDecoder(max_frame_bytes=max_frame_bytes)
        self._backlog: deque[p.Frame | IncomingRequest] = deque()
        self._responses: dict[int, bytes] = {}
        self._pending: tuple[bool, int] | None = None
        self._srv_ids = itertools.count(p.FIRST_UNITY_SRV_ID)
        self._last_tx = 0.0
        self.handshake: dict[str, Any] | None = None

    # -- connection ------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._sock is not None

    def connect(self) -> None:
        """Connect, read the handshake, send the first keepalive (and the secret)."""
        try:
            sock = socket.create_connection((self.host, self.port), timeout=self._connect_timeout_s)
        except OSError as exc:
            raise HeadsetConnectionError(
                f"cannot connect to the bridge at {self.host}:{self.port}: {exc}"
            ) from None
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = sock
        self._decoder = p.FrameDecoder(max_frame_bytes=self._max_frame_bytes)
        self._backlog.clear()
        self._pending = None
        self._send(p.KEEPALIVE)
        deadline = time.monotonic() + self._connect_timeout_s
        while self.handshake is None or not self._handshake_fresh:
            if time.monotonic() > deadline:
                self.close()
                raise HeadsetConnectionError("the bridge sent no __handshake")
            self._receive(0.05)
        self._handshake_fresh = False
        if self.secret is not None:
            self.send_syscommand(p.AUTH, {"secret": self.secret})

    _handshake_fresh = False

    def close(self) -> None:
        if self._sock is not None:
            try:
                self._sock.close()
            finally:
                self._sock = None

    # -- sending (Unity style) -------------------------------------------------------------
    def _send(self, data: bytes) -> None:
        if self._sock is None:
            raise HeadsetConnectionError("not connected to the bridge")
        try:
            self._sock.sendall(data)
        except OSError as exc:
            self.close()
            raise HeadsetConnectionError(f"sending to the bridge failed: {exc}") from None
        self._last_tx = time.monotonic()

    def send_syscommand(self, command: str, params: dict[str, Any] | None = None) -> None:
        self._send(p.encode_syscommand(command, params, null_terminate=True))

    def send_raw(self, data: bytes) -> None:
        """Send bytes as they are (tests of malformed input)."""
        self._send(data)

    def register_publisher(self, topic: str, message_name: str) -> None:
        self.send_syscommand(
            p.PUBLISH,
            {"topic": topic, "message_name": message_name, "queue_size": 10, "latch": False},
        )

    def subscribe(self, topic: str, message_name: str) -> None:
        self.send_syscommand(p.SUBSCRIBE, {"topic": topic, "message_name": message_name})

    def register_ros_service(self, service: str, srv_name: str) -> None:
        self.send_syscommand(p.ROS_SERVICE, {"topic": service, "message_name": srv_name})

    def register_unity_service(self, service: str, srv_name: str) -> None:
        self.send_syscommand(p.UNITY_SERVICE, {"topic": service, "message_name": srv_name})

    def publish(self, topic: str, msg: Any) -> None:
        payload = msg if isinstance(msg, bytes) else hi.serialize(msg)
        self._send(p.encode_frame(topic, payload, null_terminate=True))

    def keepalive_if_idle(self) -> None:
        if self.connected and time.monotonic() - self._last_tx >= self._keepalive_interval_s:
            self._send(p.KEEPALIVE)

    def request_service(self, service: str, request: Any) -> int:
        """Send ``__request`` + body; returns the srv_id (from 101, as Unity does)."""
        srv_id = next(self._srv_ids)
        payload = request if isinstance(request, bytes) else hi.serialize(request)
        self._send(
            p.encode_syscommand(p.REQUEST, {"srv_id": srv_id}, null_terminate=True)
            + p.encode_frame(service, payload, null_terminate=True)
        )
        return srv_id

    def call_service(self, service: str, request: Any, *, timeout_s: float = 2.0) -> bytes:
        """Request and wait for the response body (other frames stay readable)."""
        srv_id = self.request_service(service, request)
        deadline = time.monotonic() + timeout_s
        while srv_id not in self._responses:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise HeadsetConnectionError(f"no response to {service} request {srv_id}")
            self._receive(min(remaining, 0.05))
        return self._responses.pop(srv_id)

    def respond(self, request: IncomingRequest, response: Any) -> None:
        payload = response if isinstance(response, bytes) else hi.serialize(response)
        self._send(
            p.encode_syscommand(p.RESPONSE, {"srv_id": request.srv_id}, null_terminate=True)
            + p.encode_frame(request.service, payload, null_terminate=True)
        )

    # -- receiving -------------------------------------------------------------------------
    def read(self, timeout_s: float) -> list[p.Frame | IncomingRequest]:
        """Frames and service requests that arrived (waits at most ``timeout_s``)."""
        if not self._backlog:
            self._receive(timeout_s)
        out = list(self._backlog)
        self._backlog.clear()
        return out

    def read_topic(self, topic: str, timeout_s: float) -> p.Frame:
        """The next frame on ``topic`` (waits at most ``timeout_s``).

        Frames on other topics and service requests that arrive meanwhile stay queued, in
        order, for :meth:`read` and later calls: a frame that came in the same read as the
        awaited one is not lost (the bridge sends a latched message and a newer one back to
        back when a headset subscribes).

        Raises :class:`HeadsetConnectionError` when nothing arrives on ``topic`` in time.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            for i, item in enumerate(self._backlog):
                if isinstance(item, p.Frame) and item.destination == topic:
                    del self._backlog[i]
                    return item
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise HeadsetConnectionError(f"nothing arrived on {topic!r} within {timeout_s} s")
            self._receive(min(remaining, 0.05))

    def _receive(self, timeout_s: float) -> None:
        sock = self._sock
        if sock is None:
            raise HeadsetConnectionError("not connected to the bridge")
        ready, _, _ = select.select([sock], [], [], max(0.0, timeout_s))
        if not ready:
            return
        try:
            data = sock.recv(1 << 16)
        except OSError as exc:
            self.close()
            raise HeadsetConnectionError(f"receiving from the bridge failed: {exc}") from None
        if not data:
            self.close()
            raise HeadsetConnectionError("the bridge closed the connection")
        try:
            frames = self._decoder.feed(data)
        except p.ProtocolError as exc:
            self.close()
            raise HeadsetConnectionError(f"the bridge sent a malformed frame: {exc}") from None
        for frame in frames:
            self._dispatch(frame)

    def _dispatch(self, frame: p.Frame) -> None:
        if self._pending is not None and not frame.is_keepalive:
            is_request, srv_id = self._pending
            self._pending = None
            if is_request:
                self._backlog.append(IncomingRequest(srv_id, frame.destination, frame.payload))
            else:
                self._responses[srv_id] = frame.payload
            return
        if frame.is_keepalive:
            return
        if frame.destination == p.HANDSHAKE:
            self.handshake = p.parse_syscommand_params(frame)
            self._handshake_fresh = True
            return
        if frame.destination in (p.REQUEST, p.RESPONSE):
            srv_id = int(p.parse_syscommand_params(frame)["srv_id"])
            self._pending = (frame.destination == p.REQUEST, srv_id)
            return
        self._backlog.append(frame)


#: Subscription order matters for a client without a secret (each subscribe gets its latched
#: message at once): state first, the prompt last, so the prompt never refers to unseen state.
_SUBSCRIBE_ORDER = (
    hi.NEXT_SEQ_TOPIC,
    hi.CAMERA_TOPIC,
    hi.GROUND_TRUTH_TOPIC,
    hi.SKELETON_GRAPH_TOPIC,
    hi.SKELETON_MARKERS_TOPIC,
    hi.PROPOSAL_TOPIC,
    hi.PROPOSAL_MARKERS_TOPIC,
    hi.PATH_PREVIEW_TOPIC,
    hi.PROGRESS_TOPIC,
    hi.TREE_STATUS_TOPIC,
    hi.PROMPT_TOPIC,
)


class HeadsetSimulator:
    """Drives an :class:`OperatorModel` through a :class:`HeadsetClient`.

    Sequence numbers: the simulator declares a client id (``/foldtree/operator/client``) so
    that its seq space survives reconnects; the model counts from 0 and on the wire each
    decision carries ``base + model_seq`` where ``base`` is the first ``next_seq`` the bridge
    announced. Decisions stay in an unacknowledged list until ``next_seq`` passes them and are
    re-sent after a reconnect.

    Prompts: every decision is stamped with the id of the latest prompt handed to the model
    (the prompt the operator is looking at), as the app does.

    Prompt gating: through the relay, topics travel over DDS, which orders messages per topic
    only, so a prompt may overtake the skeleton or proposal it refers to. A prompt is therefore
    handed to the model only once the skeleton of its garment (the proposal of its step, the
    simulation's ground truth if any is sent) has arrived, or after ``prompt_hold_s``.
    """

    def __init__(
        self,
        model: OperatorModel,
        *,
        host: str = "127.0.0.1",
        port: int = 10000,
        secret: str | None = None,
        subscribe_camera: bool = True,
        backoff_s: tuple[float, float] = (0.05, 2.0),
        prompt_hold_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.model = model
        self.client = HeadsetClient(host, port, secret=secret)
        self.client_id = f"headset-sim-{uuid.uuid4().hex[:12]}"
        self._shown_prompt_id = 0
        self._subscribe_camera = subscribe_camera
        self._backoff_s = backoff_s
        self._clock = clock
        self._base: int | None = None
        self._acked_below = 0
        self._unacked: dict[int, Decision] = {}
        self._held: deque[Decision] = deque()
        # Re-send the unacknowledged decisions once per connection, on its first next_seq:
        # later next_seq messages may simply predate a decision still in flight.
        self._resend_pending = False
        self._lock = threading.Lock()
        self.decisions_sent = 0  # publishes, re-sends included
        self.decisions_resent = 0
        self.connects = 0
        self.errors: list[str] = []
        self.resend_errors: list[str] = []  # re-sends the bridge had already: expected
        self._prompt_hold_s = prompt_hold_s
        self._held_prompt: tuple[PromptUpdate, float] | None = None
        self._skeleton_garments: set[int] = set()
        self._truth_garments: set[int] = set()
        self._proposal_steps: set[tuple[int, int]] = set()
        model.attach(self._submit)

    # -- the model's submit function -------------------------------------------------------
    def _submit(self, decision: Decision) -> bool:
        with self._lock:
            if self._base is None:
                self._held.append(self._stamped(decision))
                return True
            wire = replace(self._stamped(decision), seq=self._base + decision.seq)
            self._unacked[wire.seq] = wire
        self._send_decision(wire)
        return True

    def _stamped(self, decision: Decision) -> Decision:
        if decision.prompt_id is not None:
            return decision
        return replace(decision, prompt_id=self._shown_prompt_id)

    def _send_decision(self, decision: Decision) -> None:
        if not self.client.connected:
            return  # re-sent after the reconnect
        try:
            topic, msg = hi.decision_to_message(decision)
        except InputError as exc:
            log.error("the operator model made a decision the headset cannot send: %s", exc)
            self.errors.append(str(exc))
            return
        try:
            self.client.publish(topic, msg)
            self.decisions_sent += 1
        except HeadsetConnectionError as exc:
            log.info("decision seq %d not sent yet (%s); will re-send", decision.seq, exc)

    # -- connection ------------------------------------------------------------------------
    def connect(self) -> None:
        c = self.client
        c.connect()
        self.connects += 1
        with self._lock:
            self._resend_pending = True
        for topic in (*hi.DECISION_TOPICS.values(), hi.CLIENT_TOPIC):
            c.register_publisher(topic, hi.TOPICS_BY_NAME[topic].message_name)
        from std_msgs.msg import String

        c.publish(hi.CLIENT_TOPIC, String(data=self.client_id))
        c.register_ros_service(hi.RESEND_STATE_SERVICE, "std_srvs/Trigger")
        c.register_unity_service(hi.PING_SERVICE, "std_srvs/Trigger")
        for topic in _SUBSCRIBE_ORDER:
            if topic == hi.CAMERA_TOPIC and not self._subscribe_camera:
                continue
            c.subscribe(topic, hi.TOPICS_BY_NAME[topic].message_name)
        log.info("headset-sim connected to %s:%d", c.host, c.port)

    def _on_next_seq(self, next_seq: int) -> None:
        with self._lock:
            self._acked_below = max(self._acked_below, next_seq)
            for seq in [s for s in self._unacked if s < next_seq]:
                del self._unacked[seq]
            first = self._base is None
            if first:
                self._base = next_seq
            held = list(self._held) if first else []
            self._held.clear()
            resend_now = self._resend_pending and not first
            self._resend_pending = False
            resend = sorted(self._unacked.values(), key=lambda d: d.seq) if resend_now else []
        for d in resend:
            self.decisions_resent += 1
            self._send_decision(d)
        for d in held:
            self._submit(d)

    def pump(self, timeout_s: float = 0.02) -> None:
        """Handle what arrived, tick the model, keep the link alive (one loop iteration)."""
        for item in self.client.read(timeout_s):
            if isinstance(item, IncomingRequest):
                self._answer(item)
            else:
                self._handle(item)
        self._release_prompt()
        self.model.tick(self._clock())
        self.client.keepalive_if_idle()

    def _answer(self, req: IncomingRequest) -> None:
        from std_srvs.srv import Trigger

        if req.service == hi.PING_SERVICE:
            self.client.respond(req, Trigger.Response(success=True, message=APP_NAME))
        else:
            log.warning("bridge called unknown headset service %r", req.service)

    def _handle(self, frame: p.Frame) -> None:
        topic = frame.destination
        if topic in (p.LOG, p.WARN, p.ERROR):
            text = str(p.parse_syscommand_params(frame).get("text", ""))
            level = {p.LOG: logging.INFO, p.WARN: logging.WARNING}.get(topic, logging.ERROR)
            log.log(level, "bridge says: %s", text)
            if topic == p.ERROR:
                (self.resend_errors if RESEND_REFUSAL in text else self.errors).append(text)
            return
        if frame.is_syscommand:
            return
        spec = hi.TOPICS_BY_NAME.get(topic)
        if spec is None:
            log.warning("message on unknown topic %r ignored", topic)
            return
        msg = hi.deserialize(frame.payload, hi.message_class(spec.message_name))
        if topic == hi.NEXT_SEQ_TOPIC:
            self._on_next_seq(int(msg.data))
            return
        update = hi.update_from_message(topic, msg)
        if update is not None:
            self._deliver(update)

    def _deliver(self, update: OperatorUpdate) -> None:
        if isinstance(update, PromptUpdate):
            self._held_prompt = (update, self._clock())
        else:
            if isinstance(update, SkeletonUpdate):
                self._skeleton_garments.add(update.garment_index)
            elif isinstance(update, GroundTruthUpdate):
                self._truth_garments.add(update.garment_index)
            elif isinstance(update, ProposalUpdate):
                self._proposal_steps.add((update.garment_index, update.step))
            self.model.on_update(update)
        self._release_prompt()

    def _prompt_ready(self, prompt: PromptUpdate) -> bool:
        g = prompt.garment_index
        if prompt.waiting_for is WaitingFor.NOTHING:
            return True
        if self._truth_garments and g not in self._truth_garments:
            return False
        if prompt.waiting_for is WaitingFor.PROPOSAL_DECISION:
            return (g, prompt.step) in self._proposal_steps
        if prompt.waiting_for is WaitingFor.NEW_PLAN:
            return True  # also follows a failed skeleton extraction, when none is sent
        return g in self._skeleton_garments

    def _release_prompt(self) -> None:
        if self._held_prompt is None:
            return
        prompt, since = self._held_prompt
        if not self._prompt_ready(prompt):
            if self._clock() - since < self._prompt_hold_s:
                return
            log.info("prompt %s: its state did not arrive; handing it over anyway", prompt)
        self._held_prompt = None
        self._shown_prompt_id = prompt.prompt_id
        self.model.on_update(prompt)

    def run(
        self,
        *,
        stop: threading.Event | None = None,
        give_up_after_s: float | None = None,
    ) -> bool:
        """Run until ``stop`` is set (returns True) or the bridge stayed unreachable for
        ``give_up_after_s`` (returns False)."""
        stop = stop or threading.Event()
        backoff = self._backoff_s[0]
        down_since: float | None = None
        while not stop.is_set():
            if not self.model.wants_connection:
                if self.client.connected:
                    log.info("operator model disconnects the headset")
                    self.client.close()
                self.model.tick(self._clock())
                stop.wait(0.01)
                continue
            if not self.client.connected:
                try:
                    self.connect()
                    backoff, down_since = self._backoff_s[0], None
                except HeadsetConnectionError as exc:
                    now = time.monotonic()
                    down_since = now if down_since is None else down_since
                    if give_up_after_s is not None and now - down_since > give_up_after_s:
                        log.info("bridge unreachable for %.1f s; giving up", now - down_since)
                        return False
                    log.debug("%s; retrying in %.2f s", exc, backoff)
                    stop.wait(backoff)
                    backoff = min(backoff * 2, self._backoff_s[1])
                    continue
            try:
                self.pump()
            except HeadsetConnectionError as exc:
                log.info("headset link lost: %s", exc)
                self.client.close()
            except InputError as exc:
                log.warning("bad message from the bridge: %s", exc)
        self.client.close()
        return True
