"""The main job: run Algorithm 1 over generated garments and write a Table-I-style report.

``foldtree run`` (see :mod:`trees.run_cli`) builds a :class:`~trees.run_options.RunOptions`
and calls :func:`run_main_job`, which

1. checks the options and, with ``--resume``, the earlier run in the folder
   (:mod:`trees.resume`); starts the run's journal, ``run.json`` (:mod:`trees.run_journal`);
2. builds the workcell (:mod:`trees.workcell`: the PyBullet cloth simulation or the dry run,
   each laying generated garments of the class, differing in size, colour, pattern, pose:
   :mod:`trees.garment_items`);
3. connects the operator (:mod:`trees.operator_wiring`): an in-process operator model
   (``oracle``, ``noisy``, ``replay:FILE``) or the VR headset bridge; every decision the tree
   receives is appended to ``DIR/decisions.jsonl`` as it comes (:mod:`trees.decision_recorder`,
   replayable with ``--operator replay:DIR/decisions.jsonl``);
4. ticks the Algorithm 1 tree (:func:`trees.algorithm1.create_root`) until it finishes
   (:mod:`trees.tick_loop`), showing a progress bar on stderr and one line per decision (and
   the live tree with ``--show-tree``); Ctrl-C or SIGTERM acts as the operator's STOP (the
   robot brakes, then the run ends ``interrupted``);
5. writes the files of :mod:`trees.run_files`: per garment as it finishes (then ``run.json``
   is brought up to date), the report at the end. A STOP ends the run (``--resume``
   continues it): the report then covers the garments finished before it, and the garment
   the STOP (or a failure, such as a wait timing out under ``--on-timeout fail``) interrupted
   is written to its folder with ``"stopped": true`` (before image, folds so far) and named in
   a note of ``report.md``, outside the accuracies.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import py_trees

from baxter.backend import ExecutionBackend, GarmentStage
from behaviours import blackboard_keys as K
from behaviours.workflow_state import GarmentJob, GarmentOutcome
from plans.dialogue import Decision, OperatorUpdate
from plans.operators.base import OperatorModel
from skeleton.errors import InputError
from trees.algorithm1 import create_root
from trees.console_progress import ConsoleProgress
from trees.decision_recorder import DecisionRecorder, RecordingChannel
from trees.episodes.run_hook import record_run
from trees.garment_items import make_jobs
from trees.operator_wiring import OperatorLink, check_replay, connect_operator
from trees.placement import with_placement
from trees.resume import EarlierRun, earlier_run
from trees.run_files import GarmentWriter, write_garment, write_report_files
from trees.run_journal import RunJournal, RunRecord
from trees.run_options import RunOptions, RunSettings, RunStatus, RunSummary
from trees.run_watch import RunWatch
from trees.tick_loop import Interrupts, RunBoard, how_it_ended, tick_until_done
from trees.tree_compact import CompactTreeLines
from trees.tree_monitor import TreeMonitor
from trees.workcell import Workcell, create_workcell

_log = logging.getLogger(__name__)

Clock = Callable[[], float]


@dataclass(frozen=True)
class _Run:
    """One run's fixed parts: options, settings, journal, all garments, those this process
    folds, and those an earlier run in the same folder finished (``--resume``)."""

    options: RunOptions
    settings: RunSettings
    journal: RunJournal
    jobs: Sequence[GarmentJob]
    todo: Sequence[GarmentJob]
    earlier: EarlierRun

    @property
    def out_dir(self) -> Path:
        return Path(self.options.out_dir)


@dataclass(frozen=True)
class _TreeRun:
    """How the tree's part of a run ended."""

    status: RunStatus
    message: str
    decisions: int
    tree_changes: int


def run_main_job(
    options: RunOptions,
    *,
    err: TextIO | None = None,
    backend: ExecutionBackend | None = None,
    stage: GarmentStage | None = None,
    operator_model: OperatorModel | None = None,
    clock: Clock = time.monotonic,
) -> RunSummary:
    """Run Algorithm 1 over ``options.items`` x ``options.repeats`` garments (see the module
    docstring). ``backend``/``stage``/``operator_model`` override the ones built from the
    options (the experiment reuses one simulator for all its configurations)."""
    stream = err if err is not None else sys.stderr
    run = _plan_run(options)
    if options.resume and not run.todo:
        return _nothing_to_resume(run)
    if backend is not None and stage is None:
        raise InputError("run_main_job: a backend was given without its garment stage")
    check_replay(options, run.settings)
    _prepare_out_dir(run.out_dir, resume=options.resume)
    run.journal.start(carried=len(run.earlier.carried))
    board = RunBoard()
    try:
        started = time.monotonic()
        with Interrupts() as interrupts, contextlib.ExitStack() as stack:
            if backend is None or stage is None:
                workcell = create_workcell(options.backend, cell=options.cell)
                stack.callback(workcell.close)
            else:
                workcell = Workcell(backend, stage)
            watch = RunWatch(
                run.out_dir,
                options.watch,
                total_garments=len(run.jobs),
                carried=run.earlier.carried,
                line=_line_writer(stream),
            )
            stack.callback(watch.close)
            link = stack.enter_context(
                connect_operator(options, operator_model, console=watch.console)
            )
            ended = _run_tree(
                run, workcell, link, board, _Watchers(interrupts, watch), stack, stream, clock
            )
        return _close_run(run, board, ended, clock=clock, started=started)
    finally:
        board.close()


