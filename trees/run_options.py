"""What a run of the main job is asked to do (:class:`RunOptions`) and what it did
(:class:`RunSummary`).

``foldtree run`` (:mod:`trees.run_cli`) and ``foldtree experiment table1``
(:mod:`trees.experiment`) build the options; :func:`trees.run.run_main_job` takes them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from behaviours.workflow_state import GarmentOutcome
from skeleton.errors import InputError
from skeleton.garment_classes import GarmentClass
from trees.algorithm1 import WaitTimeouts
from trees.episodes.options import RecordingOptions
from trees.garment_items import ItemSpec
from trees.report import ItemRow
from trees.run_watch import WatchOptions

if TYPE_CHECKING:
    from baxter.cell import Cell
    from plans.plan import FoldingPlan

BackendName = Literal["pybullet", "dry-run", "ros"]
BACKENDS: tuple[str, ...] = ("pybullet", "dry-run", "ros")
RunStatus = Literal["completed", "stopped", "interrupted", "failed"]


@dataclass
class RunOptions:
    """Everything ``foldtree run`` needs (see :mod:`trees.run_cli` for the flags)."""

    garment_class: GarmentClass
    plan: FoldingPlan
    out_dir: Path
    items: Sequence[ItemSpec]
    repeats: int = 1
    operator: str | None = "oracle"
    seed: int = 0
    backend: str = "pybullet"
    show_tree: bool | Literal["full", "compact"] = False
    headset: bool = False
    headset_relay: bool = False
    host: str = "127.0.0.1"
    port: int = 10000
    timeouts: WaitTimeouts | None = None
    tick_period_s: float = 0.005
    title: str = ""
    first_index: int = 0
    extra_report_rows: Sequence[ItemRow] = field(default_factory=tuple)
    resume: bool = False
    watch: WatchOptions = field(default_factory=WatchOptions)
    recording: RecordingOptions = field(default_factory=RecordingOptions)
    replay_anyway: bool = False
    #: the real cell (``--cell``): the ROS 2 robot, or the dry run behind its camera
    cell: Cell | None = None
    #: who confirms "garment placed" on a cell (``None``: the cell file's ``staging.confirm``)
    garment_placed: str | None = None

    @property
    def placement_mode(self) -> str:
        """How a garment laid on the cell is confirmed: operator, enter or auto."""
        if self.garment_placed is not None:
            return self.garment_placed
        return self.cell.staging.confirm if self.cell is not None else "operator"

    @property
    def plan_name(self) -> str:
        return self.plan.name or "plan"

    @property
    def operator_label(self) -> str:
        """Who operates, as the report and ``run.json`` name it."""
        if self.headset:
            return "headset"
        if self.headset_relay:
            return "headset (ROS 2 relay)"
        if self.watch.console:
            return "console"
        return self.operator or ""

    def check(self) -> None:
        """Refuse a plan the run cannot replicate, before anything is started or written.

        Raises
        ------
        InputError
            The plan has no actions, or is for another class than ``garment_class``, or
            ``--backend ros`` has no cell.
        """
        if self.backend == "ros" and self.cell is None:
            raise InputError(
                "--backend ros needs --cell CELL, the cell file naming the robot's topics, "
                "its limits and the camera (see cells/example.toml)"
            )
        if self.cell is not None and self.backend == "pybullet":
            raise InputError(
                "--cell describes a real cell: use it with --backend ros (the robot) or "
                "--backend dry-run (a rehearsal behind its camera)"
            )
        plan = self.plan
        if not plan.actions:
            raise InputError(
                f"plan {self.plan_name!r} has no actions; nothing to replicate (add actions "
                "with 'foldtree plan new ... --action PICK:PLACE')"
            )
        if plan.garment_class != self.garment_class:
            raise InputError(
                f"the plan is for {plan.garment_class.value!r} but --class is "
                f"{self.garment_class.value!r}"
            )


@dataclass(frozen=True)
class RunSummary:
    status: RunStatus
    message: str
    outcomes: tuple[GarmentOutcome, ...]
    rows: tuple[ItemRow, ...]
    wall_time_s: float
    out_dir: Path


#: The settings that decide which garments a run lays and which plan it replicates: a replayed
#: decision file must come from a run with the same ones (its pixel coordinates belong to
#: those garments).
GARMENT_SETTINGS: tuple[str, ...] = (
    "garment_class",
    "plan_sha256",
    "garments",
    "items_sha256",
    "repeats",
    "seed",
    "backend",
    "first_index",
)


@dataclass(frozen=True)
class RunSettings:
    """What makes two runs the same run: recorded in ``run.json`` and in the first line of
    ``decisions.jsonl``, compared by ``--resume`` (all of them) and by a replay (the
    :data:`GARMENT_SETTINGS`). The plan counts by its content
    (:meth:`~plans.plan.FoldingPlan.content_sha256`), not its name."""

    garment_class: str
    plan: str
    plan_sha256: str
    plan_steps: int
    garments: int
    items_sha256: str
    repeats: int
    seed: int
    backend: str
    operator: str
    first_index: int
    wait_timeouts: str

    @staticmethod
    def of(options: RunOptions, garments: int) -> RunSettings:
        items = json.dumps([dataclasses.astuple(i) for i in options.items], separators=(",", ":"))
        timeouts = (
            "default"
            if options.timeouts is None
            else json.dumps(dataclasses.asdict(options.timeouts), sort_keys=True)
        )
        return RunSettings(
            garment_class=options.garment_class.value,
            plan=options.plan_name,
            plan_sha256=options.plan.content_sha256(),
            plan_steps=len(options.plan.actions),
            garments=garments,
            items_sha256=hashlib.sha256(items.encode("utf-8")).hexdigest(),
            repeats=options.repeats,
            seed=options.seed,
            backend=options.backend,
            operator=options.operator_label,
            first_index=options.first_index,
            wait_timeouts=timeouts,
        )

    def to_json_dict(self) -> dict[str, object]:
        return dataclasses.asdict(self)

    def differences(self, recorded: object, keys: Sequence[str] | None = None) -> list[str]:
        """``"KEY X then, Y now"`` for every setting (of ``keys``, default all) in which the
        ``recorded`` settings (a JSON object) differ from these."""
        now = self.to_json_dict()
        then = recorded if isinstance(recorded, dict) else {}
        return [
            f"{k} {then.get(k)!r} then, {now[k]!r} now"
            for k in (keys if keys is not None else list(now))
            if then.get(k) != now[k]
        ]
