"""Start from rest for the car-like platform: a start-up static law regular at ``v = 0``, then the extended law.

The extended law's ``det Φ_m,ext = v x_p / (L cos² β)`` vanishes at rest. The start-up law decouples
instead a point ``P`` a distance ``ℓ`` ahead of the virtual front wheel's steering axis, along the
wheel's heading ``θ + β``:

    P = (x, y) + L (cos θ, sin θ) + ℓ (cos(θ + β), sin(θ + β)),

with the arm's end-effector in the platform frame as ``y2``. With ``θ̇ = v tan β / L``,
``Ṗ = (v / cos β) (cos(θ + β), sin(θ + β)) + ℓ (θ̇ + β̇) (−sin(θ + β), cos(θ + β))``, so the
platform block of Φ in ``(v, β̇)`` has ``det Φ_m = ℓ / cos β``: a static law exists at ``v = 0``
(and everywhere with ``|β| < π/2``).

Its reference is the steerable pre-flight's reference pose (``θ_d``, ``β_d`` along the task,
:func:`~mm_casadi.steerable_preflight`), through ``P_d = (X_d, Y_d) − R(θ_d)(x_pd, y_pd) +
L(cos θ_d, sin θ_d) + ℓ(cos(θ_d + β_d), sin(θ_d + β_d))``, as a quintic spline. The run starts at
rest on the reference pose. At the first sample with ``v ≥ v_switch`` (> the extended law's
``v_min``: hysteresis) the extended law takes over with its integrators set to the current
accelerations ``ż`` of the integrated channels (``v̇``, ``q̈_r``, from the forward dynamics under
the start-up torque): those channels are continuous. The steering acceleration is not an integrated
channel: the extended law commands its own ``β̈``, so ``τ_steer`` (and through ``Q*`` the other
torques) jumps; :class:`StartFromRest` reports the jump. After the switch every error follows the
extended law's third-order closed form from the switching state, as long as ``v`` stays above
``v_min`` (a run that slows below it stops there with the ``"speed"`` event: no switch back).
"""
from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..outputs import Expression, OutputMap, PlatformPoint, output_map
from ..trajectories import DesiredTrajectory
from ..validation import as_positive
from .extended import desired_derivatives
from .static import DecouplingController

__all__ = ["startup_outputs", "startup_reference", "start_from_rest", "StartFromRest"]

#: The sampled arrays of a SimulationResult (cut at the switch).
_SAMPLED = ("t", "q", "z", "y", "yd", "e", "y_dot", "yd_dot", "e_dot", "u", "det_Phi_m", "det_Phi_r")


def _require_car(robot):
    platform = robot.platform
    if not hasattr(platform, "L") or robot.q_names[:4] != ("x", "y", "theta", "beta"):
        raise ValueError(f"{robot.name}: the start-up law needs a car-like platform (q_m = x, y, theta, beta, ...), "
                         f"got {type(platform).__name__}")
    return platform


def startup_outputs(robot, ell: float) -> OutputMap:
    """Outputs of the start-up law: ``P`` (``ell`` [m] ahead of the steering axis, world frame) and the
    end-effector in the platform frame; ``det Φ_m = ell / cos β``."""
    L, ell = _require_car(robot).L, as_positive("ell", ell)

    def point(r):
        x, y, theta, beta = (r.q[i] for i in range(4))
        return ca.vertcat(x + L * ca.cos(theta) + ell * ca.cos(theta + beta),
                          y + L * ca.sin(theta) + ell * ca.sin(theta + beta))

    return output_map(robot, y1=Expression(point, ("P_x", "P_y")), y2=PlatformPoint("tool"), name="startup")


def startup_reference(extended, trajectory, t_final: float, ell: float, theta0: float = 0.0, q_r0=None):
    """``(reference, report)``: the start-up outputs' reference from the steerable pre-flight's
    reference pose along ``trajectory`` (a quintic spline on the pre-flight's grid), and the report."""
    from ..regularity.steerable import steerable_preflight
    from ..scenario_file.splines import spline_trajectory

    L = _require_car(extended.robot).L
    report = steerable_preflight(extended, trajectory, t_final, theta0=theta0, q_r0=q_r0, raise_on_singular=True)
    t, yd = report.t, trajectory(report.t)[0]
    th, be = report.theta, report.beta
    c, s = np.cos(th), np.sin(th)
    rear = yd[:, :2] - np.column_stack([c * yd[:, 2] - s * yd[:, 3], s * yd[:, 2] + c * yd[:, 3]])
    P = rear + L * np.column_stack([c, s]) + ell * np.column_stack([np.cos(th + be), np.sin(th + be)])
    return spline_trajectory(t, np.column_stack([P, yd[:, 2:]]), f"{trajectory.name}_startup"), report


