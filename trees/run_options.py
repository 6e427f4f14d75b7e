"""What a run of the main job is asked to do (:class:`RunOptions`) and what it did
(:class:`RunSummary`).

``foldtree run`` (:mod:`trees.run_cli`) and ``foldtree experiment table1``
(:mod:`trees.experiment`) build the options; :func:`trees.run.run_main_job` takes them.
"""

from __future__ import annotations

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
    from plans.plan import FoldingPlan

BackendName = Literal["pybullet", "dry-run"]
BACKENDS: tuple[str, ...] = ("pybullet", "dry-run")
RunStatus = Literal["completed", "stopped", "failed"]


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
            The plan has no actions, or is for another class than ``garment_class``.
        """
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
