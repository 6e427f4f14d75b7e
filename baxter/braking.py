"""The operator stop: a jerk-limited brake from any moving state to rest.

Why its own module: both execution backends stop the same way (the simulated Baxter and the real
one must brake identically, so a stop tried in simulation is the stop the robot performs), and
the brake is pure motion timing with no ROS or PyBullet dependency.

How: ruckig's velocity interface with target velocity and acceleration zero reaches rest in the
shortest jerk-limited time from the current (q, v, a), within the velocity, acceleration and jerk
limits of each joint. The velocity interface does not enforce position limits, so the position
extrema of the brake are checked here.
"""

from __future__ import annotations

import logging

import numpy as np

from baxter.errors import TrajectoryError
from baxter.joint_trajectory import JointTrajectory, PhaseSpan
from baxter.model import ArmModel

_LOG = logging.getLogger(__name__)


def braking_trajectory(
    arm: ArmModel,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    *,
    sample_rate_hz: float = 100.0,
) -> JointTrajectory:
    """A jerk-limited stop from the state (q, v, a) to rest, within the velocity, acceleration
    and jerk limits (ruckig's velocity interface with target velocity zero).

    Parameters
    ----------
    arm : the arm's model (limits, joint names).
    q, v, a : (7,) current joint positions [rad], velocities [rad/s], accelerations [rad/s^2].
    sample_rate_hz : rate of the output samples [Hz]; the last sample is exactly at rest.

    Raises
    ------
    TrajectoryError : ruckig fails (e.g. a non-finite state) or the rate is not positive.

    Notes
    -----
    A stop that cannot avoid passing a position limit (a joint running fast towards it) is
    still returned, because braking is always better than not braking; it is logged as a
    warning and the robot's own joint limits take over. Stops from our planned trajectories
    stay inside: the plans decelerate towards a limit no harder than the brake does.
    """
    from ruckig import ControlInterface, InputParameter, Result, Ruckig, RuckigError, Trajectory

    if not sample_rate_hz > 0:
        raise TrajectoryError(f"sample_rate_hz must be positive, got {sample_rate_hz}")
    otg = Ruckig(arm.dof)
    inp = InputParameter(arm.dof)
    inp.control_interface = ControlInterface.Velocity
    inp.current_position = np.asarray(q, dtype=float).tolist()
    # An interpolated state can exceed a limit by rounding; ruckig needs a feasible start.
    inp.current_velocity = np.clip(v, -arm.v_max, arm.v_max).tolist()
    inp.current_acceleration = np.clip(a, -arm.a_max, arm.a_max).tolist()
    inp.target_velocity = [0.0] * arm.dof
    inp.target_acceleration = [0.0] * arm.dof
    inp.max_velocity = arm.v_max.tolist()
    inp.max_acceleration = arm.a_max.tolist()
    inp.max_jerk = arm.j_max.tolist()
    traj = Trajectory(arm.dof)
    try:
        result = otg.calculate(inp, traj)
    except RuckigError as exc:
        raise TrajectoryError(f"ruckig could not compute the braking motion: {exc}") from exc
    if result not in (Result.Working, Result.Finished):
        raise TrajectoryError(f"ruckig rejected the braking motion ({result.name})")
    lo = np.array([b.min for b in traj.position_extrema])
    hi = np.array([b.max for b in traj.position_extrema])
    if np.any(lo < arm.q_min - 1e-6) or np.any(hi > arm.q_max + 1e-6):
        _LOG.warning(
            "braking from %s passes the position limits of the %s arm (range %s..%s)",
            np.round(q, 3),
            arm.arm,
            np.round(lo, 3),
            np.round(hi, 3),
        )
    duration = max(float(traj.duration), 1.0 / sample_rate_hz)
    times = np.arange(0.0, duration, 1.0 / sample_rate_hz)
    times = np.append(times, duration) if duration - times[-1] > 1e-6 else times
    rows = [traj.at_time(float(t)) for t in times]
    P = np.array([r[0] for r in rows])
    V = np.array([r[1] for r in rows])
    A = np.array([r[2] for r in rows])
    V[-1] = 0.0
    A[-1] = 0.0
    return JointTrajectory(
        joint_names=arm.joint_names,
        times_s=times,
        positions=P,
        velocities=V,
        accelerations=A,
        phases=(PhaseSpan("brake", 0.0, duration),),
    )
