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

The photos are split deterministically into a **tuning** half and a **held-out** half (per
class, files sorted by the SHA-256 of their name, alternating): tune on the tuning half only;
the held-out half is the honest figure. Both are printed, with the class inferred from the
photo (no class given) and the confidence's AUROC for right against wrong proposals.

Parts the labels do not name directly: ``chest`` = the point between the armpits (the middle
of the two; with one armpit hidden, that armpit's height on the neck-hem line). Left and right
are the garment frame's (the viewer's when the garment points up), so the labels' image-left
and image-right are swapped for a garment lying upside down.

Run: ``.venv/bin/python benchmarks/proposal_real_photos.py [-v] [--photos DIR]``.
"""

from __future__ import annotations

import argparse
import collections
import csv
import hashlib
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

# benchmarks/skeleton.py is named like the package: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from plans.plan import FoldAction, FoldingPlan  # noqa: E402
from plans.proposal import Proposal, propose, propose_by_adjacency  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from skeleton.graph import SkeletonGraph  # noqa: E402
from skeleton.pipeline import extract_skeleton, load_image  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PHOTOS = REPO.parent / "shared" / "data" / "real_garments"
TOLERANCE_FRAC_OF_DIAGONAL = 0.12

TOP_STEPS = (("left_sleeve_end", "chest"), ("right_sleeve_end", "chest"), ("hem", "neck"))
LEG_STEPS = (("left_leg_end", "right_leg_end"), ("right_leg_end", "waist"))
#: Photo folder -> (class the skeleton is extracted as, the plan's steps as part pairs).
#: Dresses are no class of ours; they are folded as a top, hem onto neck.
CLASSES: dict[str, tuple[GarmentClass, tuple[tuple[str, str], ...]]] = {
    "tshirt": (GarmentClass.SHORT_SLEEVE_TOP, TOP_STEPS),
    "longsleeve": (GarmentClass.LONG_SLEEVE_TOP, TOP_STEPS),
    "pants": (GarmentClass.TROUSERS, LEG_STEPS),
    "shorts": (GarmentClass.SHORTS, LEG_STEPS),
    "skirt": (GarmentClass.SKIRT, (("hem", "waist"),)),
    "dress": (GarmentClass.SHORT_SLEEVE_TOP, (("hem", "neck"),)),
}
TOP_CLASSES = {GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP}
HALVES = ("tuning", "held-out")

XY = tuple[float, float]


@dataclass
class Photo:
    file: str
    folder: str
    half: str
    diagonal_px: float
    points: dict[str, XY]

    @property
    def tolerance_px(self) -> float:
        return TOLERANCE_FRAC_OF_DIAGONAL * self.diagonal_px


def _read_photos(root: Path) -> list[Photo]:
    with open(root / "boxes.csv", newline="") as fh:
        boxes = {r["file"]: r for r in csv.DictReader(fh)}
    points: dict[str, dict[str, XY]] = collections.defaultdict(dict)
    with open(root / "keypoints.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            points[r["file"]][r["point"]] = (float(r["x"]), float(r["y"]))
    by_folder: dict[str, list[str]] = collections.defaultdict(list)
    with open(root / "manifest.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            if r["class"] in CLASSES:
                by_folder[r["class"]].append(r["file"])
    photos = []
    for folder, files in by_folder.items():
        for k, f in enumerate(sorted(files, key=split_key)):
            b = boxes[f]
            diag = math.hypot(float(b["x1"]) - float(b["x0"]), float(b["y1"]) - float(b["y0"]))
            photos.append(Photo(f, folder, HALVES[k % 2], diag, points[f]))
    return photos


def split_key(file: str) -> str:
    """The order that decides the halves: the SHA-256 of the file's name (no path)."""
    return hashlib.sha256(Path(file).name.encode()).hexdigest()


def _mid(a: XY, b: XY) -> XY:
    return ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)


def _foot_on_line(p: XY, a: XY, b: XY) -> XY:
    ab = np.subtract(b, a)
    t = float(np.dot(np.subtract(p, a), ab) / max(float(np.dot(ab, ab)), 1e-9))
    q = np.add(a, t * ab)
    return (float(q[0]), float(q[1]))


