"""Inverse kinematics for top-down grasps: the gripper's z axis points at the table, yaw is free.

Why this formulation: a cloth fold only needs the finger tips at a point with the fingers
vertical; the rotation about the vertical (yaw) does not matter, which leaves Baxter's 7-DoF arm
two redundant degrees of freedom. We solve the 5 constraints (3 position, 2 tilt) with damped
least squares (Levenberg-Marquardt style) on the analytic Jacobian, clamp to the joint limits
with an active set (a joint pushed against its limit is frozen for the re-solve so the others
compensate), and warm-start from the current joints so that consecutive targets on a path get
continuous solutions. Everything is batched over targets: a whole Cartesian path costs a few
numpy calls per iteration, not a Python loop per point.

An unreachable target raises :class:`~baxter.errors.IKError`; we never return a configuration
that misses the target.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from baxter.backend import Arm
from baxter.errors import IKError
from baxter.model import NEUTRAL_Q, ArmModel, BaxterModel, Frame, default_model

#: The desired gripper z axis in the base frame: straight down.
Z_DOWN: np.ndarray = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class IKOptions:
    """Tolerances and effort of the solver.

    position_tol_m : accepted position error of the tool frame [m].
    tilt_tol_rad : accepted angle between the gripper z axis and straight down [rad].
    max_iterations : Gauss-Newton steps per attempt.
    damping : Levenberg-Marquardt damping lambda (added as lambda^2 to J J^T).
    max_step_rad : largest joint step per iteration (inf-norm) [rad]; keeps steps local.
    restarts : random seeds tried (in one batch) when the warm start fails.
    max_path_step_rad : along a path, consecutive solutions may differ by at most this in any
        joint [rad]; larger jumps (a branch switch) are re-solved from the previous point.
    """

    position_tol_m: float = 1e-4
    tilt_tol_rad: float = 1e-3
    max_iterations: int = 40
    damping: float = 1e-3
    max_step_rad: float = 0.4
    restarts: int = 24
    max_path_step_rad: float = 0.35

    def __post_init__(self) -> None:
        for name in ("position_tol_m", "tilt_tol_rad", "damping", "max_step_rad"):
            if not getattr(self, name) > 0:
                raise ValueError(f"IKOptions.{name} must be positive, got {getattr(self, name)}")
        if self.max_iterations < 1 or self.restarts < 0:
            raise ValueError("IKOptions: max_iterations >= 1 and restarts >= 0 required")


def jacobian(
    arm: ArmModel, q: np.ndarray, frame: Frame = "gripper"
) -> tuple[np.ndarray, np.ndarray]:
    """Pose and geometric Jacobian of ``frame`` in the base frame.

    Parameters
    ----------
    q : (N, 7) joint angles [rad].

    Returns
    -------
    T : (N, 4, 4) ``T_base_frame``.
    J : (N, 6, 7) rows 0-2 linear velocity [m/rad], rows 3-5 angular velocity [rad/rad].
    """
    frames = arm.joint_frames(q)
    T = frames[:, 6] @ arm.frame_offset(frame)
    z = frames[:, :, :3, 2]  # (N, 7, 3) joint axes
    p = frames[:, :, :3, 3]  # (N, 7, 3) joint origins
    lin = np.cross(z, T[:, None, :3, 3] - p)  # (N, 7, 3)
    J = np.concatenate([lin, z], axis=2).transpose(0, 2, 1)
    return T, J


_YZX = np.array([1, 2, 0])
_ZXY = np.array([2, 0, 1])


def _topdown_system(arm: ArmModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tool position (N, 3), tool z axis (N, 3) and the 6x7 task Jacobian (N, 6, 7) whose
    angular rows have the free yaw (rotation about the tool z axis) projected out."""
    frames = arm.joint_frames(q)
    T = frames[:, 6] @ arm.frame_offset("gripper")
    pe, ze = T[:, :3, 3], T[:, :3, 2]
    z = frames[:, :, :3, 2]  # (N, 7, 3) joint axes
    d = pe[:, None, :] - frames[:, :, :3, 3]
    J = np.empty((q.shape[0], 6, 7))
    # Linear rows: z x d for all three components at once (the same products, elementwise).
    J[:, :3] = (z[:, :, _YZX] * d[:, :, _ZXY] - z[:, :, _ZXY] * d[:, :, _YZX]).transpose(0, 2, 1)
    along = np.einsum("ni,nji->nj", ze, z)  # (N, 7) yaw component of each joint axis
    J[:, 3:] = z.transpose(0, 2, 1) - ze[:, :, None] * along[:, None, :]
    return pe, ze, J


