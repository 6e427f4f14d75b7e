"""The garments of a run: the physical items, each folded ``repeats`` times.

A run names its items like the paper's (``purple``, ``green``, ...): items differ in size,
colour and fabric pattern, every repetition of an item is laid in a new pose, drawn from the
job's own seed, so that a run is reproducible garment by garment (``--resume`` relies on it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from behaviours.workflow_state import GarmentJob
from skeleton.errors import InputError
from skeleton.garment_classes import GarmentClass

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
#: The sizes an item may have, relative to its class's nominal garment.
SIZE_SCALE_RANGE: tuple[float, float] = (0.5, 1.6)
#: A job's seed is ``run seed * JOB_SEED_STRIDE + job index``: distinct for every garment of
#: runs with up to this many garments.
JOB_SEED_STRIDE = 100_003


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
        lo, hi = SIZE_SCALE_RANGE
        if not lo <= self.size_scale <= hi:
            raise InputError(f"item {self.name!r}: size_scale {self.size_scale} not in {lo}..{hi}")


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


def laid_items(n: int) -> list[ItemSpec]:
    """``n`` garments a person lays on a real cell: ``garment1`` ... (their size, colour and
    pattern are whatever the person brings)."""
    if n < 1:
        raise InputError(f"--garments must be >= 1, got {n}")
    return [ItemSpec(name=f"garment{i + 1}") for i in range(n)]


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
                    seed=seed * JOB_SEED_STRIDE + index,
                    size_scale=item.size_scale,
                    colour_rgb=item.colour_rgb,
                    pattern=item.pattern,
                )
            )
    return jobs