def _plan_run(options: RunOptions) -> _Run:
    """Check the options; the run's garments and, with ``--resume``, what it carries over."""
    options.check()
    jobs = make_jobs(
        options.garment_class,
        options.items,
        options.repeats,
        seed=options.seed,
        first_index=options.first_index,
    )
    settings = RunSettings.of(options, len(jobs))
    out_dir = Path(options.out_dir)
    earlier = EarlierRun((), 0)
    if options.resume:
        earlier = earlier_run(out_dir, jobs, settings)
    journal = RunJournal(options, settings, out_dir)
    return _Run(options, settings, journal, jobs, jobs[len(earlier.carried) :], earlier)


def _prepare_out_dir(out_dir: Path, *, resume: bool) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder {out_dir}: {exc.strerror}") from None
    if not resume and (out_dir / "run.json").exists():
        # folders of the earlier run's garments that this run does not redo would stay and
        # read as this run's: say so rather than delete the user's data
        _log.warning(
            "%s already holds a run; its report is replaced, but garment folders this run "
            "does not write stay (use a new --out for a clean run, or --resume to continue it)",
            out_dir,
        )


@dataclass(frozen=True)
class _Watchers:
    """What watches a run besides the progress display: Ctrl-C/SIGTERM and the web pages."""

    interrupts: Interrupts
    watch: RunWatch


def _run_tree(
    run: _Run,
    workcell: Workcell,
    link: OperatorLink,
    board: RunBoard,
    watchers: _Watchers,
    stack: contextlib.ExitStack,
    stream: TextIO,
    clock: Clock,
) -> _TreeRun:
    """Build the tree of ``run.todo`` and tick it to its end; everything it opens is closed by
    ``stack`` (in reverse order: tree, file writes, episodes, decision record, progress).

    Why one function of ~90 lines: it is the wiring of one run, each statement one part
    plugged into the next; split, the parts would travel as long argument lists."""
    options, todo, carried = run.options, run.todo, run.earlier.carried
    interrupts, watch = watchers.interrupts, watchers.watch
    progress = ConsoleProgress(stream, total=len(todo), label=options.title and f"{options.title} ")
    stack.callback(progress.finish)
    if options.resume:
        progress.line(
            f"resuming the run in {run.out_dir}: {len(carried)} of {len(run.jobs)} garments "
            f"finished earlier, {len(todo)} to go (from garment {todo[0].index})"
        )
    recorder = DecisionRecorder(
        run.out_dir / "decisions.jsonl",
        settings=run.settings.to_json_dict(),
        keep=run.earlier.decisions if options.resume else None,
    )
    stack.callback(recorder.close)

    def on_decision(decision: Decision) -> None:
        progress.on_decision(decision)
        watch.on_decision(decision)

    def on_update(update: OperatorUpdate) -> None:
        progress.on_update(update)
        watch.on_update(update)

    recording = stack.enter_context(
        record_run(
            options.recording,
            out_dir=run.out_dir,
            backend=workcell.backend,
            jobs=todo,
            plan_doc=options.plan.to_json_dict(),
            run_doc={"operator": options.operator_label, "backend": options.backend},
        )
    )
    channel = RecordingChannel(
        recording.wrap(
            with_placement(link.channel, options.placement_mode)
            if workcell.confirm_placement
            else link.channel
        ),
        recorder=recorder,
        on_decision=on_decision,
        on_update=on_update,
    )
    writer = GarmentWriter(
        run.out_dir, before_write=recorder.sync, after_write=run.journal.garment_written
    )
    stack.callback(writer.close)

    def garment_done(outcome: GarmentOutcome) -> None:
        progress.garment_done(outcome)
        watch.on_garment_done(outcome)
        writer.submit(outcome, decisions_recorded=recorder.count)
        recording.garment_done(outcome)

    root = create_root(
        plan=options.plan,
        jobs=todo,
        channel=channel,
        backend=workcell.backend,
        stage=workcell.stage,
        clock=clock,
        timeouts=link.wait_timeouts(options.timeouts),
        on_garment_done=garment_done,
        confirm_placement=workcell.confirm_placement,
    )
    tree = py_trees.trees.BehaviourTree(root)
    stack.callback(tree.shutdown)
    monitor = TreeMonitor(tree, channel=channel)
    watch.attach(tree, scale_px_per_m=_scale_px_per_m(workcell.backend))
    recording.watch_tree(monitor)
    if options.show_tree == "compact":
        CompactTreeLines(tree, progress.line)
    elif options.show_tree:
        monitor.add_change_listener(lambda text: progress.line(text))
    tree.setup(timeout=15.0)
    tick_until_done(
        tree,
        link=link,
        channel=channel,
        board=board,
        interrupts=interrupts,
        progress=progress,
        clock=clock,
        tick_period_s=options.tick_period_s,
    )
    status, message = how_it_ended(
        root, board, interrupted=interrupts.count > 0, last_decision=channel.last_decision
    )
    watch.finish(status, message)
    # the counts are read once the tree has ended: no decision is taken after it
    return _TreeRun(status, message, decisions=recorder.count, tree_changes=monitor.changes)


