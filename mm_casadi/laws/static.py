"""The static decoupling law: inner loop (14), outer loop (18), tracking law (19), error dynamics ë + K_d ė + K_p e = 0."""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..error_dynamics import OvershootWarning, closed_form_error, error_poles
from ..errors import NonFiniteResultError, StructurallySingularError
from ..limited import lexicographic_qp, limit_torque
from ..margins import RegularityPolicy
from ..outputs import OutputMap
from ..regularity.preflight import preflight_transient
from ..validation import as_gains, as_vector
from ..registry import LAWS
from .base import ControlLaw

__all__ = ["DecouplingController"]


@LAWS.register("static")
@dataclass(frozen=True, eq=False)
class DecouplingController(ControlLaw):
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
    symbolic_law : casadi.Function
        ``(q, z, xi, yd, yd_dot, yd_ddot, Kp, Kd) -> (u, xi_dot, margins)`` (the
        :class:`~mm_casadi.laws.ControlLaw` form; ``xi`` and ``xi_dot`` are empty).
    law_matrix_form : casadi.Function
        The same law as printed, ``u = (B*)⁻¹[C* z + D* + Q* v]``, ``v = Φ⁻¹(−Φ̇ z + ζ)``, for
        analysis and as a cross-check of :attr:`law_with_gains` (without torque limits).
    torque_qp : casadi.Function or None
        With ``policy.on_torque_limit == "qp"``: ``(q, u_des) -> (u, n_active, converged, M)``,
        the box QP of :mod:`mm_casadi.limited` that :attr:`law_with_gains`, :attr:`law` and
        :attr:`symbolic_law` apply to the decoupled torque ``u_des`` (one SX graph);
        ``n_active`` limits active at ``u`` (0: the law is (14)+(18)+(19) exactly),
        ``converged`` 0 at the iteration cap (``u`` still within the limits), ``M = W K`` the
        QP's matrix (Hessian ``MᵀM``). With ``policy.qp_solve == "lexicographic"``:
        ``(q, u_des) -> u``, the two-stage strict priority
        (:func:`~mm_casadi.limited.lexicographic_qp`, two qpOASES calls); it is then the law's
        :attr:`final_stage` (:attr:`law_with_gains` and :attr:`symbolic_law` give the decoupled
        torque, :attr:`law` is an MX Function with the stage, and no C is generated).
    decoupled_law : casadi.Function or None
        With ``"qp"``: :attr:`symbolic_law` without the QP (the decoupled torque ``u_des``). The
        generated C evaluates it, and the QP (``mm_rt_box_qp`` on :attr:`torque_qp`'s ``M``) only
        where ``u_des`` is beyond a limit: a real branch.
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
    symbolic_law: ca.Function = field(init=False, repr=False)
    torque_qp: ca.Function | None = field(init=False, repr=False, default=None)
    decoupled_law: ca.Function | None = field(init=False, repr=False, default=None)

    parameter_names = ("Kp", "Kd")
    error_order = 2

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
        self.policy.check_names(out.conditions, f"{self.robot.name}'s static law")
        thresholds = self.policy.thresholds(out.conditions)
        thresholds.flags.writeable = False
        set_("thresholds", thresholds)
        robot = self.robot
        q, z = robot.q, robot.z
        yd, yd_dot, yd_ddot = (ca.SX.sym(n, ny) for n in ("yd", "yd_dot", "yd_ddot"))
        Kp, Kd = ca.SX.sym("Kp", ny), ca.SX.sym("Kd", ny)
        if out.references:  # orientation errors: ë = A v + b, and ζ acts on e, ė themselves
            e, e_dot, A, b, _ = out.error_terms(yd, yd_dot, yd_ddot)
            w = -Kd * e_dot - Kp * e - b
            v = out.solve_Phi(w, A)
        else:
            zeta = yd_ddot - Kd * (ca.mtimes(out.Phi, z) - yd_dot) - Kp * (out.y - yd)  # (19)
            w = zeta - out.Phi_dot_z
            v = out.solve_Phi(w)  # (18)
        u = robot.dynamics.inverse(q, z, v)  # (14), inverse-dynamics form
        ins, names = [q, z, yd, yd_dot, yd_ddot], ["q", "z", "yd", "yd_dot", "yd_ddot"]
        name = f"{robot.name}_law"
        xi = ca.SX.sym("xi", 0)
        lexicographic = self.policy.on_torque_limit == "qp" and self.policy.qp_solve == "lexicographic"
        if lexicographic:  # two conic QPs after the SX law: a solver stage (Python only)
            set_("torque_qp", lexicographic_qp(robot, out, self.policy))
            stage_names = ("u", "q", "z", "xi", "yd", "yd_dot", "yd_ddot", "Kp", "Kd")
            stage_in = [ca.MX.sym(n, *s.shape) for n, s in zip(stage_names, (u, q, z, ca.SX(0, 1), yd, yd, yd, Kp, Kd))]
            set_("final_stage", ca.Function(f"{name}_final_stage", stage_in, [self.torque_qp(stage_in[1], stage_in[0])],
                                            list(stage_names), ["u_limited"]))
        elif self.policy.on_torque_limit == "qp":  # the box QP nearest ζ_des, u_des itself where feasible
            set_("decoupled_law", ca.Function(
                f"{name}_decoupled", [q, z, xi, yd, yd_dot, yd_ddot, Kp, Kd],
                [u, ca.SX(0, 1), ca.densify(out.condition_margins)], ["q", "z", "xi"] + names[2:] + ["Kp", "Kd"],
                ["u", "xi_dot", "margins"], {"cse": True}))
            u_des = ca.SX.sym("u_des", robot.nz)
            u_qp, n_active, converged, M = limit_torque(robot, out, self.policy, u_des)
            set_("torque_qp", ca.Function(f"{robot.name}_torque_qp", [q, u_des], [u_qp, n_active, converged, M],
                                          ["q", "u_des"], ["u", "n_active", "converged", "M"], {"cse": True}))
            u = self.torque_qp(q, u)[0]
        set_("law_with_gains", ca.Function(
            name, ins + [Kp, Kd], [u, ca.densify(out.condition_margins)], names + ["Kp", "Kd"],
            ["u", "margins"], {"cse": True}))
        set_("symbolic_law", ca.Function(
            f"{name}_p", [q, z, xi, yd, yd_dot, yd_ddot, Kp, Kd], [u, ca.SX(0, 1), ca.densify(out.condition_margins)],
            ["q", "z", "xi"] + names[2:] + ["Kp", "Kd"], ["u", "xi_dot", "margins"], {"cse": True}))
        u_fixed = self.law_with_gains(*ins, ca.DM(self.Kp), ca.DM(self.Kd))[0]
        set_("law", ca.Function(name, ins, [u_fixed], names, ["u"], {"cse": True}))
        if lexicographic:  # the law with its solver stage, as an MX Function
            mx = [ca.MX.sym(n, *s.shape) for n, s in zip(names, ins)]
            decoupled = ca.Function(f"{name}_decoupled", ins, [u_fixed], names, ["u"], {"cse": True})
            set_("law", ca.Function(name, mx, [self.torque_qp(mx[0], decoupled(*mx))], names, ["u"]))
        d = robot.expr
        v_dense = ca.solve(A if out.references else out.Phi, w)
        u_matrix = ca.solve(d.B_star, ca.mtimes(d.C_star, z) + d.D_star + ca.mtimes(d.Q_star, v_dense))
        u_matrix = ca.substitute(u_matrix, ca.vertcat(Kp, Kd), ca.DM(np.r_[self.Kp, self.Kd]))
        set_("law_matrix_form", ca.Function(f"{name}_matrix_form", ins, [u_matrix], names, ["u"]))

    def poles(self) -> np.ndarray:
        """Poles of ``ë + K_d ė + K_p e = 0`` per output, (ny, 2) complex [1/s]."""
        return error_poles(self.Kp, self.Kd)

    def closed_form(self, result, trajectory=None) -> np.ndarray:
        """``ë + K_d ė + K_p e = 0`` from the simulated ``e(0)``, ``ė(0)`` on ``result.t``."""
        return closed_form_error(result.e[0], result.e_dot[0], self.Kp, self.Kd, result.t - result.t[0])

    def result_gains(self):
        return self.Kp, self.Kd

    def preflight(self, trajectory, t_final: float, q0, z0=None, method: str = "cvodes", dt: float = 1e-3) -> None:
        """Warn about overshooting gains (:class:`OvershootWarning`), then as
        :meth:`ControlLaw.preflight`, then :func:`~mm_casadi.regularity.preflight.preflight_transient`
        of the closed-form transient from ``(q0, z0)``.

        Raises
        ------
        ValueError, SingularConfigurationError, UnreachableTargetError
        """
        complex_ = np.flatnonzero(np.abs(self.poles()[:, 0].imag) > 0)
        if complex_.size:
            labels = ", ".join(self.outputs.labels[i] for i in complex_)
            warnings.warn(f"{self.robot.name}: K_d² < 4 K_p for {labels}: the error dynamics have complex "
                          "poles and overshoot (the paper asks for gains without overshoot)", OvershootWarning,
                          stacklevel=5)
        super().preflight(trajectory, t_final, q0, z0, method, dt)
        z0 = np.zeros(self.robot.nz) if z0 is None else z0
        preflight_transient(self, trajectory, t_final, q0, z0, raise_on_singular=True)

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
        if self.final_stage is not None:
            u = self.torque_qp(args[0], u)
        u = np.asarray(u, dtype=float).ravel()
        if not np.all(np.isfinite(u)):
            raise NonFiniteResultError(f"{self.robot.name}: the law gave a non-finite torque {u} "
                                       "from finite inputs (values too large?)")
        return self.apply_limits(u)
