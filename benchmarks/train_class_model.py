"""Train the learned read-out of the outline fit (:mod:`skeleton.class_model`) and write its
weights to ``skeleton/class_model_weights.py``.

Data: the extended generator (``generate_garment(..., variety="extended")``), seed roots
20000-20009 (``--roots``), ``--per-class`` garments of each class per root, drawn as the
proposal benchmark draws them (:func:`plans.proposal_eval.heldout_garment_rng`); no benchmark
or tuning set uses these roots. Each garment's outline fit is what the pipeline computes
(:func:`skeleton.pipeline.outline_fit_of_image`, segmentation included). Model: multinomial
logistic regression on :func:`skeleton.class_model.fit_features`, features standardised, L2
penalty ``--l2`` (not on the bias), full-batch gradient descent from zero (deterministic).

Run: ``.venv/bin/python benchmarks/train_class_model.py`` (about 70 s on one core).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import textwrap
from pathlib import Path

# benchmarks/skeleton.py is named like the package: keep this folder off the import path.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.dirname(__file__)]

import numpy as np  # noqa: E402

from plans.proposal_eval import heldout_garment_rng  # noqa: E402
from skeleton.class_model import fit_features  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.outline_model import CLASSES  # noqa: E402
from skeleton.pipeline import outline_fit_of_image  # noqa: E402
from skeleton.synthetic import generate_garment  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "skeleton" / "class_model_weights.py"


def _dataset(roots: list[int], per_class: int) -> tuple[np.ndarray, np.ndarray]:
    xs, ys = [], []
    for root in roots:
        for k_cls, cls in enumerate(CLASSES):
            for k in range(per_class):
                rng = heldout_garment_rng(cls, k, seed=root)
                garment = generate_garment(cls, rng, variety="extended")
                try:
                    fit = outline_fit_of_image(garment.image_rgb)
                except FoldtreeError:
                    continue
                xs.append(fit_features(fit.residual))
                ys.append(k_cls)
    return np.array(xs), np.array(ys)


def _train(
    x: np.ndarray, y: np.ndarray, *, l2: float, steps: int, rate: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-6
    z = np.hstack([(x - mean) / scale, np.ones((len(x), 1))])
    w = np.zeros((z.shape[1], len(CLASSES)))
    target = np.eye(len(CLASSES))[y]
    penalty = np.ones_like(w)
    penalty[-1] = 0.0
    for _ in range(steps):
        logits = z @ w
        p = np.exp(logits - logits.max(axis=1, keepdims=True))
        p /= p.sum(axis=1, keepdims=True)
        w -= rate * (z.T @ (p - target) / len(z) + l2 * penalty * w)
    return mean, scale, w


def _module_text(mean: np.ndarray, scale: np.ndarray, w: np.ndarray, note: str) -> str:
    """The weights module, laid out as ``ruff format`` lays it out."""

    def column(v: np.ndarray) -> str:
        return "(\n" + "".join(f"    {float(a):.6g},\n" for a in v) + ")"

    rows = "".join("    (" + ", ".join(f"{float(a):.6g}" for a in r) + "),\n" for r in w)
    return (
        '"""Weights of :mod:`skeleton.class_model`, written by benchmarks/train_class_model.py.\n\n'
        + textwrap.fill(note, width=92)
        + '\n"""\n\n'
        + f"FEATURE_MEAN = {column(mean)}\n"
        + f"FEATURE_SCALE = {column(scale)}\n"
        + "#: (features + 1) x classes (skeleton.outline_model.CLASSES); the last row: the bias.\n"
        + f"WEIGHTS = (\n{rows})\n"
    )


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--roots", type=int, nargs="*", default=list(range(20000, 20010)))
    ap.add_argument("--per-class", type=int, default=40)
    ap.add_argument("--l2", type=float, default=1e-2)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rate", type=float, default=0.5)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    if not args.roots or args.per_class < 1:
        print("need at least one root and one garment per class", file=sys.stderr)
        return 2
    x, y = _dataset(args.roots, args.per_class)
    mean, scale, w = _train(x, y, l2=args.l2, steps=args.steps, rate=args.rate)
    z = np.hstack([(x - mean) / scale, np.ones((len(x), 1))])
    accuracy = float(((z @ w).argmax(axis=1) == y).mean())
    note = (
        f"Extended generator, seed roots {args.roots[0]}-{args.roots[-1]}, "
        f"{args.per_class} per class: {len(y)} garments; L2 {args.l2}, {args.steps} steps; "
        f"training accuracy {accuracy:.3f}."
    )
    text = _module_text(mean, scale, w, note)
    fd, tmp = tempfile.mkstemp(dir=args.out.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, args.out)
    print(f"{note}\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
