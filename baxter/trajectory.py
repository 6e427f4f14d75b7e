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

Speed (about 5 ms per fold): ruckig is called once per segment and its phase tables are read
once; all sampling (deviation probes, the 100 Hz output) is vectorised over those tables; FK
of many samples uses :meth:`~baxter.model.ArmModel.fk_positions`. Any change here must keep
the arithmetic that feeds ruckig (IK, via states) identical operation for operation: ruckig's
choice between equally valid profiles of a non-limiting joint can flip on a 1e-15 change of
a boundary state and move the motion by centiradians (tests/test_baxter_trajectory_regression.py
pins plans to catch that).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from baxter.backend import Arm, FoldRequest, FoldResult
from baxter.collision import CollisionOptions, check_motion, shared_checker
from baxter.errors import IKError, TrajectoryError
from baxter.joint_trajectory import GripperEvent, JointTrajectory, PhaseSpan
from baxter.kinematics import (
    IKOptions,
    choose_arm,
    current_arm_q,
    ik_path,
    ik_top_down,
    solve_batch,
)
from baxter.model import ArmModel, BaxterModel, default_model


@dataclass(frozen=True)
class PlanOptions:
    """Shape and timing options of a pick-lift-place motion.

    approach_height_m : pre-grasp and retreat height above pick and place [m].
    grasp_offset_m : the tool frame (finger tips) stops this far above the pick/place point [m].
    max_deviation_m : largest allowed distance of the gripper from the Cartesian path [m].
    sample_spacing_m : initial spacing of via points along the lift arc [m] (straight moves
        start as one segment); refinement adds via points where the path deviates.
    via_velocity_scale : via velocities are at most this fraction of each joint's v_max.
    gripper_dwell_s : time the arm holds still while the gripper closes / opens [s].
    sample_rate_hz : rate of the output samples [Hz].
    max_refinements : rounds of adding via points where the path deviates.
    time_budget_s : planning gives up (``TrajectoryError``) after this much wall time [s].
    ik : options of the IK solver.
    branch_seeds : when the fold's path has no continuous solution from the pre-grasp posture
        nearest the current joints, this many other postures at the pre-grasp point are tried
        (0: none; :func:`baxter.arm_fallback.plan_fold_either_arm` tries them last).
    collision : clearances the planned motion must keep from the robot's body, its other arm
        and the table (:mod:`baxter.collision`); ``None`` skips the check.
    """

    approach_height_m: float = 0.10
    grasp_offset_m: float = 0.0
    max_deviation_m: float = 0.01
    sample_spacing_m: float = 0.07
    via_velocity_scale: float = 0.8
    gripper_dwell_s: float = 0.4
    sample_rate_hz: float = 100.0
    max_refinements: int = 6
    time_budget_s: float = 20.0
    ik: IKOptions = field(default_factory=IKOptions)
    branch_seeds: int = 0
    collision: CollisionOptions | None = field(default_factory=CollisionOptions)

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
        if not self.time_budget_s > 0:
            raise TrajectoryError("PlanOptions.time_budget_s must be positive")
        if self.branch_seeds < 0:
            raise TrajectoryError("PlanOptions.branch_seeds must be >= 0")


#: No Baxter arm reaches farther than this from the base origin [m]; a point beyond is refused
#: before anything is sampled (the path's sample count grows with its length).
MAX_REACH_M = 2.0


def _check_reach(request: FoldRequest) -> None:
    for name, p in (("pick", request.p_world_pick), ("place", request.p_world_place)):
        v = np.asarray(p, dtype=float)
        if not np.all(np.isfinite(v)) or float(np.linalg.norm(v)) > MAX_REACH_M:
            raise IKError(
                f"the {name} point {tuple(float(x) for x in v)} m is out of reach (more than "
                f"{MAX_REACH_M} m from the robot base)"
            )
    if not 0.0 <= request.lift_height_m <= MAX_REACH_M:
        raise TrajectoryError(f"lift_height_m {request.lift_height_m} is not in [0, {MAX_REACH_M}]")


class _Budget:
    """Wall-time budget and stop request of one planning call, checked between stages."""

    def __init__(self, budget_s: float, should_stop: Callable[[], bool] | None) -> None:
        self._deadline = time.monotonic() + budget_s
        self._budget_s = budget_s
        self._should_stop = should_stop

    def check(self, stage: str) -> None:
        if self._should_stop is not None and self._should_stop():
            raise TrajectoryError(f"planning stopped by the operator ({stage})")
        if time.monotonic() > self._deadline:
            raise TrajectoryError(f"planning took more than {self._budget_s} s ({stage})")


