"""The heading's zero dynamics under perfect output tracking, and the mirrored task."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..trajectories import DesiredTrajectory
from ..validation import as_positive, as_vector
from .sweeps import _sample_times

__all__ = ["ZeroDynamics", "zero_dynamics", "mirrored_trajectory"]


@dataclass(frozen=True, eq=False)
class ZeroDynamics:
    """The heading under perfect output tracking.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Times [s].
    theta : numpy.ndarray, shape (N,)
        Platform heading θ(t) [rad].
    dtheta_dot_dtheta : numpy.ndarray, shape (N,)
        ``∂θ̇/∂θ`` along θ(t) [1/s]: negative where nearby headings converge (locally
        stable), positive where they diverge.
    """

    t: np.ndarray
    theta: np.ndarray
    dtheta_dot_dtheta: np.ndarray


def zero_dynamics(trajectory: DesiredTrajectory, t_final: float, theta0: float = 0.0,
                  dt: float = 1e-2, rtol: float = 1e-10, atol: float = 1e-10) -> ZeroDynamics:
    """Integrate the heading's internal dynamics when the outputs track ``trajectory`` exactly.

    With ``y = (X, Y, x_p, y_p, z_p)`` held on ``y_d(t)``, the no-slip constraint leaves
    ``θ̇ = (−sin θ Ẋ_d + cos θ Ẏ_d − ẏ_pd) / x_pd``, integrated by CVODES on the SX
    expression of the trajectory. ``∂θ̇/∂θ = −(cos θ Ẋ_d + sin θ Ẏ_d)/x_pd``: stable when the
    end-effector leads the wheel axis in the direction of travel.

    Parameters
    ----------
    trajectory : DesiredTrajectory
        Five desired outputs in the paper's order.
    t_final : float
        Horizon [s].
    theta0 : float
        θ(0) [rad].
    dt : float
        Largest output sample time [s] (samples as in :func:`preflight`).
    rtol, atol : float
        CVODES tolerances.

    Returns
    -------
    ZeroDynamics

    Raises
    ------
    ValueError
        ``x_pd`` vanishes or changes sign on the samples (θ̇ is undefined on the wheel axis).
    """
    if trajectory.ny != 5:
        raise ValueError(f"zero_dynamics needs outputs (X, Y, x_p, y_p, z_p), got {trajectory.ny}")
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    theta0 = float(as_vector("theta0", [theta0], 1)[0])
    t = _sample_times(t_final, dt)
    x_pd = trajectory(t)[0][:, 2]
    if np.any(x_pd == 0) or np.any(np.sign(x_pd) != np.sign(x_pd[0])):
        i = int(np.argmax((x_pd == 0) | (np.sign(x_pd) != np.sign(x_pd[0]))))
        raise ValueError(f"x_pd reaches the wheel axis (x_p = 0) by t = {t[i]:.6g} s: "
                         "the zero dynamics are undefined there")
    ts, theta = trajectory.t, ca.SX.sym("theta")
    yd, yd_dot, _ = trajectory.function(ts)
    theta_dot = (-ca.sin(theta) * yd_dot[0] + ca.cos(theta) * yd_dot[1] - yd_dot[3]) / yd[2]
    jac = ca.Function("zero_dynamics_jacobian", [ts, theta], [ca.jacobian(theta_dot, theta)])
    F = ca.integrator(f"{trajectory.name}_zero_dynamics", "cvodes",
                      {"t": ts, "x": theta, "ode": theta_dot}, 0.0, t[1:],
                      {"abstol": atol, "reltol": rtol, "max_num_steps": 100000})
    theta_t = np.r_[float(theta0), np.asarray(F(x0=float(theta0))["xf"]).ravel()]
    rate = np.asarray(jac.map(t.size)(t[None, :], theta_t[None, :])).ravel()
    return ZeroDynamics(t=t, theta=theta_t, dtheta_dot_dtheta=rate)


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
