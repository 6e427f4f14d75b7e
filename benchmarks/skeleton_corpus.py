#!/usr/bin/env python
"""Dump (or compare) the skeleton pipeline's SkeletonGraphs on a fixed 311-case corpus.

Corpus (mirrors docs/skeleton.md: "240 generated scenes segmented, with the mask given and with
the class given; all 71 photos"; commit 6033e80: "240 generated x seg/mask/class, 71 photos"):

* 80 generated scenes: scene i (0..79) is
  ``generate_garment(CLASSES[i % 5], np.random.default_rng(5000 + i))`` (640x480, every
  option drawn from the rng; CLASSES in GarmentClass declaration order), each run 3 ways:
    - ``gen/<seed>/<class>/seg``:   image only (segmentation, class inferred)
    - ``gen/<seed>/<class>/mask``:  image + the generator's mask (class inferred)
    - ``gen/<seed>/<class>/class``: image + the true class (segmentation)
  = 240 cases.
* all 71 photos of shared/data/real_garments/manifest.csv, ``photo/<file>``: the folder class
  given (tshirt->short_sleeve_top, longsleeve->long_sleeve_top, pants->trousers, shorts,
  skirt); ``dress`` is no class of ours, so it runs with the class inferred.

Each case value is the graph's ``to_json_dict()`` (edge paths and outline included) with every
float replaced by its ``repr`` string (exact), or ``{"error": "ExcClass: message"}`` when the
extraction raised.

Only relies on skeleton.pipeline.extract_skeleton, skeleton.synthetic.generate_garment,
skeleton.garment_classes.GarmentClass and SkeletonGraph.to_json_dict (photos are decoded with
OpenCV exactly as skeleton.pipeline.load_image does), so it runs against any checkout whose
packages are importable.

Usage:
    python skeleton_corpus.py OUT.json [--photos DIR]
    python skeleton_corpus.py --compare A.json B.json
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from pathlib import Path

N_SCENES = 80
SEED_BASE = 5000
MODES = ("seg", "mask", "class")
DEFAULT_PHOTOS = Path("/work/shared/data/real_garments")
PHOTO_CLASS = {
    "tshirt": "short_sleeve_top",
    "longsleeve": "long_sleeve_top",
    "pants": "trousers",
    "shorts": "shorts",
    "skirt": "skirt",
}


def exact(value):
    """JSON-able copy with every float as its repr string (numpy scalars/arrays included)."""
    import numpy as np

    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, dict):
        return {str(k): exact(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [exact(v) for v in value]
    if isinstance(value, np.ndarray):
        return exact(value.tolist())
    if hasattr(value, "value"):  # an enum
        return exact(value.value)
    return repr(value)


def serialize(graph):
    for name in ("to_json_dict", "to_json", "to_dict"):
        fn = getattr(graph, name, None)
        if fn is not None:
            doc = fn()
            if isinstance(doc, str):
                doc = json.loads(doc)
            return exact(doc)
    raise TypeError(f"{type(graph).__name__} has no to_json_dict/to_json/to_dict")


def load_photo(path: Path):
    import cv2
    import numpy as np

    data = np.fromfile(str(path), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if img is None:
        raise RuntimeError(f"{path}: cannot decode")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def build(photos: Path) -> dict:
    import numpy as np

    from skeleton.garment_classes import GarmentClass
    from skeleton.pipeline import extract_skeleton
    from skeleton.synthetic import generate_garment

    classes = list(GarmentClass)
    out: dict = {}

    def run(case_id, image, **kw):
        try:
            out[case_id] = serialize(extract_skeleton(image, **kw))
        except Exception as exc:
            out[case_id] = {"error": f"{type(exc).__name__}: {exc}"}

    for i in range(N_SCENES):
        seed = SEED_BASE + i
        cls = classes[i % len(classes)]
        gm = generate_garment(cls, np.random.default_rng(seed))
        stem = f"gen/{seed}/{cls.value}"
        run(f"{stem}/seg", gm.image_rgb)
        run(f"{stem}/mask", gm.image_rgb, mask=gm.mask)
        run(f"{stem}/class", gm.image_rgb, garment_class=cls)

    with open(photos / "manifest.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        case_id = f"photo/{row['file']}"
        try:
            image = load_photo(photos / row["file"])
        except Exception as exc:
            out[case_id] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        name = PHOTO_CLASS.get(row["class"])
        run(case_id, image, garment_class=GarmentClass(name) if name else None)
    return out


def compare(a_path: str, b_path: str, show: int = 10) -> int:
    a = json.loads(Path(a_path).read_text())["cases"]
    b = json.loads(Path(b_path).read_text())["cases"]
    keys = sorted(set(a) | set(b))
    only_a = [k for k in keys if k not in b]
    only_b = [k for k in keys if k not in a]
    common = [k for k in keys if k in a and k in b]
    differing = [k for k in common if a[k] != b[k]]
    print(f"cases: {len(a)} in A, {len(b)} in B, {len(common)} in both")
    print(f"identical: {len(common) - len(differing)}  differing: {len(differing)}")
    if only_a or only_b:
        print(f"only in A: {len(only_a)} {only_a[:show]}  only in B: {len(only_b)} {only_b[:show]}")
    for k in differing[:show]:
        what = _first_difference(a[k], b[k])
        print(f"  {k}: {what}")
    if len(differing) > show:
        print(f"  ... and {len(differing) - show} more")
    return 1 if differing or only_a or only_b else 0


def _first_difference(x, y, path="") -> str:
    if type(x) is not type(y):
        return f"{path or '/'}: {str(x)[:80]} != {str(y)[:80]}"
    if isinstance(x, dict):
        for k in sorted(set(x) | set(y)):
            if k not in x or k not in y:
                return f"{path}/{k}: key only in {'B' if k not in x else 'A'}"
            if x[k] != y[k]:
                return _first_difference(x[k], y[k], f"{path}/{k}")
    if isinstance(x, list):
        if len(x) != len(y):
            return f"{path}: length {len(x)} != {len(y)}"
        for i, (u, v) in enumerate(zip(x, y, strict=True)):
            if u != v:
                return _first_difference(u, v, f"{path}[{i}]")
    return f"{path or '/'}: {str(x)[:80]} != {str(y)[:80]}"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", nargs="?", help="output JSON file")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"))
    ap.add_argument("--photos", type=Path, default=DEFAULT_PHOTOS)
    args = ap.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    if not args.out:
        ap.error("OUT.json or --compare A B")
    # keep a checkout's benchmarks/skeleton.py (or this folder) from shadowing the package
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    started = time.monotonic()
    cases = build(args.photos)
    import skeleton

    doc = {
        "corpus": f"{N_SCENES} generated scenes (seeds {SEED_BASE}+i) x {'/'.join(MODES)}"
        " + real photos",
        "skeleton_package": str(Path(skeleton.__file__).resolve().parent),
        "n_cases": len(cases),
        "n_errors": sum(1 for v in cases.values() if "error" in v),
        "cases": cases,
    }
    Path(args.out).write_text(json.dumps(doc, indent=0, sort_keys=True))
    print(
        f"{len(cases)} cases ({doc['n_errors']} raised) -> {args.out} "
        f"in {time.monotonic() - started:.1f} s (package {doc['skeleton_package']})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
