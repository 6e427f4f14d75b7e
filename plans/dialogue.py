"""What the tree and its operator say to each other: the operator's decisions and what the
operator is shown (skeletons, proposals, progress, prompts).

Why here, below the tree's leaves: the same vocabulary is spoken by the leaves that wait on the
operator (``behaviours``), by the headset's wire protocol (``vr_bridge``) and by the simulated
operators (``plans.operators``); none of them may depend on another to speak it. How the
words travel (queues, threads, sockets) is the channel's business
(``behaviours.operator_channel``).
"""

from __future__ import annotations

import itertools
import secrets
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Final

import numpy as np

from skeleton.errors import InputError
from skeleton.graph import XY, SkeletonGraph


class DecisionKind(StrEnum):
    """What the operator can do (the buttons of the paper's interface)."""

    ACCEPT_REPRESENTATION = "accept_representation"
    REJECT_REPRESENTATION = "reject_representation"
    MOVE_NODE = "move_node"  # node_id, xy
    PROPOSE_ACTION = "propose_action"  # ask the robot for the next proposal
    SEND_ACTION_TO_ROBOT = "send_action_to_robot"  # accept the displayed (proposed/defined) action
    RESET_ACTION = "reset_action"  # reject the proposal: the operator will define it
    DEFINE_ACTION = "define_action"  # pick_node, place_node, lift_height_m (+ optional xy)
    SET_LIFT_HEIGHT = "set_lift_height"  # lift_height_m of the displayed action (middle node)
    ADD_ACTION_TO_PLAN = "add_action_to_plan"  # append the defined action to the plan being built
    SAVE_PLAN = "save_plan"  # the new plan is complete (representation-error branch)
    STOP = "stop"  # stop the robot now (brakes smoothly) and halt the run
    GARMENT_PLACED = "garment_placed"  # a person laid the garment on the table (a real cell)


@dataclass(frozen=True)
class Decision:
    """One operator event. Unused fields stay ``None``.

    ``pick_xy``/``place_xy`` [px] override the node positions when the operator placed a point
    off the skeleton.

    ``prompt_id`` names the :class:`PromptUpdate` the decision answers: a wait accepts only
    decisions for the prompt it showed (STOP answers none and is always accepted). ``None``
    marks a decision the tree itself carried over from the wait it answered to the next one
    (Propose Action while the representation is shown); channels never deliver ``None``.
    ``source`` is the transport's name for who sent it (a headset connection), so that a
    refusal reaches the sender; it is not part of the decision's value. Neither is recorded
    in a decision file (:meth:`to_json_dict`): a replay answers the prompts of its own run.
    """

    kind: DecisionKind
    seq: int
    node_id: int | None = None
    xy: XY | None = None
    pick_node: int | None = None
    place_node: int | None = None
    pick_xy: XY | None = None
    place_xy: XY | None = None
    lift_height_m: float | None = None
    prompt_id: int | None = field(default=None, compare=False)
    source: int | None = field(default=None, compare=False)

    def to_json_dict(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"kind": self.kind.value, "seq": self.seq}
        for name in (
            "node_id",
            "xy",
            "pick_node",
            "place_node",
            "pick_xy",
            "place_xy",
            "lift_height_m",
        ):
            value = getattr(self, name)
            if value is not None:
                doc[name] = list(value) if isinstance(value, tuple) else value
        return doc

    @staticmethod
    def from_json_dict(doc: dict[str, Any]) -> Decision:
        try:
            kind = DecisionKind(doc["kind"])
        except KeyError:
            raise InputError("decision is missing the field 'kind'") from None
        except ValueError:
            valid = ", ".join(k.value for k in DecisionKind)
            raise InputError(f"decision kind {doc['kind']!r} is not one of: {valid}") from None

        def xy(name: str) -> XY | None:
            v = doc.get(name)
            if v is None:
                return None
            if not (isinstance(v, list | tuple) and len(v) == 2):
                raise InputError(f"decision field {name!r} must be [x, y], got {v!r}")
            return (float(v[0]), float(v[1]))

        def opt_int(name: str) -> int | None:
            v = doc.get(name)
            if v is None:
                return None
            if isinstance(v, bool) or not isinstance(v, int):
                raise InputError(f"decision field {name!r} must be an integer, got {v!r}")
            return v

        seq = doc.get("seq")
        if isinstance(seq, bool) or not isinstance(seq, int):
            raise InputError(f"decision field 'seq' must be an integer, got {seq!r}")
        lift = doc.get("lift_height_m")
        if lift is not None and not isinstance(lift, int | float):
            raise InputError(f"decision field 'lift_height_m' must be a number, got {lift!r}")
        return Decision(
            kind=kind,
            seq=seq,
            node_id=opt_int("node_id"),
            xy=xy("xy"),
            pick_node=opt_int("pick_node"),
            place_node=opt_int("place_node"),
            pick_xy=xy("pick_xy"),
            place_xy=xy("place_xy"),
            lift_height_m=None if lift is None else float(lift),
        )


