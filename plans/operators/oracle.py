"""The oracle operator: a simulated human who sees where the garment's parts really are.

Why an oracle: Table I counts how often the *user* had to intervene. In simulation the generator
knows each garment's semantic points (``GroundTruthUpdate``), so a scripted operator can judge
the robot exactly as the paper's user did: accept the representation when the skeleton offers a
node at every part the plan picks or places at, accept a proposal only when it picks and places
on the right parts (``plans.proposal_check.action_is_correct``), and otherwise define the right
action itself.

The oracle is prompt-driven and stateless per prompt (:meth:`OracleOperator.decide`): the noisy
operator reuses it and perturbs its answers. It answers every prompt at most once, so a prompt
re-sent after a reconnect never produces a second decision; a prompt again (the next
``attempt``: a reminder, a reset while defining an action) is answered again.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from plans.dialogue import (
    Decision,
    DecisionKind,
    GroundTruthUpdate,
    OperatorUpdate,
    PromptUpdate,
    ProposalUpdate,
    SkeletonUpdate,
    WaitingFor,
)
from plans.operators.base import OperatorModel
from skeleton.errors import InputError
from skeleton.graph import XY, SkeletonGraph

if TYPE_CHECKING:
    from plans.plan import FoldAction, FoldingPlan

_log = logging.getLogger(__name__)

#: (garment_index, step, waiting_for, attempt): one prompt, answered once.
PromptKey = tuple[int, int, WaitingFor, int]


def _inside(xy: XY, image_size: tuple[int, int]) -> XY:
    """``xy`` [px] moved to the nearest point of the image (width, height) when outside."""
    w, h = image_size
    return (min(max(float(xy[0]), 0.0), w - 1.0), min(max(float(xy[1]), 0.0), h - 1.0))


def _template(kind: DecisionKind, **fields: Any) -> Decision:
    """A decision without its sequence number (the sending model stamps it)."""
    return Decision(kind=kind, seq=0, **fields)


class OracleOperator(OperatorModel):
    """Answers every prompt from the garment's ground truth.

    Parameters
    ----------
    plan
        The exemplary folding plan being replicated (what the user wants done).
    node_tolerance
        A skeleton node (or a proposed point) counts as "at" a part when it lies within this
        fraction of the garment's size (``frame.size_px``) of the part's true position.
    node_tolerance_px
        Instead, that distance in pixels (labels that come with their own tolerance, such as
        a labelled photo's share of its box diagonal, need no skeleton to state it).
    """

    def __init__(
        self,
        plan: FoldingPlan,
        *,
        node_tolerance: float = 0.1,
        node_tolerance_px: float | None = None,
    ) -> None:
        super().__init__()
        if not node_tolerance > 0:
            raise InputError(f"node_tolerance must be > 0, got {node_tolerance!r}")
        if node_tolerance_px is not None and not node_tolerance_px > 0:
            raise InputError(f"node_tolerance_px must be > 0, got {node_tolerance_px!r}")
        self._plan = plan
        self._tolerance = node_tolerance
        self._tolerance_px = node_tolerance_px
        self._truth: dict[int, dict[str, XY]] = {}
        self._skeletons: dict[int, SkeletonGraph] = {}
        self._shown: dict[tuple[int, int], ProposalUpdate] = {}
        self._answered: set[PromptKey] = set()
        self._latest_garment = -1

    @property
    def plan(self) -> FoldingPlan:
        return self._plan

    # -- what the oracle sees ----------------------------------------------------------------
    def observe(self, update: OperatorUpdate) -> None:
        """Remember what the tree showed (ground truth, skeleton, proposal) of the current
        garment; a later garment's first update forgets the earlier ones (garments come in
        order), so that a run of hundreds of garments does not keep every skeleton."""
        index = getattr(update, "garment_index", None)
        if isinstance(index, int) and isinstance(
            update, GroundTruthUpdate | SkeletonUpdate | ProposalUpdate | PromptUpdate
        ):
            self._forget_before(index)
        if isinstance(update, GroundTruthUpdate):
            self._truth[update.garment_index] = dict(update.points_xy)
        elif isinstance(update, SkeletonUpdate):
            self._skeletons[update.garment_index] = update.skeleton
        elif isinstance(update, ProposalUpdate):
            self._shown[(update.garment_index, update.step)] = update

    def _forget_before(self, garment_index: int) -> None:
        if garment_index <= self._latest_garment:
            return
        self._latest_garment = garment_index
        self._truth = {g: t for g, t in self._truth.items() if g >= garment_index}
        self._skeletons = {g: s for g, s in self._skeletons.items() if g >= garment_index}
        self._shown = {k: v for k, v in self._shown.items() if k[0] >= garment_index}
        self._answered = {k for k in self._answered if k[0] >= garment_index}

    def is_new_prompt(self, prompt: PromptUpdate) -> bool:
        """True the first time a prompt (and attempt) is seen (re-sent prompts are ignored)."""
        if prompt.waiting_for is WaitingFor.NOTHING:
            return False
        key = (prompt.garment_index, prompt.step, prompt.waiting_for, prompt.attempt)
        if key in self._answered:
            return False
        self._answered.add(key)
        return True

    def on_update(self, update: OperatorUpdate) -> None:
        self.observe(update)
        if isinstance(update, PromptUpdate) and self.is_new_prompt(update):
            for template in self.decide(update):
                self.send(replace(template, seq=self.next_seq()))

    # -- what the oracle decides ---------------------------------------------------------------
    def decide(self, prompt: PromptUpdate) -> list[Decision]:
        """The decisions (``seq`` unset) a careful user makes for ``prompt``."""
        g, step = prompt.garment_index, prompt.step
        if prompt.waiting_for is WaitingFor.REPRESENTATION:
            ok = self.representation_is_usable(g)
            kind = DecisionKind.ACCEPT_REPRESENTATION if ok else DecisionKind.REJECT_REPRESENTATION
            return [_template(kind)]
        if prompt.waiting_for is WaitingFor.PROPOSE_REQUEST:
            return [_template(DecisionKind.PROPOSE_ACTION)]
        if prompt.waiting_for is WaitingFor.PROPOSAL_DECISION:
            shown = self._shown.get((g, step))
            if shown is not None and self.proposal_is_right(shown):
                return [_template(DecisionKind.SEND_ACTION_TO_ROBOT)]
            return [_template(DecisionKind.RESET_ACTION)]
        if prompt.waiting_for is WaitingFor.OPERATOR_ACTION:
            return [self.right_action(g, step), _template(DecisionKind.SEND_ACTION_TO_ROBOT)]
        if prompt.waiting_for is WaitingFor.NEW_PLAN:
            out: list[Decision] = []
            for i in range(len(self._plan.actions)):
                out += [self.right_action(g, i), _template(DecisionKind.ADD_ACTION_TO_PLAN)]
            return [*out, _template(DecisionKind.SAVE_PLAN)]
        return []

    def representation_is_usable(self, garment_index: int) -> bool:
        """Whether the skeleton has a node near every part the plan needs."""
        skeleton = self._skeletons.get(garment_index)
        truth = self._truth.get(garment_index)
        if skeleton is None:
            return False
        if truth is None:
            _log.warning("oracle: no ground truth for garment %d; accepting", garment_index)
            return True
        radius = self._tolerance_of(skeleton) * skeleton.frame.size_px
        for part in self.required_parts():
            if part not in truth:
                continue
            if self._nearest_node(skeleton, truth[part])[1] > radius:
                return False
        return True

    def required_parts(self) -> list[str]:
        """The semantic parts the plan's actions pick or place at (reference nodes with one)."""
        from plans.proposal_check import reference_part_of_node

        parts: list[str] = []
        for action in self._plan.actions:
            for node in (action.pick_node, action.place_node):
                part = reference_part_of_node(self._plan, node)
                if part not in parts:
                    parts.append(part)
        return parts

    def proposal_is_right(self, shown: ProposalUpdate) -> bool:
        truth = self._truth.get(shown.garment_index)
        skeleton = self._skeletons.get(shown.garment_index)
        if truth is None or skeleton is None:
            return True  # nothing to judge against: trust the robot, as a hurried user would
        from plans.proposal import ProposedAction
        from plans.proposal_check import action_is_correct, reference_part_of_node

        if not 0 <= shown.step < len(self._plan.actions):
            return False
        action = self._plan.actions[shown.step]
        unseen = {
            reference_part_of_node(self._plan, n) for n in (action.pick_node, action.place_node)
        } - set(truth)
        if unseen:
            # a part with no ground truth (hidden on a photo) cannot be judged: as above, and
            # as the representation check skips it
            _log.info(
                "oracle: garment %d has no ground truth for %s; accepting step %d",
                shown.garment_index,
                sorted(unseen),
                shown.step,
            )
            return True
        # The shown points include the plan's offsets; the check removes them again.
        proposed = ProposedAction(
            step=shown.step,
            pick_node=shown.pick_node,
            pick_xy=shown.pick_xy,
            place_node=shown.place_node,
            place_xy=shown.place_xy,
            lift_height_m=shown.lift_height_m,
            confidence=min(1.0, max(0.0, shown.confidence)),
            pick_offset_px=skeleton.frame.offset_to_image(action.pick_offset_uv),
            place_offset_px=skeleton.frame.offset_to_image(action.place_offset_uv),
        )
        return bool(
            action_is_correct(
                self._plan,
                proposed,
                truth,
                skeleton.frame.size_px,
                frame=skeleton.frame,
                tolerance_frac=self._tolerance_of(skeleton),
            )
        )

    def right_action(self, garment_index: int, step: int) -> Decision:
        """DEFINE_ACTION for plan step ``step`` from ground truth: the nearest skeleton node when
        it is close enough to the true point, otherwise the true point itself (off-node)."""
        if not 0 <= step < len(self._plan.actions):
            raise InputError(f"plan has no step {step} (it has {len(self._plan.actions)})")
        action = self._plan.actions[step]
        skeleton = self._skeletons.get(garment_index)
        pick = self.target_xy(garment_index, action, pick=True)
        place = self.target_xy(garment_index, action, pick=False)
        pick_node, pick_xy = self._snap(skeleton, pick)
        place_node, place_xy = self._snap(skeleton, place)
        return _template(
            DecisionKind.DEFINE_ACTION,
            pick_node=pick_node,
            place_node=place_node,
            pick_xy=pick_xy,
            place_xy=place_xy,
            lift_height_m=action.lift_height_m,
        )

    def target_xy(self, garment_index: int, action: FoldAction, *, pick: bool) -> XY:
        """Where the user really wants to pick (or place) on this garment [px]: the true
        position of the node's part, displaced as in the reference garment's frame (for a node
        without a part of its own), plus the action's offset."""
        from plans.proposal_check import reference_part_of_node

        node = action.pick_node if pick else action.place_node
        offset_uv = action.pick_offset_uv if pick else action.place_offset_uv
        skeleton = self._skeletons.get(garment_index)
        truth = self._truth.get(garment_index, {})
        reference = self._plan.reference
        part = reference_part_of_node(self._plan, node)
        if part not in truth:
            # No ground truth for the part: carry the reference position over by garment frame
            # (a hidden part of a photo); a user clicks inside the image, so the point stays in.
            ref_uv = reference.frame.to_garment(reference.node(node).xy)
            uv = (ref_uv[0] + offset_uv[0], ref_uv[1] + offset_uv[1])
            if skeleton is None:
                return reference.node(node).xy
            return _inside(skeleton.frame.to_image(uv), skeleton.image_size)
        x, y = truth[part]
        if skeleton is None:
            return (float(x), float(y))
        du, dv = offset_uv
        part_node = reference.node_by_part(part)
        if reference.node(node).part is None and part_node is not None:
            nu, nv = reference.frame.to_garment(reference.node(node).xy)
            pu, pv = reference.frame.to_garment(part_node.xy)
            du, dv = du + nu - pu, dv + nv - pv
        dx, dy = skeleton.frame.offset_to_image((du, dv))
        return (float(x + dx), float(y + dy))

    def _snap(self, skeleton: SkeletonGraph | None, xy: XY) -> tuple[int | None, XY | None]:
        if skeleton is None or not skeleton.nodes:
            return None, xy
        node_id, dist = self._nearest_node(skeleton, xy)
        if dist <= 0.5 * self._tolerance_of(skeleton) * skeleton.frame.size_px:
            return node_id, None
        return None, xy

    def _tolerance_of(self, skeleton: SkeletonGraph) -> float:
        """The judging tolerance as a fraction of this skeleton's garment size."""
        if self._tolerance_px is None or not skeleton.frame.size_px > 0:
            return self._tolerance
        return self._tolerance_px / skeleton.frame.size_px

    @staticmethod
    def _nearest_node(skeleton: SkeletonGraph, xy: XY) -> tuple[int, float]:
        best, best_d = -1, math.inf
        for nd in skeleton.nodes:
            d = math.hypot(nd.xy[0] - xy[0], nd.xy[1] - xy[1])
            if d < best_d:
                best, best_d = nd.id, d
        return best, best_d