@dataclass(frozen=True)
class StartFromRest:
    """A run from rest: the start-up phase, the switch, the extended law's phase.

    Attributes
    ----------
    startup, tracking : SimulationResult
        The start-up law's run up to the switch (its own outputs ``P``, ``x_p``, …) and the extended
        law's from the switch (time from the switch; its trajectory is ``trajectory`` shifted by
        ``t_switch``, :attr:`shifted`).
    t_switch : float
        Time of the switch [s] (first sample with ``v ≥ v_switch``).
    xi0 : numpy.ndarray
        The extended law's integrators at the switch (``ż`` of the integrated channels).
    u_before, u_after : numpy.ndarray
        The start-up and the extended law's torques at the switching state; their difference is
        the torque jump (mostly ``τ_steer``: the two laws' ``β̈`` differ).
    shifted : DesiredTrajectory
    """

    startup: object
    tracking: object
    t_switch: float
    xi0: np.ndarray
    u_before: np.ndarray
    u_after: np.ndarray
    shifted: DesiredTrajectory

    @property
    def torque_jump(self) -> np.ndarray:
        """``u_after − u_before`` at the switch [N m, N]."""
        return self.u_after - self.u_before


def start_from_rest(extended, trajectory, t_final: float, ell: float = 0.3, v_switch: float = 0.3,
                    Kp=4.0, Kd=4.0, theta0: float = 0.0, q_r0=None, method: str = "rk4", dt: float = 1e-3,
                    startup_horizon: float = 5.0) -> StartFromRest:
    """Run ``extended`` on ``trajectory`` from rest: the start-up law until ``v ≥ v_switch``, then ``extended``.

    Parameters
    ----------
    extended : ExtendedController
        On a car-like platform, outputs ``(X, Y, x_p, y_p, z_p)``.
    trajectory : DesiredTrajectory
    t_final : float
        Horizon of the whole run [s].
    ell : float
        Distance of the start-up point ahead of the steering axis [m].
    v_switch : float
        Speed of the switch [m/s], above the extended law's ``v_min`` (hysteresis).
    Kp, Kd : float or array_like
        Gains of the start-up law.
    theta0, q_r0
        Heading and arm joints of the reference pose at t = 0 (as :func:`steerable_preflight`).
    method, dt
        Integrator of both phases (``simulate``'s).
    startup_horizon : float
        Longest start-up phase [s]; a run that has not reached ``v_switch`` by then is refused.

    Raises
    ------
    ValueError
        ``v_switch`` not above ``v_min``; ``v_switch`` not reached within ``startup_horizon``.
    SingularConfigurationError, UnreachableTargetError, SteeringLimitError
        From the steerable pre-flight of the task.
    """
    from ..simulate import simulate

    v_min = extended.threshold("speed")
    v_switch = as_positive("v_switch", v_switch)
    if not v_switch > v_min:
        raise ValueError(f"v_switch = {v_switch:g} m/s must be above the extended law's v_min = {v_min:g} m/s "
                         "(the hysteresis between the two laws)")
    robot = extended.robot
    reference, report = startup_reference(extended, trajectory, t_final, ell, theta0, q_r0)
    law = DecouplingController(robot, startup_outputs(robot, ell), Kp, Kd, extended.policy)
    yd0 = trajectory(np.array([0.0]))[0][0]
    th0, be0 = report.theta[0], report.beta[0]
    rot = np.array([[np.cos(th0), -np.sin(th0)], [np.sin(th0), np.cos(th0)]])
    q0 = np.zeros(robot.nq)
    q0[:2], q0[2], q0[3] = yd0[:2] - rot @ yd0[2:4], th0, be0
    q0[robot.n_platform:] = report.margins.joints[0]
    horizon = min(as_positive("startup_horizon", startup_horizon), t_final)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)  # the start-up gains' overshoot warning, if any
        first = simulate(robot, law, reference, horizon, q0, np.zeros(robot.nz), method=method, dt=dt,
                         preflight=False)
    reached = np.flatnonzero(first.z[:, 0] >= v_switch)
    if not reached.size:
        raise ValueError(f"{robot.name}: the start-up law did not reach v_switch = {v_switch:g} m/s within "
                         f"{horizon:g} s (largest v {first.z[:, 0].max():.3g} m/s)")
    k = int(reached[0])
    t_switch, q_s, z_s, u_before = float(first.t[k]), first.q[k], first.z[k], first.u[k]
    zdot = np.asarray(robot.dynamics.forward(q_s, z_s, u_before)[1]).ravel()
    xi0 = zdot[list(extended.integrated)]
    shifted = DesiredTrajectory(trajectory.t, ca.substitute(trajectory.expr, trajectory.t, trajectory.t + t_switch),
                                f"{trajectory.name}_from_switch")
    u_after = np.asarray(extended.law(q_s, z_s, xi0, *desired_derivatives(shifted)(0.0))[0], float).ravel()
    tracking = simulate(robot, extended, shifted, t_final - t_switch, q_s, z_s, method=method, dt=dt,
                        state0=xi0, preflight=False)
    startup = dataclasses.replace(first, **{f: getattr(first, f)[:k + 1] for f in _SAMPLED})
    return StartFromRest(startup, tracking, t_switch, xi0, u_before, u_after, shifted)
