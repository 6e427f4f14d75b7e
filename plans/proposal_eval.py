"""Measuring proposal accuracy on synthetic held-out garments.

Shared by ``benchmarks/proposal_accuracy.py`` (the full figures) and the test that guards the
>= 95 % goal on a small sample. For every plan, new garments of its class are generated from
seeds the example plans never saw (random rotation within ±30°, scale, size, colour, pattern,
background), their skeletons are extracted from the *image* (segmentation included, as in the
real workflow), and every proposed action is judged by
:func:`plans.proposal_check.action_is_correct` against the generator's ground-truth parts.

A representation mismatch (or a skeleton that cannot be extracted at all) counts every action
of that garment as wrong, as in the paper's Table I, where a representation error forces the
user to redefine the plan.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from plans.plan import FoldingPlan
from plans.proposal import Proposal, propose, propose_by_adjacency
from plans.proposal_check import action_is_correct, skeleton_can_serve_action
from skeleton.errors import FoldtreeError
from skeleton.garment_classes import GarmentClass
from skeleton.garment_shapes import Variety
from skeleton.graph import SkeletonGraph

_log = logging.getLogger(__name__)

#: Seed root of the held-out garments; the example plans use other seeds.
HELDOUT_SEED = 4_2024_1105

Proposer = Callable[[FoldingPlan, SkeletonGraph], Proposal]

METHODS: dict[str, Proposer] = {
    "matching": propose,
    "adjacency_only": propose_by_adjacency,
}


@dataclass
class MethodScore:
    """Counts for one method on one plan."""

    representations_ok: int = 0
    garments: int = 0
    actions_ok: int = 0
    actions: int = 0
    seconds: float = 0.0
    #: Actions for which the extracted skeleton has a node on every needed part.
    achievable: int = 0
    achievable_ok: int = 0
    confidence_ok: list[float] = field(default_factory=list)
    confidence_wrong: list[float] = field(default_factory=list)

    @property
    def accuracy(self) -> float:
        return self.actions_ok / self.actions if self.actions else float("nan")

    @property
    def accuracy_when_achievable(self) -> float:
        """Accuracy over the actions the skeleton made possible (the matcher's own share)."""
        return self.achievable_ok / self.achievable if self.achievable else float("nan")


@dataclass
class PlanScore:
    plan_name: str
    garment_class: GarmentClass
    n_steps: int
    methods: dict[str, MethodScore]
    extraction_failures: int = 0


def heldout_garment_rng(
    garment_class: GarmentClass, index: int, *, seed: int
) -> np.random.Generator:
    """The generator of held-out garment ``index`` of a class (stable across runs)."""
    class_no = list(GarmentClass).index(garment_class)
    return np.random.default_rng([seed, class_no, index])


def evaluate_plans(
    plans: Sequence[FoldingPlan],
    *,
    garments_per_class: int,
    seed: int = HELDOUT_SEED,
    methods: dict[str, Proposer] | None = None,
    variety: Variety = "standard",
    outline_fit: bool = False,
    infer_class: bool = False,
) -> list[PlanScore]:
    """Propose every plan on ``garments_per_class`` held-out garments of its class (drawn
    from the generator's ``variety`` of shapes and scenes); ``outline_fit``: the skeletons'
    :class:`skeleton.pipeline.SkeletonOptions` option of that name. ``infer_class``: the
    skeletons are extracted without their class, as the command line does by default (a
    class read wrong then fails the plan's class check)."""
    from skeleton.pipeline import SkeletonOptions, extract_skeleton
    from skeleton.synthetic import generate_garment

    chosen = methods or METHODS
    scores = [
        PlanScore(p.name, p.garment_class, len(p.actions), {m: MethodScore() for m in chosen})
        for p in plans
    ]
    for cls in dict.fromkeys(p.garment_class for p in plans):
        for k in range(garments_per_class):
            garment = generate_garment(cls, heldout_garment_rng(cls, k, seed=seed), variety=variety)
            size_px = float(np.sqrt(np.count_nonzero(garment.mask)))
            try:
                skeleton: SkeletonGraph | None = extract_skeleton(
                    garment.image_rgb,
                    garment_class=None if infer_class else cls,
                    options=SkeletonOptions(outline_fit=outline_fit),
                )
            except FoldtreeError as exc:
                _log.info("%s #%d: no skeleton: %s", cls.value, k, exc)
                skeleton = None
            for plan, score in zip(plans, scores, strict=True):
                if plan.garment_class != cls:
                    continue
                if skeleton is None:
                    score.extraction_failures += 1
                for name, proposer in chosen.items():
                    ms = score.methods[name]
                    ms.garments += 1
                    ms.actions += len(plan.actions)
                    if skeleton is None:
                        continue
                    possible = [
                        skeleton_can_serve_action(plan, k, skeleton, garment.parts_xy, size_px)
                        for k in range(len(plan.actions))
                    ]
                    ms.achievable += sum(possible)
                    t0 = time.perf_counter()
                    proposal = proposer(plan, skeleton)
                    ms.seconds += time.perf_counter() - t0
                    if proposal.representation != "matched":
                        continue
                    ms.representations_ok += 1
                    for a in proposal.actions:
                        ok = action_is_correct(
                            plan, a, garment.parts_xy, size_px, frame=skeleton.frame
                        )
                        ms.actions_ok += ok
                        ms.achievable_ok += ok and possible[a.step]
                        (ms.confidence_ok if ok else ms.confidence_wrong).append(a.confidence)
    return scores


def auroc(right: Sequence[float], wrong: Sequence[float]) -> float:
    """P(confidence of a right action > that of a wrong one), ties counting half; NaN when
    either list is empty. Why this figure: it says whether a confidence threshold can flag
    the wrong actions to the operator, whatever the threshold."""
    if not right or not wrong:
        return float("nan")
    r, w = np.asarray(right, dtype=float)[:, None], np.asarray(wrong, dtype=float)[None, :]
    return float(((r > w).sum() + 0.5 * (r == w).sum()) / (r.size * w.size))


def totals(
    scores: Sequence[PlanScore], method: str, *, achievable_only: bool = False
) -> tuple[int, int]:
    """(correct actions, all actions) of ``method`` over ``scores``; with ``achievable_only``
    only the actions whose parts the skeleton had a node on."""
    ms = [s.methods[method] for s in scores]
    if achievable_only:
        return sum(m.achievable_ok for m in ms), sum(m.achievable for m in ms)
    return sum(m.actions_ok for m in ms), sum(m.actions for m in ms)
