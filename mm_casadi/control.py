"""The decoupling controller: inner loop (14), outer loop (18), tracking law (19), error dynamics."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .errors import NonFiniteResultError, SingularConfigurationError
from .outputs import OutputMap
from .validation import as_gains, as_positive, as_vector

__all__ = ["DecouplingController", "closed_form_error", "DEFAULT_SINGULARITY_THRESHOLD"]

#: Default threshold on |det Φ_m| and |det Φ_r| below which the law is refused.
DEFAULT_SINGULARITY_THRESHOLD = 1e-3


@dataclass(frozen=True)
class DecouplingController:
    """Input-output decoupling controller ``u(q, z, y_d, ẏ_d, ÿ_d)`` of (14) + (18) + (19).

    Parameters
    ----------
    robot : MobileManipulator
        The controller's model (may differ from the simulated plant).
    outputs : OutputMap
        Output choice, built on ``robot``.
    Kp, Kd : float or array_like
        Positive gains of (19), scalar or one per output [1/s^2], [1/s].
    singularity_threshold : float
        :meth:`torque` refuses configurations with ``|det Φ_m|`` or ``|det Φ_r|`` below it.

    Attributes
    ----------
    law : casadi.Function
        ``(q, z, yd, yd_dot, yd_ddot) -> u`` with the gains fixed (fast inverse-dynamics form).
    law_with_gains : casadi.Function
        ``(q, z, yd, yd_dot, yd_ddot, Kp, Kd) -> (u, det_Phi_m, det_Phi_r)``: the form compiled
        to C. ``u = (B*)⁻¹ G_fᵀ τ(q, q̇, G_f v + Ġ_f z)`` with ``v`` from back-substitution
        through the block-triangular Φ; it never forms ``M``, ``Q*`` or ``C*``.
    law_matrix_form : casadi.Function
        The same law as printed, ``u = (B*)⁻¹[C* z + D* + Q* v]``, ``v = Φ⁻¹(−Φ̇ z + ζ)``, for
        analysis and as a cross-check of :attr:`law_with_gains`.
    """

    robot: object
    outputs: OutputMap
    Kp: np.ndarray
    Kd: np.ndarray
    singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD
    law: ca.Function = field(init=False, repr=False)
    law_with_gains: ca.Function = field(init=False, repr=False)
    law_matrix_form: ca.Function = field(init=False, repr=False)

    def __post_init__(self):
        if self.outputs.robot is not self.robot:
            raise ValueError("outputs must be built on the controller's robot")
        ny = self.outputs.ny
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        for gain in ("Kp", "Kd"):  # read-only: the compiled graphs hold these values
            value = as_gains(gain, getattr(self, gain), ny)
            value.flags.writeable = False
            set_(gain, value)
        set_("singularity_threshold", as_positive("singularity_threshold", self.singularity_threshold))
        robot, out = self.robot, self.outputs
        q, z = robot.q, robot.z
        yd, yd_dot, yd_ddot = (ca.SX.sym(n, ny) for n in ("yd", "yd_dot", "yd_ddot"))
        Kp, Kd = ca.SX.sym("Kp", ny), ca.SX.sym("Kd", ny)
        zeta = yd_ddot - Kd * (ca.mtimes(out.Phi, z) - yd_dot) - Kp * (out.y - yd)  # (19)
        w = zeta - out.Phi_dot_z
        v = out.solve_Phi(w)  # (18)
        u = robot.dynamics.inverse(q, z, v)  # (14), inverse-dynamics form
        ins, names = [q, z, yd, yd_dot, yd_ddot], ["q", "z", "yd", "yd_dot", "yd_ddot"]
        name = f"{robot.name}_law"
        set_("law_with_gains", ca.Function(
            name, ins + [Kp, Kd], [u, out.det_Phi_m, out.det_Phi_r], names + ["Kp", "Kd"],
            ["u", "det_Phi_m", "det_Phi_r"], {"cse": True}))
        u_fixed = self.law_with_gains(*ins, ca.DM(self.Kp), ca.DM(self.Kd))[0]
        set_("law", ca.Function(name, ins, [u_fixed], names, ["u"], {"cse": True}))
        d = robot.expr
        v_dense = ca.solve(out.Phi, w)
        u_matrix = ca.solve(d.B_star, ca.mtimes(d.C_star, z) + d.D_star + ca.mtimes(d.Q_star, v_dense))
        u_matrix = ca.substitute(u_matrix, ca.vertcat(Kp, Kd), ca.DM(np.r_[self.Kp, self.Kd]))
        set_("law_matrix_form", ca.Function(f"{name}_matrix_form", ins, [u_matrix], names, ["u"]))

    def check_regular(self, det_Phi_m: float, det_Phi_r: float, time=None) -> None:
        """Raise :class:`SingularConfigurationError` when a margin is below the threshold."""
        for condition, value in (("det_Phi_m", det_Phi_m), ("det_Phi_r", det_Phi_r)):
            if not abs(value) >= self.singularity_threshold:  # also catches NaN
                raise SingularConfigurationError(condition, float(value), self.singularity_threshold,
                                                 time, self.robot.name)

    def torque(self, q, z, yd, yd_dot, yd_ddot) -> np.ndarray:
        """Control input ``u`` [N m, N, N m] for one state and one desired output sample.

        Raises
        ------
        ValueError
            A wrong shape or a non-finite entry (the argument is named).
        NonFiniteResultError
            Finite inputs so large that the torque overflows.
        SingularConfigurationError
            ``|det Φ_m|`` or ``|det Φ_r|`` below :attr:`singularity_threshold`.
        """
        nq, nz, ny = self.robot.nq, self.robot.nz, self.outputs.ny
        args = [as_vector("q", q, nq), as_vector("z", z, nz), as_vector("yd", yd, ny),
                as_vector("yd_dot", yd_dot, ny), as_vector("yd_ddot", yd_ddot, ny)]
        u, det_m, det_r = self.law_with_gains(*args, self.Kp, self.Kd)
        self.check_regular(float(det_m), float(det_r))
        u = np.asarray(u, dtype=float).ravel()
        if not np.all(np.isfinite(u)):
            raise NonFiniteResultError(f"{self.robot.name}: the law gave a non-finite torque {u} "
                                       "from finite inputs (values too large?)")
        return u


def closed_form_error(e0, e_dot0, Kp, Kd, t) -> np.ndarray:
    """Solution of ``ë + K_d ė + K_p e = 0`` from ``e(0)``, ``ė(0)``, per output.

    Parameters
    ----------
    e0, e_dot0, Kp, Kd : array_like, shape (ny,)
        Initial errors, their rates and the gains (broadcast).
    t : array_like, shape (N,)
        Times since the start [s].

    Returns
    -------
    numpy.ndarray, shape (N, ny)
    """
    t = np.asarray(t, dtype=float)[:, None]
    e0, e_dot0, Kp, Kd = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, float)) for x in (e0, e_dot0, Kp, Kd)))
    alpha = -Kd / 2  # roots alpha ± beta
    disc = Kd**2 / 4 - Kp
    out = np.empty((t.shape[0], e0.size))
    for i in range(e0.size):
        a, d = alpha[i], disc[i]
        if abs(d) <= 1e-12 * Kd[i] ** 2:  # repeated root
            out[:, i] = (e0[i] + (e_dot0[i] - a * e0[i]) * t[:, 0]) * np.exp(a * t[:, 0])
        elif d > 0:
            s1, s2 = a + np.sqrt(d), a - np.sqrt(d)
            c1 = (e_dot0[i] - s2 * e0[i]) / (s1 - s2)
            out[:, i] = c1 * np.exp(s1 * t[:, 0]) + (e0[i] - c1) * np.exp(s2 * t[:, 0])
        else:
            w = np.sqrt(-d)
            out[:, i] = np.exp(a * t[:, 0]) * (e0[i] * np.cos(w * t[:, 0])
                                               + (e_dot0[i] - a * e0[i]) / w * np.sin(w * t[:, 0]))
    return out
