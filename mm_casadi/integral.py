"""Integral action for the static law: ``ζ = ÿ_d − K_d ė − K_p e − K_i ∫e``, third-order error dynamics.

The command is the static law's (14)+(18)+(19) with ``ÿ_d − K_i ξ`` in place of ``ÿ_d``,
``ξ = ∫e`` the controller's state, so the torque limits (``"qp"``, ``"saturate"``) and the
regularity checks are the static law's. With an exact model every output error obeys
``e⃛ + K_d ë + K_p ė + K_i e = 0`` while it integrates: Hurwitz iff ``K_d K_p > K_i`` (strict; equality
is marginally stable). A model error that the PD law leaves as a steady offset (a constant
``d`` in ``ë + K_d ė + K_p e = d``, e.g. ``(1 − f) g`` for inertias off by ``f``) is removed.

Two choices, both conditional integration:

- **Error band** (``band``, per output, [m] or [rad]): ``ξ̇_i = e_i`` only while ``|e_i| < band_i``.
  The start's transient (the paper's ``z_p`` starts 0.5 m off) then runs as the PD law's, closed
  form (19), without winding ``ξ`` up: with ``K_p = K_d = 100`` the slow poles of
  ``s³ + 100 s² + 100 s + K_i`` sit near ``−0.5`` for any ``K_i ≪ 10⁴``, so a large initial error
  integrated from the start would linger for ~10 s. Inside the band the response is third order
  from the state at entry. ``band=None`` integrates always.
- **Initial value** ``ξ(0) = 0``: the integrator holds nothing before it has seen an error; with an
  exact model ``ξ`` returns to 0, so ``∫e`` over the run is 0 and an error that starts non-zero
  changes sign once (the third-order overshoot, warned about).

**Anti-windup**: ``ξ̇ = 0`` while a torque limit is active (any ``|u_i|`` at its limit, with the
policy's ``"qp"`` or ``"saturate"``).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .control import DecouplingController, OvershootWarning
from .extension import hurwitz_gains, third_order_error
from .margins import RegularityPolicy
from .validation import as_gains, as_vector

__all__ = ["IntegralController", "integral_poles", "integral_error"]


def integral_poles(Kp, Kd, Ki) -> np.ndarray:
    """Roots of ``s³ + K_d s² + K_p s + K_i`` per output, shape (ny, 3) complex [1/s]."""
    Kp, Kd, Ki = np.broadcast_arrays(*(np.atleast_1d(np.asarray(k, float)) for k in (Kp, Kd, Ki)))
    return np.array([np.roots([1.0, d, p, i]) for p, d, i in zip(Kp, Kd, Ki)])


def integral_error(e0, e_dot0, xi0, Kp, Kd, Ki, t) -> np.ndarray:
    """Closed-form error of the integral law with an exact model, from ``e(0)``, ``ė(0)``, ``ξ(0)``.

    ``e⃛ + K_d ë + K_p ė + K_i e = 0`` with ``ë(0) = −K_d ė(0) − K_p e(0) − K_i ξ(0)``; shape (N, ny).
    """
    e0, e_dot0, xi0, Kp, Kd, Ki = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(x, float)) for x in (e0, e_dot0, xi0, Kp, Kd, Ki)))
    e_ddot0 = -Kd * e_dot0 - Kp * e0 - Ki * xi0
    return third_order_error(e0, e_dot0, e_ddot0, Ki, Kp, Kd, t)


@dataclass(frozen=True, eq=False)
class IntegralController:
    """The static decoupling law with integral action on every output error.

    Parameters
    ----------
    robot, outputs, Kp, Kd, policy
        As :class:`DecouplingController` (whose law this one calls, :attr:`static`).
    Ki : float or array_like
        Integral gains [1/s³], ``0 < K_i < K_d K_p`` per output.
    band : float or array_like, optional
        Integrate output ``i`` only while ``|e_i| < band_i`` (its unit); ``None`` always.

    Raises
    ------
    ValueError
        Gains not Hurwitz (``K_d K_p ≤ K_i``, the output named) or not positive; a bad band.

    Attributes
    ----------
    static : DecouplingController
    n_state : int
        ``ny``: the state is ``ξ = ∫e`` [m s or rad s].
    law : casadi.Function
        ``(q, z, xi, yd, yd_dot, yd_ddot) -> (u, xi_dot)``.
    """

    robot: object
    outputs: object
    Kp: np.ndarray
    Kd: np.ndarray
    Ki: np.ndarray
    policy: RegularityPolicy = field(default_factory=RegularityPolicy)
    band: object = None
    static: DecouplingController = field(init=False, repr=False)
    law: ca.Function = field(init=False, repr=False)
    dets: ca.Function = field(init=False, repr=False)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        static = DecouplingController(self.robot, self.outputs, self.Kp, self.Kd, self.policy)
        ny = self.outputs.ny
        Ki, Kp, Kd = hurwitz_gains(self.Ki, static.Kp, static.Kd, ny)  # K0 = Ki, K1 = Kp, K2 = Kd
        Ki.flags.writeable = False
        set_("static", static)
        set_("Kp", static.Kp)
        set_("Kd", static.Kd)
        set_("Ki", Ki)
        band = None if self.band is None else as_gains("band", self.band, ny)
        if band is not None:
            band.flags.writeable = False
        set_("band", band)
        robot, out = self.robot, self.outputs
        q, z, xi = robot.q, robot.z, ca.SX.sym("xi", ny)
        yd, yd_dot, yd_ddot = (ca.SX.sym(n, ny) for n in ("yd", "yd_dot", "yd_ddot"))
        u = static.law(q, z, yd, yd_dot, yd_ddot - ca.DM(Ki) * xi)
        e = out.y - yd
        integrate = ca.SX.ones(ny) if band is None else ca.fabs(e) < ca.DM(band)
        limits = self.policy.limits(robot.nz)
        if limits is not None and self.policy.on_torque_limit != "refuse":  # anti-windup
            at_limit = ca.mmax(ca.fabs(u) - ca.DM(limits)) >= 0
            integrate = integrate * (1 - at_limit)
        names = ["q", "z", "xi", "yd", "yd_dot", "yd_ddot"]
        set_("law", ca.Function(f"{robot.name}_integral_law", [q, z, xi, yd, yd_dot, yd_ddot],
                                [u, integrate * e], names, ["u", "xi_dot"], {"cse": True}))
        set_("dets", ca.Function(f"{robot.name}_integral_dets", [q, z], list(out.functions["dets"](q)),
                                 ["q", "z"], ["det_Phi_m", "det_Phi_r"]))

    # regularity decided by the static law
    @property
    def thresholds(self) -> np.ndarray:
        return self.static.thresholds

    def singular_error(self, index, value, time=None):
        return self.static.singular_error(index, value, time)

    def check_regular(self, margins, time=None) -> None:
        self.static.check_regular(margins, time)

    @property
    def n_state(self) -> int:
        return self.outputs.ny

    def poles(self) -> np.ndarray:
        """:func:`integral_poles` of the gains, (ny, 3)."""
        return integral_poles(self.Kp, self.Kd, self.Ki)

    def feedback(self, q, z, xi, t, trajectory):
        """``(u, ξ̇)`` at time ``t`` along ``trajectory`` (the closed loop of :func:`~mm_casadi.simulate`)."""
        return self.law(q, z, xi, *trajectory.function(t))

    def torque(self, q, z, xi, yd, yd_dot, yd_ddot):
        """``(u, ξ̇)`` for one state, checked as :meth:`DecouplingController.torque` checks."""
        ny = self.outputs.ny
        xi = as_vector("xi", xi, ny)
        u = self.static.torque(q, z, yd, yd_dot, np.asarray(yd_ddot, float) - self.Ki * xi)
        _, xi_dot = self.law(q, z, xi, yd, yd_dot, yd_ddot)
        return u, np.asarray(xi_dot, float).ravel()

    def preflight(self, trajectory, t_final: float, q0):
        """The static law's task check from the start's arm joints, and the gains: an
        :class:`OvershootWarning` when ``s³ + K_d s² + K_p s + K_i`` has complex roots."""
        from .regularity.preflight import preflight

        poles = self.poles()
        complex_ = np.flatnonzero(np.any(np.abs(poles.imag) > 0, axis=1))
        if complex_.size:
            labels = ", ".join(self.outputs.labels[i] for i in complex_)
            slow = poles[complex_[0]][np.argmax(np.abs(poles[complex_[0]].imag))]
            warnings.warn(f"{self.robot.name}: s³ + K_d s² + K_p s + K_i has complex roots for {labels} "
                          f"(e.g. {slow.real:.3g} ± {abs(slow.imag):.3g}i): the errors overshoot", OvershootWarning,
                          stacklevel=4)
        q0 = as_vector("q0", q0, self.robot.nq)
        preflight(self.outputs, trajectory, t_final, q_r0=q0[self.robot.n_platform:], policy=self.policy,
                  raise_on_singular=True)

    def closed_form(self, result, trajectory=None) -> np.ndarray:
        """The errors an exact model gives from ``result``'s first sample, integrating throughout
        (``band`` never left, no limit active): :func:`integral_error`."""
        return integral_error(result.e[0], result.e_dot[0], result.controller_state[0], self.Kp, self.Kd,
                              self.Ki, result.t - result.t[0])
