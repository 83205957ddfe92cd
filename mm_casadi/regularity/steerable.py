"""Pre-flight of a steerable platform's task: speed, steering angle and extended margins along the reference."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SingularConfigurationError, SteeringLimitError
from ..validation import as_positive
from .preflight import PreflightReport, Violation, preflight
from .sweeps import _sample_times
from .zero_dynamics import zero_dynamics

__all__ = ["SteerablePreflightReport", "steerable_preflight", "DEFAULT_V_MIN"]

#: Default smallest admissible platform speed |v| [m/s] along a reference.
DEFAULT_V_MIN = 0.05


def _first_crossing(t, values, level):
    """Earliest time where ``|values|`` falls below (``level > 0``) or the sign changes
    (interpolated), with the value there; ``None`` if neither happens."""
    found = []
    low = np.flatnonzero(np.abs(values) < level)
    if low.size:
        found.append((float(t[low[0]]), float(values[low[0]])))
    flip = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    if flip.size:
        k = flip[0]
        found.append((float(t[k] + (t[k + 1] - t[k]) * values[k] / (values[k] - values[k + 1])), 0.0))
    return min(found) if found else None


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
        locally stable).
    v, beta, beta_dot : numpy.ndarray, shape (N,)
        Speed of the rear-axle midpoint [m/s], steering angle ``β = atan(L θ̇ / v)`` [rad] and
        its rate [rad/s] that the reference needs.
    margins : PreflightReport
        Reach and the extended law's margins along the reference: ``det_Phi_m`` holds
        ``det Φ_m,ext`` [m/s for the car], ``det_Phi_r`` the arm's.
    v_min, beta_max : float
        Smallest admissible |v| [m/s] and the steering stop [rad].
    x_p_crossing : float or None
        Time [s] at which the reference's x_p reaches the rear-axle line, if it does.
    model : str
    """

    t: np.ndarray
    theta: np.ndarray
    theta_rate: np.ndarray
    v: np.ndarray
    beta: np.ndarray
    beta_dot: np.ndarray
    margins: PreflightReport
    v_min: float
    beta_max: float
    x_p_crossing: float | None
    model: str = ""

    @property
    def violation(self) -> Violation | None:
        """The earliest :class:`Violation`: ``"v"`` (|v| below ``v_min`` or v changes sign:
        the platform comes to rest), ``"beta_max"`` (|β| beyond the stop, time interpolated),
        ``"x_p"`` (the end-effector reference crosses the rear-axle line), or the reach and
        determinant conditions of :attr:`margins`; ``None`` when the reference is regular."""
        found = []
        if self.x_p_crossing is not None:
            found.append(Violation("x_p", self.x_p_crossing, 0.0))
        ok = np.isfinite(self.v)
        hit = _first_crossing(self.t[ok], self.v[ok], self.v_min)
        if hit:
            found.append(Violation("v", *hit))
        over = np.flatnonzero(np.abs(self.beta[ok]) > self.beta_max)
        if over.size:
            k, t, b = over[0], self.t[ok], np.abs(self.beta[ok])
            time = t[k] if k == 0 else t[k - 1] + (t[k] - t[k - 1]) * (self.beta_max - b[k - 1]) / (b[k] - b[k - 1])
            found.append(Violation("beta_max", float(time), float(self.beta[ok][k])))
        if self.margins.violation is not None:
            found.append(self.margins.violation)
        return min(found, key=lambda v: v.time) if found else None

    @property
    def regular(self) -> bool:
        return self.violation is None

    def raise_if_singular(self) -> None:
        """Raise on the earliest :attr:`violation`, if any.

        Raises
        ------
        SingularConfigurationError
            ``condition`` ``"v"`` (value: the speed, threshold ``v_min``), ``"x_p"``, or a
            determinant of the extended law.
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
        if v.condition in ("v", "x_p"):
            threshold = self.v_min if v.condition == "v" else self.margins.threshold
            raise SingularConfigurationError(v.condition, v.value, threshold, v.time, self.model)
        self.margins.raise_if_singular()


def _platform_motion(trajectory, L: float) -> ca.Function:
    """``(t, θ) -> (θ̇, v, β, β̇)`` under perfect tracking of ``y = (X, Y, x_p, y_p, z_p)``.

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
    return ca.Function("platform_motion", [t, theta], [theta_dot, v, beta, beta_dot],
                       ["t", "theta"], ["theta_dot", "v", "beta", "beta_dot"])