def truth_parts(photo: Photo) -> dict[str, XY]:
    """The labelled positions of our part names, left/right in the garment's frame."""
    p = photo.points
    cls = CLASSES[photo.folder][0]
    out: dict[str, XY] = {}
    if cls in TOP_CLASSES:
        top, bottom, pairs = "neck_center", "hem_center", [("left_sleeve_end", "right_sleeve_end")]
        names = {"neck_center": "neck", "hem_center": "hem"}
    elif cls == GarmentClass.SKIRT:
        top, bottom, pairs = "waist_center", "hem_center", []
        names = {"waist_center": "waist", "hem_center": "hem"}
    else:
        top, bottom, pairs = "waist_center", "crotch", [("left_leg_end", "right_leg_end")]
        names = {"waist_center": "waist", "crotch": "crotch"}
    for label, part in names.items():
        if label in p:
            out[part] = p[label]
    if top not in p or bottom not in p:
        return out
    up = np.subtract(p[top], p[bottom])
    right = np.array([-up[1], up[0]])  # image x right, y down: the garment's right of "up"
    upside_down = float(np.dot(right, (1.0, 0.0))) < 0
    for a, b in pairs:
        if upside_down:
            a, b = b, a
        for src, dst in ((a, pairs[0][0]), (b, pairs[0][1])):
            if src in p:
                out[dst] = p[src]
    if cls in TOP_CLASSES:
        la, ra = p.get("left_armpit"), p.get("right_armpit")
        if la is not None and ra is not None:
            out["chest"] = _mid(la, ra)
        elif la is not None or ra is not None:
            out["chest"] = _foot_on_line(la or ra, p[top], p[bottom])  # type: ignore[arg-type]
    return out


def _nearest_node(skeleton: SkeletonGraph, xy: XY) -> tuple[int, float]:
    d = [math.dist(nd.xy, xy) for nd in skeleton.nodes]
    k = int(np.argmin(d))
    return skeleton.nodes[k].id, d[k]


def plan_on_reference(photo: Photo, skeleton: SkeletonGraph) -> FoldingPlan | None:
    """The class's plan with the nodes a user would click (nearest to each labelled part), or
    None when some part the plan needs has no node within the tolerance or no label."""
    cls, steps = CLASSES[photo.folder]
    truth = truth_parts(photo)
    actions = []
    for pick, place in steps:
        if pick not in truth or place not in truth:
            return None
        (i, di), (j, dj) = (
            _nearest_node(skeleton, truth[pick]),
            _nearest_node(skeleton, truth[place]),
        )
        if max(di, dj) > photo.tolerance_px or i == j:
            return None
        actions.append(FoldAction(i, j))
    return FoldingPlan.create(cls, skeleton, actions, name=f"{photo.folder}_reference")


@dataclass
class Tally:
    ours: int = 0
    plain: int = 0
    actions: int = 0
    can_serve: int = 0
    class_ok: int = 0
    photos: int = 0
    seconds: list[float] = field(default_factory=list)


def judged_steps(photo: Photo, steps: tuple[tuple[str, str], ...]) -> list[int]:
    """The steps whose two parts are labelled on ``photo`` (a hidden part cannot be judged)."""
    truth = truth_parts(photo)
    return [k for k, (a, b) in enumerate(steps) if a in truth and b in truth]


def _right(proposal: Proposal, photo: Photo, steps: tuple[tuple[str, str], ...]) -> dict[int, bool]:
    """Per judged step: are pick and place within the tolerance of the labelled parts?"""
    truth = truth_parts(photo)
    judged = judged_steps(photo, steps)
    if proposal.representation != "matched":
        return dict.fromkeys(judged, False)
    return {
        a.step: math.dist(a.pick_xy, truth[steps[a.step][0]]) <= photo.tolerance_px
        and math.dist(a.place_xy, truth[steps[a.step][1]]) <= photo.tolerance_px
        for a in proposal.actions
        if a.step in judged
    }


