"""Regenerate the example folding plans in this folder.

Each plan is defined on the skeleton that :func:`skeleton.pipeline.extract_skeleton` finds in a
generated reference garment (upright, plain, on a table; the first seed from a fixed one whose
skeleton puts every part node on its ground-truth part, as a user would accept it), so the node
ids are the canonical ones (``0..k-1`` = the class's parts in
:data:`skeleton.garment_classes.PARTS` order).

The plans follow the paper's experiment (section IV-A, Table I) where it names them (short
sleeve top 2 and 4 steps, long sleeve top 3 steps, trousers 2 steps) and the obvious folds for
the other two classes:

- short sleeve top, 2 steps: left sleeve onto the chest, right sleeve onto the chest;
- short sleeve top, 4 steps: both sleeves in, then the body in thirds, as a shop folds a
  T-shirt: the hem up by a third of the length (onto a point a third below the neck), then the
  doubled lower band, picked just inside its folded edge, onto the neck. (Folding the hem in
  two halves, left then right, is not a fold a person makes with one hand: the hem is one
  edge, and a hand spread along it, as the simulated gripper holds it, lifts all of it.)
- long sleeve top, 3 steps: both sleeves onto the chest, then the hem onto the neck;
- trousers, 2 steps: the left leg onto the right one, then the leg ends onto the waist, lifted
  0.25 m: about half the fold's length, so the legs swing over in a half circle as a person
  lifts them, rather than being pushed along the stack (at 0.15 m the simulated fold dragged
  the stack and scored 0.04-0.10 lower IoU on seeds 0-3). The leg ends go onto the waist
  straight above them (the waist node moved across by the leg end's offset from it in the
  reference, :data:`_ABOVE_RIGHT_LEG`), not onto the waist's middle: after the first fold the
  legs lie on the right leg, whose top end is half a waist to the right of the waist node, and
  folding the stack up to the node is a slanted fold (8-15 degrees) that turns the doubled
  legs by twice that, which is not how a person folds them (and which the simulated stack did
  not follow: IoU median 0.84 against 0.88 straight up, trousers tuning seeds 0-3; shorts
  0.81 against 0.86);
- shorts, 2 steps: as trousers; skirt, 1 step: the hem onto the waist.

Run: ``.venv/bin/python plans/make_examples.py [OUT_DIR]`` (default: this folder).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from plans.plan import FoldAction, FoldingPlan, save_plan
from skeleton.errors import FoldtreeError, SkeletonError
from skeleton.garment_classes import PARTS, GarmentClass
from skeleton.graph import SkeletonGraph
from skeleton.pipeline import extract_skeleton
from skeleton.synthetic import generate_garment

SEED = 20261213
HERE = Path(__file__).resolve().parent

#: (file stem, class, actions as (pick part, place part, lift [m], pick offset, place offset)).
_Step = tuple[str, str, float, tuple[float, float], tuple[float, float]]
_NONE = (0.0, 0.0)
#: A third of a top's hem-to-neck length in garment sizes (the reference tops measure 1.0).
_THIRD = 0.34
#: Garment-frame u of the right leg's end minus the waist node's in the reference skeletons
#: (trousers: 52 px of 215, shorts: 90 px of 314): the waist straight above the right leg.
_ABOVE_RIGHT_LEG = {GarmentClass.TROUSERS: (0.24, 0.0), GarmentClass.SHORTS: (0.29, 0.0)}
EXAMPLES: tuple[tuple[str, GarmentClass, tuple[_Step, ...]], ...] = (
    (
        "short_sleeve_top_2step",
        GarmentClass.SHORT_SLEEVE_TOP,
        (
            ("left_sleeve_end", "chest", 0.10, _NONE, _NONE),
            ("right_sleeve_end", "chest", 0.10, _NONE, _NONE),
        ),
    ),
    (
        "short_sleeve_top_4step",
        GarmentClass.SHORT_SLEEVE_TOP,
        (
            ("left_sleeve_end", "chest", 0.10, _NONE, _NONE),
            ("right_sleeve_end", "chest", 0.10, _NONE, _NONE),
            ("hem", "neck", 0.15, _NONE, (0.0, -_THIRD)),
            ("hem", "neck", 0.15, (0.0, _THIRD + 0.06), (0.0, -0.06)),
        ),
    ),
    (
        "long_sleeve_top_3step",
        GarmentClass.LONG_SLEEVE_TOP,
        (
            ("left_sleeve_end", "chest", 0.12, _NONE, _NONE),
            ("right_sleeve_end", "chest", 0.12, _NONE, _NONE),
            ("hem", "neck", 0.15, _NONE, _NONE),
        ),
    ),
    (
        "trousers_2step",
        GarmentClass.TROUSERS,
        (
            ("left_leg_end", "right_leg_end", 0.12, _NONE, _NONE),
            ("right_leg_end", "waist", 0.25, _NONE, _ABOVE_RIGHT_LEG[GarmentClass.TROUSERS]),
        ),
    ),
    (
        "shorts_2step",
        GarmentClass.SHORTS,
        (
            ("left_leg_end", "right_leg_end", 0.10, _NONE, _NONE),
            ("right_leg_end", "waist", 0.12, _NONE, _ABOVE_RIGHT_LEG[GarmentClass.SHORTS]),
        ),
    ),
    (
        "skirt_1step",
        GarmentClass.SKIRT,
        (("hem", "waist", 0.12, _NONE, _NONE),),
    ),
)


#: A reference skeleton is accepted when every node the plan needs lies within this fraction of
#: the garment size of its ground-truth part (a user records an exemplary plan on a clean
#: representation; half the 10 % a proposal is allowed, so the reference's own placement error
#: does not eat the proposals' tolerance).
REFERENCE_TOLERANCE_FRAC = 0.05
MAX_REFERENCE_TRIES = 50


def _nearest_node(skeleton: SkeletonGraph, xy: tuple[float, float]) -> int:
    return min(range(len(skeleton.nodes)), key=lambda i: math.dist(skeleton.nodes[i].xy, xy))


def reference_skeleton(
    garment_class: GarmentClass, needed_parts: tuple[str, ...], *, seed: int = SEED
) -> SkeletonGraph:
    """The skeleton of the first generated reference garment (seeds ``seed, seed+1, ...``)
    whose nodes for ``needed_parts`` (the plan's) sit on their ground-truth parts, each being
    the node nearest to its part (the one a user would select for it).

    Why: the user defines a plan on a representation they accepted; a plan recorded on a
    skeleton with a misplaced node would teach the proposals the wrong part.
    """
    problems = []
    for s in range(seed, seed + MAX_REFERENCE_TRIES):
        garment = generate_garment(
            garment_class,
            np.random.default_rng(s),
            rotation_deg=0.0,
            pattern="plain",
            background="table",
        )
        try:
            skeleton = extract_skeleton(garment.image_rgb, garment_class=garment_class)
        except FoldtreeError as exc:
            problems.append(f"seed {s}: {exc}")
            continue
        size_px = float(np.sqrt(np.count_nonzero(garment.mask)))
        off = [
            part
            for i, part in enumerate(PARTS[garment_class])
            if part in needed_parts
            and (
                i >= len(skeleton.nodes)
                or skeleton.nodes[i].part != part
                or math.dist(skeleton.nodes[i].xy, garment.parts_xy[part])
                > REFERENCE_TOLERANCE_FRAC * size_px
                or _nearest_node(skeleton, garment.parts_xy[part]) != i
            )
        ]
        if not off:
            return skeleton
        problems.append(f"seed {s}: parts off their ground truth: {off}")
    raise SkeletonError(
        f"no acceptable reference {garment_class.value} in {MAX_REFERENCE_TRIES} seeds from "
        f"{seed}: " + "; ".join(problems[-3:])
    )


def make_plan(
    stem: str, garment_class: GarmentClass, steps: tuple[_Step, ...], *, seed: int = SEED
) -> FoldingPlan:
    """One example plan on the first acceptable reference garment of ``garment_class``."""
    needed = tuple(dict.fromkeys(part for step in steps for part in step[:2]))
    reference = reference_skeleton(garment_class, needed, seed=seed)
    index = PARTS[garment_class].index  # canonical node id of a part
    actions = [
        FoldAction(
            index(pick),
            index(place),
            lift,
            pick_offset_uv=pick_off,
            place_offset_uv=place_off,
        )
        for pick, place, lift, pick_off, place_off in steps
    ]
    return FoldingPlan.create(garment_class, reference, actions, name=stem)


def main(argv: list[str]) -> int:
    out_dir = Path(argv[0]) if argv else HERE
    out_dir.mkdir(parents=True, exist_ok=True)
    for stem, garment_class, steps in EXAMPLES:
        path = save_plan(make_plan(stem, garment_class, steps), out_dir / f"{stem}.json")
        print(f"wrote {path}")  # noqa: T201 - a script's output
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
