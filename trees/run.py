"""The main job: run Algorithm 1 over generated garments and write a Table-I-style report.

``foldtree run`` (see :mod:`trees.run_cli`) builds a :class:`RunOptions` and calls
:func:`run_main_job`, which

1. builds the execution backend (PyBullet cloth simulation, or the dry run) and the garment
   stage that lays generated garments of the class (differing in size, colour, pattern, pose);
2. connects the operator: an in-process operator model (``oracle``, ``noisy``, ``replay:FILE``)
   or the VR headset bridge; every decision the tree receives is recorded to
   ``DIR/decisions.jsonl`` (replayable with ``--operator replay:DIR/decisions.jsonl``);
3. ticks the Algorithm 1 tree (:func:`trees.algorithm1.create_root`) until it finishes, showing a
   progress bar on stderr and one line per decision (and the live tree with ``--show-tree``);
   Ctrl-C acts as the operator's STOP (the robot brakes, then the run ends);
4. writes per-garment results (``DIR/garments/NNN_ITEM_rR/result.json``, ``before.png``,
   ``after.png``, and ``new_plan.json`` when the operator defined a new plan) from a writer
   thread, and at the end ``DIR/report.md``, ``DIR/report.csv`` and
   ``DIR/run.json``, all atomically. A STOP ends the run (``--resume`` continues it, see
   :func:`finished_garments`): the report
   then covers the garments finished before it, and the garment the STOP (or a failure, such
   as a wait timing out under ``--on-timeout fail``) interrupted is written
   to its folder with ``"stopped": true`` (before image, folds so far) and named in a note of
   ``report.md``, outside the accuracies.
"""

from __future__ import annotations

import concurrent.futures
import json
import logging
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, TextIO

import numpy as np
import py_trees
from py_trees.common import Status

from baxter.backend import ExecutionBackend
from behaviours import blackboard_keys as K
from behaviours.operator_channel import InProcessChannel, OperatorChannel
from behaviours.workflow_state import GarmentJob, GarmentOutcome, GarmentTally
from plans.dialogue import Decision, OperatorUpdate, ProgressUpdate, PromptUpdate, WaitingFor
from plans.operators.base import OperatorModel
from skeleton.errors import FoldtreeError, InputError
from skeleton.garment_classes import GarmentClass
from skeleton.graph import XY
from trees.algorithm1 import WaitTimeouts, create_root
from trees.decision_recorder import DecisionRecorder, RecordingChannel
from trees.report import ItemRow, item_rows, write_atomic, write_png, write_report
from trees.run_watch import RunWatch, WatchOptions
from trees.tree_monitor import TreeMonitor

if TYPE_CHECKING:
    from plans.plan import FoldingPlan

_log = logging.getLogger(__name__)

BackendName = Literal["pybullet", "dry-run"]
BACKENDS: tuple[str, ...] = ("pybullet", "dry-run")

#: Distinct garment colours [RGB] for generated items (named like the paper's items).
PALETTE: tuple[tuple[str, tuple[int, int, int]], ...] = (
    ("purple", (120, 60, 150)),
    ("green", (60, 140, 70)),
    ("white", (235, 235, 230)),
    ("red", (190, 40, 45)),
    ("blue", (50, 80, 170)),
    ("yellow", (225, 190, 60)),
    ("black", (35, 35, 38)),
    ("orange", (230, 120, 40)),
)
PATTERN_CYCLE: tuple[str, ...] = ("plain", "stripes", "dots", "print")


@dataclass(frozen=True)
class ItemSpec:
    """A physical garment item: its name and what distinguishes it from its siblings."""

    name: str
    size_scale: float = 1.0
    colour_rgb: tuple[int, int, int] | None = None
    pattern: str | None = None

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name:
            raise InputError(f"item name {self.name!r} must be non-empty and contain no '/'")
        if not 0.5 <= self.size_scale <= 1.6:
            raise InputError(f"item {self.name!r}: size_scale {self.size_scale} not in 0.5..1.6")