def solve_batch(
    arm: ArmModel,
    p_targets: np.ndarray,
    q_seeds: np.ndarray,
    *,
    options: IKOptions = IKOptions(),
    stop_at_first: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped-least-squares IK for N top-down targets at once.

    Parameters
    ----------
    p_targets : (N, 3) tool-frame positions in the base frame [m].
    q_seeds : (N, 7) starting joint angles [rad] (clipped to the limits).
    stop_at_first : stop as soon as one target converged (random restarts of one target).

    Returns
    -------
    q : (N, 7) joint angles inside the limits [rad].
    ok : (N,) bool, True where both tolerances are met.
    """
    p_targets = np.atleast_2d(np.asarray(p_targets, dtype=float))
    q = arm.clip(np.atleast_2d(np.asarray(q_seeds, dtype=float)))
    n = q.shape[0]
    ok = np.zeros(n, dtype=bool)
    lam2_eye = options.damping**2 * np.eye(6)
    tol2 = options.position_tol_m**2
    cos_tol = np.cos(options.tilt_tol_rad)
    q_min, q_max = arm.q_min, arm.q_max
    max_step = options.max_step_rad
    # The unconverged rows live in contiguous working arrays (qa, pa) and are written back to
    # q only when they converge or the solver stops: the arithmetic per row is exactly that
    # of iterating on q[active] in place, without a gather and a scatter per iteration.
    active = np.arange(n)
    qa = q.copy()
    pa = p_targets
    e = np.empty((n, 6))
    for _ in range(options.max_iterations):
        pe, ze, J = _topdown_system(arm, qa)
        e_p = pa - pe
        err2 = np.einsum("ij,ij->i", e_p, e_p)
        done = (err2 < tol2) & (-ze[:, 2] > cos_tol)
        if done.any():
            ok[active[done]] = True
            q[active[done]] = qa[done]
            if stop_at_first:
                break
            keep = ~done
            if not keep.any():
                return q, ok
            active, qa, pa = active[keep], qa[keep], pa[keep]
            J, e_p, ze, err2 = J[keep], e_p[keep], ze[keep], err2[keep]
        m = active.size
        ea = e[:m]
        # Far from the target a full Gauss-Newton step overshoots: clamp the task-space error
        # per iteration (12 cm, 0.4 rad), the usual trick for DLS IK. The tilt error is the
        # rotation vector ze x (0, 0, -1) = (-ze_y, ze_x, 0).
        ea[:, :3] = e_p * np.minimum(1.0, 0.12 / np.maximum(np.sqrt(err2), 1e-12))[:, None]
        ea[:, 3], ea[:, 4], ea[:, 5] = -ze[:, 1], ze[:, 0], 0.0
        ea[:, 3:] *= np.minimum(1.0, 0.4 / np.maximum(_norm(ea[:, 3:]), 1e-12))[:, None]
        dq = _dls_step(J, ea, lam2_eye)
        # Active set: joints that would leave their range are frozen and the rest re-solved.
        q_new = qa + dq
        blocked = (q_new < q_min) | (q_new > q_max)
        if blocked.any():
            rows = np.any(blocked, axis=1)
            dq[rows] = _dls_step(J[rows] * (~blocked[rows])[:, None, :], ea[rows], lam2_eye)
        step = np.abs(dq).max(axis=1, keepdims=True)
        dq *= np.minimum(1.0, max_step / np.maximum(step, 1e-12))
        qa = np.minimum(np.maximum(qa + dq, q_min), q_max)  # = np.clip, without its overhead
    q[active] = qa
    return q, ok


def _norm(x: np.ndarray) -> np.ndarray:
    """Row norms of an (N, 3) array (cheaper than np.linalg.norm for tiny arrays)."""
    return np.sqrt(np.einsum("ij,ij->i", x, x))


def _dls_step(J: np.ndarray, e: np.ndarray, lam2_eye: np.ndarray) -> np.ndarray:
    """dq = J^T (J J^T + lambda^2 I)^-1 e, batched: J (N,6,7), e (N,6) -> (N,7)."""
    Jt = J.transpose(0, 2, 1)
    A = J @ Jt
    A += lam2_eye
    y = np.linalg.solve(A, e[:, :, None])
    return (Jt @ y)[:, :, 0]


def _fmt(p: np.ndarray) -> str:
    """A point as '(x, y, z)' in metres with millimetre resolution."""
    return "(" + ", ".join(f"{float(v):.4g}" for v in p) + ")"


def _random_seeds(arm: ArmModel, k: int, rng: np.random.Generator) -> np.ndarray:
    mid = 0.5 * (arm.q_min + arm.q_max)
    half = 0.45 * (arm.q_max - arm.q_min)  # stay away from the limits
    return mid + half * rng.uniform(-1.0, 1.0, size=(k, 7))


def ik_top_down(
    arm: ArmModel,
    p_world_target: Sequence[float] | np.ndarray,
    q_seed: np.ndarray,
    *,
    options: IKOptions = IKOptions(),
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Joint angles (7,) [rad] that put the tool frame at ``p_world_target`` [m], z down.

    Tries the warm start first; on failure, ``options.restarts`` random seeds in one batch and
    returns the converged solution nearest to ``q_seed``. Raises :class:`IKError` when none
    converges (the target is out of reach of this arm with a vertical gripper).
    """
    p = np.asarray(p_world_target, dtype=float).reshape(1, 3)
    seed = np.asarray(q_seed, dtype=float).reshape(1, 7)
    q, ok = solve_batch(arm, p, seed, options=options)
    if ok[0]:
        return q[0]
    if options.restarts > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        seeds = np.vstack([NEUTRAL_Q, _random_seeds(arm, options.restarts, rng)])
        qs, oks = solve_batch(
            arm, np.repeat(p, len(seeds), axis=0), seeds, options=options, stop_at_first=True
        )
        if np.any(oks):
            cand = qs[oks]
            return cand[np.argmin(np.max(np.abs(cand - seed), axis=1))]
    T = arm.fk(q[0])
    raise IKError(
        f"the {arm.arm} arm cannot reach {_fmt(p[0])} m (base frame) with the "
        f"gripper pointing down inside its joint limits; closest reached "
        f"{_fmt(T[:3, 3])} m. Move the target towards the robot's workspace "
        f"(see docs/real_robot.md) or use the other arm."
    )


def ik_path(
    arm: ArmModel,
    p_world_path: np.ndarray,
    q_seed: np.ndarray,
    *,
    options: IKOptions = IKOptions(),
    rng: np.random.Generator | None = None,
    seed_solves_first: bool = False,
) -> np.ndarray:
    """Continuous joint solutions (N, 7) [rad] for a sampled Cartesian path (N, 3) [m].

    ``seed_solves_first`` says that ``q_seed`` already solves the first point (a path that
    continues the previous one), which is then taken as is.

    Strategy: solve the first point from ``q_seed``, then all remaining points in one batch
    seeded with the previous solution extrapolated along the path (first-order continuation);
    points that fail or jump by more than ``max_path_step_rad`` in some joint are re-solved one
    by one from their predecessor. Raises :class:`IKError` if some point is unreachable.
    """
    P = np.atleast_2d(np.asarray(p_world_path, dtype=float))
    n = P.shape[0]
    q_out = np.empty((n, 7))
    if seed_solves_first:
        q_out[0] = q_seed
    else:
        q_out[0] = ik_top_down(arm, P[0], q_seed, options=options, rng=rng)
    if n == 1:
        return q_out
    # Seeds: q0 plus the Jacobian pseudo-inverse prediction for each point's offset from P[0].
    Jp = _topdown_system(arm, q_out[:1])[2][0, :3]  # the linear rows of jacobian()
    pinv = Jp.T @ np.linalg.inv(Jp @ Jp.T + 1e-4 * np.eye(3))
    seeds = arm.clip(q_out[0] + (P[1:] - P[0]) @ pinv.T)
    q_rest, ok = solve_batch(arm, P[1:], seeds, options=options)
    q_out[1:] = q_rest
    # Points up to the first failure keep their batch solutions: find it in one pass, then
    # walk on point by point (a re-solve changes the predecessor of the next point).
    fine = ok & (np.max(np.abs(np.diff(q_out, axis=0)), axis=1) <= options.max_path_step_rad)
    first = 1 + int(np.argmin(fine)) if not fine.all() else n
    for i in range(first, n):
        jump = np.max(np.abs(q_out[i] - q_out[i - 1]))
        if ok[i - 1] and jump <= options.max_path_step_rad:
            continue
        q_out[i] = ik_top_down(arm, P[i], q_out[i - 1], options=options, rng=rng)
        # If the re-solve still jumps, the path crosses a region with no continuous solution.
        if np.max(np.abs(q_out[i] - q_out[i - 1])) > 2 * options.max_path_step_rad:
            raise IKError(
                f"the {arm.arm} arm has no continuous top-down solution along the path near "
                f"{_fmt(P[i])} m (joint jump "
                f"{np.max(np.abs(q_out[i] - q_out[i - 1])):.2f} rad); sample the path finer or "
                "pick another arm"
            )
        ok[i - 1] = True
    return q_out


def choose_arm(
    p_world_pick: Sequence[float],
    p_world_place: Sequence[float],
    q_current: dict[str, float] | np.ndarray,
    *,
    model: BaxterModel | None = None,
    options: IKOptions = IKOptions(),
) -> Arm:
    """The arm that reaches both pick and place with a vertical gripper, by reachability.

    When both arms can, the one needing the smaller joint motion (current -> pick -> place) wins,
    ties going to the arm on the side of the pick/place midpoint. Raises :class:`IKError`
    naming the unreachable point per arm when neither can.
    """
    model = model if model is not None else default_model()
    costs: dict[Arm, float] = {}
    reasons: list[str] = []
    arms: tuple[Arm, Arm] = ("left", "right")
    for name in arms:
        arm = model.arm(name)
        q0 = current_arm_q(model, name, q_current)
        try:
            q_pick = ik_top_down(arm, p_world_pick, q0, options=options)
            q_place = ik_top_down(arm, p_world_place, q_pick, options=options)
        except IKError as exc:
            reasons.append(str(exc))
            continue
        costs[name] = float(np.sum(np.abs(q_pick - q0)) + np.sum(np.abs(q_place - q_pick)))
    if not costs:
        raise IKError("neither arm reaches the fold: " + " | ".join(reasons))
    if len(costs) == 2 and abs(costs["left"] - costs["right"]) < 0.05:
        mid_y = 0.5 * (p_world_pick[1] + p_world_place[1])
        return "left" if mid_y >= 0 else "right"
    return min(costs, key=lambda a: costs[a])


def current_arm_q(
    model: BaxterModel, arm: Arm, q_current: dict[str, float] | np.ndarray
) -> np.ndarray:
    """The 7 joint angles of ``arm`` from a joint-state dict or an array.

    ``q_current`` is either a ``{joint_name: angle}`` dict (extra joints ignored), a (7,) array
    (taken as that arm's s0..w2) or a (14,) array (left arm s0..w2, then right arm).
    """
    names = model.arm(arm).joint_names
    if isinstance(q_current, dict):
        missing = [n for n in names if n not in q_current]
        if missing:
            raise IKError(f"current joint state lacks {missing}; it has {sorted(q_current)}")
        return np.array([float(q_current[n]) for n in names])
    q = np.asarray(q_current, dtype=float)
    if q.shape == (7,):
        return q.copy()
    if q.shape == (14,):
        return q[:7].copy() if arm == "left" else q[7:].copy()
    raise IKError(f"current joints must be a dict, (7,) or (14,) array; got shape {q.shape}")
