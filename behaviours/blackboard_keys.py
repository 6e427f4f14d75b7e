"""Every blackboard key of the folding tree, in one place.

Why constants: a typo in a key string is a silent bug in py_trees (a reader sees "key does not
exist" and fails). Each behaviour's docstring lists the keys it reads and writes by these names;
``docs/tree.md`` has the same table.

All keys live under the ``/foldtree`` namespace so that other trees (a ROS wrapper, a live
viewer) can share the global blackboard without collisions.
"""

from __future__ import annotations

NAMESPACE = "/foldtree"

# -- operator inbox (written by OperatorInbox, the only reader of the channel) ----------------
#: deque[Decision]: operator decisions not yet consumed by a waiting behaviour.
PENDING_DECISIONS = f"{NAMESPACE}/pending_decisions"
#: bool: the operator pressed STOP; the stop branch preempts the workflow.
STOP_REQUESTED = f"{NAMESPACE}/stop_requested"
#: bool: an operator is attached right now (waits pause while False).
OPERATOR_CONNECTED = f"{NAMESPACE}/operator_connected"

# -- the run -------------------------------------------------------------------------------
#: FoldingPlan: the exemplary plan being replicated.
PLAN = f"{NAMESPACE}/plan"
#: list[int]: the step indices of the plan (the source of "for every action").
PLAN_STEPS = f"{NAMESPACE}/plan_steps"
#: list[GarmentJob]: the garments of the run (the source of "for every garment").
GARMENT_JOBS = f"{NAMESPACE}/garment_jobs"
#: list[GarmentOutcome]: finished garments, in order.
RESULTS = f"{NAMESPACE}/results"
#: concurrent.futures.Future | None: the fold being executed (the stop branch waits on it).
MOTION_FUTURE = f"{NAMESPACE}/motion_future"
#: str: why the stop branch could not confirm the robot at rest ("" when it could).
HALT_FAILURE = f"{NAMESPACE}/halt_failure"

# -- the current garment -----------------------------------------------------------------------
#: GarmentJob: the garment being folded.
CURRENT_JOB = f"{NAMESPACE}/current_job"
#: GarmentTally: the counts and records of the current garment (mutable, reset per garment).
TALLY = f"{NAMESPACE}/tally"
#: dict[str, XY] | None: simulated ground-truth part positions [px] (None on a real robot).
GROUND_TRUTH = f"{NAMESPACE}/ground_truth"
#: np.ndarray (H, W, 3) uint8: the latest camera image.
CAMERA_IMAGE = f"{NAMESPACE}/camera_image"
#: np.ndarray | None: the image before the first fold of the current garment.
BEFORE_IMAGE = f"{NAMESPACE}/before_image"
#: np.ndarray | None: the image after the last fold of the current garment.
AFTER_IMAGE = f"{NAMESPACE}/after_image"
#: SkeletonGraph | None: the current skeleton (operator MOVE_NODE edits applied).
SKELETON = f"{NAMESPACE}/skeleton"
#: str: why the skeleton is None (extraction error message), "" otherwise.
SKELETON_ERROR = f"{NAMESPACE}/skeleton_error"
#: bool: the operator's verdict on the representation.
REPRESENTATION_ACCEPTED = f"{NAMESPACE}/representation_accepted"

# -- the current action ------------------------------------------------------------------------
#: int: index of the plan action being replicated.
STEP = f"{NAMESPACE}/step"
#: ShownAction | None: the action shown to the operator / about to be executed.
CURRENT_ACTION = f"{NAMESPACE}/current_action"
#: bool: the operator sent the proposed action to the robot unchanged.
PROPOSAL_ACCEPTED = f"{NAMESPACE}/proposal_accepted"
#: list[ShownAction]: the plan the operator defined after rejecting the representation.
NEW_PLAN_ACTIONS = f"{NAMESPACE}/new_plan_actions"

ALL_KEYS: tuple[str, ...] = (
    PENDING_DECISIONS,
    STOP_REQUESTED,
    OPERATOR_CONNECTED,
    PLAN,
    PLAN_STEPS,
    GARMENT_JOBS,
    RESULTS,
    MOTION_FUTURE,
    HALT_FAILURE,
    CURRENT_JOB,
    TALLY,
    GROUND_TRUTH,
    CAMERA_IMAGE,
    BEFORE_IMAGE,
    AFTER_IMAGE,
    SKELETON,
    SKELETON_ERROR,
    REPRESENTATION_ACCEPTED,
    STEP,
    CURRENT_ACTION,
    PROPOSAL_ACCEPTED,
    NEW_PLAN_ACTIONS,
)
