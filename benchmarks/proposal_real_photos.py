"""Are the proposals right on real garment photos? Plans defined on one labelled photo per class.

The CC0 photos of ``../shared/data/real_garments`` carry hand-labelled points
(``keypoints.csv``) and boxes (``boxes.csv``). For every class a plan is defined on one
*reference* photo the way a user would: its skeleton is extracted (class given) and each action
picks and places at the node nearest to the labelled part (the first photo of the tuning half,
in hash order, whose skeleton has a node within the tolerance of every part the plan needs).
The plan is then proposed on every other photo of the class, and an action is **right** when
its pick and its place point both lie within 12 % of the garment box's diagonal of the labelled
points of the parts the plan means. The paper's plain rule (same adjacency matrix,
:func:`plans.proposal.propose_by_adjacency`) runs on the same skeletons in the same process.

The photos are split deterministically into a **tuning** half and a **held-out** half: tune on
the tuning half only; the held-out half is the honest figure. Both are printed, with the class
inferred from the photo (no class given) and the confidence's AUROC for right against wrong
proposals.

Part positions from the labels, and the split: :mod:`skeleton.photo_labels`; the plans and the
reference rule: :mod:`plans.photo_plans` (shared with `foldtree experiment table1 --photos`).

Run: ``.venv/bin/python benchmarks/proposal_real_photos.py [-v] [--photos DIR]``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

# benchmarks/skeleton.py is named like the package: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from plans.photo_plans import (  # noqa: E402
    CLASSES,
    TOLERANCE_FRAC_OF_DIAGONAL,
    nearest_node,
    reference_plan,
    tolerance_px,
)
from plans.plan import FoldingPlan  # noqa: E402
from plans.proposal import (  # noqa: E402
    REVIEW_BELOW_CONFIDENCE,
    MatchOptions,
    Proposal,
    propose,
    propose_by_adjacency,
)
from plans.proposal_eval import auroc  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.garment_classes import TOP_CLASSES, GarmentClass  # noqa: E402
from skeleton.graph import SkeletonGraph  # noqa: E402
from skeleton.photo_labels import (  # noqa: E402
    HALVES,
    LabelledPhoto,
    read_labelled_photos,
    truth_parts,
)
from skeleton.pipeline import SkeletonOptions, extract_skeleton, load_image  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PHOTOS = REPO.parent / "shared" / "data" / "real_garments"


@dataclass
class Tally:
    ours: int = 0
    plain: int = 0
    actions: int = 0
    can_serve: int = 0
    class_ok: int = 0
    photos: int = 0
    seconds: list[float] = field(default_factory=list)


def judged_steps(photo: LabelledPhoto, steps: tuple[tuple[str, str], ...]) -> list[int]:
    """The steps whose two parts are labelled on ``photo`` (a hidden part cannot be judged)."""
    truth = truth_parts(photo)
    return [k for k, (a, b) in enumerate(steps) if a in truth and b in truth]


def _right(
    proposal: Proposal, photo: LabelledPhoto, steps: tuple[tuple[str, str], ...]
) -> dict[int, bool]:
    """Per judged step: are pick and place within the tolerance of the labelled parts?"""
    truth = truth_parts(photo)
    judged = judged_steps(photo, steps)
    if proposal.representation != "matched":
        return dict.fromkeys(judged, False)
    return {
        a.step: math.dist(a.pick_xy, truth[steps[a.step][0]]) <= tolerance_px(photo)
        and math.dist(a.place_xy, truth[steps[a.step][1]]) <= tolerance_px(photo)
        for a in proposal.actions
        if a.step in judged
    }


def _can_serve(skeleton: SkeletonGraph, photo: LabelledPhoto, part: str) -> bool:
    return nearest_node(skeleton, truth_parts(photo)[part])[1] <= tolerance_px(photo)


#: The skeleton options of every extraction (``--outline-fit`` sets ``outline_fit``).
OPTIONS = SkeletonOptions()


def _extract(image: np.ndarray, cls: GarmentClass | None) -> SkeletonGraph | None:
    try:
        return extract_skeleton(image, garment_class=cls, options=OPTIONS)
    except FoldtreeError:
        return None


@dataclass
class Results:
    tally: dict[tuple[str, str], Tally]
    references: dict[str, str] = field(default_factory=dict)
    #: (half, confidence) of every right / wrong matched action.
    conf_right: list[tuple[str, float]] = field(default_factory=list)
    conf_wrong: list[tuple[str, float]] = field(default_factory=list)


def _evaluate(
    photos: list[LabelledPhoto],
    skeletons: dict[str, SkeletonGraph | None],
    inferred: dict[str, GarmentClass | None],
    options: MatchOptions,
    verbose: bool,
    free: dict[str, SkeletonGraph | None] | None = None,
) -> tuple[Results, dict[str, FoldingPlan]]:
    """``free``: the photos' skeletons extracted without their class, to propose on
    (``--infer-class``); the references are always extracted with theirs."""
    res = Results({(f, h): Tally() for f in CLASSES for h in HALVES})
    plans = {}
    for folder, (cls, steps) in CLASSES.items():
        mine = [p for p in photos if p.folder == folder]
        ref = reference_plan(mine, lambda p: skeletons[p.file])
        if ref is None:
            print(f"{folder}: no tuning photo can carry the plan", file=sys.stderr)
            continue
        res.references[folder], plans[folder] = ref[0].file, ref[1]
        for ph in mine:
            t = res.tally[(folder, ph.half)]
            g = inferred[ph.file]
            t.photos += 1
            t.class_ok += g == cls or (folder == "dress" and g in TOP_CLASSES)
            if ph is ref[0]:
                continue
            judged = judged_steps(ph, steps)
            t.actions += len(judged)
            sk = skeletons[ph.file] if free is None else free[ph.file]
            if sk is None:
                if verbose:
                    print(f"  {ph.file}: no skeleton")
                continue
            ours = propose(ref[1], sk, options=options)
            ok = _right(ours, ph, steps)
            t.ours += sum(ok.values())
            t.plain += sum(_right(propose_by_adjacency(ref[1], sk), ph, steps).values())
            t.can_serve += sum(
                _can_serve(sk, ph, steps[k][0]) and _can_serve(sk, ph, steps[k][1]) for k in judged
            )
            for a in ours.actions:
                if a.step in ok:
                    into = res.conf_right if ok[a.step] else res.conf_wrong
                    into.append((ph.half, a.confidence))
            if verbose and not all(ok.values()):
                verdict = "".join("+" if ok[k] else "-" for k in sorted(ok))
                print(f"  {ph.half:8} {ph.file}: {ours.representation} {verdict} {ours.reason}")
    return res, plans


def _cross_class(
    root: Path,
    photos: list[LabelledPhoto],
    plans: dict[str, FoldingPlan],
    options: MatchOptions,
    *,
    verbose: bool = False,
) -> tuple[int, int]:
    """Every photo of our five classes under every other class's plan: (matched, tried);
    the class check should make every one a mismatch."""
    matched = tried = 0
    for ph in photos:
        if ph.folder == "dress":
            continue
        image = load_image(root / ph.file)
        for folder, plan in plans.items():
            if folder in ("dress", ph.folder):
                continue
            tried += 1
            sk = _extract(image, plan.garment_class)
            if sk is not None and propose(plan, sk, options=options).representation == "matched":
                matched += 1
                if verbose:
                    print(f"  {ph.file} matched under the {folder} plan")
    return matched, tried


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--photos", type=Path, default=PHOTOS, help="folder with the labels")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every wrong proposal")
    ap.add_argument(
        "--class-check",
        choices=("class", "family", "off"),
        default=MatchOptions().class_check,
        help="propose's",
    )
    ap.add_argument("--no-cross", action="store_true", help="skip the other classes' plans")
    ap.add_argument(
        "--tuning-only",
        action="store_true",
        help="the tuning half only (what to look at while changing the code)",
    )
    ap.add_argument(
        "--outline-fit",
        action="store_true",
        help="settle class, way up and class check with the outline models",
    )
    ap.add_argument(
        "--infer-class",
        action="store_true",
        help="propose on skeletons extracted without their class (the command line's "
        "default path; the plans' references keep theirs)",
    )
    args = ap.parse_args(argv)
    global OPTIONS
    OPTIONS = SkeletonOptions(outline_fit=args.outline_fit)
    if not (args.photos / "keypoints.csv").is_file():
        print(f"no labelled photos: {args.photos / 'keypoints.csv'} not found", file=sys.stderr)
        return 2
    photos = read_labelled_photos(args.photos)
    if args.tuning_only:
        photos = [p for p in photos if p.half == "tuning"]
    skeletons: dict[str, SkeletonGraph | None] = {}
    inferred: dict[str, GarmentClass | None] = {}
    free_skeletons: dict[str, SkeletonGraph | None] = {}
    seconds: dict[str, float] = {}
    for ph in photos:
        image = load_image(args.photos / ph.file)
        t0 = time.perf_counter()
        skeletons[ph.file] = _extract(image, CLASSES[ph.folder][0])
        seconds[ph.file] = time.perf_counter() - t0
        free = _extract(image, None)
        inferred[ph.file] = None if free is None else free.garment_class
        free_skeletons[ph.file] = free
    options = MatchOptions(class_check=args.class_check)
    res, plans = _evaluate(
        photos,
        skeletons,
        inferred,
        options,
        args.verbose,
        free_skeletons if args.infer_class else None,
    )
    _print_report(res.tally, res.references, res.conf_right, res.conf_wrong, seconds)
    if not args.no_cross:
        matched, tried = _cross_class(args.photos, photos, plans, options, verbose=args.verbose)
        print(f"other classes' plans (class check {args.class_check!r}): {matched}/{tried} matched")
    return 0


def _print_report(
    tally: dict[tuple[str, str], Tally],
    references: dict[str, str],
    conf_right: list[tuple[str, float]],
    conf_wrong: list[tuple[str, float]],
    seconds: dict[str, float],
) -> None:
    print(f"tolerance: {TOLERANCE_FRAC_OF_DIAGONAL:.0%} of the box diagonal; reference photos:")
    for folder, f in references.items():
        print(f"  {folder:<10} {f}")
    head = (
        f"{'class':<10} {'half':<8} {'ours':>9} {'plain rule':>11} {'node there':>11} {'class':>7}"
    )
    print(head)
    print("-" * len(head))
    for half in HALVES:
        s = Tally()
        for folder in CLASSES:
            t = tally[(folder, half)]
            print(
                f"{folder:<10} {half:<8} {t.ours:>4}/{t.actions:<4} {t.plain:>5}/{t.actions:<5} "
                f"{t.can_serve:>5}/{t.actions:<5} {t.class_ok:>3}/{t.photos:<3}"
            )
            for k in ("ours", "plain", "actions", "can_serve", "class_ok", "photos"):
                setattr(s, k, getattr(s, k) + getattr(t, k))
        print(
            f"{'all':<10} {half:<8} {s.ours:>4}/{s.actions:<4} {s.plain:>5}/{s.actions:<5} "
            f"{s.can_serve:>5}/{s.actions:<5} {s.class_ok:>3}/{s.photos:<3}"
            f"  = ours {100 * s.ours / max(s.actions, 1):.1f}%, plain "
            f"{100 * s.plain / max(s.actions, 1):.1f}%, "
            f"class {100 * s.class_ok / max(s.photos, 1):.0f}%"
        )
        print("-" * len(head))
    for half in (*HALVES, "both halves"):
        right = [c for h, c in conf_right if half in (h, "both halves")]
        wrong = [c for h, c in conf_wrong if half in (h, "both halves")]
        print(
            f"confidence AUROC, {half} (right vs wrong matched actions): "
            f"{auroc(right, wrong):.3f} ({len(right)} right, {len(wrong)} wrong); below "
            f"{REVIEW_BELOW_CONFIDENCE} (flagged to the operator): "
            f"{sum(c < REVIEW_BELOW_CONFIDENCE for c in wrong)}/{len(wrong)} wrong, "
            f"{sum(c < REVIEW_BELOW_CONFIDENCE for c in right)}/{len(right)} right"
        )
    ms = sorted(1e3 * s for s in seconds.values())
    print(f"skeleton extraction wall time per photo: median {ms[len(ms) // 2]:.1f} ms")
    print("'class' = the class inferred from the photo (no class given); a dress counts as a top")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