# -- what the operator is shown ---------------------------------------------------------------


@dataclass(frozen=True)
class SkeletonUpdate:
    garment_index: int
    skeleton: SkeletonGraph


@dataclass(frozen=True)
class ProposalUpdate:
    """An action shown to the operator (proposed by the robot or defined by the operator)."""

    garment_index: int
    step: int
    pick_node: int
    place_node: int
    pick_xy: XY
    place_xy: XY
    lift_height_m: float
    confidence: float
    source: str = "proposal"  # "proposal" | "operator"


@dataclass(frozen=True)
class PathPreviewUpdate:
    """The planned gripper path of the action shown, before the operator sends it (the
    paper's trajectory preview): the planner's own path, in the image [px] and above the
    table [m], sampled evenly in time.

    ``step``, ``pick_xy``, ``place_xy`` and ``lift_height_m`` name the action it belongs to
    (a view drops the preview of an action no longer shown); ``phases`` tells the approach
    from where the arm is from the fold itself. ``reachable`` is False, with
    ``reason``, when the planner cannot reach the action (the path is then empty).
    """

    garment_index: int
    step: int
    pick_xy: XY
    place_xy: XY
    lift_height_m: float
    arm: str
    duration_s: float
    path_xy: tuple[XY, ...]
    height_m: tuple[float, ...]
    phases: tuple[str, ...] = ()  # of each sample: approach, descend, grasp, lift, lower, ...
    reachable: bool = True
    reason: str = ""

    def to_json_dict(self) -> dict[str, Any]:
        """The document the headset, the console and the episodes get (rounded to what a
        view can show: 0.1 px, 0.1 mm)."""
        return {
            "garment_index": self.garment_index,
            "step": self.step,
            "pick_xy": [round(float(c), 2) for c in self.pick_xy],
            "place_xy": [round(float(c), 2) for c in self.place_xy],
            "lift_height_m": self.lift_height_m,
            "arm": self.arm,
            "duration_s": round(self.duration_s, 3),
            "path_xy": [[round(float(x), 1), round(float(y), 1)] for x, y in self.path_xy],
            "height_m": [round(h, 4) for h in self.height_m],
            "phases": list(self.phases),
            "reachable": self.reachable,
            "reason": self.reason,
        }

    @classmethod
    def from_json_dict(cls, doc: Mapping[str, Any]) -> PathPreviewUpdate:
        """The preview of :meth:`to_json_dict` (the headset's side)."""

        def xy(v: Any) -> XY:
            return (float(v[0]), float(v[1]))

        return cls(
            garment_index=int(doc["garment_index"]),
            step=int(doc["step"]),
            pick_xy=xy(doc["pick_xy"]),
            place_xy=xy(doc["place_xy"]),
            lift_height_m=float(doc["lift_height_m"]),
            arm=str(doc["arm"]),
            duration_s=float(doc["duration_s"]),
            path_xy=tuple(xy(p) for p in doc["path_xy"]),
            height_m=tuple(float(h) for h in doc["height_m"]),
            phases=tuple(str(p) for p in doc.get("phases", ())),
            reachable=bool(doc["reachable"]),
            reason=str(doc["reason"]),
        )


