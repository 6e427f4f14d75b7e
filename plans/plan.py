"""Folding plans: the sequence of pick-place actions a user defines once per garment class.

A plan is defined on the *node ids* of one reference skeleton (the paper's section III-B): the
user picks a pick node and a place node and raises or lowers the "middle node" between them,
which is the lift height of the trajectory. Storing node ids rather than pixels is what lets a
plan be replicated on other garments of the same class (:mod:`plans.proposal`). The reference
skeleton itself is stored inside the plan so that a proposal can compare the new garment's
skeleton with the one the plan was made on, not just its node numbering.

Optional offsets move a pick or place point away from its node, in the garment's own frame
(:class:`skeleton.graph.GarmentFrame`: dimensionless ``(u, v)``, ``u`` left-to-right, ``v`` up,
in units of the garment size), so that "the hem, a bit to the left" survives rotation and
rescaling of the next garment.

Plans are versioned JSON documents (``"schema": "foldtree.plan/1"``), written atomically and
validated on load with messages that name the file, the field and the bad value.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import stat
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal, cast

from baxter.backend import LIFT_HEIGHT_RANGE_TEXT, lift_height_in_range
from plans.json_text import parse_json
from skeleton.errors import SchemaError
from skeleton.garment_classes import GarmentClass
from skeleton.graph import SkeletonGraph

SCHEMA = "foldtree.plan/1"

#: The middle node's height above the table [m] of an action that gives none: a plan file's
#: action without ``lift_height_m``, ``foldtree plan new --action PICK:PLACE``, an operator's
#: action that says no height where the plan has no step to take it from. The range every
#: lift height must be in is :data:`baxter.backend.MAX_LIFT_HEIGHT_M`'s.
DEFAULT_LIFT_HEIGHT_M = 0.10
#: The most actions a plan may have: a garment is folded in a handful (the paper's plans have
#: 2-4); more is a broken file or a runaway script, not a plan.
MAX_PLAN_ACTIONS = 64
#: The largest plan file read [bytes]: the reference skeleton dominates, a few kB.
MAX_PLAN_FILE_BYTES = 1_000_000
#: Largest offset magnitude per axis, in garment sizes: anything larger leaves the garment.
MAX_OFFSET_UV = 1.0

Arm = Literal["left", "right"]
_ARMS: tuple[str, ...] = ("left", "right")
UV = tuple[float, float]

_ACTION_FIELDS = frozenset(
    {"pick_node", "place_node", "lift_height_m", "pick_offset_uv", "place_offset_uv", "arm"}
)
_PLAN_FIELDS = frozenset({"schema", "name", "created_utc", "garment_class", "actions", "reference"})


class PlanError(SchemaError):
    """A folding plan (a value, or a plan file) is invalid; the message names field and value."""


def _utc_now_iso() -> str:
    return datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def _check_node_id(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise PlanError(f"{name} = {value!r} must be an integer node id")
    if value < 0:
        raise PlanError(f"{name} = {value!r} must be a non-negative node id")
    return value


def _check_uv(name: str, value: object) -> UV:
    if not (isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2):
        raise PlanError(f"{name} = {value!r} must be a pair [u, v] of numbers")
    out = []
    for c in value:
        if isinstance(c, bool) or not isinstance(c, int | float) or not math.isfinite(c):
            raise PlanError(f"{name} = {value!r} must be a pair [u, v] of finite numbers")
        if abs(c) > MAX_OFFSET_UV:
            raise PlanError(
                f"{name} = {value!r}: each component must be within ±{MAX_OFFSET_UV} garment sizes"
            )
        out.append(float(c))
    return (out[0], out[1])


@dataclass(frozen=True)
class FoldAction:
    """One pick-place fold defined on the node ids of a skeleton.

    Parameters
    ----------
    pick_node, place_node
        Node ids of the skeleton the action is defined on.
    lift_height_m
        Height of the middle node of the trajectory above the table [m], ``0 < h <= 0.5``.
    pick_offset_uv, place_offset_uv
        Offsets of the pick/place points from their nodes in the garment frame
        (dimensionless, garment sizes; ``u`` to the garment's right, ``v`` up).
    arm
        The Baxter arm to use, or ``None`` to let the executor choose.
    """

    pick_node: int
    place_node: int
    lift_height_m: float = DEFAULT_LIFT_HEIGHT_M
    pick_offset_uv: UV = (0.0, 0.0)
    place_offset_uv: UV = (0.0, 0.0)
    arm: Arm | None = None

    def __post_init__(self) -> None:
        _check_node_id("pick_node", self.pick_node)
        _check_node_id("place_node", self.place_node)
        h = self.lift_height_m
        if isinstance(h, bool) or not isinstance(h, int | float) or not math.isfinite(h):
            raise PlanError(f"lift_height_m = {h!r} must be a finite number [m]")
        if not lift_height_in_range(h):
            raise PlanError(f"lift_height_m = {h!r} must be in {LIFT_HEIGHT_RANGE_TEXT}")
        object.__setattr__(self, "lift_height_m", float(h))
        object.__setattr__(self, "pick_offset_uv", _check_uv("pick_offset_uv", self.pick_offset_uv))
        object.__setattr__(
            self, "place_offset_uv", _check_uv("place_offset_uv", self.place_offset_uv)
        )
        if self.arm is not None and self.arm not in _ARMS:
            raise PlanError(f"arm = {self.arm!r} must be one of {_ARMS} or null")
        if self.pick_node == self.place_node and self.pick_offset_uv == self.place_offset_uv:
            raise PlanError(
                f"pick_node = place_node = {self.pick_node} with equal offsets: the action "
                "would not move the cloth"
            )

    # -- serialization -------------------------------------------------------------------
    def to_json_dict(self) -> dict[str, Any]:
        return {
            "pick_node": self.pick_node,
            "place_node": self.place_node,
            "lift_height_m": self.lift_height_m,
            "pick_offset_uv": list(self.pick_offset_uv),
            "place_offset_uv": list(self.place_offset_uv),
            "arm": self.arm,
        }

    @staticmethod
    def from_json_dict(doc: object) -> FoldAction:
        """Parse one action; errors name the field relative to the action (``pick_node``)."""
        if not isinstance(doc, Mapping):
            raise PlanError(f"= {doc!r} must be an object with pick_node and place_node")
        unknown = sorted(set(doc) - _ACTION_FIELDS)
        if unknown:
            raise PlanError(f"has unknown field(s) {unknown}; valid: {sorted(_ACTION_FIELDS)}")
        for required in ("pick_node", "place_node"):
            if required not in doc:
                raise PlanError(f"is missing the field {required!r}")
        return FoldAction(
            pick_node=doc["pick_node"],
            place_node=doc["place_node"],
            lift_height_m=doc.get("lift_height_m", DEFAULT_LIFT_HEIGHT_M),
            pick_offset_uv=doc.get("pick_offset_uv", (0.0, 0.0)),
            place_offset_uv=doc.get("place_offset_uv", (0.0, 0.0)),
            arm=doc.get("arm"),
        )


@dataclass(frozen=True)
class FoldingPlan:
    """A sequence of fold actions for one garment class, defined on a reference skeleton.

    ``created_utc`` is an ISO-8601 UTC time stamp (``2026-12-13T05:00:00Z``); use
    :meth:`create` to stamp it now. An empty ``actions`` tuple is a valid plan under
    construction (the operator adds actions one by one); executors should refuse to run it.
    """

    garment_class: GarmentClass
    reference: SkeletonGraph = field(repr=False)
    actions: tuple[FoldAction, ...]
    name: str = ""
    created_utc: str = ""

    def __post_init__(self) -> None:
        try:
            gc = GarmentClass(self.garment_class)
        except ValueError:
            valid = ", ".join(c.value for c in GarmentClass)
            raise PlanError(
                f"garment_class = {self.garment_class!r} is not one of: {valid}"
            ) from None
        object.__setattr__(self, "garment_class", gc)
        if not isinstance(self.reference, SkeletonGraph):
            raise PlanError(f"reference = {type(self.reference).__name__} is not a SkeletonGraph")
        ref_class = self.reference.garment_class
        if ref_class is not None and ref_class != gc:
            raise PlanError(
                f"reference.garment_class = {ref_class.value!r} differs from "
                f"garment_class = {gc.value!r}"
            )
        object.__setattr__(self, "actions", tuple(self.actions))
        if len(self.actions) > MAX_PLAN_ACTIONS:
            raise PlanError(
                f"actions: {len(self.actions)} actions; a plan has at most {MAX_PLAN_ACTIONS}"
            )
        n = len(self.reference.nodes)
        for i, a in enumerate(self.actions):
            if not isinstance(a, FoldAction):
                raise PlanError(f"actions[{i}] = {a!r} is not a FoldAction")
            for name in ("pick_node", "place_node"):
                node_id = getattr(a, name)
                if node_id >= n:
                    raise PlanError(
                        f"actions[{i}].{name} = {node_id} is not a node of the reference "
                        f"skeleton (nodes 0..{n - 1})"
                    )
        if not isinstance(self.name, str):
            raise PlanError(f"name = {self.name!r} must be a string")
        if not isinstance(self.created_utc, str):
            raise PlanError(f"created_utc = {self.created_utc!r} must be an ISO-8601 string")
        if self.created_utc:
            try:
                datetime.fromisoformat(self.created_utc)
            except ValueError:
                raise PlanError(
                    f"created_utc = {self.created_utc!r} is not an ISO-8601 time stamp"
                ) from None

    @staticmethod
    def create(
        garment_class: GarmentClass,
        reference: SkeletonGraph,
        actions: Sequence[FoldAction],
        *,
        name: str = "",
        now_utc: datetime | None = None,
    ) -> FoldingPlan:
        """A plan stamped with ``now_utc`` (default: the current time)."""
        stamp = (
            _utc_now_iso()
            if now_utc is None
            else now_utc.astimezone(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")
        )
        return FoldingPlan(garment_class, reference, tuple(actions), name=name, created_utc=stamp)

    def with_action(self, action: FoldAction) -> FoldingPlan:
        """The operator's "Add Action to Plan": a new plan with ``action`` appended."""
        return FoldingPlan(
            self.garment_class,
            self.reference,
            (*self.actions, action),
            name=self.name,
            created_utc=self.created_utc,
        )

    def used_nodes(self) -> tuple[int, ...]:
        """Sorted ids of the reference nodes that some action picks or places at."""
        return tuple(sorted({n for a in self.actions for n in (a.pick_node, a.place_node)}))

    def content_sha256(self) -> str:
        """A hex digest of what the plan does: its class, actions and reference skeleton (not
        its name or time stamp), so that two runs can tell whether they replicate the same
        plan whatever its file is called."""
        doc = self.to_json_dict()
        content = {k: doc[k] for k in ("garment_class", "actions", "reference")}
        text = json.dumps(content, sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    # -- serialization -------------------------------------------------------------------
    def to_json_dict(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA,
            "name": self.name,
            "created_utc": self.created_utc,
            "garment_class": self.garment_class.value,
            "actions": [a.to_json_dict() for a in self.actions],
            "reference": self.reference.to_json_dict(),
        }

    @staticmethod
    def from_json_dict(doc: object) -> FoldingPlan:
        """Inverse of :meth:`to_json_dict`; raises :class:`PlanError` naming field and value."""
        if not isinstance(doc, Mapping):
            raise PlanError(f"the document must be a JSON object, got {type(doc).__name__}")
        schema = doc.get("schema")
        if schema != SCHEMA:
            raise PlanError(f"schema = {schema!r} is not {SCHEMA!r}")
        unknown = sorted(set(doc) - _PLAN_FIELDS)
        if unknown:
            raise PlanError(f"unknown field(s) {unknown}; valid: {sorted(_PLAN_FIELDS)}")
        for required in ("garment_class", "actions", "reference"):
            if required not in doc:
                raise PlanError(f"missing the field {required!r}")
        gc_name = doc["garment_class"]
        try:
            gc = GarmentClass(gc_name)
        except (ValueError, TypeError):
            valid = ", ".join(c.value for c in GarmentClass)
            raise PlanError(f"garment_class = {gc_name!r} is not one of: {valid}") from None
        ref_doc = doc["reference"]
        if not isinstance(ref_doc, Mapping):
            raise PlanError(f"reference = {ref_doc!r} must be a skeleton object")
        try:
            reference = SkeletonGraph.from_json_dict(ref_doc)
        except SchemaError as exc:
            raise PlanError(f"reference: {exc}") from None
        raw_actions = doc["actions"]
        if not isinstance(raw_actions, list):
            raise PlanError(f"actions = {raw_actions!r} must be a list of actions")
        actions = []
        for i, raw in enumerate(raw_actions):
            try:
                actions.append(FoldAction.from_json_dict(raw))
            except PlanError as exc:
                msg = str(exc)
                sep = "." if msg.split(" ", 1)[0] in _ACTION_FIELDS else " "
                raise PlanError(f"actions[{i}]{sep}{msg}") from None
        name = doc.get("name", "")
        created = doc.get("created_utc", "")
        return FoldingPlan(
            gc,
            reference,
            tuple(actions),
            name=cast(str, name),
            created_utc=cast(str, created),
        )


def plan_to_json(plan: FoldingPlan) -> str:
    """The plan document as text: one line per field and per action (readable and diffable),
    the reference skeleton on one line."""
    doc = plan.to_json_dict()
    lines = []
    for key, value in doc.items():
        if key == "actions":
            items = [f"  {json.dumps(a)}" for a in value]
            body = "[\n" + ",\n".join(items) + "\n ]" if items else "[]"
            lines.append(f' "actions": {body}')
        else:
            lines.append(f" {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def save_plan(plan: FoldingPlan, path: str | os.PathLike[str]) -> Path:
    """Write ``plan`` to ``path`` atomically.

    Why: a plan is the user's work from a VR session; a crash (or a full disk) while saving must
    never leave a half-written file or destroy the previous version. The document goes to a
    temporary file in the same directory (same file system, so the rename is atomic), is
    fsync'ed, and replaces ``path`` with :func:`os.replace`; the directory is fsync'ed too so
    the rename itself survives a power cut. On any failure the temporary file is removed and
    the old plan, if any, is left untouched.
    """
    target = Path(path)
    text = plan_to_json(plan)
    directory = target.parent if str(target.parent) else Path(".")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        # mkstemp creates the file private (0600); a plan is a shareable document, so keep an
        # existing file's permissions, or use the usual 0644.
        try:
            mode = stat.S_IMODE(os.stat(target).st_mode)
        except FileNotFoundError:
            mode = 0o644
        os.fchmod(fd, mode)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise
    with contextlib.suppress(OSError):  # not every platform/file system allows it
        dir_fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    return target


def load_plan(path: str | os.PathLike[str]) -> FoldingPlan:
    """Read and validate a plan file; every error message starts with the file name."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_PLAN_FILE_BYTES:
            raise PlanError(
                f"{p}: {size} bytes is larger than a plan file may be "
                f"({MAX_PLAN_FILE_BYTES} bytes; a plan of {MAX_PLAN_ACTIONS} actions on its "
                "reference skeleton takes a few tens of kB)"
            )
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PlanError(f"{p}: no such plan file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PlanError(f"{p}: cannot read the plan file: {exc}") from None
    try:
        doc = parse_json(text, source=str(p))
    except SchemaError as exc:
        raise PlanError(str(exc)) from None
    try:
        return FoldingPlan.from_json_dict(doc)
    except PlanError as exc:
        raise PlanError(f"{p}: {exc}") from None
