"""Pick-lift-place planning: Cartesian path, inverse kinematics, jerk-limited timing (ruckig).

The motion (paper, section III-B): from the current joints the gripper goes to a pre-grasp
point above the pick node, descends, grasps, lifts along an arc through the middle node (the
point ``lift_height_m`` above the midpoint of pick and place), lowers onto the place node,
releases and retreats upwards. The gripper points straight down throughout (yaw free).

How it is timed: the community edition of ruckig has no offline intermediate waypoints (those
go to a cloud service, which we never use), and it does not enforce position limits. So each
Cartesian phase is sampled into via points, solved by IK, and the motion is chained from one
ruckig segment per pair of consecutive via points. Every segment starts in exactly the state
(position, velocity, acceleration) where the previous one ended, so the whole motion is
continuous in position, velocity and acceleration, and jerk-limited. Via velocities come from
central differences of the neighbouring via points, clipped so that they are reachable from
the neighbouring stops; we check each segment's position extrema against the joint limits
ourselves and zero a via velocity that makes a joint overshoot. Finally the gripper path is
compared with the Cartesian path; segments deviating more than ``max_deviation_m`` get more
via points (and gentler via velocities) until it fits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from baxter.backend import Arm, FoldRequest, FoldResult
from baxter.errors import TrajectoryError
from baxter.joint_trajectory import GripperEvent, JointTrajectory, PhaseSpan
from baxter.kinematics import IKOptions, choose_arm, current_arm_q, ik_path, ik_top_down
from baxter.model import ArmModel, BaxterModel, default_model


@dataclass(frozen=True)
class PlanOptions:
    """Shape and timing options of a pick-lift-place motion.

    approach_height_m : pre-grasp and retreat height above pick and place [m].
    grasp_offset_m : the tool frame (finger tips) stops this far above the pick/place point [m].
    max_deviation_m : largest allowed distance of the gripper from the Cartesian path [m].
    sample_spacing_m : initial spacing of via points along the Cartesian path [m].
    via_velocity_scale : via velocities are at most this fraction of each joint's v_max.
    gripper_dwell_s : time the arm holds still while the gripper closes / opens [s].
    sample_rate_hz : rate of the output samples [Hz].
    max_refinements : rounds of adding via points where the path deviates.
    ik : options of the IK solver.
    """

    approach_height_m: float = 0.10
    grasp_offset_m: float = 0.0
    max_deviation_m: float = 0.01
    sample_spacing_m: float = 0.06
    via_velocity_scale: float = 0.8
    gripper_dwell_s: float = 0.4
    sample_rate_hz: float = 100.0
    max_refinements: int = 6
    ik: IKOptions = field(default_factory=IKOptions)

    def __post_init__(self) -> None:
        if self.approach_height_m < 0 or self.grasp_offset_m < 0:
            raise TrajectoryError("approach_height_m and grasp_offset_m must be >= 0")
        for name in ("max_deviation_m", "sample_spacing_m", "sample_rate_hz"):
            if not getattr(self, name) > 0:
                raise TrajectoryError(f"PlanOptions.{name} must be positive")
        if not 0.0 <= self.via_velocity_scale <= 1.0:
            raise TrajectoryError("via_velocity_scale must lie in [0, 1]")
        if self.gripper_dwell_s < 0 or self.max_refinements < 0:
            raise TrajectoryError("gripper_dwell_s and max_refinements must be >= 0")


@dataclass(frozen=True)
class FoldPlan:
    """A planned fold: the arm, its timed joint trajectory and quality figures.

    cartesian_waypoints : (K, 3) the via points [m] (base frame) the motion passes exactly.
    waypoint_phases : phase label of each via point.
    gripper_path_deviation_m : max distance of the tool frame from the Cartesian path [m]
        over the Cartesian phases (descend, lift, lower, retreat).
    max_velocity_ratio / max_acceleration_ratio : max |v|/v_max and |a|/a_max over all samples.
    p_world_top : the middle node the lift passes through [m].
    """

    arm: Arm
    trajectory: JointTrajectory
    cartesian_waypoints: np.ndarray = field(repr=False)
    waypoint_phases: tuple[str, ...]
    gripper_path_deviation_m: float
    max_velocity_ratio: float
    max_acceleration_ratio: float
    p_world_top: tuple[float, float, float]

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s

    def result(self, *, completed: bool = True, duration_s: float | None = None) -> FoldResult:
        """The :class:`FoldResult` of executing this plan (``duration_s`` if stopped early)."""
        return FoldResult(
            completed=completed,
            arm=self.arm,
            duration_s=self.duration_s if duration_s is None else duration_s,
            max_velocity_ratio=self.max_velocity_ratio,
            max_acceleration_ratio=self.max_acceleration_ratio,
            gripper_path_deviation_m=self.gripper_path_deviation_m,
        )


# --------------------------------------------------------------------------------------------
# Cartesian path: phases as curves p(s), s in [0, 1]

CurveFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class _Curve:
    label: str
    fn: CurveFn
    length_m: float
    must_include: tuple[float, ...] = ()


def _line(a: np.ndarray, b: np.ndarray) -> CurveFn:
    return lambda s: a + np.outer(s, b - a)


def _arc(p: np.ndarray, top: np.ndarray, q: np.ndarray) -> CurveFn:
    """Quadratic Bezier from p to q passing through ``top`` at s = 0.5."""
    c = 2.0 * top - 0.5 * (p + q)
    return lambda s: np.outer((1 - s) ** 2, p) + np.outer(2 * s * (1 - s), c) + np.outer(s**2, q)


def _curve_length(fn: CurveFn) -> float:
    pts = fn(np.linspace(0.0, 1.0, 65))
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


def _polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance (M,) of points (M, 3) to the polyline through poly (K, 3)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    ap = points[:, None, :] - a[None]
    t = np.clip(np.einsum("mkj,kj->mk", ap, ab) / denom, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - closest, axis=2), axis=1)


# --------------------------------------------------------------------------------------------
# Timing


@dataclass
class _Chain:
    """Joint via points between two stops (velocity zero at both ends)."""

    label_of_segment: list[str]
    q: np.ndarray  # (m+1, 7)
    curve: _Curve | None  # None: free joint-space motion (approach)
    s: np.ndarray  # (m+1,) curve parameters of the via points
    velocity_scale: float = 1.0


def _via_states(arm: ArmModel, q: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations (m+1, 7) at the via points of a chain, zero at both ends.

    Strategy: per-joint velocities chosen independently make neighbouring segments disagree
    (a jerk-limited joint cannot change its velocity within a short segment and overshoots),
    so we derive all via states from ONE smooth time parameterisation of the chain: a cubic
    spline q(s) through the via points (s = cumulative joint-space chord), traversed at a path
    speed sigma(s) that ramps up from the first stop and down to the last under a constant path
    acceleration, and is capped so that sigma |dq/ds| <= scale v_max, sigma^2 |d2q/ds2| <=
    a_max / 2 and sigma^3 |d3q/ds3| <= j_max / 2. Then v = sigma dq/ds and
    a = sigma^2 d2q/ds2 + sdd dq/ds, so consecutive ruckig segments agree and each lasts about
    delta_s / sigma.
    """
    m = q.shape[0] - 1
    v = np.zeros_like(q)
    a = np.zeros_like(q)
    if m < 2 or scale <= 0:
        return v, a
    from scipy.interpolate import CubicSpline

    chord = np.linalg.norm(np.diff(q, axis=0) / arm.v_max, axis=1)
    s = np.concatenate([[0.0], np.cumsum(np.maximum(chord, 1e-9))])
    spline = CubicSpline(s, q, axis=0)
    d1, d2, d3 = spline(s, 1), spline(s, 2), spline(s, 3)
    sig_v = scale / np.max(np.abs(d1) / arm.v_max, axis=1)
    sig_a = np.sqrt(0.5 / np.maximum(np.max(np.abs(d2) / arm.a_max, axis=1), 1e-12))
    sig_j = np.cbrt(0.5 / np.maximum(np.max(np.abs(d3) / arm.j_max, axis=1), 1e-12))
    sigma_cap = float(np.min(np.minimum(np.minimum(sig_v, sig_a), sig_j)))
    # Constant path acceleration for the ramps: alpha |dq/ds| <= a_max / 2.
    alpha = 0.5 / float(np.max(np.abs(d1) / arm.a_max))
    dist = np.minimum(s, s[-1] - s)
    sigma = np.minimum(sigma_cap, np.sqrt(alpha * dist))  # v^2 = alpha d (half of 2 a d)
    ramp_up = (np.sqrt(alpha * s) < sigma_cap) & (s < 0.5 * s[-1])
    ramp_down = (np.sqrt(alpha * (s[-1] - s)) < sigma_cap) & (s >= 0.5 * s[-1])
    sdd = np.where(ramp_up, 0.5 * alpha, np.where(ramp_down, -0.5 * alpha, 0.0))
    v = sigma[:, None] * d1
    a = (sigma**2)[:, None] * d2 + sdd[:, None] * d1
    v[0] = v[-1] = 0.0
    a[0] = a[-1] = 0.0
    # Never ask for more than the limits at a via point.
    v /= np.maximum(np.max(np.abs(v) / (scale * arm.v_max), axis=1, keepdims=True), 1.0)
    a /= np.maximum(np.max(np.abs(a) / (0.8 * arm.a_max), axis=1, keepdims=True), 1.0)
    return v, a


