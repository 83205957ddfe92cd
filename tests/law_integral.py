"""A control law written in the tests, as one file: the static decoupling law with integral action.

``ζ = ÿ_d − K_d ė − K_p e − K_i ξ`` with ``ξ̇ = e`` (the integrated output error, the law's own
state). With an exact model ``ë = ζ − ÿ_d``, so every output obeys
``e⃛ + K_d ë + K_p ė + K_i e = 0`` (Hurwitz for ``K_d K_p > K_i``), from
``ë(0) = −K_d ė(0) − K_p e(0) − K_i ξ(0)``. Nothing outside this file knows the law: simulation,
the sampled loop, the stop rules and the results reach it through :class:`mm_casadi.laws.ControlLaw`.
"""
import casadi as ca

import mm_casadi as mm
from mm_casadi.error_dynamics import hurwitz_gains, polynomial_poles, third_order_error


class IntegralLaw(mm.ControlLaw):
    """Static decoupling plus integral action on the output errors (gains Ki [1/s³], Kp [1/s²], Kd [1/s])."""

    parameter_names = ("Ki", "Kp", "Kd")
    error_order = 3

    def __init__(self, robot, outputs, Ki, Kp, Kd, policy=None):
        self.robot, self.outputs = robot, outputs
        self.policy = policy or mm.RegularityPolicy()
        self.Ki, self.Kp, self.Kd = hurwitz_gains(Ki, Kp, Kd, outputs.ny)
        self.thresholds = self.policy.thresholds(outputs.conditions)
        ny = outputs.ny
        self.state_names = tuple(f"int_e_{label}" for label in outputs.labels)
        q, z, xi = robot.q, robot.z, ca.SX.sym("xi", ny)
        yd, yd_dot, yd_ddot = (ca.SX.sym(n, ny) for n in ("yd", "yd_dot", "yd_ddot"))
        Ki, Kp, Kd = (ca.SX.sym(n, ny) for n in self.parameter_names)
        e, e_dot = outputs.y - yd, ca.mtimes(outputs.Phi, z) - yd_dot
        zeta = yd_ddot - Kd * e_dot - Kp * e - Ki * xi
        u = robot.dynamics.inverse(q, z, outputs.solve_Phi(zeta - outputs.Phi_dot_z))
        self.symbolic_law = ca.Function(
            f"{robot.name}_integral_law", [q, z, xi, yd, yd_dot, yd_ddot, Ki, Kp, Kd],
            [u, e, ca.densify(outputs.condition_margins)],
            ["q", "z", "xi", "yd", "yd_dot", "yd_ddot", "Ki", "Kp", "Kd"], ["u", "xi_dot", "margins"], {"cse": True})

    # the desired outputs up to ÿ_d are all it takes, though the errors are third order
    @property
    def trajectory_terms(self):
        return tuple(mm.TrajectoryTerm(n, self.outputs.ny) for n in mm.OUTPUT_TERMS[:3])

    @property
    def n_state(self):
        return self.outputs.ny

    def poles(self):
        return polynomial_poles(self.Ki, self.Kp, self.Kd)

    def closed_form(self, result, trajectory):
        e0, e_dot0 = result.e[0], result.e_dot[0]
        e_ddot0 = -self.Kd * e_dot0 - self.Kp * e0 - self.Ki * result.controller_state[0]
        return third_order_error(e0, e_dot0, e_ddot0, self.Ki, self.Kp, self.Kd, result.t - result.t[0])
