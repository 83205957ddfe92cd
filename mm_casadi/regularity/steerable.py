"""Pre-flight of a steerable platform's task: speed, steering angle and extended margins along the reference."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SteeringLimitError
from ..validation import as_positive, as_vector
from .preflight import PreflightReport, Violation, first_crossing, preflight

__all__ = ["SteerablePreflightReport", "steerable_preflight"]


@dataclass(frozen=True, eq=False)
class SteerablePreflightReport:
    """The platform's motion under perfect tracking of a reference, and where it stops being regular.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times [s]. Entries below are NaN after an ``x_p`` crossing, where the heading
        is undefined.
    theta, theta_rate : numpy.ndarray, shape (N,)
        Heading θ(t) [rad] from the zero dynamics and ``∂θ̇/∂θ`` along it [1/s] (negative:
        locally stable); on a three-input platform the heading is an output, ``θ_d(t)``, and
        ``theta_rate`` is NaN (no zero dynamics).
    v, beta, beta_dot : numpy.ndarray, shape (N,)
        Speed of the reference point [m/s] (the car's rear-axle midpoint), the steering angle
        [rad] and its rate [rad/s] that the reference needs (car: ``β = atan(L θ̇ / v)``; with
        two steered wheels, the one of larger ``|β|`` at each sample).
    margins : PreflightReport
        Reach and the extended law's conditions (``"speed"`` [m/s], ``"platform"`` [m], ``"arm"``)
        at the reference states ``(q, z)``; its ``det_Phi_m`` holds ``det Φ_m,ext``.
    beta_max : float
        The steering stop [rad].
    x_p_crossing : float or None
        Time [s] at which the reference's x_p reaches the rear-axle line, if it does.
    model : str
    steering : numpy.ndarray, shape (N, k), optional
        Every steering angle [rad] (three-input platforms; ``beta`` is their largest).
    swivel : numpy.ndarray, shape (N,), optional
        The driven castor's swivel angle γ(t) [rad] of a (2, 1) platform, integrated from
        ``q0``'s (no input controls it); its condition is ``"castor"`` in :attr:`margins`.
    """

    t: np.ndarray
    theta: np.ndarray
    theta_rate: np.ndarray
    v: np.ndarray
    beta: np.ndarray
    beta_dot: np.ndarray
    margins: PreflightReport
    beta_max: float
    x_p_crossing: float | None
    model: str = ""
    steering: np.ndarray | None = None
    swivel: np.ndarray | None = None

    @property
    def violation(self) -> Violation | None:
        """The earliest :class:`Violation`: one of :attr:`margins` (``"speed"``: |v| below its
        threshold or v changes sign, the platform comes to rest; ``"platform"``: the
        end-effector reference reaches the rear-axle line; ``"arm"``; ``"unreachable"``), or
        ``"beta_max"`` (|β| beyond the stop, time interpolated); ``None`` when regular."""
        found = [] if self.margins.violation is None else [self.margins.violation]
        if self.x_p_crossing is not None:
            found.append(Violation("platform", self.x_p_crossing, 0.0))
        ok = np.isfinite(self.beta)
        t, b = self.t[ok], np.abs(self.beta[ok])
        over = np.flatnonzero(b > self.beta_max)
        if over.size:
            k = over[0]
            time = t[k] if k == 0 else t[k - 1] + (t[k] - t[k - 1]) * (self.beta_max - b[k - 1]) / (b[k] - b[k - 1])
            found.append(Violation("beta_max", float(time), float(self.beta[ok][k])))
        return min(found, key=lambda v: v.time) if found else None

    @property
    def regular(self) -> bool:
        return self.violation is None

    def raise_if_singular(self) -> None:
        """Raise on the earliest :attr:`violation`, if any.

        Raises
        ------
        SingularConfigurationError
            A condition of the extended law (named, with its meaning and unit).
        SteeringLimitError
            The reference needs ``|β| > beta_max``.
        UnreachableTargetError
            The arm target leaves the reach.
        """
        v = self.violation
        if v is None:
            return
        if v.condition == "beta_max":
            raise SteeringLimitError(v.value, self.beta_max, v.time, self.model)
        if v.condition == "unreachable":
            self.margins.raise_if_singular()
        raise self.margins.singular_error(v)


def _platform_motion(trajectory, L: float) -> ca.Function:
    """``(t, θ) -> (θ̇, ∂θ̇/∂θ, v, β, β̇)`` under perfect tracking of ``y = (X, Y, x_p, y_p, z_p)``.

    The rear axle does not slip sideways, so with the end-effector at ``(x_p, y_p)`` in the
    frame of the rear-axle midpoint, ``θ̇ = (−sin θ Ẋ + cos θ Ẏ − ẏ_p) / x_p`` (the unicycle's
    formula) and ``v = cos θ Ẋ + sin θ Ẏ + θ̇ y_p − ẋ_p``; the steering follows from
    ``θ̇ = v tan β / L``.
    """
    t, theta = trajectory.t, ca.SX.sym("theta")
    yd, yd_dot, _ = trajectory.function(t)
    c, s = ca.cos(theta), ca.sin(theta)
    theta_dot = (-s * yd_dot[0] + c * yd_dot[1] - yd_dot[3]) / yd[2]
    v = c * yd_dot[0] + s * yd_dot[1] + theta_dot * yd[3] - yd_dot[2]
    beta = ca.atan(L * theta_dot / v)
    beta_dot = ca.jacobian(beta, t) + ca.jacobian(beta, theta) * theta_dot
    return ca.Function("platform_motion", [t, theta], [theta_dot, ca.jacobian(theta_dot, theta), v, beta,
                                                       beta_dot],
                       ["t", "theta"], ["theta_dot", "theta_rate", "v", "beta", "beta_dot"])


def steerable_preflight(controller, trajectory, t_final: float, theta0: float = 0.0,
                        dt: float = 1e-2, beta_max: float | None = None, q_r0=None,
                        branch: int = -1, raise_on_singular: bool = False,
                        gamma0: float = 0.0) -> SteerablePreflightReport:
    """Check a reference for a steerable platform before simulating it.

    ``v`` and ``β`` are not outputs: along the reference they follow from the heading's zero
    dynamics (the unicycle's ``θ̇ = (−sin θ Ẋ_d + cos θ Ẏ_d − ẏ_pd)/x_pd`` with ``x_p`` measured
    from the rear axle; the general :func:`~mm_casadi.regularity.zero_dynamics` needs an
    invertible Φ, which the car's outputs do not have) and ``β = atan(L θ̇ / v)``. This
    integrates the heading by CVODES and evaluates, at the reference
    states ``(q, z)``, the extended law's conditions (``controller.outputs.conditions``: the
    speed, since ``det Φ_m,ext = v x_p / (L cos² β)`` depends on it, the distance from the
    rear-axle line and the arm's), the reach, and ``|β| ≤ beta_max``.

    Parameters
    ----------
    controller : ExtendedController
        On a platform with wheelbase ``L`` and stop ``beta_max`` (:class:`CarLikePlatform`),
        outputs ``(X, Y, x_p, y_p, z_p)``; its policy's thresholds apply.
    trajectory : DesiredTrajectory
    t_final : float
        Horizon [s].
    theta0 : float
        Heading at t = 0 [rad].
    dt : float
        Largest sample time [s].
    beta_max : float, optional
        Steering stop [rad]; default the platform's.
    q_r0, branch
        The arm's joints at t = 0 (followed by Newton), or the RTR's closed-form branch (as
        :func:`~mm_casadi.regularity.preflight`).
    raise_on_singular : bool
        Raise on the earliest violation (:meth:`SteerablePreflightReport.raise_if_singular`).
    gamma0 : float
        Swivel angle of a (2, 1) platform's driven castor at t = 0 [rad].

    Returns
    -------
    SteerablePreflightReport

    Notes
    -----
    On a three-input steerable platform (:class:`~mm_casadi.DualSteerPlatform`,
    :class:`~mm_casadi.SteeredWheelPlatform`) with ``y1 = (X, Y, θ)`` and ``y2 = (x_p, y_p, z_p)``
    the outputs fix the platform's pose, ``(x, y) = (X, Y) − R(θ)(x_p, y_p)``, so nothing is
    integrated for it: its platform-frame twist ``(u, w, ω)`` gives the speed and steering
    (``steering_for_twist``); only a castor's swivel angle γ is integrated (from ``gamma0``,
    by CVODES), since no input controls it and ``B*`` depends on it (condition ``"castor"``).
    """
    outputs, robot = controller.outputs, controller.robot
    platform = robot.platform
    three_input = hasattr(platform, "steering_for_twist")
    if three_input and outputs.labels != ("X", "Y", "theta", "x_p", "y_p", "z_p"):
        raise ValueError(f"steerable_preflight on {type(platform).__name__} needs the outputs (X, Y, theta, "
                         f"x_p, y_p, z_p), got {outputs.labels}")
    if not three_input and (outputs.labels != ("X", "Y", "x_p", "y_p", "z_p") or not hasattr(platform, "L")):
        raise ValueError(f"steerable_preflight needs a car-like platform and the outputs (X, Y, x_p, "
                         f"y_p, z_p), got {type(platform).__name__} and {outputs.labels}")
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    beta_max = as_positive("beta_max", platform.beta_max if beta_max is None else beta_max)
    arm = preflight(outputs, trajectory, t_final, dt, controller.policy, q_r0, branch)
    if three_input:
        return _three_input_preflight(controller, trajectory, arm, beta_max, raise_on_singular, gamma0)
    t = arm.t
    n, x_p = t.size, trajectory(t)[0][:, 2]
    crossing = first_crossing(t, x_p, 1e-12)
    if crossing is not None:  # the heading is undefined on the rear-axle line: stop before it
        n = int(np.searchsorted(t, crossing[0], side="left"))
    motion = _platform_motion(trajectory, platform.L)
    theta = np.full(t.size, np.nan)
    theta[0] = float(as_vector("theta0", [theta0], 1)[0])
    if n >= 2:
        heading = ca.SX.sym("theta")
        F = ca.integrator(f"{robot.name}_heading", "cvodes",
                          {"t": trajectory.t, "x": heading, "ode": motion(trajectory.t, heading)[0]},
                          0.0, t[1:n], {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 100000})
        theta[1:n] = np.asarray(F(x0=theta[0])["xf"]).ravel()
    _, theta_rate, v, beta, beta_dot = (np.asarray(a, dtype=float).ravel()
                                        for a in motion.map(t.size)(t[None, :], np.nan_to_num(theta)[None, :]))
    theta_rate, v, beta, beta_dot = (np.where(np.isfinite(theta), a, np.nan)
                                     for a in (theta_rate, v, beta, beta_dot))
    ok = arm.reachable & np.isfinite(theta)
    Q = np.zeros((ok.sum(), robot.nq))
    Q[:, platform.heading_index], Q[:, 3] = theta[ok], beta[ok]
    report = _margins_at_reference(controller, trajectory, arm, ok, Q, [v[ok], beta_dot[ok]])
    report = SteerablePreflightReport(t=t, theta=theta, theta_rate=theta_rate, v=v, beta=beta,
                                      beta_dot=beta_dot, margins=report, beta_max=beta_max,
                                      x_p_crossing=None if crossing is None else crossing[0],
                                      model=robot.name)
    if raise_on_singular:
        report.raise_if_singular()
    return report


def _margins_at_reference(controller, trajectory, arm, ok, Q, eta) -> PreflightReport:
    """The extended law's margins at the reference states: ``Q`` (platform coordinates filled,
    pose x = y = 0 — the margins do not depend on it) gets the arm joints of ``arm``,
    ``z = (η, q̇_r)`` with ``q̇_r = Φ_r⁻¹ ẏ2d``, on the samples ``ok``."""
    outputs, robot = controller.outputs, controller.robot
    t, n_ok = arm.t, Q.shape[0]
    k, m = outputs.n_platform_outputs, robot.nz - len(robot.arm.joint_names)
    Q[:, robot.n_platform:] = arm.joints[ok]
    Phi = np.asarray(outputs.functions["Phi"].map(n_ok)(Q.T)).reshape(outputs.ny, -1, robot.nz)
    y2_dot = trajectory(t)[1][ok, k:]
    q_r_dot = np.array([np.linalg.lstsq(Phi[k:, i, m:], y2_dot[i], rcond=None)[0] for i in range(n_ok)])
    Z = np.column_stack(list(eta) + [q_r_dot.reshape(n_ok, -1)])
    margins = np.asarray(outputs.functions["conditions"].map(n_ok)(Q.T, Z.T)).reshape(-1, n_ok)
    det_m, det_r = (np.asarray(d).ravel() for d in controller.dets.map(n_ok)(Q.T, Z.T))
    Phis = np.asarray(controller.decoupling_matrix.map(n_ok)(Q.T, Z.T)).reshape(outputs.ny, n_ok, -1)
    Phis = Phis.transpose(1, 0, 2)
    finite = np.all(np.isfinite(Phis), axis=(1, 2))  # NaN where v = 0 exactly (β = atan(0/0))
    sigma = np.full(n_ok, np.nan)
    sigma[finite] = np.linalg.svd(Phis[finite], compute_uv=False)[:, -1] if finite.any() else []

    def along(values):
        full = np.full(t.size, np.nan)
        full[ok] = values
        return full

    names = outputs.condition_names
    return PreflightReport(t=t, targets=arm.targets, joints=arm.joints, reachable=arm.reachable,
                           det_Phi_m=along(det_m), det_Phi_r=along(det_r), sigma_min=along(sigma),
                           margins={name: along(margins[i]) for i, name in enumerate(names)},
                           thresholds=dict(zip(names, controller.thresholds)),
                           conditions=outputs.conditions, model=robot.name)


def _three_input_motion(trajectory, platform) -> ca.Function:
    """``t -> (θ, u, w, ω, v, β…, β̇…)`` under perfect tracking of ``y = (X, Y, θ, x_p, y_p, z_p)``:
    the reference point at ``(X, Y) − R(θ)(x_p, y_p)``, its velocity in the platform frame
    ``(u, w)``, the yaw rate ``ω = θ̇``, and the platform's speed and steering for that twist."""
    t = trajectory.t
    yd = trajectory.function(t)[0]
    theta = yd[2]
    c, s = ca.cos(theta), ca.sin(theta)
    x = yd[0] - c * yd[3] + s * yd[4]
    y = yd[1] - s * yd[3] - c * yd[4]
    dx, dy, omega = (ca.jacobian(e, t) for e in (x, y, theta))
    u, w = c * dx + s * dy, -s * dx + c * dy
    v, *betas = platform.steering_for_twist(u, w, omega)
    rates = [ca.jacobian(b, t) for b in betas]
    return ca.Function("platform_motion", [t], [theta, u, w, omega, v, ca.vertcat(*betas), ca.vertcat(*rates)],
                       ["t"], ["theta", "u", "w", "omega", "v", "beta", "beta_dot"])