class _Timer:
    """One ruckig instance reused for all segments; wraps its errors into TrajectoryError."""

    def __init__(self, arm: ArmModel) -> None:
        from ruckig import InputParameter, Ruckig, Trajectory

        self._arm = arm
        self._otg = Ruckig(7)
        self._inp = InputParameter(7)
        self._inp.max_velocity = arm.v_max.tolist()
        self._inp.max_acceleration = arm.a_max.tolist()
        self._inp.max_jerk = arm.j_max.tolist()
        self._Trajectory = Trajectory

    def segment(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        a0: np.ndarray,
        q1: np.ndarray,
        v1: np.ndarray,
        a1: np.ndarray,
    ) -> object:
        from ruckig import Result, RuckigError

        inp = self._inp
        inp.current_position = q0.tolist()
        inp.current_velocity = v0.tolist()
        inp.current_acceleration = a0.tolist()
        inp.target_position = q1.tolist()
        inp.target_velocity = v1.tolist()
        inp.target_acceleration = a1.tolist()
        traj = self._Trajectory(7)
        try:
            result = self._otg.calculate(inp, traj)
        except RuckigError as exc:
            raise TrajectoryError(f"ruckig could not time a segment: {exc}") from exc
        if result not in (Result.Working, Result.Finished):
            raise TrajectoryError(
                f"ruckig rejected a segment ({result.name}) from {np.round(q0, 4)} to "
                f"{np.round(q1, 4)} with via velocities {np.round(v1, 3)}"
            )
        return traj


