"""The heading's zero dynamics under perfect output tracking, and the mirrored task."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import UnreachableTargetError
from ..outputs import OutputMap
from ..trajectories import DesiredTrajectory
from ..validation import as_positive, as_vector
from .preflight import preflight
from .sweeps import _sample_times

__all__ = ["ZeroDynamics", "zero_dynamics", "mirrored_trajectory"]


@dataclass(frozen=True, eq=False)
class ZeroDynamics:
    """The uncontrolled motion under perfect output tracking (the heading, for class (2, 0)).

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Times [s].
    q : numpy.ndarray, shape (N, nq)
        The whole configuration along ``y(q(t)) = y_d(t)``.
    theta : numpy.ndarray, shape (N,)
        Platform heading θ(t) [rad].
    dtheta_dot_dtheta : numpy.ndarray, shape (N,) or None
        ``∂θ̇/∂θ`` along θ(t) on the output manifold [1/s]: negative where nearby headings
        converge (locally stable), positive where they diverge; ``None`` when the heading is
        itself determined by the outputs (e.g. ``θ`` an output of a (3, 0) platform): then
        no zero dynamics remain but the cyclic wheel angles.
    """

    t: np.ndarray
    q: np.ndarray
    theta: np.ndarray
    dtheta_dot_dtheta: np.ndarray | None


def _start(outputs, trajectory, theta0, q_r0, branch):
    """A configuration on the output manifold at t = 0: arm joints from y2_d(0), heading θ0,
    and the first m platform coordinates (the position, and the heading too if it is an
    output) solved from y1_d(0) by Newton."""
    robot, k = outputs.robot, outputs.n_platform_outputs
    report = preflight(outputs, trajectory, 1e-3, dt=1e-3, q_r0=q_r0, branch=branch)
    if not report.reachable[0]:
        raise UnreachableTargetError(0.0, report.targets[0], robot.name)
    q = np.zeros(robot.nq)
    q[robot.platform.heading_index] = theta0
    q[robot.n_platform:] = report.joints[0]
    unknown = ca.SX.sym("pose", k)
    q_sym = ca.vertcat(unknown, ca.DM(q[k:]))
    y1 = ca.substitute(outputs.y[:k], robot.q, q_sym)
    y1_d = trajectory(0.0)[0][:k]
    solver = ca.rootfinder("zero_dynamics_start", "newton", {"x": unknown, "g": y1 - ca.DM(y1_d)},
                           {"error_on_fail": False, "abstol": 1e-13})
    q[:k] = np.asarray(solver(q[:k], [])).ravel()
    return q


def zero_dynamics(outputs: OutputMap, trajectory: DesiredTrajectory, t_final: float, theta0: float = 0.0,
                  dt: float = 1e-2, rtol: float = 1e-10, atol: float = 1e-10, q_r0=None,
                  branch: int = -1) -> ZeroDynamics:
    """Integrate the internal dynamics when the outputs track ``trajectory`` exactly, for any robot.

    On the manifold ``y(q) = y_d(t)`` the auxiliary velocities are ``z = Φ⁻¹ ẏ_d`` (a
    correction ``−10 (y − y_d)`` holds the numerical solution on it), so ``q̇ = G_f(q) Φ(q)⁻¹
    (ẏ_d − 10 (y − y_d))`` is integrated by CVODES from the start on the manifold with heading
    ``θ0``. For the paper's unicycle this is ``θ̇ = (−sin θ Ẋ_d + cos θ Ẏ_d − ẏ_pd)/x_pd``:
    stable when the end-effector leads the wheel axle in the direction of travel.

    Parameters
    ----------
    outputs : OutputMap
    trajectory : DesiredTrajectory
        Desired outputs in the order of ``outputs.labels``.
    t_final : float
        Horizon [s].
    theta0 : float
        θ(0) [rad] (ignored when the heading is an output).
    dt : float
        Largest output sample time [s] (samples as in :func:`preflight`).
    rtol, atol : float
        CVODES tolerances.
    q_r0, branch
        The arm's start: as in :func:`preflight`.

    Returns
    -------
    ZeroDynamics

    Raises
    ------
    SingularConfigurationError
        The desired trajectory reaches a singular set (e.g. the wheel axle, where θ̇ is
        undefined): checked by :func:`preflight` first.
    UnreachableTargetError
        ``y2_d(0)`` is out of the arm's reach.
    """
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    theta0 = float(as_vector("theta0", [theta0], 1)[0])
    if trajectory.ny != outputs.ny:
        raise ValueError(f"trajectory has {trajectory.ny} outputs, {outputs.name!r} has {outputs.ny}")
    robot = outputs.robot
    if robot.platform.heading_index is None:
        raise ValueError(f"{type(robot.platform).__name__} has no heading coordinate")
    preflight(outputs, trajectory, t_final, dt=dt, q_r0=q_r0, branch=branch, raise_on_singular=True)
    q0 = _start(outputs, trajectory, theta0, q_r0, branch)
    t = _sample_times(t_final, dt)
    ts = trajectory.t
    yd, yd_dot, _ = trajectory.function(ts)
    z = outputs.solve_Phi(yd_dot - 10.0 * (outputs.y - yd))
    qdot = ca.mtimes(robot.G_f, z)
    F = ca.integrator(f"{robot.name}_zero_dynamics", "cvodes", {"t": ts, "x": robot.q, "ode": qdot},
                      0.0, t[1:], {"abstol": atol, "reltol": rtol, "max_num_steps": 100000})
    q = np.vstack([q0, np.asarray(F(x0=q0)["xf"]).T])
    h = robot.platform.heading_index
    k = outputs.n_platform_outputs
    rate = None
    if h >= k:  # the heading is free: its rate's derivative along the manifold
        # tangent v with δθ = 1, arm and wheels fixed, position from ∂y1/∂(q_m[:k]) δ + ∂y1/∂θ = 0
        J = ca.jacobian(outputs.y[:k], robot.q)
        v_pose = -ca.solve(J[:, :k], J[:, h])
        v = ca.vertcat(v_pose, ca.DM.zeros(robot.nq - k))
        v[h] = 1
        sensitivity = ca.Function("heading_sensitivity", [ts, robot.q], [ca.mtimes(ca.jacobian(qdot[h], robot.q), v)])
        rate = np.asarray(sensitivity.map(t.size)(t[None, :], q.T)).ravel()
    return ZeroDynamics(t=t, q=q, theta=q[:, h], dtheta_dot_dtheta=rate)


def mirrored_trajectory(trajectory: DesiredTrajectory) -> DesiredTrajectory:
    """The same task with the end-effector mirrored across the wheel axis: ``x_pd → −x_pd``.

    The world path ``(X_d, Y_d)`` and ``y_pd``, ``z_pd`` are kept, so the end-effector now
    trails the axle in the direction of travel and the zero dynamics change sign: the
    heading equilibrium that was stable becomes unstable. (Mirroring ``X_d`` as well would
    reverse the travel and make it lead again.) With base offset ``a``, the mirrored task is
    reachable by the mirrored robot ``paper_robot(a=-a)``; ``det Φ_m`` changes sign.
    """
    if trajectory.ny != 5:
        raise ValueError(f"mirrored_trajectory needs outputs (X, Y, x_p, y_p, z_p), got {trajectory.ny}")
    mirror = ca.DM([1, 1, -1, 1, 1])
    return DesiredTrajectory(trajectory.t, mirror * trajectory.expr, f"{trajectory.name}_mirrored")
