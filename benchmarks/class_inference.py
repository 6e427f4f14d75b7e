"""How often the skeleton pipeline infers the right garment class when none is given.

``foldtree skeleton IMAGE`` without ``--class`` relies on this rule (docs/skeleton.md, "Class
inference"); a wrong class gives wrong canonical node indices. Two sets: the CC0 photos of
``../shared/data/real_garments`` (the ``dress`` folder is not one of our classes and is left out)
and generated garments (``generate_garment`` with seeds ``BASE + i``, ``--per-class`` of each
class; use two seed ranges, one of them not looked at while setting thresholds). Prints the
number right per set and the confusions (true -> inferred).

Run: ``.venv/bin/python benchmarks/class_inference.py [-v] [--photos DIR] [--half tuning]
[--seeds 6000 8000]
[--extended-roots ROOT ...] [--check-roots ROOT ...]``. ``--extended-roots`` also infers the
class on the extended generator (the proposal benchmark's garments); ``--check-roots``
measures the trousers, shorts and skirt plans' class check there (own class accepted, other
classes rejected).
"""

from __future__ import annotations

import argparse
import collections
import csv
import os
import sys
from pathlib import Path

# benchmarks/skeleton.py is named like the package: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from plans.proposal_eval import heldout_garment_rng  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.garment_classes import GarmentClass  # noqa: E402
from skeleton.photo_labels import HALVES, read_labelled_photos  # noqa: E402
from skeleton.pipeline import SkeletonOptions, extract_skeleton, load_image  # noqa: E402
from skeleton.synthetic import generate_garment  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PHOTOS = REPO.parent / "shared" / "data" / "real_garments"
#: Photo folder class -> garment class.
CLASS_OF = {
    "tshirt": GarmentClass.SHORT_SLEEVE_TOP,
    "longsleeve": GarmentClass.LONG_SLEEVE_TOP,
    "pants": GarmentClass.TROUSERS,
    "shorts": GarmentClass.SHORTS,
    "skirt": GarmentClass.SKIRT,
}


#: The skeleton options of every extraction (``--outline-fit`` sets ``outline_fit``).
OPTIONS = SkeletonOptions()


def _inferred(image: np.ndarray) -> str:
    try:
        return extract_skeleton(image, options=OPTIONS).garment_class.value
    except FoldtreeError as e:
        return type(e).__name__


def _report(name: str, pairs: list[tuple[str, str, str]], verbose: bool) -> None:
    right = sum(t == g for t, g, _ in pairs)
    print(f"{name}: {right}/{len(pairs)} right")
    per: dict[str, list[bool]] = collections.defaultdict(list)
    for t, g, _ in pairs:
        per[t].append(t == g)
    print("  per class: " + ", ".join(f"{k} {sum(v)}/{len(v)}" for k, v in sorted(per.items())))
    conf = collections.Counter((t, g) for t, g, _ in pairs if t != g)
    for (t, g), n in sorted(conf.items()):
        print(f"  {t} -> {g}: {n}")
    if verbose:
        for t, g, what in pairs:
            if t != g:
                print(f"    {what}: {t} -> {g}")


#: The plans' classes whose class check ``--check-roots`` measures.
CHECKED = (GarmentClass.TROUSERS, GarmentClass.SHORTS, GarmentClass.SKIRT)


def _class_check(
    roots: list[int], per_class: int, checked: tuple[GarmentClass, ...] = CHECKED
) -> None:
    """Extended generator garments of every class extracted as each class of ``checked``:
    how often the shape class (what a plan's class check compares) is the given class, for
    the garment's own class and for the others (which a plan should reject)."""
    own: dict[str, list[bool]] = collections.defaultdict(list)
    other: dict[str, list[bool]] = collections.defaultdict(list)
    for root in roots:
        for cls in GarmentClass:
            for k in range(per_class):
                rng = heldout_garment_rng(cls, k, seed=root)
                image = generate_garment(cls, rng, variety="extended").image_rgb
                for given in checked:
                    try:
                        sk = extract_skeleton(image, garment_class=given, options=OPTIONS)
                    except FoldtreeError:
                        continue
                    (own if cls is given else other)[given.value].append(sk.shape_class is given)
    print(f"class check, extended roots {roots}, {per_class} per class (shape class = given):")
    for given in checked:
        o, x = own[given.value], other[given.value]
        print(
            f"  under {given.value:<9} own class {sum(o)}/{len(o)} accepted, "
            f"other classes {sum(x)}/{len(x)} accepted"
        )
    print(
        f"  all: own {sum(map(sum, own.values()))}/{sum(map(len, own.values()))}, "
        f"other {sum(map(sum, other.values()))}/{sum(map(len, other.values()))}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--photos", type=Path, default=PHOTOS)
    ap.add_argument(
        "--half",
        choices=HALVES,
        help="only this half of the photos' split (skeleton.photo_labels; default: all)",
    )
    ap.add_argument("--seeds", type=int, nargs="*", default=[6000, 8000])
    ap.add_argument("--per-class", type=int, default=20)
    ap.add_argument("-v", "--verbose", action="store_true")
    ap.add_argument("--outline-fit", action="store_true", help="class from the outline models")
    ap.add_argument(
        "--check-roots",
        type=int,
        nargs="*",
        default=[],
        help="also measure the legs and skirt plans' class check on these extended roots",
    )
    ap.add_argument(
        "--extended-roots",
        type=int,
        nargs="*",
        default=[],
        help="also infer the class of the extended generator's garments of these roots",
    )
    ap.add_argument("--check-per-class", type=int, default=40, help="garments per class")
    ap.add_argument(
        "--check-classes",
        nargs="*",
        choices=[c.value for c in GarmentClass],
        help="the plans' classes --check-roots measures (default: trousers, shorts, skirt)",
    )
    args = ap.parse_args()
    global OPTIONS
    OPTIONS = SkeletonOptions(outline_fit=args.outline_fit)
    if (args.photos / "manifest.csv").is_file():
        with open(args.photos / "manifest.csv", newline="") as f:
            rows = [r for r in csv.DictReader(f) if r["class"] in CLASS_OF]
        if args.half is not None:
            half_of = {p.file: p.half for p in read_labelled_photos(args.photos)}
            rows = [r for r in rows if half_of.get(r["file"]) == args.half]
        pairs = [
            (CLASS_OF[r["class"]].value, _inferred(load_image(args.photos / r["file"])), r["file"])
            for r in rows
        ]
        _report("photos" if args.half is None else f"photos, {args.half} half", pairs, args.verbose)
    else:
        print(f"photos: {args.photos} not found, skipped")
    for base in args.seeds:
        pairs = []
        for i, cls in enumerate(list(GarmentClass) * args.per_class):
            gm = generate_garment(cls, np.random.default_rng(base + i))
            pairs.append((cls.value, _inferred(gm.image_rgb), f"seed {base + i}"))
        _report(f"generated, seeds {base}+i", pairs, args.verbose)
    for root in args.extended_roots:
        pairs = []
        for cls in GarmentClass:
            for k in range(args.check_per_class):
                rng = heldout_garment_rng(cls, k, seed=root)
                image = generate_garment(cls, rng, variety="extended").image_rgb
                pairs.append((cls.value, _inferred(image), f"extended root {root} #{k}"))
        _report(f"generated extended, root {root}", pairs, args.verbose)
    if args.check_roots:
        checked = (
            CHECKED if not args.check_classes else tuple(map(GarmentClass, args.check_classes))
        )
        _class_check(args.check_roots, args.check_per_class, checked)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