@dataclass
class _TimedChain:
    segments: list[object]  # ruckig Trajectory per segment
    durations: np.ndarray


def _time_chain(timer: _Timer, arm: ArmModel, chain: _Chain, scale: float) -> _TimedChain:
    """Time one chain; via velocities that make a joint leave its limits are zeroed."""
    v, a = _via_states(arm, chain.q, scale * chain.velocity_scale)
    for _attempt in range(8):
        segs: list[object] = []
        bad = False
        for k in range(chain.q.shape[0] - 1):
            traj = timer.segment(chain.q[k], v[k], a[k], chain.q[k + 1], v[k + 1], a[k + 1])
            ext = traj.position_extrema  # type: ignore[attr-defined]
            lo = np.array([b.min for b in ext])
            hi = np.array([b.max for b in ext])
            over = (lo < arm.q_min - 1e-9) | (hi > arm.q_max + 1e-9)
            if np.any(over):
                v[k, over] = a[k, over] = 0.0
                v[k + 1, over] = a[k + 1, over] = 0.0
                bad = True
                break
            segs.append(traj)
        if not bad:
            return _TimedChain(segs, np.array([t.duration for t in segs]))  # type: ignore[attr-defined]
    raise TrajectoryError(
        f"could not keep the {arm.arm} arm inside its position limits on the "
        f"{chain.label_of_segment[0]} phase; the via points lie too close to a limit"
    )


# --------------------------------------------------------------------------------------------
# Planning


def _sample_curve(curve: _Curve, spacing_m: float) -> np.ndarray:
    n = max(1, int(np.ceil(curve.length_m / spacing_m)))
    s = np.linspace(0.0, 1.0, n + 1)
    if curve.must_include:
        s = np.unique(np.concatenate([s, np.asarray(curve.must_include)]))
    return s


def _labels_for(curve: _Curve, s: np.ndarray) -> list[str]:
    if curve.label == "lift":
        mids = 0.5 * (s[:-1] + s[1:])
        return ["lift" if m < 0.5 else "lower" for m in mids]
    return [curve.label] * (len(s) - 1)


