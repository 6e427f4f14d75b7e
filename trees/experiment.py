"""``foldtree experiment table1``: the paper's automatic-folding experiment, in simulation.

The paper folds 3 short sleeve tops (purple, green, white) with a 2-step and a 4-step plan,
2 long sleeve tops (large, small) with a 3-step plan and 2 trousers ("pois", i.e. dotted, and
white) with a 2-step plan, 3 repetitions each, and reports Table I. Here the items are
generated garments differing in size, colour and pattern the same way, the user is the oracle
operator (or any ``--operator``), and the table is printed beside the paper's numbers.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from skeleton.errors import InputError
from skeleton.garment_classes import GarmentClass
from trees.episodes.options import RecordingOptions
from trees.garment_items import ItemSpec
from trees.report import ItemRow, render_markdown, write_report
from trees.run import run_main_job
from trees.run_options import RunOptions
from trees.workcell import create_workcell

PLANS_DIR = Path(__file__).resolve().parents[1] / "plans"


@dataclass(frozen=True)
class Configuration:
    """One block of Table I: a class, its plan file and its items."""

    name: str
    garment_class: GarmentClass
    plan_file: str
    items: tuple[ItemSpec, ...]


SHORT_SLEEVE_ITEMS = (
    ItemSpec("purple", size_scale=1.0, colour_rgb=(120, 60, 150), pattern="plain"),
    ItemSpec("green", size_scale=0.93, colour_rgb=(60, 140, 70), pattern="stripes"),
    ItemSpec("white", size_scale=1.07, colour_rgb=(235, 235, 230), pattern="print"),
)

TABLE1: tuple[Configuration, ...] = (
    Configuration(
        "short_sleeve_top_2step",
        GarmentClass.SHORT_SLEEVE_TOP,
        "short_sleeve_top_2step.json",
        SHORT_SLEEVE_ITEMS,
    ),
    Configuration(
        "short_sleeve_top_4step",
        GarmentClass.SHORT_SLEEVE_TOP,
        "short_sleeve_top_4step.json",
        SHORT_SLEEVE_ITEMS,
    ),
    Configuration(
        "long_sleeve_top_3step",
        GarmentClass.LONG_SLEEVE_TOP,
        "long_sleeve_top_3step.json",
        (
            ItemSpec("large", size_scale=1.15, colour_rgb=(50, 80, 170), pattern="plain"),
            ItemSpec("small", size_scale=0.85, colour_rgb=(190, 40, 45), pattern="stripes"),
        ),
    ),
    Configuration(
        "trousers_2step",
        GarmentClass.TROUSERS,
        "trousers_2step.json",
        (
            ItemSpec("pois", size_scale=1.0, colour_rgb=(40, 50, 110), pattern="dots"),
            ItemSpec("white", size_scale=1.05, colour_rgb=(235, 235, 230), pattern="plain"),
        ),
    ),
)


@dataclass(frozen=True)
class Table1Result:
    """What :func:`run_table1` did: the table rows, wall time [s], the Markdown table, and
    ``status`` (``"completed"``, or the first configuration's ``"stopped"``/``"failed"``, after
    which the remaining configurations were not run)."""

    rows: tuple[ItemRow, ...]
    wall_time_s: float
    table: str
    status: str = "completed"
    message: str = ""


def run_table1(
    out_dir: Path,
    *,
    repeats: int = 3,
    operator: str = "oracle",
    backend_name: str = "pybullet",
    seed: int = 0,
    plans_dir: Path = PLANS_DIR,
    configurations: Sequence[Configuration] = TABLE1,
    err: TextIO | None = None,
    recording: RecordingOptions | None = None,
) -> Table1Result:
    """Run every configuration (one shared backend); the Markdown table is also written to
    ``out_dir/report.md`` and ``report.csv`` (also when a STOP or failure ended it early)."""
    from plans.plan import load_plan

    stream = err if err is not None else sys.stderr
    plans = {}
    for cfg in configurations:
        path = plans_dir / cfg.plan_file
        if not path.is_file():
            raise InputError(f"experiment plan {path} is missing; pass --plans-dir")
        plans[cfg.name] = load_plan(path)
    started = time.monotonic()
    rows: list[ItemRow] = []
    workcell = create_workcell(backend_name)
    next_index = 0
    status, message = "completed", ""
    total = sum(len(c.items) * repeats for c in configurations)
    try:
        for n, cfg in enumerate(configurations, start=1):
            stream.write(
                f"[{n}/{len(configurations)}] {cfg.name}: {len(cfg.items)} items x {repeats} "
                f"repetitions (garments {next_index + 1}-{next_index + len(cfg.items) * repeats}"
                f" of {total}, {time.monotonic() - started:.0f} s so far)\n"
            )
            summary = run_main_job(
                RunOptions(
                    garment_class=cfg.garment_class,
                    plan=plans[cfg.name],
                    out_dir=out_dir / cfg.name,
                    items=cfg.items,
                    repeats=repeats,
                    operator=operator,
                    seed=seed,
                    backend=backend_name,
                    title=cfg.name,
                    first_index=next_index,
                    recording=recording or RecordingOptions(),
                ),
                err=stream,
                backend=workcell.backend,
                stage=workcell.stage,
            )
            next_index += len(cfg.items) * repeats
            rows += summary.rows
            if summary.status != "completed":
                status, message = summary.status, f"{cfg.name}: {summary.message}"
                stream.write(f"{cfg.name}: {summary.status}: {summary.message}\n")
                break
    finally:
        workcell.close()
    wall = time.monotonic() - started
    title = (
        f"Table I in simulation ({backend_name}, operator {operator}, {repeats} repetitions, "
        f"{wall / 60:.1f} min)"
    )
    write_report(out_dir, rows, title=title, with_paper=True)
    table = render_markdown(rows, title=title, with_paper=True)
    return Table1Result(tuple(rows), wall, table, status, message)
