"""The small values the folding tree keeps on its blackboard.

Why here and not in the behaviours: the waits, the proposal leaf, the motion leaf and the report
all speak about the same things (the garment being folded, the action shown to the operator,
what was executed), so the values live in one module that imports nothing of py_trees.

Pixel coordinates are ``(x, y)`` [px], x to the right, y down.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from baxter.backend import LIFT_HEIGHT_RANGE_TEXT, GarmentLayout, lift_height_in_range
from plans.dialogue import ProposalUpdate
from skeleton.errors import InputError
from skeleton.garment_classes import GarmentClass
from skeleton.graph import XY, SkeletonGraph

ActionSource = Literal["proposal", "operator", "new_plan"]


@dataclass(frozen=True, kw_only=True)
class GarmentJob(GarmentLayout):
    """One garment placed in front of the robot ("for every garment in class"): the garment a
    simulated stage lays (the :class:`~baxter.backend.GarmentLayout` fields; a real stage
    ignores them) and its place in the run.

    ``index`` counts garments over the whole run (it is the ``garment_index`` of every update);
    ``item`` names the physical item (Table I's "purple", "pois"), ``repeat`` its repetition.
    """

    index: int
    item: str
    repeat: int

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.index < 0 or self.repeat < 0:
            raise InputError(
                f"garment job index/repeat must be >= 0, got {self.index}/{self.repeat}"
            )

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "item": self.item,
            "repeat": self.repeat,
            "garment_class": self.garment_class.value,
            "seed": self.seed,
            "size_scale": self.size_scale,
            "colour_rgb": list(self.colour_rgb) if self.colour_rgb else None,
            "pattern": self.pattern,
            "rotation_deg": self.rotation_deg,
        }

    @classmethod
    def from_json_dict(cls, doc: dict[str, Any]) -> GarmentJob:
        """The inverse of :meth:`to_json_dict` (raises ``KeyError``/``ValueError``/``TypeError``
        on a malformed document; callers say which file)."""
        rgb = doc.get("colour_rgb")
        return cls(
            index=int(doc["index"]),
            item=str(doc["item"]),
            repeat=int(doc["repeat"]),
            garment_class=GarmentClass(doc["garment_class"]),
            seed=int(doc.get("seed", 0)),
            size_scale=float(doc.get("size_scale", 1.0)),
            colour_rgb=None if rgb is None else (int(rgb[0]), int(rgb[1]), int(rgb[2])),
            pattern=doc.get("pattern"),
            rotation_deg=None if doc.get("rotation_deg") is None else float(doc["rotation_deg"]),
        )


@dataclass(frozen=True)
class ShownAction:
    """A pick-lift-place action as shown to the operator and executed by the robot.

    ``pick_node``/``place_node`` are skeleton node ids, ``None`` when the operator placed the
    point off the skeleton; ``pick_xy``/``place_xy`` [px] are always the points the robot uses.
    """

    step: int
    pick_node: int | None
    place_node: int | None
    pick_xy: XY
    place_xy: XY
    lift_height_m: float
    confidence: float = 1.0
    source: ActionSource = "proposal"

    def __post_init__(self) -> None:
        if not lift_height_in_range(self.lift_height_m):
            raise InputError(
                f"lift height {self.lift_height_m!r} m is outside {LIFT_HEIGHT_RANGE_TEXT}; give "
                "the height of the middle node above the table in metres"
            )

    def to_update(self, garment_index: int) -> ProposalUpdate:
        return ProposalUpdate(
            garment_index=garment_index,
            step=self.step,
            pick_node=-1 if self.pick_node is None else self.pick_node,
            place_node=-1 if self.place_node is None else self.place_node,
            pick_xy=self.pick_xy,
            place_xy=self.place_xy,
            lift_height_m=self.lift_height_m,
            confidence=self.confidence,
            source="proposal" if self.source == "proposal" else "operator",
        )

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "pick": {"node": self.pick_node, "xy": list(self.pick_xy)},
            "place": {"node": self.place_node, "xy": list(self.place_xy)},
            "lift_height_m": self.lift_height_m,
            "confidence": self.confidence,
            "source": self.source,
        }

    @classmethod
    def from_json_dict(cls, doc: dict[str, Any]) -> ShownAction:
        """The inverse of :meth:`to_json_dict`."""
        source = doc.get("source", "proposal")
        if source not in ("proposal", "operator", "new_plan"):
            raise ValueError(f"unknown action source {source!r}")

        def node(end: dict[str, Any]) -> int | None:
            return None if end.get("node") is None else int(end["node"])

        def xy(end: dict[str, Any]) -> XY:
            x, y = end["xy"]
            return (float(x), float(y))

        return cls(
            step=int(doc["step"]),
            pick_node=node(doc["pick"]),
            place_node=node(doc["place"]),
            pick_xy=xy(doc["pick"]),
            place_xy=xy(doc["place"]),
            lift_height_m=float(doc["lift_height_m"]),
            confidence=float(doc.get("confidence", 1.0)),
            source=source,
        )


@dataclass(frozen=True)
class ExecutedAction:
    """What the robot did with one action.

    ``completed``: the motion ran to its end. ``failure``: why the fold is an *execution
    failure* ("" when it is not): it could not be planned, grasped nothing or dropped the
    cloth, or folded it far from the ideal fold. ``error``: what went wrong, for the record (a
    failure, or the operator's stop). ``fold_iou``: the fold's silhouette IoU with its ideal
    geometric fold (:mod:`baxter.fold_fidelity`; ``None`` where the backend cannot see the
    cloth).
    Only a completed fold without a failure counts as executed (:attr:`executed`); a fold the
    operator stopped is neither executed nor a failure.
    """

    action: ShownAction
    completed: bool
    arm: str = ""
    duration_s: float = 0.0
    wall_time_s: float = 0.0
    error: str = ""
    failure: str = ""
    fold_iou: float | None = None

    @property
    def executed(self) -> bool:
        return self.completed and not self.failure

    def to_json_dict(self) -> dict[str, Any]:
        return {
            **self.action.to_json_dict(),
            "completed": self.completed,
            "executed": self.executed,
            "execution_failure": self.failure,
            "arm": self.arm,
            "trajectory_duration_s": self.duration_s,
            "wall_time_s": self.wall_time_s,
            "error": self.error,
            "fold_iou": self.fold_iou,
        }

    @classmethod
    def from_json_dict(cls, doc: dict[str, Any]) -> ExecutedAction:
        """The inverse of :meth:`to_json_dict`."""
        return cls(
            action=ShownAction.from_json_dict(doc),
            completed=bool(doc["completed"]),
            arm=str(doc.get("arm", "")),
            duration_s=float(doc.get("trajectory_duration_s", 0.0)),
            wall_time_s=float(doc.get("wall_time_s", 0.0)),
            error=str(doc.get("error", "")),
            failure=str(doc.get("execution_failure", "")),
            fold_iou=None if doc.get("fold_iou") is None else float(doc["fold_iou"]),
        )


@dataclass
class GarmentTally:
    """Mutable record of the garment being folded (only the tree's thread touches it)."""

    job: GarmentJob
    plan_steps: int
    started_s: float
    representation_accepted: bool | None = None
    proposals_shown: int = 0
    proposal_errors: int = 0
    executed: list[ExecutedAction] = field(default_factory=list)
    new_plan: list[ShownAction] = field(default_factory=list)
    skeleton_error: str = ""
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class GarmentOutcome:
    """A finished garment: Table I counts plus what was executed.

    Counting follows the paper: a representation error makes every proposal of that repetition
    wrong (the operator redefined the whole plan); otherwise a proposal is right when the operator
    sent it to the robot unchanged.

    ``stopped`` marks the garment the operator's STOP interrupted: its folds so far are kept
    (the user wants to see where the cloth was left) but its counts are incomplete, so reports
    leave it out of the accuracies.
    """

    job: GarmentJob
    plan_steps: int
    representation_accepted: bool
    proposal_errors: int
    executed: tuple[ExecutedAction, ...]
    duration_s: float
    skeleton_error: str = ""
    new_plan: tuple[ShownAction, ...] = ()
    skeleton: SkeletonGraph | None = field(default=None, repr=False, compare=False)
    before_image: np.ndarray | None = field(default=None, repr=False, compare=False)
    after_image: np.ndarray | None = field(default=None, repr=False, compare=False)
    stopped: bool = False

    @classmethod
    def interrupted(
        cls,
        tally: GarmentTally,
        *,
        now_s: float,
        skeleton: SkeletonGraph | None = None,
        before_image: np.ndarray | None = None,
    ) -> GarmentOutcome:
        """The outcome of the garment a STOP interrupted, from its tally so far."""
        return cls(
            job=tally.job,
            plan_steps=tally.plan_steps,
            representation_accepted=bool(tally.representation_accepted),
            proposal_errors=tally.proposal_errors,
            executed=tuple(tally.executed),
            duration_s=max(0.0, now_s - tally.started_s),
            skeleton_error=tally.skeleton_error,
            new_plan=tuple(tally.new_plan),
            skeleton=skeleton,
            before_image=before_image,
            stopped=True,
        )

    def without_images(self) -> GarmentOutcome:
        """The counts and actions only (no skeleton, no images): what a run keeps of every
        garment once its files are written, so that its memory does not grow with two camera
        images per garment."""
        return replace(self, skeleton=None, before_image=None, after_image=None)

    @property
    def proposals_correct(self) -> int:
        if not self.representation_accepted:
            return 0
        return self.plan_steps - self.proposal_errors

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "job": self.job.to_json_dict(),
            "plan_steps": self.plan_steps,
            "representation_accepted": self.representation_accepted,
            "representation_error": not self.representation_accepted,
            "proposal_errors": self.proposal_errors,
            "proposals_correct": self.proposals_correct,
            "duration_s": self.duration_s,
            "skeleton_error": self.skeleton_error,
            "executed": [e.to_json_dict() for e in self.executed],
            "new_plan": [a.to_json_dict() for a in self.new_plan],
            "stopped": self.stopped,
        }

    @classmethod
    def from_json_dict(cls, doc: dict[str, Any]) -> GarmentOutcome:
        """The counts and actions of a ``result.json`` (:meth:`to_json_dict`); the skeleton and
        the images are not part of it (``None``). Used to continue a run
        (``foldtree run --resume``), whose report counts the garments finished before."""
        return cls(
            job=GarmentJob.from_json_dict(doc["job"]),
            plan_steps=int(doc["plan_steps"]),
            representation_accepted=bool(doc["representation_accepted"]),
            proposal_errors=int(doc["proposal_errors"]),
            executed=tuple(ExecutedAction.from_json_dict(e) for e in doc.get("executed", [])),
            duration_s=float(doc.get("duration_s", 0.0)),
            skeleton_error=str(doc.get("skeleton_error", "")),
            new_plan=tuple(ShownAction.from_json_dict(a) for a in doc.get("new_plan", [])),
            stopped=bool(doc.get("stopped", False)),
        )