def _three_input_preflight(controller, trajectory, arm, beta_max, raise_on_singular, gamma0):
    """The three-input branch of :func:`steerable_preflight`, after the arm's pre-flight ``arm``."""
    robot = controller.robot
    platform = robot.platform
    t = arm.t
    motion = _three_input_motion(trajectory, platform)
    theta, u, w, omega, v, beta, beta_dot = (np.asarray(a, float) for a in motion.map(t.size)(t[None, :]))
    theta, u, w, omega, v = (a.ravel() for a in (theta, u, w, omega, v))
    beta, beta_dot = beta.T, beta_dot.T  # (N, k)
    swivel = None
    if getattr(platform, "swivel_index", None) is not None:  # integrate the castor's swivel angle
        tau, gamma = trajectory.t, ca.SX.sym("gamma")
        _, _, _, om, vv, bb, _ = motion(tau)
        F = ca.integrator(f"{robot.name}_swivel", "cvodes",
                          {"t": tau, "x": gamma, "ode": platform.swivel_rate(gamma, vv, om, bb[0])},
                          0.0, t[1:], {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 100000})
        swivel = np.r_[float(as_vector("gamma0", [gamma0], 1)[0]), np.asarray(F(x0=gamma0)["xf"]).ravel()]
    ok = arm.reachable & np.all(np.isfinite(beta), axis=1)
    Q = np.zeros((ok.sum(), robot.nq))
    Q[:, platform.heading_index] = theta[ok]
    Q[:, list(platform.steering_indices)] = beta[ok]
    if swivel is not None:
        Q[:, platform.swivel_index] = swivel[ok]
    yaw = [omega[ok]] if len(platform.auxiliary_names) - len(platform.steering_indices) == 2 else []
    report = _margins_at_reference(controller, trajectory, arm, ok, Q, [v[ok], *yaw, *beta_dot[ok].T])
    largest = np.argmax(np.abs(np.nan_to_num(beta)), axis=1)
    pick = lambda a: a[np.arange(t.size), largest]  # noqa: E731
    report = SteerablePreflightReport(t=t, theta=theta, theta_rate=np.full(t.size, np.nan), v=v, beta=pick(beta),
                                      beta_dot=pick(beta_dot), margins=report, beta_max=beta_max,
                                      x_p_crossing=None, model=robot.name, steering=beta, swivel=swivel)
    if raise_on_singular:
        report.raise_if_singular()
    return report