def _line_writer(stream: TextIO) -> Callable[[str], None]:
    def line(text: str) -> None:
        stream.write(text + "\n")
        stream.flush()

    return line


def _scale_px_per_m(backend: ExecutionBackend) -> float | None:
    """The camera's scale on the table, for the console's side view (when the backend has it)."""
    scale = getattr(backend, "scale_px_per_m", None)
    return float(scale()) if callable(scale) else None


_WHY = {
    "stopped": "Stopped by the operator",
    "interrupted": "Interrupted (Ctrl-C or SIGTERM)",
}


def _close_run(
    run: _Run, board: RunBoard, ended: _TreeRun, *, clock: Clock, started: float
) -> RunSummary:
    """Write the interrupted garment (if any), the report and ``run.json``; the summary."""
    out_dir = run.out_dir
    new_results = board.results
    results = sorted([*run.earlier.carried, *new_results], key=lambda o: o.job.index)
    status, message = ended.status, ended.message
    notes: list[str] = []
    interrupted = None
    if status != "completed":
        interrupted = _interrupted_garment(board, new_results, now_s=clock())
    if interrupted is not None:
        folder = write_garment(out_dir, interrupted)
        done = sum(e.executed for e in interrupted.executed)
        why = _WHY.get(status, f"The run failed ({message})")
        notes.append(
            f"{why} during garment {interrupted.job.index} "
            f"({interrupted.job.item}, repeat {interrupted.job.repeat + 1}) after {done} "
            f"completed fold(s); it is not counted above (its decisions were incomplete). "
            f"Its before image and folds so far: {folder.relative_to(out_dir)}/."
        )
        if status in _WHY:
            message = (
                f"{message} during garment {interrupted.job.index} after {done} "
                f"completed fold(s) (partial result in {folder})"
            )
    if run.earlier.carried:
        notes.append(
            f"Resumed: {len(run.earlier.carried)} garment(s) were finished by an earlier run "
            "in this folder and are counted above with this run's."
        )
    wall = time.monotonic() - started
    rows = write_report_files(run.options, out_dir, results, notes=notes)
    run.journal.finish(
        RunRecord(
            status=status,
            message=message,
            garments=len(run.jobs),
            garments_finished=len(results),
            garments_carried_over=len(run.earlier.carried),
            garment_stopped=None if interrupted is None else interrupted.job.index,
            wall_time_s=wall,
            decisions_recorded=ended.decisions,
            tree_changes=ended.tree_changes,
        )
    )
    return RunSummary(status, message, tuple(results), tuple(rows), wall, out_dir)


def _interrupted_garment(
    board: RunBoard, results: Sequence[GarmentOutcome], *, now_s: float
) -> GarmentOutcome | None:
    """The garment a STOP (or a failure) interrupted (``None`` when it fell between garments):
    the robot may have folded part of it, and the user expects that partial result on disk."""
    tally = board.tally
    if tally is None or any(o.job.index == tally.job.index for o in results):
        return None
    return GarmentOutcome.interrupted(
        tally,
        now_s=now_s,
        skeleton=board.get(K.SKELETON),
        before_image=board.get(K.BEFORE_IMAGE),
    )


def _nothing_to_resume(run: _Run) -> RunSummary:
    """A resumed run whose garments were all finished: the files are rewritten, nothing runs."""
    carried = run.earlier.carried
    message = f"nothing to resume: all {len(run.jobs)} garments were finished earlier"
    rows = write_report_files(run.options, run.out_dir, carried)
    run.journal.finish(
        RunRecord(
            status="completed",
            message=message,
            garments=len(run.jobs),
            garments_finished=len(carried),
            garments_carried_over=len(carried),
            garment_stopped=None,
            wall_time_s=0.0,
            decisions_recorded=run.earlier.decisions,
            tree_changes=0,
        )
    )
    return RunSummary("completed", message, tuple(carried), tuple(rows), 0.0, run.out_dir)
