"""``foldtree plan new`` and ``foldtree propose``: record a folding plan on a reference image,
and propose it on new garment images.

Only the standard library is imported at module level (``foldtree --help`` stays instant); the
skeleton pipeline and the matcher are imported inside the handlers.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from plans.proposal import Proposal
    from skeleton.graph import SkeletonGraph

_ACTION_RE = re.compile(r"^\s*(\d+)\s*:\s*(\d+)\s*(?::\s*([^:\s]+)\s*)?$")


class _DefaultLiftHeight:
    """``plans.plan.DEFAULT_LIFT_HEIGHT_M`` for the help text, imported only when the help is
    shown (this module imports only the standard library, so ``foldtree --help`` stays
    instant)."""

    def __str__(self) -> str:
        from plans.plan import DEFAULT_LIFT_HEIGHT_M

        return f"{DEFAULT_LIFT_HEIGHT_M:.2f}"


def register(subparsers: Any) -> None:
    """Add ``plan`` (with ``plan new``) and ``propose`` to the ``foldtree`` dispatcher."""
    plan = subparsers.add_parser(
        "plan",
        help="record folding plans",
        description="Record folding plans on the skeleton of a reference garment image.",
    )
    plan_sub = plan.add_subparsers(dest="plan_command", metavar="PLAN_COMMAND", required=True)
    new = plan_sub.add_parser(
        "new",
        help="record a plan from node ids of a reference image's skeleton",
        description=(
            "Extract the skeleton of REF_IMAGE (as `foldtree skeleton REF_IMAGE --json` prints "
            "it, with --class) and store it with the given actions as a folding plan."
        ),
    )
    new.add_argument(
        "--class", dest="garment_class", required=True, metavar="CLASS", help="garment class"
    )
    new.add_argument("--image", required=True, metavar="REF_IMAGE", help="reference image")
    action = new.add_argument(
        "--action",
        action="append",
        required=True,
        metavar="PICK:PLACE[:HEIGHT_M]",
        help="one fold: pick and place node ids, lift height [m] (default %(lift_default)s)",
    )
    action.lift_default = _DefaultLiftHeight()
    new.add_argument(
        "--out", required=True, metavar="PLAN.json", help="plan file to write (atomically)"
    )
    new.add_argument("--name", default=None, help="plan name (default: the output file's stem)")
    new.add_argument(
        "--force-class",
        action="store_true",
        help="record the plan for --class even when the reference image looks like another "
        "class (the skeleton's class inference)",
    )
    new.set_defaults(handler=_handle_plan_new)

    propose = subparsers.add_parser(
        "propose",
        help="propose a plan's actions on new garment images",
        description=(
            "For every IMAGE, extract its skeleton and propose each action of the plan on it. "
            "With --json, print one JSON object per image per line."
        ),
    )
    propose.add_argument(
        "--plan", required=True, metavar="PLAN.json", help="plan file (foldtree.plan/1)"
    )
    propose.add_argument("images", nargs="+", metavar="IMAGE", help="garment images")
    propose.add_argument("--json", action="store_true", help="JSON Lines output")
    propose.add_argument(
        "--overlay",
        metavar="DIR",
        default=None,
        help=(
            "write DIR/<image stem>.proposal.png per image: the skeleton and the proposed "
            "pick -> place arrows (step, lift height, confidence; orange = check it)"
        ),
    )
    propose.set_defaults(handler=_handle_propose)


def parse_action_spec(spec: str) -> tuple[int, int, float]:
    """Parse ``PICK:PLACE[:HEIGHT_M]`` (default height ``plans.plan.DEFAULT_LIFT_HEIGHT_M``);
    raises :class:`InputError` naming the bad value."""
    from plans.plan import DEFAULT_LIFT_HEIGHT_M
    from skeleton.errors import InputError

    m = _ACTION_RE.match(spec)
    if m is None:
        raise InputError(
            f"--action {spec!r} is not PICK:PLACE[:HEIGHT_M] (node ids as printed by "
            "`foldtree skeleton IMAGE --json`, e.g. 1:3 or 1:3:0.12)"
        )
    height = DEFAULT_LIFT_HEIGHT_M
    if m.group(3) is not None:
        try:
            height = float(m.group(3))
        except ValueError:
            raise InputError(
                f"--action {spec!r}: height {m.group(3)!r} is not a number in metres"
            ) from None
    return int(m.group(1)), int(m.group(2)), height


def _check_class(path: str, image: Any, garment_class: Any) -> None:
    """Refuse a reference image whose garment the skeleton's class inference takes for another
    class: a plan for trousers recorded on a shirt replicates nothing sensible. An image whose
    class cannot be inferred is not refused (the extraction with the class given worked)."""
    from plans.plan import PlanError
    from skeleton.errors import FoldtreeError
    from skeleton.pipeline import extract_skeleton

    try:
        inferred = extract_skeleton(image).garment_class
    except FoldtreeError:
        return
    if inferred is not None and inferred != garment_class:
        raise PlanError(
            f"{path}: the garment looks like a {inferred.value}, not a {garment_class.value} "
            f"(the skeleton's class inference); give --class {inferred.value}, or "
            "--force-class to record the plan as given"
        )


def _handle_plan_new(args: argparse.Namespace) -> int:
    from plans.plan import FoldAction, FoldingPlan, PlanError, save_plan
    from skeleton.errors import FoldtreeError
    from skeleton.garment_classes import parse_garment_class
    from skeleton.pipeline import extract_skeleton, load_image

    garment_class = parse_garment_class(args.garment_class)
    specs = [parse_action_spec(s) for s in args.action]  # all syntax errors before the work
    actions = []
    for k, (pick, place, height) in enumerate(specs):
        try:
            actions.append(FoldAction(pick, place, height))
        except PlanError as exc:
            raise PlanError(f"--action {args.action[k]!r}: {exc}") from None
    image = load_image(args.image)
    try:
        skeleton = extract_skeleton(image, garment_class=garment_class)
    except FoldtreeError as exc:
        raise type(exc)(f"{args.image}: {exc}") from None
    if not args.force_class:
        _check_class(args.image, image, garment_class)
    n = len(skeleton.nodes)
    for spec, (pick, place, _) in zip(args.action, specs, strict=True):
        for what, node_id in (("pick", pick), ("place", place)):
            if node_id >= n:
                raise PlanError(
                    f"--action {spec!r}: {what} node {node_id} is not a node of the skeleton "
                    f"of {args.image} (nodes 0..{n - 1}; see `foldtree skeleton "
                    f"{args.image} --json`)"
                )
    out = Path(args.out)
    try:
        plan = FoldingPlan.create(
            garment_class, skeleton, actions, name=args.name if args.name else out.stem
        )
    except PlanError as exc:
        raise PlanError(f"{args.image}: {exc}") from None
    if not out.parent.is_dir():
        raise PlanError(f"--out {args.out!r}: the directory {str(out.parent)!r} does not exist")
    if out.is_dir():
        # os.replace onto a directory would raise; say what to give instead
        raise PlanError(f"--out {args.out!r} is a directory; give a file name such as PLAN.json")
    try:
        save_plan(plan, out)
    except OSError as exc:
        raise PlanError(
            f"--out {args.out!r}: cannot write the plan: {exc.strerror or exc}"
        ) from None
    sys.stderr.write(
        f"wrote {out}: {len(plan.actions)} action(s) for {garment_class.value} on a skeleton "
        f"with {n} nodes\n"
    )
    return 0


def _handle_propose(args: argparse.Namespace) -> int:
    from plans.plan import load_plan
    from plans.proposal import propose
    from skeleton.errors import FoldtreeError, InputError
    from skeleton.pipeline import extract_skeleton, load_image

    plan = load_plan(args.plan)
    if args.overlay is not None and not Path(args.overlay).is_dir():
        raise InputError(f"--overlay {args.overlay!r}: not an existing directory (create it first)")
    code = 0
    for path in args.images:
        try:
            image = load_image(path)
        except InputError as exc:
            _report_bad_image(path, exc)
            code = 2
            continue
        try:
            skeleton = extract_skeleton(image, garment_class=plan.garment_class)
            proposal = propose(plan, skeleton)
            doc: dict[str, Any] = {"path": path, **proposal.to_json_dict()}
            if args.overlay is not None:
                _write_proposal_overlay(Path(args.overlay), path, image, skeleton, proposal)
        except InputError as exc:
            _report_bad_image(path, exc)
            code = 2
            continue
        except FoldtreeError as exc:
            # No usable skeleton (e.g. no garment found) is a representation failure, which is
            # a result for this image, not bad input.
            doc = {"path": path, "representation": "mismatch", "actions": [], "reason": str(exc)}
            if args.overlay is not None:
                _write_proposal_overlay(Path(args.overlay), path, image, None, None, str(exc))
        sys.stdout.write((json.dumps(doc) if args.json else _describe(doc)) + "\n")
        sys.stdout.flush()
    return code


def _write_proposal_overlay(
    out_dir: Path,
    path: str,
    image: np.ndarray,
    skeleton: SkeletonGraph | None,
    proposal: Proposal | None,
    reason: str = "",
) -> None:
    """``out_dir/<stem>.proposal.png``: the skeleton, and per action an arrow from pick to
    place labelled with its step (1-based, as an operator counts), lift height and
    confidence; actions below :data:`plans.proposal.REVIEW_BELOW_CONFIDENCE` in orange. A
    mismatch shows the skeleton (if any) and the reason."""
    from skeleton.overlay import Arrow, draw_arrows, draw_overlay, write_png

    arrows = [
        Arrow(
            a.pick_xy,
            a.place_xy,
            f"{a.step + 1}: lift {a.lift_height_m:.2f} m, conf {a.confidence:.2f}",
            flagged=a.needs_review,
        )
        for a in (proposal.actions if proposal is not None else ())
    ]
    if proposal is not None and proposal.representation == "matched":
        title = f"matched, confidence {proposal.confidence:.2f}"
    else:
        title = f"mismatch: {proposal.reason if proposal is not None else reason}"[:90]
    base = image if skeleton is None else draw_overlay(image, skeleton)
    write_png(out_dir / f"{Path(path).stem}.proposal.png", draw_arrows(base, arrows, title=title))


def _report_bad_image(path: str, exc: Exception) -> None:
    msg = str(exc)
    where = "" if msg.startswith(path) else f"{path}: "
    sys.stderr.write(f"foldtree propose: error: {where}{msg}\n")


def _describe(doc: dict[str, Any]) -> str:
    lines = [f"{doc['path']}: {doc['representation']} ({doc.get('reason', '')})"]
    for a in doc["actions"]:
        px, py = a["pick"]["xy"]
        qx, qy = a["place"]["xy"]
        lines.append(
            f"  step {a['step']}: pick node {a['pick']['node']} at ({px:.1f}, {py:.1f}) -> "
            f"place node {a['place']['node']} at ({qx:.1f}, {qy:.1f}), lift "
            f"{a['lift_height_m']:.3f} m, confidence {a['confidence']:.2f}"
        )
    return "\n".join(lines)