@dataclass(frozen=True, eq=False)
class FoldPlan:
    """A planned fold: the arm, its timed joint trajectory and quality figures.

    cartesian_waypoints : (K, 3) the via points [m] (base frame) the motion passes exactly,
        chain by chain (a chain's first point repeats the previous chain's last).
    joint_waypoints : (K, 7) the joint angles [rad] at those via points.
    waypoint_phases : phase label of each via point.
    gripper_path_deviation_m : max distance of the tool frame from the Cartesian path [m]
        over the Cartesian phases (descend, lift, lower, retreat).
    max_velocity_ratio / max_acceleration_ratio : max |v|/v_max and |a|/a_max over all samples.
    p_world_top : the middle node the lift passes through [m].
    """

    arm: Arm
    trajectory: JointTrajectory
    cartesian_waypoints: np.ndarray = field(repr=False)
    joint_waypoints: np.ndarray = field(repr=False)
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
    pts = fn(_LENGTH_S)
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


#: Curve parameters of the polyline that measures a curve's length.
_LENGTH_S = np.linspace(0.0, 1.0, 65)


def _polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance (M,) of points (M, 3) to the polyline through poly (K, 3).

    Strategy: the (M, K) tables of dot products come from two matrix products instead of an
    (M, K, 3) difference array, so hundreds of samples against a 32-segment polyline cost a few
    small BLAS calls. Coordinates are taken relative to the polyline's first point, which keeps
    the expanded squares well conditioned (errors ~1e-13 m at millimetre distances).
    """
    o = poly[0]
    a = poly[:-1] - o
    ab = poly[1:] - poly[:-1]
    x = points - o
    ab2 = np.einsum("ij,ij->i", ab, ab)
    xab = x @ ab.T - np.einsum("ij,ij->i", a, ab)  # (M, K): (x - a) . ab
    t = np.clip(xab / np.maximum(ab2, 1e-18), 0.0, 1.0)
    # |x - a - t ab|^2 = |x - a|^2 - 2 t (x - a).ab + t^2 |ab|^2
    xa2 = np.einsum("ij,ij->i", x, x)[:, None] - 2.0 * (x @ a.T) + np.einsum("ij,ij->i", a, a)
    d2 = xa2 - t * (2.0 * xab - t * ab2)
    return np.sqrt(np.maximum(np.min(d2, axis=1), 0.0))


# --------------------------------------------------------------------------------------------
# Timing


@dataclass
class _Chain:
    """Joint via points between two stops (velocity zero at both ends)."""

    label_of_segment: list[str]
    q: np.ndarray  # (m+1, 7)
    curve: _Curve | None  # None: free joint-space motion (approach)
    s: np.ndarray  # (m+1,) curve parameters of the via points
    #: (m+1,) factor on the path speed at each via point; refinement lowers it where the
    #: gripper strays from the path.
    slowdown: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.slowdown is None:
            self.slowdown = np.ones(self.q.shape[0])


def _path_derivatives(s: np.ndarray, q: np.ndarray, ds: np.ndarray) -> tuple[np.ndarray, ...]:
    """First, second and third derivatives (m+1, 7) of q(s) at the knots s (m+1,), m >= 2.

    Three-point non-uniform finite differences inside; one-sided (copied) at the ends.
    ``ds = np.diff(s)``. The third derivative is ``np.gradient(d2, s, axis=0)``, written out
    with the first derivative's coefficients (the same arithmetic, without its overhead).
    """
    h0 = ds[:-1, None]
    h1 = ds[1:, None]
    ca = -h1 / (h0 * (h0 + h1))
    cb = (h1 - h0) / (h0 * h1)
    cc = h0 / (h1 * (h0 + h1))
    qm, q0, qp = q[:-2], q[1:-1], q[2:]
    d1 = np.empty_like(q)
    d2 = np.empty_like(q)
    d3 = np.empty_like(q)
    d1[1:-1] = ca * qm + cb * q0 + cc * qp
    d2[1:-1] = 2.0 * (h1 * qm - (h0 + h1) * q0 + h0 * qp) / (h0 * h1 * (h0 + h1))
    d1[0] = (q[1] - q[0]) / ds[0]
    d1[-1] = (q[-1] - q[-2]) / ds[-1]
    d2[0], d2[-1] = d2[1], d2[-2]
    if np.all(ds == ds[0]):  # np.gradient's uniform-spacing branch
        d3[1:-1] = (d2[2:] - d2[:-2]) / (2.0 * ds[0])
    else:
        d3[1:-1] = ca * d2[:-2] + cb * d2[1:-1] + cc * d2[2:]
    d3[0] = (d2[1] - d2[0]) / ds[0]
    d3[-1] = (d2[-1] - d2[-2]) / ds[-1]
    return d1, d2, d3


class _Segment:
    """One timed ruckig segment: its phase table read out of ruckig once, and its extrema.

    ``raw`` (dof, 40) holds per dof the 7 phase durations, 7 jerks and the 8 accelerations,
    velocities and positions at the phase starts (ruckig's ``Profile.t, j, a, v, p``), then
    the position extrema (min, max), one row per dof, read with one list comprehension and
    one array conversion (each attribute access of the binding copies a list).
    """

    __slots__ = ("braked", "duration", "over", "raw", "traj")

    def __init__(self, traj: object, q_lo: np.ndarray, q_hi: np.ndarray) -> None:
        profiles = traj.profiles[0]  # type: ignore[attr-defined]
        extrema = traj.position_extrema  # type: ignore[attr-defined]
        self.traj = traj
        self.duration = float(traj.duration)  # type: ignore[attr-defined]
        self.raw = np.array(
            [
                pr.t + pr.j + pr.a + pr.v + pr.p + [b.min, b.max]
                for pr, b in zip(profiles, extrema, strict=True)
            ]
        )
        self.braked = any(pr.brake.duration > 0 for pr in profiles)
        #: (dof,) joints whose position extrema leave [q_lo, q_hi].
        self.over: np.ndarray = (self.raw[:, 38] < q_lo) | (self.raw[:, 39] > q_hi)


_bitwise_count = getattr(np, "bitwise_count", None)


class _ProfileBank:
    """Vectorised sampling of many ruckig trajectories (same dof) at once.

    Strategy: each dof of a ruckig trajectory is 7 phases of constant jerk; we stack the phase
    tables of all segments into one array ``(segments, dof, 8, 5)`` (per phase: start time,
    jerk, and the acceleration, velocity and position at its start), then any set of
    (segment, time) samples is a phase lookup, one gather of the 5 numbers of each sample's
    phase and a cubic evaluation in numpy, instead of one ``at_time()`` call per
    sample. Segments with a brake pre-phase (never produced by our inputs) fall back to
    ``at_time``.
    """

    def __init__(self, segments: list[_Segment]) -> None:
        self._trajs = [sg.traj for sg in segments]
        self._braked = np.array([sg.braked for sg in segments])
        raw = np.stack([sg.raw for sg in segments])  # (nseg, dof, 40)
        nseg, dof = raw.shape[:2]
        cum = np.cumsum(raw[:, :, :7], axis=2)  # phase end times
        tab = np.empty((nseg, dof, 8, 5))
        tab[:, :, 0, 0] = 0.0
        tab[:, :, 1:, 0] = cum
        tab[:, :, :7, 1] = raw[:, :, 7:14]
        tab[:, :, 7, 1] = 0.0
        tab[:, :, :, 2:] = raw[:, :, 14:38].reshape(nseg, dof, 3, 8).transpose(0, 1, 3, 2)
        # Quantity-major (5, nseg * dof * 8): a gather yields one contiguous (n, dof) array
        # per quantity, which keeps the cubic evaluation on contiguous memory.
        self._tab = np.ascontiguousarray(tab.reshape(-1, 5).T)
        self._dof = dof
        # Starts of phases 1..6, padded with +inf to 8 per dof: a sample's phase index is
        # then the popcount of its 8 comparison bytes read as one 64-bit word.
        bounds = np.full((nseg, dof, 8), np.inf)
        bounds[:, :, :6] = cum[:, :, :6]
        self._bounds = bounds

    def _phase_index(self, seg: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """(n, dof) how many phase boundaries 1..6 lie at or before ``tau`` (the phase index).

        Counted as set bits of the 8 comparison bytes per dof viewed as one uint64 (much
        cheaper than np.sum over a short axis).
        """
        after = tau[:, None, None] >= self._bounds[seg]  # (n, dof, 8) bool, C-contiguous
        if _bitwise_count is None:  # numpy < 2.0
            return after.view(np.uint8) @ np.ones(8, dtype=np.uint8)
        return _bitwise_count(after.view(np.uint64))[:, :, 0]

    def sample(self, seg: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States (n, dof) of segments ``seg`` (n,) at local times ``tau`` (n,) [s]."""
        dof = self._dof
        k = self._phase_index(seg, tau)
        rows = (seg[:, None] * dof + np.arange(dof)) * 8 + k
        t0, jk, ak, vk, pk = np.take(self._tab, rows, axis=1)  # each (n, dof)
        dt = np.maximum(tau[:, None] - t0, 0.0)
        pos = pk + dt * (vk + dt * (ak / 2.0 + dt * jk / 6.0))
        vel = vk + dt * (ak + dt * jk / 2.0)
        acc = ak + dt * jk
        if self._braked.any():
            for i in np.nonzero(self._braked[seg])[0]:
                state = self._trajs[int(seg[i])].at_time(float(tau[i]))  # type: ignore[attr-defined]
                pos[i], vel[i], acc[i] = state
        return pos, vel, acc

    def sample_positions(self, seg: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Positions (n, dof) only, as :meth:`sample` computes them (for the path checks)."""
        if self._braked.any():
            return self.sample(seg, tau)[0]
        k = self._phase_index(seg, tau)
        rows = (seg[:, None] * self._dof + np.arange(self._dof)) * 8 + k
        t0, jk, ak, vk, pk = np.take(self._tab, rows, axis=1)
        dt = np.maximum(tau[:, None] - t0, 0.0)
        return pk + dt * (vk + dt * (ak / 2.0 + dt * jk / 6.0))


def _via_states(
    arm: ArmModel, q: np.ndarray, scale: float, slowdown: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations (m+1, 7) at the via points of a chain, zero at both ends.

    Strategy: per-joint velocities chosen independently make neighbouring segments disagree
    (a jerk-limited joint cannot change its velocity within a short segment and overshoots),
    so we derive all via states from ONE smooth time parameterisation of the chain: a cubic
    spline q(s) through the via points (s = cumulative joint-space chord), traversed at a path
    speed sigma(s) capped at every via point so that sigma |dq/ds| <= scale v_max,
    sigma^2 |d2q/ds2| <= a_max / 2 and sigma^3 |d3q/ds3| <= j_max / 2, and limited by forward
    and backward passes to a bounded path acceleration (zero at both stops). Then
    v = sigma dq/ds and a = sigma^2 d2q/ds2 + sdd dq/ds, so consecutive ruckig segments agree
    and each lasts about delta_s / sigma.
    """
    m = q.shape[0] - 1
    v = np.zeros_like(q)
    a = np.zeros_like(q)
    if m < 2 or scale <= 0:
        return v, a
    dq = np.diff(q, axis=0) / arm.v_max
    chord = np.sqrt(np.add.reduce(dq * dq, axis=1))  # np.linalg.norm(dq, axis=1), inlined
    s = np.empty(m + 1)
    s[0] = 0.0
    np.cumsum(np.maximum(chord, 1e-9), out=s[1:])
    ds = np.diff(s)
    d1, d2, d3 = _path_derivatives(s, q, ds)
    abs_d1 = np.abs(d1)
    sig_v = scale / (abs_d1 / arm.v_max).max(axis=1)
    sig_a = np.sqrt(0.5 / np.maximum((np.abs(d2) / arm.a_max).max(axis=1), 1e-12))
    sig_j = np.cbrt(0.5 / np.maximum((np.abs(d3) / arm.j_max).max(axis=1), 1e-12))
    # Path speed: the local caps, then forward/backward passes so that sigma^2 changes by at
    # most alpha * delta_s between via points (v^2 = v0^2 + 2 a d with a margin of 2), where
    # alpha bounds the path acceleration by a_max / 2 on every joint.
    sig2 = np.minimum(np.minimum(sig_v, sig_a), sig_j) ** 2
    if slowdown is not None:  # a refined chain is traversed more slowly where it deviated
        sig2 *= slowdown**2
    alpha = 0.5 / float((abs_d1 / arm.a_max).max())
    # The passes run on Python floats (the same IEEE operations, without numpy scalar cost).
    sl = sig2.tolist()
    sl[0] = sl[-1] = 0.0
    step = (alpha * ds).tolist()
    for i in range(1, m + 1):
        sl[i] = min(sl[i], sl[i - 1] + step[i - 1])
    for i in range(m - 1, -1, -1):
        sl[i] = min(sl[i], sl[i + 1] + step[i])
    sig2 = np.array(sl)
    sigma = np.sqrt(sig2)
    sdd = np.zeros(m + 1)
    sdd[1:-1] = (sig2[2:] - sig2[:-2]) / (2.0 * (s[2:] - s[:-2]))  # sdd = d(sigma^2)/ds / 2
    v = sigma[:, None] * d1
    a = (sigma**2)[:, None] * d2 + sdd[:, None] * d1
    v[0] = v[-1] = 0.0
    a[0] = a[-1] = 0.0
    # Never ask for more than the limits at a via point.
    v /= np.maximum((np.abs(v) / (scale * arm.v_max)).max(axis=1, keepdims=True), 1.0)
    a /= np.maximum((np.abs(a) / (0.8 * arm.a_max)).max(axis=1, keepdims=True), 1.0)
    return v, a


class _Timer:
    """One ruckig instance reused for all segments; wraps its errors into TrajectoryError."""

    def __init__(self, arm: ArmModel) -> None:
        from ruckig import InputParameter, Ruckig, Synchronization, Trajectory

        self._arm = arm
        self._otg = Ruckig(7)
        self._inp = InputParameter(7)
        self._inp.max_velocity = arm.v_max.tolist()
        self._inp.max_acceleration = arm.a_max.tolist()
        self._inp.max_jerk = arm.j_max.tolist()
        # Phase synchronisation makes all joints' profiles proportional when the boundary
        # states allow it (rest to rest): a straight line in joint space, the closest a single
        # segment gets to a short straight Cartesian move. Ruckig falls back to time sync.
        self._inp.synchronization = Synchronization.Phase
        self._Trajectory = Trajectory
        # Refinement re-times whole chains, but most segments keep their exact boundary
        # states: those are looked up instead of recomputed.
        self._cache: dict[bytes, _Segment] = {}
        self._q_lo = arm.q_min - 1e-9
        self._q_hi = arm.q_max + 1e-9

    def segment(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        a0: np.ndarray,
        q1: np.ndarray,
        v1: np.ndarray,
        a1: np.ndarray,
    ) -> _Segment:
        from ruckig import Result, RuckigError

        state = np.concatenate([q0, v0, a0, q1, v1, a1])
        key = state.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        x = state.tolist()
        inp = self._inp
        inp.current_position = x[0:7]
        inp.current_velocity = x[7:14]
        inp.current_acceleration = x[14:21]
        inp.target_position = x[21:28]
        inp.target_velocity = x[28:35]
        inp.target_acceleration = x[35:42]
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
        seg = _Segment(traj, self._q_lo, self._q_hi)
        self._cache[key] = seg
        return seg


@dataclass
class _TimedChain:
    """The timed segments of one chain (their sampling bank is built where they are sampled,
    for all chains sampled together: one table instead of one per chain plus a merge)."""

    segments: list[_Segment]
    durations: np.ndarray


def _time_chain(timer: _Timer, arm: ArmModel, chain: _Chain, scale: float) -> _TimedChain:
    """Time one chain; via velocities that make a joint leave its limits are zeroed."""
    v, a = _via_states(arm, chain.q, scale, chain.slowdown)
    for _attempt in range(8):
        segs: list[_Segment] = []
        bad = False
        for k in range(chain.q.shape[0] - 1):
            seg = timer.segment(chain.q[k], v[k], a[k], chain.q[k + 1], v[k + 1], a[k + 1])
            over = seg.over
            if over.any():
                v[k, over] = a[k, over] = 0.0
                v[k + 1, over] = a[k + 1, over] = 0.0
                bad = True
                break
            segs.append(seg)
        if not bad:
            durations = np.array([sg.duration for sg in segs])
            return _TimedChain(segs, durations)
    raise TrajectoryError(
        f"could not keep the {arm.arm} arm inside its position limits on the "
        f"{chain.label_of_segment[0]} phase; the via points lie too close to a limit"
    )


# --------------------------------------------------------------------------------------------
# Planning


def _sample_curve(curve: _Curve, spacing_m: float) -> np.ndarray:
    # A straight move in one phase-synchronised segment is a straight joint-space line, which
    # stays close to the Cartesian line; via points there only add curvature.
    straight = curve.label in ("descend", "retreat")
    n = 1 if straight else max(1, int(np.ceil(curve.length_m / spacing_m)))
    s = np.linspace(0.0, 1.0, n + 1)
    if not straight and n >= 2:
        # The first and last segments leave / reach a stop; with jerk-limited acceleration
        # from rest they bend the most, so they start out half as long.
        s = np.concatenate([s, [0.5 * s[1], 0.5 * (s[-2] + 1.0)]])
    if curve.must_include:
        s = np.concatenate([s, np.asarray(curve.must_include)])
    return np.unique(s)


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
    should_stop: Callable[[], bool] | None = None,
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
    should_stop : polled between planning stages; when it returns True planning ends with a
        ``TrajectoryError`` (the operator pressed STOP). So does exceeding
        ``options.time_budget_s``.

    The table is taken to be the plane of the lower of the pick and place points (the garment
    lies on it); the motion must keep clear of it, of the robot's body and of the other arm
    standing at its current joints (``PlanOptions.collision``).

    Raises
    ------
    IKError : a point of the path is out of reach.
    CollisionError : (an :class:`IKError`) the motion would hit the robot, the other arm or
        the table.
    TrajectoryError : the motion cannot be timed within the limits.
    """
    model = model if model is not None else default_model()
    options = options if options is not None else PlanOptions()
    _check_reach(request)
    budget = _Budget(options.time_budget_s, should_stop)
    if request.lift_height_m < 0:
        raise TrajectoryError(f"lift_height_m must be >= 0, got {request.lift_height_m}")
    if request.lift_height_m < 1e-4 and np.allclose(
        request.p_world_pick, request.p_world_place, atol=1e-4
    ):
        raise TrajectoryError(
            f"pick and place coincide at {request.p_world_pick} and the lift height is 0: "
            "there is nothing to fold; move the place point or lift the garment"
        )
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

    # IK of the via points: the phases form one continuous path from the pre-grasp point, so
    # all its via points are solved in one batch (continuation from q_pre, see ik_path) and
    # then split into chains that share their end points.
    q_pre = ik_top_down(arm, pre, q0, options=options.ik, rng=rng)
    used = [c for c in curves if c.length_m >= 1e-6]
    params = [_sample_curve(c, options.sample_spacing_m) for c in used]
    if used:
        points = [pre[None]] + [c.fn(sp[1:]) for c, sp in zip(used, params, strict=True)]
        q_pre, Q_all = _continuous_path(arm, np.vstack(points), q_pre, options, rng)
        budget.check("inverse kinematics")
    chains: list[_Chain] = [
        _Chain(["approach"], np.vstack([q0, q_pre]), None, np.array([0.0, 1.0]))
    ]
    if used:
        start = 0
        for curve, sp in zip(used, params, strict=True):
            Q = Q_all[start : start + sp.size]
            chains.append(_Chain(_labels_for(curve, sp), Q, curve, sp))
            start += sp.size - 1

    timer = _Timer(arm)
    scale = options.via_velocity_scale
    timed: list[_TimedChain] = [_time_chain(timer, arm, c, scale) for c in chains]
    dirty = list(range(len(chains)))
    chain_worst = [0.0] * len(chains)
    for _round in range(options.max_refinements + 1):
        budget.check("refinement")
        refine: dict[int, list[int]] = {}
        checked = _check_deviations(
            arm, [chains[ci] for ci in dirty], [timed[ci] for ci in dirty], options
        )
        for ci, (chain_dev, bad) in zip(dirty, checked, strict=True):
            chain_worst[ci] = chain_dev
            if bad:
                refine[ci] = bad
        worst = max(chain_worst)
        if not refine:
            break
        for ci, seg_ids in refine.items():
            chains[ci] = _refine_chain(arm, chains[ci], seg_ids, options)
            timed[ci] = _time_chain(timer, arm, chains[ci], scale)
        dirty = list(refine)
    else:
        raise TrajectoryError(
            f"the gripper deviates {worst:.4f} m from the Cartesian path after "
            f"{options.max_refinements} refinements (allowed {options.max_deviation_m} m)"
        )

    traj, chain_windows = _assemble(arm, chains, timed, options)
    budget.check("collision check")
    if options.collision is not None:
        check_motion(
            arm_name,
            traj.positions,
            q_other=_other_arm_q(model, arm_name, q_current),
            table_height_m=min(float(request.p_world_pick[2]), float(request.p_world_place[2])),
            times_s=traj.times_s,
            checker=shared_checker(options.collision),
        )
    # Final figure on the output samples: each Cartesian chain's samples against its own curve.
    # The samples of a window [t0, t1] are a contiguous index range; one FK covers them all.
    deviation = worst
    ranges: list[tuple[_Curve, int, int]] = []
    for chain, (t0, t1) in zip(chains, chain_windows, strict=True):
        if chain.curve is not None:
            i0 = int(np.searchsorted(traj.times_s, t0, "left"))  # first sample >= t0
            i1 = int(np.searchsorted(traj.times_s, t1, "right"))  # past the last <= t1
            ranges.append((chain.curve, i0, i1))
    ranges = [r for r in ranges if r[2] > r[1]]
    if ranges:
        first = ranges[0][1]
        p_all = arm.fk_positions(traj.positions[first : max(r[2] for r in ranges)])
        for curve, i0, i1 in ranges:
            ref_s = _REF_S if curve.label == "lift" else _LINE_S
            d = _polyline_distance(p_all[i0 - first : i1 - first], curve.fn(ref_s))
            deviation = max(deviation, float(d.max()))
    # The Cartesian targets of the via points (FK of the start pose for the approach).
    waypoints = np.vstack(
        [
            np.vstack([arm.fk_position(c.q[0]), pre]) if c.curve is None else c.curve.fn(c.s)
            for c in chains
        ]
    )
    phases = tuple(lab for c in chains for lab in [c.label_of_segment[0], *c.label_of_segment])
    return FoldPlan(
        arm=arm_name,
        trajectory=traj,
        cartesian_waypoints=waypoints,
        joint_waypoints=np.vstack([c.q for c in chains]),
        waypoint_phases=phases,
        gripper_path_deviation_m=deviation,
        max_velocity_ratio=traj.max_velocity_ratio(arm.v_max),
        max_acceleration_ratio=traj.max_acceleration_ratio(arm.a_max),
        p_world_top=(float(top[0]), float(top[1]), float(top[2])),
    )


def _continuous_path(
    arm: ArmModel,
    p_world_path: np.ndarray,
    q_pre: np.ndarray,
    options: PlanOptions,
    rng: np.random.Generator | None,
) -> tuple[np.ndarray, np.ndarray]:
    """The pre-grasp posture and the continuous joint path (N, 7) [rad] through
    ``p_world_path`` (its first point the pre-grasp point), from ``q_pre`` if the path continues
    from it, else from another posture at the pre-grasp point.

    Why: the arm has two redundant degrees of freedom at a top-down pose (the elbow's swivel,
    the gripper's yaw), and the posture nearest the current joints may run into a joint limit
    part way along the fold (a leg folded onto the other near the robot's body, x about
    0.22-0.28 m, y about 0: the left arm's path jumps by 0.8 rad) where another posture at the
    same pre-grasp point follows the whole path. The approach is a joint-space move, so it can
    start the path from any posture. Postures are tried nearest the current one first, at most
    ``options.branch_seeds`` of them: a posture far from the current one makes a longer
    approach, so :func:`baxter.arm_fallback.plan_fold_either_arm` tries the other arm at its
    nearest posture before this.
    """
    ik = options.ik
    try:
        return q_pre, ik_path(arm, p_world_path, q_pre, options=ik, rng=rng, seed_solves_first=True)
    except IKError as exc:
        if options.branch_seeds == 0:
            raise
        first = exc
    rng = rng if rng is not None else np.random.default_rng(0)
    n = options.branch_seeds
    mid, half = 0.5 * (arm.q_min + arm.q_max), 0.45 * (arm.q_max - arm.q_min)
    seeds = mid + half * rng.uniform(-1.0, 1.0, size=(n, 7))
    q_alt, ok = solve_batch(arm, np.repeat(p_world_path[:1], n, axis=0), seeds, options=ik)
    q_alt = q_alt[ok]
    for q in q_alt[np.argsort(np.max(np.abs(q_alt - q_pre), axis=1))]:
        try:
            return q, ik_path(arm, p_world_path, q, options=ik, rng=rng, seed_solves_first=True)
        except IKError:
            continue
    raise first


def _other_arm_q(
    model: BaxterModel, arm: Arm, q_current: dict[str, float] | np.ndarray
) -> np.ndarray | None:
    """The standing arm's joints, when the current state has them (a (7,) array has not)."""
    other: Arm = "right" if arm == "left" else "left"
    if not isinstance(q_current, dict) and np.asarray(q_current).shape == (7,):
        return None
    try:
        return current_arm_q(model, other, q_current)
    except IKError:
        return None


#: Curve parameters of the reference polylines (chord error of the arcs < 0.1 mm).
_REF_S = np.linspace(0.0, 1.0, 33)
_LINE_S = np.array([0.0, 1.0])
_CHECK_FRACTIONS = np.array([0.15, 0.3, 0.5, 0.7, 0.85])
#: Curve parameters (within a segment) of the 8-piece reference stretch of each segment.
_CHECK_REF_U = np.linspace(0.0, 1.0, 9)
#: Segments are refined above this fraction of the tolerance: the probes may miss the maximum.
_CHECK_MARGIN = 0.8


def _check_deviations(
    arm: ArmModel, chains: list[_Chain], timed: list[_TimedChain], options: PlanOptions
) -> list[tuple[float, list[int]]]:
    """Max deviation of each chain from its Cartesian curve, and the segments to refine.

    Each segment is probed at five instants between its via points, where a jerk-limited
    segment strays furthest from the path, against the stretch of the curve between those via
    points (a conservative distance); the probes can miss the maximum slightly, so segments
    above ``_CHECK_MARGIN * max_deviation_m`` are refined. All chains are checked in one
    batch (one profile sampling, one FK, one distance computation): per segment the
    arithmetic is the same as checking the chains one by one.
    """
    out: list[tuple[float, list[int]]] = [(0.0, [])] * len(chains)
    todo = [i for i, c in enumerate(chains) if c.curve is not None]
    if not todo:
        return out
    nsegs = [len(timed[i].segments) for i in todo]
    total = sum(nsegs)
    nf = _CHECK_FRACTIONS.size
    bank = _ProfileBank([sg for i in todo for sg in timed[i].segments])
    durations = np.concatenate([timed[i].durations for i in todo])
    seg = np.repeat(np.arange(total), nf)
    tau = (durations[:, None] * _CHECK_FRACTIONS[None, :]).ravel()
    qs = bank.sample_positions(seg, tau)
    p = arm.fk_positions(qs).reshape(total, nf, 3)
    # Reference stretch of each segment: 9 points of the curve between its via points.
    u = _CHECK_REF_U
    refs = []
    for i, n in zip(todo, nsegs, strict=True):
        chain = chains[i]
        s_ref = chain.s[:-1, None] + (chain.s[1:] - chain.s[:-1])[:, None] * u[None, :]
        refs.append(chain.curve.fn(s_ref.ravel()).reshape(n, u.size, 3))  # type: ignore[union-attr]
    ref = refs[0] if len(refs) == 1 else np.concatenate(refs)
    a, b = ref[:, :-1], ref[:, 1:]  # (total, 8, 3)
    ab = b - a
    denom = np.maximum(np.einsum("skj,skj->sk", ab, ab), 1e-18)
    ap = p[:, :, None, :] - a[:, None]  # (total, 5, 8, 3)
    t = np.clip(np.einsum("sfkj,skj->sfk", ap, ab) / denom[:, None], 0.0, 1.0)
    diff = ap - t[..., None] * ab[:, None]
    d = np.sqrt(np.min(np.einsum("sfkj,sfkj->sfk", diff, diff), axis=2)).max(axis=1)
    limit = _CHECK_MARGIN * options.max_deviation_m
    start = 0
    for i, n in zip(todo, nsegs, strict=True):
        di = d[start : start + n]
        out[i] = (float(di.max()), np.nonzero(di > limit)[0].tolist())
        start += n
    return out


def _refine_chain(arm: ArmModel, chain: _Chain, seg_ids: list[int], options: PlanOptions) -> _Chain:
    """Slow down around each deviating segment and give it a via point in its middle.

    Both help: a slower segment bends less between its via points (ruckig's per-joint
    profiles disagree less), and a shorter one has less room to bend. Only the deviating
    stretch changes, so the rest of the chain keeps its speed (and its cached segments).
    """
    if chain.curve is None:  # only Cartesian chains are refined
        raise TrajectoryError("internal: cannot refine a joint-space chain")
    ids = np.array(seg_ids)
    slow = np.ones(chain.q.shape[0]) if chain.slowdown is None else chain.slowdown.copy()
    slow[ids] *= _REFINE_SLOWDOWN
    slow[ids + 1] *= _REFINE_SLOWDOWN
    s_new = 0.5 * (chain.s[ids] + chain.s[ids + 1])
    seeds = 0.5 * (chain.q[ids] + chain.q[ids + 1])
    q_new, ok = solve_batch(arm, chain.curve.fn(s_new), seeds, options=options.ik)
    for i in np.nonzero(~ok)[0]:
        q_new[i] = ik_top_down(
            arm, chain.curve.fn(s_new[i : i + 1])[0], seeds[i], options=options.ik
        )
    s_all = np.concatenate([chain.s, s_new])
    order = np.argsort(s_all)
    s_sorted = s_all[order]
    return _Chain(
        _labels_for(chain.curve, s_sorted),
        np.vstack([chain.q, q_new])[order],
        chain.curve,
        s_sorted,
        np.concatenate([slow, np.minimum(slow[ids], slow[ids + 1])])[order],
    )


#: Path speed factor applied around a deviating segment per refinement round.
_REFINE_SLOWDOWN = 0.65


def _assemble(
    arm: ArmModel, chains: list[_Chain], timed: list[_TimedChain], options: PlanOptions
) -> tuple[JointTrajectory, list[tuple[float, float]]]:
    """Concatenate chains and gripper dwells into samples at ``sample_rate_hz``.

    Returns the trajectory and the time window of each chain.
    """
    # Timeline: (t_start, duration, label, ruckig segment or the held joint position).
    pieces: list[tuple[float, float, str, object]] = []
    windows: list[tuple[float, float]] = []
    events: list[GripperEvent] = []
    t = 0.0
    n_seg = 0
    for chain, tc in zip(chains, timed, strict=True):
        t_chain = t
        for dur, label in zip(tc.durations.tolist(), chain.label_of_segment, strict=True):
            pieces.append((t, dur, label, n_seg))  # index into the concatenated bank
            n_seg += 1
            t += dur
        windows.append((t_chain, t))
        last = chain.label_of_segment[-1]
        if last in ("descend", "lower"):
            events.append(GripperEvent(t, "close" if last == "descend" else "open"))
            if options.gripper_dwell_s > 0:
                label = "grasp" if last == "descend" else "release"
                pieces.append((t, options.gripper_dwell_s, label, chain.q[-1]))
                t += options.gripper_dwell_s
    duration = t
    times = np.arange(0.0, duration, 1.0 / options.sample_rate_hz)
    if duration - times[-1] > 1e-6:
        times = np.append(times, duration)
    else:
        times[-1] = duration
    P = np.empty((times.size, 7))
    V = np.zeros((times.size, 7))
    A = np.zeros((times.size, 7))
    starts = np.array([pc[0] for pc in pieces])
    idx = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(pieces) - 1)
    seg_of_piece = np.full(len(pieces), -1)
    for k, (_t0, _dur, _label, what) in enumerate(pieces):
        if isinstance(what, np.ndarray):
            P[idx == k] = what
        else:
            seg_of_piece[k] = int(what)  # type: ignore[call-overload]
    moving = seg_of_piece[idx] >= 0
    durs = np.array([pc[1] for pc in pieces])
    tau = np.minimum(times[moving] - starts[idx[moving]], durs[idx[moving]])
    bank = _ProfileBank([sg for tc in timed for sg in tc.segments])
    P[moving], V[moving], A[moving] = bank.sample(seg_of_piece[idx[moving]], tau)
    merged: list[list] = []  # [label, t_start, t_end] of consecutive pieces of one phase
    for t0, dur, label, _ in pieces:
        if merged and merged[-1][0] == label:
            merged[-1][2] = t0 + dur
        else:
            merged.append([label, t0, t0 + dur])
    spans = [PhaseSpan(label, t0, t1) for label, t0, t1 in merged]
    traj = JointTrajectory(
        joint_names=arm.joint_names,
        times_s=times,
        positions=P,
        velocities=V,
        accelerations=A,
        gripper_events=tuple(events),
        phases=tuple(spans),
    )
    return traj, windows
