"""The decoupling controller: inner loop (14), outer loop (18), tracking law (19), error dynamics."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .errors import (NonFiniteResultError, SingularConfigurationError, StructurallySingularError,
                     TorqueLimitError)
from .margins import RegularityPolicy, first_singular
from .outputs import OutputMap
from .validation import as_gains, as_vector

__all__ = ["DecouplingController", "closed_form_error", "error_poles", "OvershootWarning"]


class OvershootWarning(UserWarning):
    """Gains whose error dynamics have complex poles (``K_d² < 4 K_p``): the errors overshoot."""


def error_poles(Kp, Kd) -> np.ndarray:
    """Poles of ``ë + K_d ė + K_p e = 0`` per output, shape (ny, 2) complex [1/s]."""
    Kp, Kd = np.broadcast_arrays(np.atleast_1d(np.asarray(Kp, float)), np.atleast_1d(np.asarray(Kd, float)))
    with np.errstate(over="ignore", invalid="ignore"):
        root = np.sqrt((Kd**2 / 4 - Kp).astype(complex))
    return np.stack([-Kd / 2 + root, -Kd / 2 - root], axis=1)


@dataclass(frozen=True, eq=False)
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
    policy : RegularityPolicy, optional
        Thresholds of the regularity margins and the actuator limits (:mod:`mm_casadi.margins`);
        by default :meth:`RegularityPolicy.for_robot`: the robot's own actuator limits (a URDF's
        ``effort``), refused, and the conditions' default thresholds.

    Raises
    ------
    StructurallySingularError
        Φ is singular at every state (e.g. a steering rate that no output sees at first order):
        no static decoupling law exists for these outputs.

    Attributes
    ----------
    thresholds : numpy.ndarray
        The policy's thresholds, one per condition of ``outputs.conditions``.
    law : casadi.Function
        ``(q, z, yd, yd_dot, yd_ddot) -> u`` with the gains fixed (fast inverse-dynamics form).
    law_with_gains : casadi.Function
        ``(q, z, yd, yd_dot, yd_ddot, Kp, Kd) -> (u, margins)``, margins as
        ``outputs.conditions``: the form compiled to C. ``u = (B*)⁻¹ G_fᵀ τ(q, q̇, G_f v + Ġ_f z)`` with ``v`` from back-substitution
        through the block-triangular Φ; it never forms ``M``, ``Q*`` or ``C*``.
    law_matrix_form : casadi.Function
        The same law as printed, ``u = (B*)⁻¹[C* z + D* + Q* v]``, ``v = Φ⁻¹(−Φ̇ z + ζ)``, for
        analysis and as a cross-check of :attr:`law_with_gains`.
    """

    robot: object
    outputs: OutputMap
    Kp: np.ndarray
    Kd: np.ndarray
    policy: RegularityPolicy | None = None
    thresholds: np.ndarray = field(init=False, repr=False)
    law: ca.Function = field(init=False, repr=False)
    law_with_gains: ca.Function = field(init=False, repr=False)
    law_matrix_form: ca.Function = field(init=False, repr=False)

    def __post_init__(self):
        if self.outputs.robot is not self.robot:
            raise ValueError("outputs must be built on the controller's robot")
        structure, out = self.outputs.structure, self.outputs
        if structure.singular:
            unseen = (f"; no output sees {', '.join(structure.unseen_inputs)} at first order (its "
                      "derivative enters the outputs only at a higher order)") if structure.unseen_inputs else ""
            raise StructurallySingularError(
                f"{self.robot.name}: outputs {out.name!r} {out.labels} give a Φ of generic rank "
                f"{structure.rank} < {structure.size} at every state{unseen}: no static decoupling "
                "law exists; choose other outputs or extend the dynamics", structure.rank,
                structure.size, structure.unseen_inputs)
        ny = self.outputs.ny
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        for gain in ("Kp", "Kd"):  # read-only: the compiled graphs hold these values
            value = as_gains(gain, getattr(self, gain), ny)
            value.flags.writeable = False
            set_(gain, value)
        if self.policy is None:  # the robot's own actuator limits (a URDF's effort), refused
            object.__setattr__(self, "policy", RegularityPolicy.for_robot(self.robot))
        if not isinstance(self.policy, RegularityPolicy):
            raise ValueError(f"policy must be a RegularityPolicy, got {self.policy!r}")
        self.policy.limits(self.robot.nz)  # checks the count
        thresholds = self.policy.thresholds(out.conditions)
        thresholds.flags.writeable = False
        set_("thresholds", thresholds)
        robot = self.robot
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
            name, ins + [Kp, Kd], [u, ca.densify(out.condition_margins)], names + ["Kp", "Kd"],
            ["u", "margins"], {"cse": True}))
        u_fixed = self.law_with_gains(*ins, ca.DM(self.Kp), ca.DM(self.Kd))[0]
        set_("law", ca.Function(name, ins, [u_fixed], names, ["u"], {"cse": True}))
        d = robot.expr
        v_dense = ca.solve(out.Phi, w)
        u_matrix = ca.solve(d.B_star, ca.mtimes(d.C_star, z) + d.D_star + ca.mtimes(d.Q_star, v_dense))
        u_matrix = ca.substitute(u_matrix, ca.vertcat(Kp, Kd), ca.DM(np.r_[self.Kp, self.Kd]))
        set_("law_matrix_form", ca.Function(f"{name}_matrix_form", ins, [u_matrix], names, ["u"]))

    def singular_error(self, index: int, value: float, time=None) -> SingularConfigurationError:
        """The error for condition ``index`` of :attr:`outputs` at margin ``value``."""
        c = self.outputs.conditions[index]
        meaning = c.meaning
        if c.name == "arm":
            meaning += f"; {self.robot.arm.describe_singularity()}"
        return SingularConfigurationError(c.name, float(value), float(self.thresholds[index]), time,
                                          self.robot.name, meaning, c.unit)

    def check_regular(self, margins, time=None) -> None:
        """Raise :class:`SingularConfigurationError` when a margin is below its threshold (or NaN)."""
        margins = np.asarray(margins, dtype=float).ravel()
        hit = first_singular(margins, self.thresholds)
        if hit is not None:
            raise self.singular_error(hit[1], margins[hit[1]], time)

    def apply_limits(self, u: np.ndarray, time=None) -> np.ndarray:
        """``u`` within the policy's torque limits: clipped, or :class:`TorqueLimitError`."""
        limits = self.policy.limits(self.robot.nz)
        if limits is None:
            return u
        over = np.abs(u) > limits
        if over.any() and self.policy.on_torque_limit == "refuse":
            i = int(np.argmax(over))
            raise TorqueLimitError(self.robot.u_names[i], float(u[i]), float(limits[i]), time, self.robot.name)
        return np.clip(u, -limits, limits)

    def torque(self, q, z, yd, yd_dot, yd_ddot) -> np.ndarray:
        """Control input ``u`` [N m, N, N m] for one state and one desired output sample.

        Raises
        ------
        ValueError
            A wrong shape or a non-finite entry (the argument is named).
        NonFiniteResultError
            Finite inputs so large that the torque overflows.
        SingularConfigurationError
            A regularity margin below its threshold (the condition is named).
        TorqueLimitError
            An actuator beyond its limit, with ``policy.on_torque_limit == "refuse"``.
        """
        nq, nz, ny = self.robot.nq, self.robot.nz, self.outputs.ny
        args = [as_vector("q", q, nq), as_vector("z", z, nz), as_vector("yd", yd, ny),
                as_vector("yd_dot", yd_dot, ny), as_vector("yd_ddot", yd_ddot, ny)]
        u, margins = self.law_with_gains(*args, self.Kp, self.Kd)
        self.check_regular(margins)
        u = np.asarray(u, dtype=float).ravel()
        if not np.all(np.isfinite(u)):
            raise NonFiniteResultError(f"{self.robot.name}: the law gave a non-finite torque {u} "
                                       "from finite inputs (values too large?)")
        return self.apply_limits(u)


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