def _can_serve(skeleton: SkeletonGraph, photo: Photo, part: str) -> bool:
    return _nearest_node(skeleton, truth_parts(photo)[part])[1] <= photo.tolerance_px


def auroc(right: list[float], wrong: list[float]) -> float:
    """P(confidence of a right proposal > that of a wrong one), ties counting half."""
    if not right or not wrong:
        return float("nan")
    r, w = np.asarray(right)[:, None], np.asarray(wrong)[None, :]
    return float(((r > w).sum() + 0.5 * (r == w).sum()) / (r.size * w.size))


def _extract(image: np.ndarray, cls: GarmentClass | None) -> SkeletonGraph | None:
    try:
        return extract_skeleton(image, garment_class=cls)
    except FoldtreeError:
        return None


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--photos", type=Path, default=PHOTOS, help="folder with the labels")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every wrong proposal")
    args = ap.parse_args(argv)
    if not (args.photos / "keypoints.csv").is_file():
        print(f"no labelled photos: {args.photos / 'keypoints.csv'} not found", file=sys.stderr)
        return 2
    photos = _read_photos(args.photos)
    skeletons: dict[str, SkeletonGraph | None] = {}
    inferred: dict[str, GarmentClass | None] = {}
    seconds: dict[str, float] = {}
    for ph in photos:
        image = load_image(args.photos / ph.file)
        t0 = time.perf_counter()
        skeletons[ph.file] = _extract(image, CLASSES[ph.folder][0])
        seconds[ph.file] = time.perf_counter() - t0
        free = _extract(image, None)
        inferred[ph.file] = None if free is None else free.garment_class

    tally = {(f, h): Tally() for f in CLASSES for h in HALVES}
    conf_right: list[float] = []
    conf_wrong: list[float] = []
    references = {}
    for folder, (cls, steps) in CLASSES.items():
        mine = [p for p in photos if p.folder == folder]
        ref = next(
            (
                (p, plan)
                for p in mine
                if p.half == "tuning"
                and (sk := skeletons[p.file]) is not None
                and (plan := plan_on_reference(p, sk)) is not None
            ),
            None,
        )
        if ref is None:
            print(f"{folder}: no tuning photo can carry the plan", file=sys.stderr)
            continue
        references[folder] = ref[0].file
        for ph in mine:
            t = tally[(folder, ph.half)]
            g = inferred[ph.file]
            t.photos += 1
            t.class_ok += g == cls or (folder == "dress" and g in TOP_CLASSES)
            if ph is ref[0]:
                continue
            judged = judged_steps(ph, steps)
            t.actions += len(judged)
            sk = skeletons[ph.file]
            if sk is None:
                if args.verbose:
                    print(f"  {ph.file}: no skeleton")
                continue
            ours = propose(ref[1], sk)
            ok = _right(ours, ph, steps)
            t.ours += sum(ok.values())
            t.plain += sum(_right(propose_by_adjacency(ref[1], sk), ph, steps).values())
            t.can_serve += sum(
                _can_serve(sk, ph, steps[k][0]) and _can_serve(sk, ph, steps[k][1]) for k in judged
            )
            for a in ours.actions:
                if a.step in ok:
                    (conf_right if ok[a.step] else conf_wrong).append(a.confidence)
            if args.verbose and not all(ok.values()):
                verdict = "".join("+" if ok[k] else "-" for k in sorted(ok))
                print(f"  {ph.half:8} {ph.file}: {ours.representation} {verdict} {ours.reason}")
    _print_report(tally, references, conf_right, conf_wrong, seconds)
    return 0


def _print_report(
    tally: dict[tuple[str, str], Tally],
    references: dict[str, str],
    conf_right: list[float],
    conf_wrong: list[float],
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
    print(
        f"confidence AUROC (right vs wrong matched actions, both halves): "
        f"{auroc(conf_right, conf_wrong):.3f} ({len(conf_right)} right, {len(conf_wrong)} wrong)"
    )
    ms = sorted(1e3 * s for s in seconds.values())
    print(f"skeleton extraction wall time per photo: median {ms[len(ms) // 2]:.1f} ms")
    print("'class' = the class inferred from the photo (no class given); a dress counts as a top")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