@dataclass(frozen=True)
class ProgressUpdate:
    garment_index: int
    step: int
    phase: str  # e.g. "planning", "pre_grasp", "grasp", "lift", "place", "release", "done"
    fraction: float  # 0..1 of the current action


@dataclass(frozen=True)
class CameraImageUpdate:
    image_rgb: np.ndarray = field(repr=False)  # (H, W, 3) uint8
    stamp_s: float


@dataclass(frozen=True)
class TreeStatusUpdate:
    """The tree's state: ``tip`` is the running leaf, ``ascii`` the py_trees unicode tree."""

    status: str
    tip: str
    feedback: str
    ascii: str = ""


class WaitingFor(StrEnum):
    """What the tree is waiting for from the operator right now."""

    REPRESENTATION = "representation"  # accept/reject the skeleton (moving nodes allowed)
    PROPOSE_REQUEST = "propose_request"  # press "Propose Action" (moving nodes allowed)
    PROPOSAL_DECISION = "proposal_decision"  # send the shown action to the robot, or reset it
    OPERATOR_ACTION = "operator_action"  # define an action (after a reset), then send it
    NEW_PLAN = "new_plan"  # representation rejected: define actions, add to plan, save plan
    GARMENT_PLACED = "garment_placed"  # lay the garment on the table, then confirm (a real cell)
    NOTHING = "nothing"  # the robot is busy or the run is over


@dataclass(frozen=True)
class PromptUpdate:
    """Tells the operator which decision the tree waits for (drives UIs and scripted
    operators alike).

    ``attempt`` is 0 for a wait's first prompt and counts its prompts again (a reminder after
    a timeout, a reset while defining an action): an operator answers each
    ``(garment_index, step, waiting_for, attempt)`` once, so a prompt re-sent after a
    reconnect (same attempt) is not answered twice, and a prompt again (next attempt) is.
    """

    garment_index: int
    step: int
    waiting_for: WaitingFor
    message: str = ""
    prompt_id: int = 0  # what decisions answering this prompt name; 0 = answers nothing
    attempt: int = 0


#: Prompt ids stay below 2**53 so that a headset can send them as exact doubles.
MAX_PROMPT_ID: Final = 2**53 - 1
_COUNTER_BITS: Final = 21


class PromptIds:
    """Allocates prompt ids that no other run uses: a random session number in the high bits,
    a counter in the low ones. Why random: a decision made for a prompt of an earlier run (a
    relay that replays, a headset that re-sends) must never match a prompt of this one."""

    def __init__(self, session: int | None = None) -> None:
        self.session = secrets.randbits(52 - _COUNTER_BITS) | 1 if session is None else session
        if not 0 < self.session < 2 ** (53 - _COUNTER_BITS):
            raise InputError(f"prompt session {session!r} is out of range")
        self._counter = itertools.count(1)
        self._lock = threading.Lock()

    def next(self) -> int:
        with self._lock:
            n = next(self._counter) % (1 << _COUNTER_BITS) or next(self._counter)
        return (self.session << _COUNTER_BITS) | n


@dataclass(frozen=True)
class GroundTruthUpdate:
    """Simulation only: where the garment's semantic parts really are in the camera image
    [px]. A scripted operator plays the human who sees the garment; a real run never sends it."""

    garment_index: int
    garment_class: str
    points_xy: dict[str, XY]


OperatorUpdate = (
    SkeletonUpdate
    | ProposalUpdate
    | PathPreviewUpdate
    | ProgressUpdate
    | CameraImageUpdate
    | TreeStatusUpdate
    | PromptUpdate
    | GroundTruthUpdate
)
