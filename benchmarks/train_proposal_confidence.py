"""Train the proposals' confidence (:mod:`plans.proposal_confidence`) and write its weights to
``plans/proposal_confidence_weights.py``.

Data: every example plan in ``plans/`` proposed on the extended generator's garments of its
class (``--per-class`` per class and seed root, drawn as ``benchmarks/proposal_accuracy.py``
draws them: :func:`plans.proposal_eval.heldout_garment_rng`), skeletons extracted from the
image with the class given; each matched action is labelled right or wrong by
:func:`plans.proposal_check.action_is_correct` against the generator's parts, and described
by :func:`plans.proposal_confidence.action_features`. Default roots: the tuning roots
1000-3000 and 20000-20009. Model: one logistic regression per garment family (tops, legged
garments, skirts), features standardised, L2 penalty ``--l2`` (not on the bias), Newton steps
from zero (deterministic).

``--check ROOT...`` prints the AUROC of the trained model on other roots without training on
them (what the final figure on a fresh root uses).

Run: ``.venv/bin/python benchmarks/train_proposal_confidence.py`` (a few minutes on one core).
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

from plans.plan import load_plan  # noqa: E402
from plans.proposal import propose  # noqa: E402
from plans.proposal_check import action_is_correct  # noqa: E402
from plans.proposal_confidence import FEATURES, action_features  # noqa: E402
from plans.proposal_eval import auroc, heldout_garment_rng  # noqa: E402
from skeleton.errors import FoldtreeError  # noqa: E402
from skeleton.garment_classes import garment_family  # noqa: E402
from skeleton.pipeline import extract_skeleton  # noqa: E402
from skeleton.synthetic import generate_garment  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "plans" / "proposal_confidence_weights.py"
TUNING_ROOTS = [1000, 2000, 3000, *range(20000, 20010)]
FAMILIES = ("top", "legged", "skirt")

Data = tuple[np.ndarray, np.ndarray, np.ndarray]
Model = tuple[np.ndarray, np.ndarray, np.ndarray]


def dataset(root: int, per_class: int) -> Data:
    """Features (n, len(FEATURES)), labels (n,: 1 = right) and garment families (n,) of
    every matched action on ``per_class`` garments of each plan's class from seed root
    ``root``."""
    plans = [load_plan(p) for p in sorted((REPO / "plans").glob("*.json"))]
    xs, ys, fs = [], [], []
    for cls in dict.fromkeys(p.garment_class for p in plans):
        for k in range(per_class):
            garment = generate_garment(
                cls, heldout_garment_rng(cls, k, seed=root), variety="extended"
            )
            size_px = float(np.sqrt(np.count_nonzero(garment.mask)))
            try:
                skeleton = extract_skeleton(garment.image_rgb, garment_class=cls)
            except FoldtreeError:
                continue
            for plan in (p for p in plans if p.garment_class == cls):
                proposal = propose(plan, skeleton)
                if proposal.representation != "matched":
                    continue
                for a in proposal.actions:
                    x = action_features(
                        plan, skeleton, a.step, a.pick_node, a.place_node,
                        proposal.node_confidence,
                    )  # fmt: skip
                    if x is None:
                        continue
                    xs.append(x)
                    fs.append(garment_family(cls))
                    ys.append(
                        action_is_correct(plan, a, garment.parts_xy, size_px, frame=skeleton.frame)
                    )
    return np.array(xs).reshape(-1, len(FEATURES)), np.array(ys, dtype=float), np.array(fs)


def train(x: np.ndarray, y: np.ndarray, *, l2: float, steps: int) -> Model:
    """``(mean, scale, weights)``: weights (features + 1,) with the bias last."""
    mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-9
    z = np.hstack([(x - mean) / scale, np.ones((len(x), 1))])
    penalty = np.diag(np.r_[np.ones(z.shape[1] - 1), 0.0]) * l2 * len(z)
    w = np.zeros(z.shape[1])
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-(z @ w)))
        grad = z.T @ (p - y) + penalty @ w
        hess = (z * (p * (1.0 - p))[:, None]).T @ z + penalty
        w = w - np.linalg.solve(hess, grad)
    return mean, scale, w


def predict(models: dict[str, Model], data: Data) -> np.ndarray:
    """Each action's probability of being right, by its family's model."""
    x, _, fam = data
    p = np.zeros(len(x))
    for f, (mean, scale, w) in models.items():
        mine = fam == f
        p[mine] = 1.0 / (1.0 + np.exp(-(((x[mine] - mean) / scale) @ w[:-1] + w[-1])))
    return p


def _module_text(models: dict[str, Model], note: str) -> str:
    """The weights module, laid out as ``ruff format`` lays it out."""

    def table(k: int) -> str:
        rows = "".join(
            f'    "{f}": (\n' + "".join(f"        {float(a):.6g},\n" for a in m[k]) + "    ),\n"
            for f, m in models.items()
        )
        return "{\n" + rows + "}"

    return (
        '"""Weights of :mod:`plans.proposal_confidence`, written by\n'
        "benchmarks/train_proposal_confidence.py.\n\n"
        + textwrap.fill(note, width=92)
        + '\n"""\n\n'
        + "#: Per garment family (skeleton.garment_classes.garment_family), one value per feature\n"
        + "#: (plans.proposal_confidence.FEATURES); the weights end with the bias.\n"
        + f"FEATURE_MEAN = {table(0)}\n"
        + f"FEATURE_SCALE = {table(1)}\n"
        + f"WEIGHTS = {table(2)}\n"
    )


def _report(name: str, p: np.ndarray, y: np.ndarray) -> str:
    return (
        f"{name}: {len(y)} actions, {int((1 - y).sum())} wrong, "
        f"AUROC {auroc(p[y == 1].tolist(), p[y == 0].tolist()):.3f}"
    )


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--roots", type=int, nargs="*", default=TUNING_ROOTS)
    ap.add_argument("--per-class", type=int, default=40)
    ap.add_argument("--l2", type=float, default=1e-2)
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--check", type=int, nargs="*", default=[], help="roots to evaluate on")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    if not args.roots or args.per_class < 1:
        print("need at least one root and one garment per class", file=sys.stderr)
        return 2
    parts = [dataset(r, args.per_class) for r in args.roots]
    data = (
        np.vstack([p[0] for p in parts]),
        np.concatenate([p[1] for p in parts]),
        np.concatenate([p[2] for p in parts]),
    )
    x, y, fam = data
    models = {f: train(x[fam == f], y[fam == f], l2=args.l2, steps=args.steps) for f in FAMILIES}
    for root, part in zip(args.roots, parts, strict=True):
        print(_report(f"root {root} (trained on)", predict(models, part), part[1]))
    for root in args.check:
        part = dataset(root, args.per_class)
        print(_report(f"root {root} (not trained on)", predict(models, part), part[1]))
    roots = ", ".join(str(r) for r in args.roots)
    note = (
        f"Extended generator, seed roots {roots}, {args.per_class} per class: {len(y)} "
        f"matched actions ({int((1 - y).sum())} wrong); L2 {args.l2}, {args.steps} Newton "
        f"steps; training AUROC {auroc(*_split(predict(models, data), y)):.3f}."
    )
    fd, tmp = tempfile.mkstemp(dir=args.out.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(_module_text(models, note))
    os.replace(tmp, args.out)
    print(f"{note}\nwrote {args.out}")
    return 0


def _split(p: np.ndarray, y: np.ndarray) -> tuple[list[float], list[float]]:
    return p[y == 1].tolist(), p[y == 0].tolist()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
