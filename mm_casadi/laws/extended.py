"""The extended law: integrators on the inputs that reach the outputs too early, third-order tracking."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..bodies import rotation_matrix
from ..error_dynamics import hurwitz_gains, polynomial_poles, third_order_error
from ..errors import NonFiniteResultError, StructurallySingularError
from ..lie import AffineSystem, decouplability, generic_states, lie_derivative, relative_degrees
from ..margins import Condition, RegularityPolicy
from ..outputs import Heading, OutputMap, ToolAngle, WorldPoint, solve_block
from ..regularity.steerable import steerable_preflight
from ..validation import as_positive, as_vector
from ..registry import LAWS
from .base import ControlLaw

__all__ = ["ExtendedController", "extended_system", "desired_derivatives"]


def desired_derivatives(trajectory) -> ca.Function:
    """``t -> (yd, yd_dot, yd_ddot, yd_dddot)`` of a :class:`DesiredTrajectory` (the jerk by
    one more automatic derivative of its ``yd_ddot``)."""
    t = trajectory.t
    yd, yd_dot, yd_ddot = trajectory.function(t)
    return ca.Function(f"{trajectory.name}_derivatives", [t], [yd, yd_dot, yd_ddot, ca.densify(ca.jacobian(yd_ddot, t))],
                       ["t"], ["yd", "yd_dot", "yd_ddot", "yd_dddot"])


def extended_system(outputs: OutputMap, integrated) -> AffineSystem:
    """The system after the inner loop with one integrator on each input in ``integrated``.

    State ``x = (q, z, ξ)``: ``q̇ = G_f z``, ``ż = S_e ξ + S_l w_l``, ``ξ̇ = j``, where ``ξ``
    are the integrated accelerations (now states), ``j`` their rates (new inputs) and ``w_l``
    the accelerations left as inputs. The new input vector ``ν`` is ordered like ``z``: entry
    k is ``j`` if ``z_k`` is integrated, else ``w_k``.

    Parameters
    ----------
    outputs : OutputMap
    integrated : sequence of int
        Indices into ``z`` of the inputs that get an integrator.
    """
    robot = outputs.robot
    integrated = tuple(int(k) for k in integrated)
    xi = ca.SX.sym("xi", len(integrated))
    S = ca.SX.eye(robot.nz)
    S_e = S[:, list(integrated)] if integrated else ca.SX.zeros(robot.nz, 0)
    x = ca.vertcat(robot.q, robot.z, xi)
    f = ca.vertcat(ca.mtimes(robot.G_f, robot.z), ca.mtimes(S_e, xi), ca.SX.zeros(xi.numel()))
    g = ca.SX.zeros(x.numel(), robot.nz)
    for k in range(robot.nz):
        if k in integrated:
            g[robot.nq + robot.nz + integrated.index(k), k] = 1
        else:
            g[robot.nq + k, k] = 1
    return AffineSystem(x, f, g, outputs.y)


def _platform_conditions(outputs, det_ext):
    """The extended law's platform conditions ``[(Condition, margin SX)]``: from the platform's
    ``extended_regularity_margins(point, eta, q_m)`` when ``y1`` is a world point of the tool or
    platform (then with its platform-frame coordinates), optionally followed by the heading or a
    world yaw (three-input platforms), else ``det Φ_m,ext`` itself."""
    robot = outputs.robot
    hook = getattr(robot.platform, "extended_regularity_margins", None)
    y1 = outputs.spec.y1
    world_point = bool(y1) and isinstance(y1[0], WorldPoint) and y1[0].axes == "XY" and all(
        isinstance(x, Heading) or (isinstance(x, ToolAngle) and x.angle == "yaw" and x.relative_to == "world")
        for x in y1[1:])
    if hook is None or not world_point:
        return [(Condition("platform", "", "det Φ_m,ext (the platform block of the extended "
                           "decoupling matrix is singular)", 1e-3), det_ext)]
    origin, chain = robot.platform.frame(robot.q_m)
    point = ca.mtimes(rotation_matrix(chain).T, ca.vertcat(outputs.y[:2], 0) - origin)[:2]
    eta = robot.z[:robot.nz - len(robot.arm.joint_names)]
    return [(Condition(name, unit, meaning, threshold), margin)
            for name, margin, unit, meaning, threshold in hook(point, eta, q_m=robot.q_m)]


@LAWS.register("extended")
@dataclass(frozen=True, eq=False)
class ExtendedController(ControlLaw):
    """Input-output decoupling by dynamic extension, for outputs with no static law.

    From :func:`~mm_casadi.lie.decouplability` on ``q̇ = G_f z, ż = w``: the inputs that reach
    the outputs first (for a car-like platform with the paper's outputs: the drive and the arm
    accelerations, order 2) get one integrator each, so that the late one (the steering
    acceleration β̈, order 3) catches up and every output has relative degree 3. The
    extended decoupling matrix is block-triangular, ``Φ_ext = [[Φ_m,ext, *], [0, Φ_r]]``, and
    the law (13) on the extended system with
    ``ν = y⃛_d − K2 (ÿ − ÿ_d) − K1 (ẏ − ẏ_d) − K0 (y − y_d)`` gives ``y⃛ = ν``: every error obeys
    ``e⃛ + K2 ë + K1 ė + K0 e = 0``. The controller has a state, the integrated accelerations
    ``ξ``; the torque follows from the inverse dynamics at ``ż = S_e ξ + S_l w_l``.

    For the car-like platform (reference point the rear-axle midpoint, wheelbase ``L``)
    ``det Φ_m,ext = v · x_p / (L cos² β)``: the law is singular at rest (``v = 0``) and with
    the end-effector on the rear-axle line (``x_p = 0``), the analogue of the unicycle's
    ``x_p ≠ 0``; ``Φ_r`` is the arm's, as for the static law. The regularity conditions are
    then ``"speed"`` (margin ``v`` [m/s]), ``"platform"`` (``x_p`` [m]) and the static law's
    ``"arm"`` (and ``"representation"``); they depend on ``z``, so ``outputs.conditions`` of
    this controller are functions of ``(q, z)``.

    Parameters
    ----------
    robot : MobileManipulator
    outputs : OutputMap
        Built on ``robot``. The controller keeps a copy as :attr:`outputs` whose
        ``conditions``, ``condition_margins`` and ``functions["conditions"]`` are the extended
        law's (what :func:`~mm_casadi.simulate` and the pre-flight check).
    K0, K1, K2 : float or array_like
        Gains per output [1/s³], [1/s²], [1/s], positive with ``K2·K1 > K0`` (Hurwitz).
    policy : RegularityPolicy, optional
        Thresholds of the conditions by name and the torque limits (:mod:`mm_casadi.margins`);
        by default :meth:`RegularityPolicy.for_robot` (the robot's own actuator limits, refused).
    v_min : float, optional
        Threshold of the ``"speed"`` condition [m/s] (default: the platform's).
    samples, seed : int
        Random states of the structural checks (:func:`~mm_casadi.lie.generic_states`).

    Attributes
    ----------
    integrated : tuple of int
        Indices into ``z`` of the integrated inputs; ``state_names`` their labels.
    thresholds : numpy.ndarray
        One per condition of :attr:`outputs`.
    law_with_gains : casadi.Function
        ``(q, z, xi, yd, yd_dot, yd_ddot, yd_dddot, K0, K1, K2) -> (u, xi_dot, margins)``.
    law : casadi.Function
        ``(q, z, xi, yd, yd_dot, yd_ddot, yd_dddot) -> (u, xi_dot)`` with the gains fixed.
    derivatives : casadi.Function
        ``(q, z, xi) -> (y, y_dot, y_ddot)`` (``ÿ`` with the commanded accelerations).
    decoupling_matrix : casadi.Function
        ``(q, z) -> Phi_ext``; ``dets`` ``(q, z) -> (det_Phi_m, det_Phi_r)`` its diagonal blocks'.

    Raises
    ------
    ValueError
        Gains not Hurwitz; outputs that a static law decouples already (use
        :class:`~mm_casadi.control.DecouplingController`).
    StructurallySingularError
        The extended decoupling matrix is singular at every sampled state, or not
        block-triangular, or some output still has a lower relative degree.
    """

    robot: object
    outputs: OutputMap
    K0: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    policy: RegularityPolicy | None = None
    v_min: float | None = None
    samples: int = 8
    seed: int = 0
    integrated: tuple = field(init=False)
    state_names: tuple = field(init=False)
    thresholds: np.ndarray = field(init=False, repr=False)
    law_with_gains: ca.Function = field(init=False, repr=False)
    law: ca.Function = field(init=False, repr=False)
    derivatives: ca.Function = field(init=False, repr=False)
    decoupling_matrix: ca.Function = field(init=False, repr=False)
    dets: ca.Function = field(init=False, repr=False)
    symbolic_law: ca.Function = field(init=False, repr=False)

    parameter_names = ("K0", "K1", "K2")
    error_order = 3
    scenario_options = (("v_min", "v_min"),)

    def __post_init__(self):
        if self.outputs.robot is not self.robot:
            raise ValueError("outputs must be built on the controller's robot")
        if getattr(self.outputs, "references", ()):
            raise ValueError(f"outputs {self.outputs.name!r}: an orientation error (ToolOrientation with "
                             "representation='error') is tracked by the static DecouplingController only")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        robot, out, ny = self.robot, self.outputs, self.outputs.ny
        for name, value in zip(("K0", "K1", "K2"), hurwitz_gains(self.K0, self.K1, self.K2, ny)):
            value.flags.writeable = False  # the compiled graphs hold these values
            set_(name, value)
        if self.policy is None:  # the robot's own actuator limits (a URDF's effort), refused
            object.__setattr__(self, "policy", RegularityPolicy.for_robot(self.robot))
        if not isinstance(self.policy, RegularityPolicy):
            raise ValueError(f"policy must be a RegularityPolicy, got {self.policy!r}")
        self.policy.limits(robot.nz)  # checks the count
        if self.policy.on_torque_limit == "qp":
            raise ValueError(f"{robot.name}: on_torque_limit='qp' is for the static law only: the extended "
                             "law's drive and arm torques are set by its integrator states, which a pointwise "
                             "QP cannot limit (use 'refuse' or 'saturate')")
        structure = decouplability(out, samples=self.samples, seed=self.seed)
        if structure.decouplable:
            raise ValueError(f"{robot.name}: outputs {out.name!r} are decoupled by the static law "
                             "(DecouplingController); no extension is needed")
        first = [k for k, _ in structure.first_orders().values()]
        if None in first:
            unreached = [u for u, (k, _) in structure.first_orders().items() if k is None]
            raise StructurallySingularError(
                f"{robot.name}: {', '.join(unreached)} reach no output up to order "
                f"{structure.max_order}: no extension can decouple {out.name!r}",
                structure.rank, structure.size, unreached)
        integrated = tuple(k for k, order in enumerate(first) if order < max(first))
        set_("integrated", integrated)
        set_("state_names", tuple(structure.input_labels[k] for k in integrated))
        system = extended_system(out, integrated)
        states = [np.r_[x, np.random.default_rng(self.seed).normal(size=len(integrated))]
                  for x in generic_states(robot, self.samples, self.seed)]
        rho = relative_degrees(system, states, max_order=4)
        if any(r != 2 for r in rho):
            raise StructurallySingularError(
                f"{robot.name}: after integrating {', '.join(self.state_names)} the outputs' "
                f"relative degrees are {[r + 1 for r in rho]}, not all 3", structure.rank, structure.size)
        L = [system.h]  # y, ẏ, ÿ, y⃛'s drift: L_f^k h
        for _ in range(3):
            L.append(lie_derivative(L[-1], system.f, system.x))
        Phi = ca.densify(lie_derivative(L[2], system.g, system.x))  # Φ_ext (ny × nz)
        q, z, xi = robot.q, robot.z, system.x[robot.nq + robot.nz:]
        if ca.depends_on(Phi, xi):
            raise StructurallySingularError(f"{robot.name}: Φ_ext depends on the integrator states",
                                            structure.rank, structure.size)
        k = out.n_platform_outputs
        det_m, det_r = solve_block(Phi[:k, :k], ca.SX.zeros(k))[1], solve_block(Phi[k:, k:], ca.SX.zeros(ny - k))[1]
        cse = {"cse": True}
        set_("decoupling_matrix", ca.Function(f"{robot.name}_Phi_ext", [q, z], [Phi], ["q", "z"], ["Phi_ext"], cse))
        set_("dets", ca.Function(f"{robot.name}_ext_dets", [q, z], [det_m, det_r], ["q", "z"],
                                 ["det_Phi_m", "det_Phi_r"], cse))
        sampled = [(np.asarray(self.decoupling_matrix(*x), float), [float(d) for d in self.dets(*x)])
                   for x in ((s[:robot.nq], s[robot.nq:robot.nq + robot.nz]) for s in states)]
        if any(np.abs(P[k:, :k]).max() > 1e-10 * max(1.0, np.abs(P).max()) for P, _ in sampled):
            raise StructurallySingularError(f"{robot.name}: Φ_ext is not block-triangular "
                                            "(y2 sees a platform input)", structure.rank, structure.size)
        if not any(abs(dm * dr) > 1e-9 for _, (dm, dr) in sampled):
            raise StructurallySingularError(f"{robot.name}: Φ_ext is singular at every sampled state",
                                            structure.rank, structure.size)
        # the extended law's regularity conditions: its platform block's, then the static arm's
        pairs = _platform_conditions(out, det_m)
        if self.v_min is not None:
            pairs = [(dataclasses.replace(c, default_threshold=as_positive("v_min", self.v_min))
                      if c.name == "speed" else c, m) for c, m in pairs]
        pairs += list(zip(out.conditions[1:], ca.vertsplit(out.condition_margins)[1:]))
        conditions, margins = tuple(c for c, _ in pairs), ca.densify(ca.vertcat(*(m for _, m in pairs)))
        functions = dict(out.functions, conditions=ca.Function(f"{robot.name}_ext_conditions", [q, z], [margins],
                                                               ["q", "z"], ["margins"], cse))
        set_("outputs", dataclasses.replace(out, conditions=conditions, condition_margins=margins,
                                            functions=functions))
        self.policy.check_names(conditions, f"{robot.name}'s extended law")
        thresholds = self.policy.thresholds(conditions)
        thresholds.flags.writeable = False
        set_("thresholds", thresholds)
        set_("derivatives", ca.Function(f"{robot.name}_ext_derivatives", [q, z, xi], L[:3],
                                        ["q", "z", "xi"], ["y", "y_dot", "y_ddot"], cse))
        yd = [ca.SX.sym(n, ny) for n in ("yd", "yd_dot", "yd_ddot", "yd_dddot")]
        K0, K1, K2 = (ca.SX.sym(n, ny) for n in ("K0", "K1", "K2"))
        nu = yd[3] - K2 * (L[2] - yd[2]) - K1 * (L[1] - yd[1]) - K0 * (L[0] - yd[0])
        rhs = nu - L[3]
        new_r, _ = solve_block(Phi[k:, k:], rhs[k:])
        new_m, _ = solve_block(Phi[:k, :k], rhs[:k] - ca.mtimes(Phi[:k, k:], new_r))
        new = ca.vertcat(new_m, new_r)  # ν ordered like z: rates of ξ, or the late accelerations
        rows = slice(robot.nq, robot.nq + robot.nz)
        zdot = system.f[rows] + ca.mtimes(system.g[rows, :], new)  # S_e ξ + S_l w_l
        xi_dot = ca.vertcat(*[new[j] for j in integrated]) if integrated else ca.SX.zeros(0)
        u = robot.dynamics.inverse(q, z, zdot)
        ins, names = [q, z, xi, *yd], ["q", "z", "xi", "yd", "yd_dot", "yd_ddot", "yd_dddot"]
        set_("law_with_gains", ca.Function(
            f"{robot.name}_ext_law", ins + [K0, K1, K2], [u, xi_dot, margins],
            names + ["K0", "K1", "K2"], ["u", "xi_dot", "margins"], cse))
        set_("symbolic_law", self.law_with_gains)
        fixed = self.law_with_gains(*ins, *(ca.DM(g) for g in (self.K0, self.K1, self.K2)))[:2]
        set_("law", ca.Function(f"{robot.name}_ext_law", ins, fixed, names, ["u", "xi_dot"], cse))

    @property
    def n_state(self) -> int:
        """Size of the controller state ξ."""
        return len(self.integrated)

    def determinants(self, q, z) -> tuple:
        """``(det Φ_m,ext, det Φ_r)`` at the rows of ``q``, ``z`` (they depend on ``z``)."""
        det_m, det_r = self.dets.map(np.shape(q)[0])(np.asarray(q).T, np.asarray(z).T)
        return np.asarray(det_m).ravel(), np.asarray(det_r).ravel()

    def poles(self) -> np.ndarray:
        """Poles of ``e⃛ + K2 ë + K1 ė + K0 e = 0`` per output, (ny, 3) complex [1/s]."""
        return polynomial_poles(self.K0, self.K1, self.K2)

    def preflight(self, trajectory, t_final: float, q0, z0=None, method: str = "cvodes", dt: float = 1e-3):
        """What :func:`~mm_casadi.simulate` checks first: :func:`~mm_casadi.steerable_preflight`
        from the heading and arm joints of ``q0``, raising on the first violation (``z0``,
        ``method`` and ``dt`` are not used).

        Raises
        ------
        ValueError
            A platform without a steerable pre-flight (simulate with ``preflight=False``).
        """
        q0 = as_vector("q0", q0, self.robot.nq)
        swivel = getattr(self.robot.platform, "swivel_index", None)
        return steerable_preflight(self, trajectory, t_final, theta0=float(q0[self.robot.platform.heading_index]),
                                   q_r0=q0[self.robot.n_platform:], raise_on_singular=True,
                                   gamma0=0.0 if swivel is None else float(q0[swivel]))

    def error_accelerations(self, result, trajectory) -> np.ndarray:
        """``ë = ÿ − ÿ_d`` along a simulation ``result`` (N, ny), with ``ÿ`` from the state
        ``(q, z, ξ)`` (the accelerations ``ż`` that the law commands; exact for the model)."""
        n = result.t.size
        y_ddot = self.derivatives.map(n)(result.q.T, result.z.T, result.controller_state.T)[2]
        return np.asarray(y_ddot).T - trajectory(result.t)[2]

    def closed_form(self, result, trajectory) -> np.ndarray:
        """The errors an exact model must show: :func:`third_order_error` from the simulated
        ``e(0)``, ``ė(0)``, ``ë(0)`` with this controller's gains, on ``result.t``."""
        e_ddot0 = self.error_accelerations(result, trajectory)[0]
        return third_order_error(result.e[0], result.e_dot[0], e_ddot0, self.K0, self.K1, self.K2,
                                 result.t - result.t[0])

    def torque(self, q, z, xi, yd, yd_dot, yd_ddot, yd_dddot):
        """Control input ``u`` and the integrators' rate ``ξ̇`` for one state and desired sample.

        Raises
        ------
        ValueError
            A wrong shape or a non-finite entry (the argument is named).
        SingularConfigurationError
            A margin of :attr:`outputs`' conditions below its threshold (e.g. ``"speed"``: at
            rest; ``"platform"``: the end-effector on the rear-axle line).
        NonFiniteResultError
            Finite inputs so large that the result overflows.
        TorqueLimitError
            An actuator beyond its limit, with ``policy.on_torque_limit == "refuse"``.
        """
        nq, nz, ny = self.robot.nq, self.robot.nz, self.outputs.ny
        args = [as_vector("q", q, nq), as_vector("z", z, nz), as_vector("xi", xi, self.n_state)]
        args += [as_vector(n, v, ny) for n, v in zip(("yd", "yd_dot", "yd_ddot", "yd_dddot"),
                                                      (yd, yd_dot, yd_ddot, yd_dddot))]
        u, xi_dot, margins = self.law_with_gains(*args, self.K0, self.K1, self.K2)
        self.check_regular(margins)
        u, xi_dot = (np.asarray(v, dtype=float).ravel() for v in (u, xi_dot))
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(xi_dot))):
            raise NonFiniteResultError(f"{self.robot.name}: the extended law gave a non-finite result "
                                       "from finite inputs (values too large?)")
        return self.apply_limits(u), xi_dot