def plan_fold(
    request: FoldRequest,
    q_current: dict[str, float] | np.ndarray,
    *,
    model: BaxterModel | None = None,
    options: PlanOptions | None = None,
    rng: np.random.Generator | None = None,
) -> FoldPlan:
    """Plan one pick-lift-place fold from the current joints.

    Parameters
    ----------
    request : pick, place [m] in the base frame, lift height [m], optional arm.
    q_current : current joints: ``{name: angle}`` or a (7,) / (14,) array, see
        :func:`baxter.kinematics.current_arm_q`.
    model : the robot model (default: our URDF).
    options : :class:`PlanOptions`.
    rng : random generator for IK restarts (default: seeded, deterministic).

    Raises
    ------
    IKError : a point of the path is out of reach.
    TrajectoryError : the motion cannot be timed within the limits.
    """
    model = model if model is not None else default_model()
    options = options if options is not None else PlanOptions()
    if request.lift_height_m < 0:
        raise TrajectoryError(f"lift_height_m must be >= 0, got {request.lift_height_m}")
    arm_name: Arm = (
        request.arm
        if request.arm is not None
        else choose_arm(
            request.p_world_pick, request.p_world_place, q_current, model=model, options=options.ik
        )
    )
    arm = model.arm(arm_name)
    q0 = arm.clip(current_arm_q(model, arm_name, q_current))

    up = np.array([0.0, 0.0, 1.0])
    pick = np.asarray(request.p_world_pick, dtype=float) + options.grasp_offset_m * up
    place = np.asarray(request.p_world_place, dtype=float) + options.grasp_offset_m * up
    top = 0.5 * (np.asarray(request.p_world_pick) + np.asarray(request.p_world_place))
    top = top + request.lift_height_m * up
    top = np.maximum(top, np.array([-np.inf, -np.inf, max(pick[2], place[2])]))
    pre = pick + options.approach_height_m * up
    post = place + options.approach_height_m * up

    curves = [
        _Curve("descend", _line(pre, pick), float(np.linalg.norm(pre - pick))),
        _Curve("lift", _arc(pick, top, place), 0.0, must_include=(0.5,)),
        _Curve("retreat", _line(place, post), float(np.linalg.norm(post - place))),
    ]
    curves[1] = _Curve("lift", curves[1].fn, _curve_length(curves[1].fn), (0.5,))

    # IK of the via points; each phase warm-starts from the previous phase's end.
    q_pre = ik_top_down(arm, pre, q0, options=options.ik, rng=rng)
    chains: list[_Chain] = [
        _Chain(["approach"], np.vstack([q0, q_pre]), None, np.array([0.0, 1.0]))
    ]
    q_seed = q_pre
    for curve in curves:
        if curve.length_m < 1e-6:
            continue
        s = _sample_curve(curve, options.sample_spacing_m)
        Q = ik_path(arm, curve.fn(s), q_seed, options=options.ik, rng=rng)
        chains.append(_Chain(_labels_for(curve, s), Q, curve, s))
        q_seed = Q[-1]

    timer = _Timer(arm)
    scale = options.via_velocity_scale
    for _round in range(options.max_refinements + 1):
        timed = [_time_chain(timer, arm, c, scale) for c in chains]
        worst, refine = _check_deviation(arm, chains, timed, options.max_deviation_m)
        if not refine:
            break
        for ci, seg_ids in refine.items():
            chains[ci] = _refine_chain(arm, chains[ci], seg_ids, options)
    else:
        raise TrajectoryError(
            f"the gripper deviates {worst:.4f} m from the Cartesian path after "
            f"{options.max_refinements} refinements (allowed {options.max_deviation_m} m)"
        )

    traj = _assemble(arm, chains, timed, options)
    cart_mask = traj.phase_mask("descend", "lift", "lower", "retreat")
    deviation = 0.0
    if np.any(cart_mask):
        p = arm.fk_position(traj.positions[cart_mask])
        ref = np.vstack([c.curve.fn(np.linspace(0, 1, 129)) for c in chains if c.curve is not None])
        deviation = float(np.max(_polyline_distance(p, ref)))
    waypoints = np.vstack([arm.fk_position(c.q) for c in chains])
    phases = tuple(lab for c in chains for lab in [c.label_of_segment[0], *c.label_of_segment])
    return FoldPlan(
        arm=arm_name,
        trajectory=traj,
        cartesian_waypoints=waypoints,
        waypoint_phases=phases,
        gripper_path_deviation_m=max(deviation, worst),
        max_velocity_ratio=traj.max_velocity_ratio(arm.v_max),
        max_acceleration_ratio=traj.max_acceleration_ratio(arm.a_max),
        p_world_top=(float(top[0]), float(top[1]), float(top[2])),
    )


