"""Integral action for the static law: ``ζ = ÿ_d − K_d ė − K_p e − K_i ∫e``, third-order error dynamics.

The command is the static law's (14)+(18)+(19) with ``ÿ_d − K_i ξ`` in place of ``ÿ_d``,
``ξ = ∫e`` the law's state, so the torque limits (``"qp"``, ``"saturate"``) and the regularity
checks are the static law's. With an exact model every output error obeys
``e⃛ + K_d ë + K_p ė + K_i e = 0`` while it integrates: Hurwitz iff ``K_d K_p > K_i`` (strict;
equality is marginally stable, refused). A model error that the PD law leaves as a steady offset
(a constant ``d`` in ``ë + K_d ė + K_p e = d``, e.g. ``(1 − f) g`` for inertias off by ``f``:
2 cm in ``z_p`` for ``f = 0.8``) is removed.

Choices:

- **Initial value** ``ξ(0) = 0``: the integrator holds nothing before it has seen an error
  (a start at the PD law's ``ë(0)``). With an exact model ``ξ`` returns to 0, so ``∫e`` over the
  run is 0 and an error that starts non-zero changes sign (the third-order overshoot the
  pre-flight warns about). Other values through ``state0``.
- **Error band** (``band``, per output, optional): conditional integration, ``ξ̇_i = e_i`` only
  while ``|e_i| < band_i``; outside it the law is the PD law, closed form (19). With
  ``K_p = K_d = 100`` the slow poles of ``s³ + 100 s² + 100 s + K_i`` sit near ``−0.5`` for any
  ``K_i ≪ 10⁴``, so a large start error integrated from the start lingers; the band keeps it out.
- **Anti-windup**: ``ξ̇ = 0`` while a torque limit is active (any ``|u_i|`` at its limit, with the
  policy's ``"qp"`` or ``"saturate"``).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..error_dynamics import OvershootWarning, hurwitz_gains, polynomial_poles, third_order_error
from ..margins import RegularityPolicy
from ..outputs import OutputMap
from ..registry import LAWS
from ..validation import as_gains, as_vector
from .base import OUTPUT_TERMS, ControlLaw, TrajectoryTerm
from .static import DecouplingController

__all__ = ["IntegralController", "integral_error"]


def integral_error(e0, e_dot0, xi0, Kp, Kd, Ki, t) -> np.ndarray:
    """Closed-form error of the integral law with an exact model, from ``e(0)``, ``ė(0)``, ``ξ(0)``.

    ``e⃛ + K_d ë + K_p ė + K_i e = 0`` with ``ë(0) = −K_d ė(0) − K_p e(0) − K_i ξ(0)``; shape (N, ny).
    """
    e0, e_dot0, xi0, Kp, Kd, Ki = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(x, float)) for x in (e0, e_dot0, xi0, Kp, Kd, Ki)))
    e_ddot0 = -Kd * e_dot0 - Kp * e0 - Ki * xi0
    return third_order_error(e0, e_dot0, e_ddot0, Ki, Kp, Kd, t)


@LAWS.register("integral")
@dataclass(frozen=True, eq=False)
class IntegralController(ControlLaw):
    """The static decoupling law with integral action on every output error.

    Parameters
    ----------
    robot, outputs, Kp, Kd, policy
        As :class:`DecouplingController` (whose law this one calls: :attr:`static`).
    Ki : float or array_like
        Integral gains [1/s³], ``0 < K_i < K_d K_p`` per output (300 for the paper's robot at
        ``K_p = K_d = 100``: the 20 % mass-mismatch offset of ``z_p`` below 1 mm by 5 s).
    band : float or array_like, optional
        Integrate output ``i`` only while ``|e_i| < band_i`` (its unit); ``None``: always.

    Raises
    ------
    ValueError
        Gains not Hurwitz (``K_d K_p ≤ K_i``, the output named) or not positive; a bad band.

    Attributes
    ----------
    static : DecouplingController
    symbolic_law : casadi.Function
        ``(q, z, xi, yd, yd_dot, yd_ddot, Kp, Kd, Ki) -> (u, xi_dot, margins)``.
    law : casadi.Function
        ``(q, z, xi, yd, yd_dot, yd_ddot) -> (u, xi_dot)`` with the gains fixed.
    """

    robot: object
    outputs: OutputMap
    Kp: np.ndarray
    Kd: np.ndarray
    Ki: np.ndarray
    policy: RegularityPolicy = field(default_factory=RegularityPolicy)
    band: object = None
    static: DecouplingController = field(init=False, repr=False)
    thresholds: np.ndarray = field(init=False, repr=False)
    symbolic_law: ca.Function = field(init=False, repr=False)
    law: ca.Function = field(init=False, repr=False)

    parameter_names = ("Kp", "Kd", "Ki")
    error_order = 3
    scenario_options = (("integral_band", "band"),)  # (scenario key, keyword)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        if getattr(self.outputs, "references", ()):
            raise ValueError(f"outputs {self.outputs.name!r}: an orientation error (ToolOrientation with "
                             "representation='error') is tracked by the static DecouplingController only")
        static = DecouplingController(self.robot, self.outputs, self.Kp, self.Kd, self.policy)
        if static.final_stage is not None:
            raise ValueError("qp_solve='lexicographic' is a solver stage after the static law: integral "
                             "action takes the weighted QP (qp_solve='weighted') only")
        ny = self.outputs.ny
        Ki, _, _ = hurwitz_gains(self.Ki, static.Kp, static.Kd, ny)  # K0 = Ki, K1 = Kp, K2 = Kd
        Ki.flags.writeable = False
        for key, value in (("static", static), ("Kp", static.Kp), ("Kd", static.Kd), ("Ki", Ki),
                           ("thresholds", static.thresholds)):
            set_(key, value)
        band = None if self.band is None else as_gains("band", self.band, ny)
        if band is not None:
            band.flags.writeable = False
        set_("band", band)
        robot, out = self.robot, self.outputs
        q, z, xi = robot.q, robot.z, ca.SX.sym("xi", ny)
        yd, yd_dot, yd_ddot = (ca.SX.sym(n, ny) for n in OUTPUT_TERMS[:3])
        Kp, Kd, Ki_s = (ca.SX.sym(n, ny) for n in self.parameter_names)
        u, margins = static.law_with_gains(q, z, yd, yd_dot, yd_ddot - Ki_s * xi, Kp, Kd)
        e = out.y - yd
        integrate = ca.SX.ones(ny) if band is None else ca.fabs(e) < ca.DM(band)
        limits = self.policy.limits(robot.nz)
        if limits is not None and self.policy.on_torque_limit != "refuse":  # anti-windup
            integrate = integrate * (ca.mmax(ca.fabs(u) - ca.DM(limits)) < 0)
        names = ["q", "z", "xi", *OUTPUT_TERMS[:3]]
        set_("symbolic_law", ca.Function(f"{robot.name}_integral_law", [q, z, xi, yd, yd_dot, yd_ddot, Kp, Kd, Ki_s],
                                         [u, integrate * e, margins], names + list(self.parameter_names),
                                         ["u", "xi_dot", "margins"], {"cse": True}))
        fixed = self.symbolic_law(q, z, xi, yd, yd_dot, yd_ddot, *self.parameter_values())[:2]
        set_("law", ca.Function(f"{robot.name}_integral_law", [q, z, xi, yd, yd_dot, yd_ddot], fixed, names,
                                ["u", "xi_dot"], {"cse": True}))

    @property
    def state_names(self) -> tuple:
        return tuple(f"int_e_{label}" for label in self.outputs.labels)

    @property
    def n_state(self) -> int:
        return self.outputs.ny

    @property
    def trajectory_terms(self) -> tuple:
        """``y_d``, ``ẏ_d``, ``ÿ_d``: the errors are third order, the law needs no ``y⃛_d``."""
        return tuple(TrajectoryTerm(n, self.outputs.ny) for n in OUTPUT_TERMS[:3])

    def poles(self) -> np.ndarray:
        """Roots of ``s³ + K_d s² + K_p s + K_i`` per output, (ny, 3) complex [1/s]."""
        return polynomial_poles(self.Ki, self.Kp, self.Kd)

    def closed_form(self, result, trajectory=None) -> np.ndarray:
        """The errors an exact model gives from ``result``'s first sample while integrating
        throughout (no band left, no limit active): :func:`integral_error`."""
        return integral_error(result.e[0], result.e_dot[0], result.controller_state[0], self.Kp, self.Kd,
                              self.Ki, result.t - result.t[0])

    def torque(self, q, z, xi, yd, yd_dot, yd_ddot):
        """``(u, ξ̇)`` for one state, checked as :meth:`DecouplingController.torque` checks."""
        xi = as_vector("xi", xi, self.outputs.ny)
        u = self.static.torque(q, z, yd, yd_dot, np.asarray(yd_ddot, float) - self.Ki * xi)
        xi_dot = self.law(q, z, xi, yd, yd_dot, yd_ddot)[1]
        return u, np.asarray(xi_dot, float).ravel()

    def preflight(self, trajectory, t_final: float, q0, z0=None, method: str = "cvodes", dt: float = 1e-3) -> None:
        """:class:`OvershootWarning` when ``s³ + K_d s² + K_p s + K_i`` has complex roots, then
        :meth:`ControlLaw.preflight` (the gains' RK4 step, the task from the arm joints of ``q0``)."""
        poles = self.poles()
        oscillating = np.flatnonzero(np.any(np.abs(poles.imag) > 0, axis=1))
        if oscillating.size:
            labels = ", ".join(self.outputs.labels[i] for i in oscillating)
            pair = poles[oscillating[0]][np.argmax(np.abs(poles[oscillating[0]].imag))]
            warnings.warn(f"{self.robot.name}: s³ + K_d s² + K_p s + K_i has complex roots for {labels} "
                          f"({pair.real:.3g} ± {abs(pair.imag):.3g}i): the errors overshoot", OvershootWarning,
                          stacklevel=5)
        super().preflight(trajectory, t_final, q0, z0, method, dt)