def default_items(n: int, *, seed: int = 0) -> list[ItemSpec]:
    """``n`` items differing in size, colour and pattern (deterministic in ``seed``)."""
    if n < 1:
        raise InputError(f"--garments must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    sizes = np.linspace(0.9, 1.1, n) if n > 1 else np.array([1.0])
    order = rng.permutation(len(PALETTE))
    items = []
    for i in range(n):
        name, rgb = PALETTE[int(order[i % len(PALETTE)])]
        if i >= len(PALETTE):
            name = f"{name}{i // len(PALETTE) + 1}"
        items.append(
            ItemSpec(
                name=name,
                size_scale=float(sizes[i]),
                colour_rgb=rgb,
                pattern=PATTERN_CYCLE[i % len(PATTERN_CYCLE)],
            )
        )
    return items


def make_jobs(
    garment_class: GarmentClass,
    items: Sequence[ItemSpec],
    repeats: int,
    *,
    seed: int = 0,
    first_index: int = 0,
) -> list[GarmentJob]:
    """Every item ``repeats`` times (item after item, as in the paper); each repetition is laid
    in a new pose (its own seed)."""
    if repeats < 1:
        raise InputError(f"--repeats must be >= 1, got {repeats}")
    jobs: list[GarmentJob] = []
    for item in items:
        for r in range(repeats):
            index = first_index + len(jobs)
            jobs.append(
                GarmentJob(
                    index=index,
                    item=item.name,
                    repeat=r,
                    garment_class=garment_class,
                    seed=seed * 100_003 + index,
                    size_scale=item.size_scale,
                    colour_rgb=item.colour_rgb,
                    pattern=item.pattern,
                )
            )
    return jobs


class SimulationStage:
    """Lays generated garments in the PyBullet simulation and reads their true parts back.

    Each job gets its own pose (yaw within +-15 deg, centre within +-3 cm) drawn from its seed;
    size, colour and fabric pattern (stripes, dots, print) come from the item.
    """

    def __init__(self, backend: Any) -> None:
        self._backend = backend

    def lay(self, job: GarmentJob) -> Mapping[str, XY] | None:
        rng = np.random.default_rng(job.seed)
        yaw_deg = job.rotation_deg if job.rotation_deg is not None else rng.uniform(-15, 15)
        cx, cy = self._backend.options.scene.garment_centre_m
        dx, dy = rng.uniform(-0.03, 0.03, size=2)
        rgba = None
        if job.colour_rgb is not None:
            r, g, b = (c / 255.0 for c in job.colour_rgb)
            rgba = (r, g, b, 1.0)
        self._backend.reset_garment(
            job.garment_class.value,
            rng,
            yaw_rad=math.radians(float(yaw_deg)),
            centre_m=(float(cx + dx), float(cy + dy)),
            size_scale=job.size_scale,
            rgba=rgba,
            pattern=job.pattern or "plain",
        )
        parts: Mapping[str, XY] = self._backend.ground_truth_parts_px()
        return parts


def create_backend(name: str, *, seed: int = 0) -> tuple[ExecutionBackend, Any]:
    """The backend ``name`` and its garment stage."""
    if name == "dry-run":
        from trees.dry_run_backend import BackendStage, DryRunBackend

        dry = DryRunBackend()
        return dry, BackendStage(dry)
    if name == "pybullet":
        try:
            from baxter.sim_backend import PyBulletBackend
        except ImportError as exc:
            raise FoldtreeError(
                f"the PyBullet backend is not available ({exc}); use --backend dry-run"
            ) from None
        sim = PyBulletBackend()
        return sim, SimulationStage(sim)
    raise InputError(f"unknown backend {name!r}; valid: {', '.join(BACKENDS)}")


def open_headset(host: str, port: int) -> OperatorChannel:
    """The VR headset bridge as the operator channel (imported only when asked for)."""
    try:
        from vr_bridge.embedded import open_headset_channel
    except ImportError as exc:
        raise FoldtreeError(f"the VR headset bridge is not available: {exc}") from None
    return open_headset_channel(host=host, port=port)


def open_headset_relay() -> OperatorChannel:
    """The operator reached over ROS 2 topics relayed by ``foldtree bridge`` (relay mode)."""
    try:
        from vr_bridge.ros_channel import RosOperatorChannel
    except ImportError as exc:
        raise FoldtreeError(f"the ROS 2 operator channel is not available: {exc}") from None
    return RosOperatorChannel()


def _operator_label(options: RunOptions) -> str:
    if options.headset:
        return "headset"
    if options.headset_relay:
        return "headset (ROS 2 relay)"
    if options.watch.console:
        return "console"
    return options.operator or ""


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


@dataclass(frozen=True)
class RunSummary:
    status: Literal["completed", "stopped", "failed"]
    message: str
    outcomes: tuple[GarmentOutcome, ...]
    rows: tuple[ItemRow, ...]
    wall_time_s: float
    out_dir: Path


class ConsoleProgress:
    """A progress bar on stderr and one line per operator decision."""

    def __init__(self, stream: TextIO, *, total: int, label: str = "") -> None:
        self._stream = stream
        self._total = total
        self._label = label
        self._done = 0
        self._status = ""
        self._tty = bool(getattr(stream, "isatty", lambda: False)())
        self._last_draw = 0.0
        self._bar_visible = False
        self._garment: int | None = None

    def _clear(self) -> None:
        if self._tty and self._bar_visible:
            self._stream.write("\r\x1b[2K")
            self._bar_visible = False

    def line(self, text: str) -> None:
        self._clear()
        self._stream.write(text + "\n")
        self._stream.flush()
        self.draw(force=True)

    def on_decision(self, decision: Decision) -> None:
        fields = {k: v for k, v in decision.to_json_dict().items() if k not in ("kind", "seq")}
        extra = " ".join(f"{k}={v}" for k, v in fields.items())
        where = "" if self._garment is None else f" (garment {self._garment})"
        self.line(f"decision #{decision.seq}{where}: {decision.kind.value} {extra}".rstrip())

    def on_update(self, update: OperatorUpdate) -> None:
        if isinstance(update, ProgressUpdate):
            self._status = (
                f"garment {update.garment_index} step {update.step}: {update.phase} "
                f"{update.fraction:.0%}"
            )
            self.draw()
        elif isinstance(update, PromptUpdate):
            self._garment = update.garment_index
            if update.waiting_for is WaitingFor.NOTHING:
                self._status = update.message
            else:
                self._status = f"garment {update.garment_index}: waiting for {update.waiting_for}"
            self.draw()

    def garment_done(self, outcome: GarmentOutcome) -> None:
        self._done += 1
        rep = "accepted" if outcome.representation_accepted else "REJECTED"
        self.line(
            f"garment {outcome.job.index} ({outcome.job.item}, repeat {outcome.job.repeat + 1}): "
            f"representation {rep}, proposals {outcome.proposals_correct}/{outcome.plan_steps}, "
            f"{sum(e.completed for e in outcome.executed)}/{len(outcome.executed)} folds "
            f"completed, {outcome.duration_s:.1f} s"
        )

    def draw(self, *, force: bool = False) -> None:
        if not self._tty:
            return
        now = time.monotonic()
        if not force and now - self._last_draw < 0.1:
            return
        self._last_draw = now
        width = 24
        filled = round(width * self._done / max(1, self._total))
        bar = "#" * filled + "-" * (width - filled)
        text = f"{self._label}[{bar}] {self._done}/{self._total} {self._status}"
        self._stream.write("\r\x1b[2K" + text[:160])
        self._stream.flush()
        self._bar_visible = True

    def finish(self) -> None:
        self._clear()
        self._stream.flush()


def _garment_dir(out_dir: Path, job: GarmentJob) -> Path:
    return out_dir / "garments" / f"{job.index:03d}_{job.item}_r{job.repeat + 1}"


def write_garment(out_dir: Path, outcome: GarmentOutcome) -> Path:
    """``result.json``, ``before.png``, ``after.png`` of one garment (atomic writes)."""
    folder = _garment_dir(out_dir, outcome.job)
    doc = outcome.to_json_dict()
    if outcome.before_image is not None:
        write_png(folder / "before.png", outcome.before_image)
        doc["before_image"] = "before.png"
    if outcome.after_image is not None:
        write_png(folder / "after.png", outcome.after_image)
        doc["after_image"] = "after.png"
    if outcome.new_plan and outcome.skeleton is not None:
        from plans.plan import save_plan
        from trees.new_plan import plan_from_actions

        try:
            plan = plan_from_actions(
                outcome.job.garment_class,
                outcome.skeleton,
                outcome.new_plan,
                name=f"{outcome.job.item}_r{outcome.job.repeat + 1}_operator_plan",
            )
        except FoldtreeError as exc:
            # regression: the operator's plan on a rejected (often badly framed) skeleton may not
            # fit the plan format (an offset beyond +-1 garment size); that aborted the whole
            # run from the writer thread. Its actions stay in result.json ("new_plan").
            _log.warning(
                "garment %d: operator's plan not saved as a plan file: %s", outcome.job.index, exc
            )
            doc["new_plan_error"] = str(exc)
        else:
            save_plan(plan, folder / "new_plan.json")
            doc["new_plan_file"] = "new_plan.json"
    write_atomic(folder / "result.json", json.dumps(doc, indent=1) + "\n")
    return folder


Clock = Callable[[], float]


def failure_reason(root: py_trees.behaviour.Behaviour) -> str:
    """Why a failed tree failed: the first failed leaf (in tree order) that is not a branch
    condition, as ``"name: feedback"``.

    Why not ``tree.tip()``: after a wait fails inside one branch of a selector, the selector
    tries its other branch, whose condition (e.g. ``Representation rejected?``) then fails
    last; the tip names that condition, not the wait that timed out.
    """
    conditions = (py_trees.behaviours.CheckBlackboardVariableValue,)
    failed = [
        b
        for b in root.iterate()
        if not b.children and b.status == Status.FAILURE and not isinstance(b, conditions)
    ]
    culprit = failed[0] if failed else root.tip()
    if culprit is None:
        return "failed"
    return f"{culprit.name}: {culprit.feedback_message}"


def _interrupted_garment(
    storage: Mapping[str, Any], results: Sequence[GarmentOutcome], *, now_s: float
) -> GarmentOutcome | None:
    """The garment a STOP (or a failure) interrupted (``None`` when it fell between garments).

    Why: a STOP mid-garment used to drop that garment from the run's files entirely, although
    the robot had already folded part of it; users expect the partial result on disk.
    """
    tally: GarmentTally | None = storage.get(K.TALLY)
    if tally is None or any(o.job.index == tally.job.index for o in results):
        return None
    return GarmentOutcome.interrupted(
        tally,
        now_s=now_s,
        skeleton=storage.get(K.SKELETON),
        before_image=storage.get(K.BEFORE_IMAGE),
    )


def finished_garments(
    out_dir: Path, jobs: Sequence[GarmentJob], options: RunOptions
) -> list[GarmentOutcome]:
    """The garments of ``jobs`` an earlier run in ``out_dir`` finished (``--resume``).

    Why this check: a resumed run must be the same run (class, plan, items, repeats, seed,
    backend), or its report would add up garments of two different experiments. A garment the
    STOP interrupted (``"stopped": true``) is not finished: it is folded again from the start.

    Raises
    ------
    InputError
        No earlier run in ``out_dir``, other settings than the earlier run's, or a
        ``result.json`` that cannot be read or belongs to another garment.
    """
    run_file = out_dir / "run.json"
    if not run_file.is_file():
        raise InputError(
            f"nothing to resume in {out_dir}: it holds no run.json (run without --resume to "
            "start a run there)"
        )
    try:
        earlier = json.loads(run_file.read_text(encoding="utf-8"))
        if not isinstance(earlier, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot resume: {run_file} is unreadable ({exc})") from None
    now = {
        "garment_class": options.garment_class.value,
        "plan": options.plan.name or "plan",
        "plan_steps": len(options.plan.actions),
        "seed": options.seed,
        "garments": len(jobs),
        "backend": options.backend,
    }
    differ = [
        f"{k} {earlier.get(k)!r} then, {v!r} now" for k, v in now.items() if earlier.get(k) != v
    ]
    if differ:
        raise InputError(
            f"cannot resume the run in {out_dir} with other settings ({'; '.join(differ)}): "
            "give the earlier run's --class, --plan, --garments, --repeats, --seed and "
            "--backend, or a new --out for a new run"
        )
    carried = []
    for job in jobs:
        path = _garment_dir(out_dir, job) / "result.json"
        if not path.is_file():
            continue
        try:
            outcome = GarmentOutcome.from_json_dict(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
            raise InputError(
                f"cannot resume: {path} is unreadable ({type(exc).__name__}: {exc}); move that "
                "garment's folder away to fold it again"
            ) from None
        if outcome.job != job:
            raise InputError(
                f"cannot resume: {path} is garment {outcome.job.to_json_dict()}, but this run's "
                f"garment {job.index} is {job.to_json_dict()}"
            )
        if not outcome.stopped:
            carried.append(outcome)
    return carried


def _write_run_files(
    options: RunOptions,
    out_dir: Path,
    results: Sequence[GarmentOutcome],
    *,
    notes: Sequence[str],
    status: str,
    message: str,
    garments: int,
    interrupted: GarmentOutcome | None,
    carried: int,
    wall_time_s: float,
    decisions: int,
    tree_changes: int,
) -> list[ItemRow]:
    """``report.md``, ``report.csv`` and ``run.json`` (atomic writes); returns the rows."""
    plan = options.plan
    plan_name = plan.name or "plan"
    rows = [*options.extra_report_rows]
    rows += item_rows(results, plan=plan_name, plan_steps=len(plan.actions))
    title = options.title or (
        f"foldtree run: {options.garment_class.value}, {len(plan.actions)}-step plan "
        f"{plan_name!r}, operator {_operator_label(options)}"
    )
    write_report(out_dir, rows, title=title, notes=notes)
    doc = {
        "status": status,
        "message": message,
        "garment_class": options.garment_class.value,
        "plan": plan_name,
        "plan_steps": len(plan.actions),
        "operator": _operator_label(options),
        "backend": options.backend,
        "seed": options.seed,
        "garments": garments,
        "garments_finished": len(results),
        "garments_carried_over": carried,
        "garment_stopped": None if interrupted is None else interrupted.job.index,
        "wall_time_s": wall_time_s,
        "decisions_recorded": decisions,
        "tree_changes": tree_changes,
    }
    write_atomic(out_dir / "run.json", json.dumps(doc, indent=1) + "\n")
    return rows


def _nothing_to_resume(
    options: RunOptions, out_dir: Path, carried: Sequence[GarmentOutcome], garments: int
) -> RunSummary:
    """A resumed run whose garments were all finished: the files are rewritten, nothing runs."""
    decisions = out_dir / "decisions.jsonl"
    count = decisions.read_text(encoding="utf-8").count("\n") if decisions.is_file() else 0
    message = f"nothing to resume: all {garments} garments were finished earlier"
    rows = _write_run_files(
        options,
        out_dir,
        carried,
        notes=[],
        status="completed",
        message=message,
        garments=garments,
        interrupted=None,
        carried=len(carried),
        wall_time_s=0.0,
        decisions=count,
        tree_changes=0,
    )
    return RunSummary(
        status="completed",
        message=message,
        outcomes=tuple(carried),
        rows=tuple(rows),
        wall_time_s=0.0,
        out_dir=out_dir,
    )


def run_main_job(
    options: RunOptions,
    *,
    err: TextIO | None = None,
    backend: ExecutionBackend | None = None,
    stage: Any = None,
    operator_model: OperatorModel | None = None,
    clock: Clock = time.monotonic,
) -> RunSummary:
    """Run Algorithm 1 over ``options.items`` x ``options.repeats`` garments (see the module
    docstring). ``backend``/``stage``/``operator_model`` override the ones built from the
    options (the experiment reuses one simulator for all its configurations)."""
    stream = err if err is not None else sys.stderr
    out_dir = Path(options.out_dir)
    plan = options.plan
    if not plan.actions:
        # regression: an empty plan got as far as the tree's setup and exited 1, not 2
        raise InputError(
            f"plan {plan.name or 'plan'!r} has no actions; nothing to replicate (add actions "
            "with 'foldtree plan new ... --action PICK:PLACE')"
        )
    if plan.garment_class != options.garment_class:
        raise InputError(
            f"the plan is for {plan.garment_class.value!r} but --class is "
            f"{options.garment_class.value!r}"
        )
    jobs = make_jobs(
        options.garment_class,
        options.items,
        options.repeats,
        seed=options.seed,
        first_index=options.first_index,
    )
    carried: list[GarmentOutcome] = []
    if options.resume:
        carried = finished_garments(out_dir, jobs, options)
        finished = {o.job.index for o in carried}
        todo = [j for j in jobs if j.index not in finished]
        if not todo:
            return _nothing_to_resume(options, out_dir, carried, len(jobs))
    else:
        todo = jobs
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder {out_dir}: {exc.strerror}") from None
    if not options.resume and (out_dir / "run.json").exists():
        # folders of the earlier run's garments that this run does not redo would stay and
        # read as this run's: say so rather than delete the user's data
        _log.warning(
            "%s already holds a run; its report is replaced, but garment folders this run "
            "does not write stay (use a new --out for a clean run, or --resume to continue it)",
            out_dir,
        )

    own_backend = backend is None
    if backend is None:
        backend, stage = create_backend(options.backend, seed=options.seed)
    elif stage is None:
        raise InputError("run_main_job: a backend was given without its garment stage")

    model = operator_model
    inner: OperatorChannel
    in_process: InProcessChannel | None = None
    progress = ConsoleProgress(stream, total=len(todo), label=options.title and f"{options.title} ")
    watch = RunWatch(out_dir, options.watch, total_garments=len(jobs), line=progress.line)
    if watch.console is not None:
        inner = watch.console
    elif options.headset:
        # The bridge's socket thread hands each decision to the tree; with Python's default
        # 5 ms GIL switch interval a busy tick thread delays that hand-off by up to 5 ms (the
        # bridge benchmark's p99). 1 ms keeps a button press under 2 ms end to end.
        sys.setswitchinterval(0.001)
        inner = open_headset(options.host, options.port)
        _log.info("waiting for the headset on %s:%d", options.host, options.port)
    elif options.headset_relay:
        inner = open_headset_relay()
        _log.info("waiting for a headset relayed over ROS 2 by 'foldtree bridge'")
    else:
        if model is None:
            if not options.operator:
                raise InputError("give --operator (oracle, noisy or replay:FILE) or --headset")
            from plans.operators.factory import make_operator

            model = make_operator(options.operator, rng_seed=options.seed, plan=plan)
        in_process = InProcessChannel(on_update=model.on_update)
        model.attach(in_process.submit)
        inner = in_process

    if options.resume:
        progress.line(
            f"resuming the run in {out_dir}: {len(carried)} of {len(jobs)} garments finished "
            f"earlier, {len(todo)} to go (from garment {todo[0].index})"
        )
    recorder = DecisionRecorder(out_dir / "decisions.jsonl", append=options.resume)

    def on_decision(decision: Decision) -> None:
        progress.on_decision(decision)
        watch.on_decision(decision)

    def on_update(update: OperatorUpdate) -> None:
        progress.on_update(update)
        watch.on_update(update)

    channel = RecordingChannel(
        inner, recorder=recorder, on_decision=on_decision, on_update=on_update
    )
    writer = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="writer")
    writes: list[concurrent.futures.Future[Path]] = []

    def garment_done(outcome: GarmentOutcome) -> None:
        progress.garment_done(outcome)
        watch.on_garment_done(outcome, carried)
        writes.append(writer.submit(write_garment, out_dir, outcome))

    root = create_root(
        plan=plan,
        jobs=todo,
        channel=channel,
        backend=backend,
        stage=stage,
        clock=clock,
        timeouts=options.timeouts,
        on_garment_done=garment_done,
    )
    tree = py_trees.trees.BehaviourTree(root)
    monitor = TreeMonitor(tree, channel=channel)
    watch.attach(tree, scale_px_per_m=getattr(backend, "scale_px_per_m", lambda: None)())
    if options.show_tree == "compact":
        from trees.tree_compact import CompactTreeLines

        CompactTreeLines(tree, progress.line)
    elif options.show_tree:
        monitor.add_change_listener(lambda text: progress.line(text))
    started = time.monotonic()
    status: Literal["completed", "stopped", "failed"] = "completed"
    message = ""
    try:
        tree.setup(timeout=15.0)
        stop_requests = 0
        if model is not None and in_process is not None:
            in_process.set_connected(model.wants_connection)
        was_connected = channel.is_connected()
        if not was_connected:
            progress.line("waiting for the operator to connect (every wait is paused until then)")
        while True:
            try:
                now = clock()
                if model is not None:
                    model.tick(now)
                    if in_process is not None:
                        in_process.set_connected(model.wants_connection)
                connected = channel.is_connected()
                if connected != was_connected:
                    # the user sees why the run stands still (and that it goes on)
                    progress.line(
                        "operator connected: resuming"
                        if connected
                        else "operator disconnected: the tree is paused (a fold already "
                        "under way finishes)"
                    )
                    was_connected = connected
                tree.tick()
                if root.status in (Status.SUCCESS, Status.FAILURE):
                    break
                time.sleep(options.tick_period_s)
            except KeyboardInterrupt:
                stop_requests += 1
                if stop_requests > 1:
                    raise
                progress.line("interrupted: stopping the robot (Ctrl-C again to abort)")
                py_trees.blackboard.Blackboard.set(K.STOP_REQUESTED, True)
        stopped = bool(py_trees.blackboard.Blackboard.get(K.STOP_REQUESTED))
        if root.status == Status.FAILURE:
            status = "failed"
            message = failure_reason(root)
        elif py_trees.blackboard.Blackboard.storage.get(K.HALT_FAILURE):
            status = "failed"
            message = str(py_trees.blackboard.Blackboard.storage[K.HALT_FAILURE])
        elif stopped:
            status, message = "stopped", "stopped by the operator"
        else:
            message = "all garments folded"
    finally:
        tree.shutdown()
        for f in writes:
            f.result()
        writer.shutdown(wait=True)
        recorder.close()
        watch.close(status, message)
        progress.finish()
        close = getattr(inner, "close", None)
        if (options.headset or options.headset_relay) and callable(close):
            close()
        if own_backend:
            backend.close()

    storage = py_trees.blackboard.Blackboard.storage
    new_results: list[GarmentOutcome] = list(storage.get(K.RESULTS) or [])
    results = sorted([*carried, *new_results], key=lambda o: o.job.index)
    notes: list[str] = []
    interrupted = None
    if status != "completed":
        interrupted = _interrupted_garment(storage, new_results, now_s=clock())
    if interrupted is not None:
        folder = write_garment(out_dir, interrupted)
        done = sum(e.completed for e in interrupted.executed)
        why = "Stopped by the operator" if status == "stopped" else f"The run failed ({message})"
        notes.append(
            f"{why} during garment {interrupted.job.index} "
            f"({interrupted.job.item}, repeat {interrupted.job.repeat + 1}) after {done} "
            f"completed fold(s); it is not counted above (its decisions were incomplete). "
            f"Its before image and folds so far: {folder.relative_to(out_dir)}/."
        )
        if status == "stopped":
            message = (
                f"stopped by the operator during garment {interrupted.job.index} after {done} "
                f"completed fold(s) (partial result in {folder})"
            )
    if carried:
        notes.append(
            f"Resumed: {len(carried)} garment(s) were finished by an earlier run in this "
            "folder and are counted above with this run's."
        )
    wall = time.monotonic() - started
    rows = _write_run_files(
        options,
        out_dir,
        results,
        notes=notes,
        status=status,
        message=message,
        garments=len(jobs),
        interrupted=interrupted,
        carried=len(carried),
        wall_time_s=wall,
        decisions=recorder.count,
        tree_changes=monitor.changes,
    )
    return RunSummary(
        status=status,
        message=message,
        outcomes=tuple(results),
        rows=tuple(rows),
        wall_time_s=wall,
        out_dir=out_dir,
    )