def steerable_preflight(controller, trajectory, t_final: float, theta0: float = 0.0,
                        dt: float = 1e-2, v_min: float = DEFAULT_V_MIN, beta_max: float | None = None,
                        branch: int = -1, raise_on_singular: bool = False) -> SteerablePreflightReport:
    """Check a reference for a steerable platform before simulating it.

    ``v`` and ``β`` are not outputs: along the reference they follow from the heading's zero
    dynamics (:func:`~mm_casadi.regularity.zero_dynamics`, with ``x_p`` measured from the rear
    axle) and ``β = atan(L θ̇ / v)``. This integrates them and checks ``|v| ≥ v_min`` (the
    extended law is singular at rest), ``|β| ≤ beta_max`` and, at the reference states, the
    reach and the extended law's margins (:attr:`ExtendedController.margins`, functions of
    ``(q, z)`` since ``det Φ_m,ext = v x_p / (L cos² β)`` depends on the speed).

    Parameters
    ----------
    controller : ExtendedController
        On a platform with wheelbase ``L`` and stop ``beta_max`` (:class:`CarLikePlatform`),
        outputs ``(X, Y, x_p, y_p, z_p)``.
    trajectory : DesiredTrajectory
    t_final : float
        Horizon [s].
    theta0 : float
        Heading at t = 0 [rad].
    dt : float
        Largest sample time [s].
    v_min : float
        Smallest admissible |v| [m/s].
    beta_max : float, optional
        Steering stop [rad]; default the platform's.
    branch : {-1, +1}
        Arm inverse-kinematics branch (as :func:`~mm_casadi.regularity.preflight`).
    raise_on_singular : bool
        Raise on the earliest violation (:meth:`SteerablePreflightReport.raise_if_singular`).

    Returns
    -------
    SteerablePreflightReport
    """
    outputs, robot = controller.outputs, controller.robot
    platform = robot.platform
    if outputs.labels != ("X", "Y", "x_p", "y_p", "z_p") or not hasattr(platform, "L"):
        raise ValueError(f"steerable_preflight needs a car-like platform and the outputs (X, Y, x_p, "
                         f"y_p, z_p), got {type(platform).__name__} and {outputs.labels}")
    t_final, dt, v_min = (as_positive(n, v) for n, v in (("t_final", t_final), ("dt", dt), ("v_min", v_min)))
    beta_max = as_positive("beta_max", platform.beta_max if beta_max is None else beta_max)
    arm = preflight(outputs, trajectory, t_final, dt, controller.singularity_threshold, branch)
    t = arm.t
    n, x_p = t.size, trajectory(t)[0][:, 2]
    crossing = _first_crossing(t, x_p, 1e-12)
    if crossing is not None:  # the heading is undefined on the rear-axle line: stop before it
        n = int(np.searchsorted(t, crossing[0], side="left"))
    theta = np.full(t.size, np.nan)
    theta_rate = np.full(t.size, np.nan)
    if n >= 2:
        heading = zero_dynamics(trajectory, t[n - 1], theta0, dt=t[1] - t[0])
        theta[:n], theta_rate[:n] = heading.theta, heading.dtheta_dot_dtheta
    elif n == 1:
        theta[0] = theta0
    motion = _platform_motion(trajectory, platform.L)
    _, v, beta, beta_dot = (np.asarray(a, dtype=float).ravel()
                            for a in motion.map(t.size)(t[None, :], np.nan_to_num(theta)[None, :]))
    v, beta, beta_dot = (np.where(np.isfinite(theta), a, np.nan) for a in (v, beta, beta_dot))
    # the reference state (pose x = y = 0: the margins do not depend on it), q̇_r = Φ_r⁻¹ ẏ2d
    k, m = outputs.n_platform_outputs, robot.nz - len(robot.arm.joint_names)
    ok = arm.reachable & np.isfinite(theta)
    Q = np.zeros((ok.sum(), robot.nq))
    Q[:, 2], Q[:, 3], Q[:, robot.n_platform:] = theta[ok], beta[ok], arm.joints[ok]
    Phi = np.asarray(outputs.functions["Phi"].map(Q.shape[0])(Q.T)).reshape(outputs.ny, -1, robot.nz)
    y2_dot = trajectory(t)[1][ok, k:]
    q_r_dot = np.array([np.linalg.lstsq(Phi[k:, i, m:], y2_dot[i], rcond=None)[0] for i in range(Q.shape[0])])
    Z = np.column_stack([v[ok], beta_dot[ok], q_r_dot.reshape(Q.shape[0], -1)])
    det_m, det_r, Phi_ext = (np.asarray(a) for a in controller.margins.map(Q.shape[0])(Q.T, Z.T))
    Phis = Phi_ext.reshape(outputs.ny, -1, robot.nz).transpose(1, 0, 2)
    finite = np.all(np.isfinite(Phis), axis=(1, 2))  # NaN where v = 0 exactly (β = atan(0/0))
    sigma = np.full((Phis.shape[0], min(Phis.shape[1:])), np.nan)
    sigma[finite] = np.linalg.svd(Phis[finite], compute_uv=False)
    grids = {}
    for name, values in (("det_Phi_m", det_m.ravel()), ("det_Phi_r", det_r.ravel()),
                         ("sigma_min", sigma[:, -1] if sigma.size else np.empty(0))):
        grids[name] = np.full(t.size, np.nan)
        grids[name][ok] = values
    margins = PreflightReport(t=t, targets=arm.targets, joints=arm.joints, reachable=arm.reachable,
                              threshold=arm.threshold, branch=branch, model=robot.name, **grids)
    report = SteerablePreflightReport(t=t, theta=theta, theta_rate=theta_rate, v=v, beta=beta,
                                      beta_dot=beta_dot, margins=margins, v_min=v_min, beta_max=beta_max,
                                      x_p_crossing=None if crossing is None else crossing[0],
                                      model=robot.name)
    if raise_on_singular:
        report.raise_if_singular()
    return report