def _check_deviation(
    arm: ArmModel, chains: list[_Chain], timed: list[_TimedChain], tol: float
) -> tuple[float, dict[int, list[int]]]:
    """Max deviation over the Cartesian chains, and the segments exceeding ``tol``."""
    worst = 0.0
    refine: dict[int, list[int]] = {}
    fractions = np.array([0.2, 0.4, 0.5, 0.6, 0.8])
    for ci, (chain, tc) in enumerate(zip(chains, timed, strict=True)):
        if chain.curve is None:
            continue
        qs = []
        for seg, dur in zip(tc.segments, tc.durations, strict=True):
            for f in fractions:
                qs.append(seg.at_time(f * dur)[0])  # type: ignore[attr-defined]
        p = arm.fk_position(np.array(qs))
        ref = chain.curve.fn(np.linspace(0.0, 1.0, 129))
        d = _polyline_distance(p, ref).reshape(len(tc.segments), len(fractions)).max(axis=1)
        worst = max(worst, float(d.max()))
        bad = np.nonzero(d > tol)[0]
        if bad.size:
            refine[ci] = bad.tolist()
    return worst, refine


def _refine_chain(arm: ArmModel, chain: _Chain, seg_ids: list[int], options: PlanOptions) -> _Chain:
    """Insert a via point in the middle of each deviating segment; soften via velocities."""
    if chain.curve is None:  # only Cartesian chains are refined
        raise TrajectoryError("internal: cannot refine a joint-space chain")
    s_new = 0.5 * (chain.s[np.array(seg_ids)] + chain.s[np.array(seg_ids) + 1])
    s_all = np.concatenate([chain.s, s_new])
    order = np.argsort(s_all)
    q_new = np.empty((len(s_new), 7))
    for i, (k, s) in enumerate(zip(seg_ids, s_new, strict=True)):
        p = chain.curve.fn(np.array([s]))[0]
        q_new[i] = ik_top_down(arm, p, 0.5 * (chain.q[k] + chain.q[k + 1]), options=options.ik)
    q_all = np.vstack([chain.q, q_new])[order]
    s_sorted = s_all[order]
    return _Chain(
        _labels_for(chain.curve, s_sorted),
        q_all,
        chain.curve,
        s_sorted,
        velocity_scale=chain.velocity_scale * 0.85,
    )


def _assemble(
    arm: ArmModel, chains: list[_Chain], timed: list[_TimedChain], options: PlanOptions
) -> JointTrajectory:
    """Concatenate chains and gripper dwells into samples at ``sample_rate_hz``."""
    # Timeline of pieces: (t_start, duration, label, sampler)
    pieces: list[tuple[float, float, str, Callable[[float], tuple[list[float], ...]] | None]] = []
    t = 0.0
    events: list[GripperEvent] = []
    holds: dict[int, np.ndarray] = {}
    for chain, tc in zip(chains, timed, strict=True):
        for seg, dur, label in zip(tc.segments, tc.durations, chain.label_of_segment, strict=True):
            pieces.append((t, float(dur), label, seg.at_time))  # type: ignore[attr-defined]
            t += float(dur)
        last_label = chain.label_of_segment[-1]
        if last_label in ("descend", "lower") and options.gripper_dwell_s > 0:
            dwell = "grasp" if last_label == "descend" else "release"
            events.append(GripperEvent(t, "close" if dwell == "grasp" else "open"))
            holds[len(pieces)] = chain.q[-1]
            pieces.append((t, options.gripper_dwell_s, dwell, None))
            t += options.gripper_dwell_s
        elif last_label in ("descend", "lower"):
            events.append(GripperEvent(t, "close" if last_label == "descend" else "open"))
    duration = t
    dt = 1.0 / options.sample_rate_hz
    times = np.arange(0.0, duration, dt)
    if duration - times[-1] > 1e-6:
        times = np.append(times, duration)
    else:
        times[-1] = duration
    n = times.size
    P = np.empty((n, 7))
    V = np.zeros((n, 7))
    A = np.zeros((n, 7))
    starts = np.array([p[0] for p in pieces])
    idx = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(pieces) - 1)
    for i in range(n):
        k = int(idx[i])
        t0, dur, _label, sampler = pieces[k]
        if sampler is None:
            P[i] = holds[k]
            continue
        pos, vel, acc = sampler(min(times[i] - t0, dur))
        P[i], V[i], A[i] = pos, vel, acc
    # Phase spans: merge consecutive pieces with equal labels.
    spans: list[PhaseSpan] = []
    for t0, dur, label, _ in pieces:
        if spans and spans[-1].label == label:
            spans[-1] = PhaseSpan(label, spans[-1].t_start_s, t0 + dur)
        else:
            spans.append(PhaseSpan(label, t0, t0 + dur))
    return JointTrajectory(
        joint_names=arm.joint_names,
        times_s=times,
        positions=P,
        velocities=V,
        accelerations=A,
        gripper_events=tuple(events),
        phases=tuple(spans),
    )
