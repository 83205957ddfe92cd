"""Singularity-aware planning of the free outputs y2_d(t) and the start, the heading's zero dynamics inside the NLP."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import OptimizationError
from ..outputs import OutputMap
from ..trajectories import DesiredTrajectory
from ..validation import as_positive
from .solver import solve
from .splines import CubicSpline
from .start import polish_start, start_configurations
from .tracking import PerfectTracking

__all__ = ["Task", "Plan", "plan_free_outputs", "full_trajectory"]

#: The margins are constrained at nodes and after every RK4 substep to ``GUARD · ε``; the plan
#: is then checked on a 10 ms grid and, where the spline dips below ε between those points, the
#: bound is raised by the shortfall and the NLP re-solved (warm start), at most ``REFINEMENTS`` times.
GUARD = 1.02
REFINEMENTS = 3


def _worst_margins(tracking, task, spline, coefficients, q0, signs, t_final, dt=1e-2):
    """Smallest signed margins of the motion along a candidate plan from ``q0``, on a ``dt`` grid."""
    trajectory = full_trajectory(task.world, spline.expression(coefficients, spline.t), spline.t, "check")
    times = np.linspace(0.0, t_final, int(round(t_final / dt)) + 1)
    Q = tracking.integrate(trajectory, q0, times, 1)
    return (signs[:, None] * np.asarray(tracking.margins.map(times.size)(Q.T))).min(axis=1)


@dataclass(frozen=True, eq=False)
class Task:
    """A world task and what the designer wants of the arm's free outputs.

    Attributes
    ----------
    name : str
    world : DesiredTrajectory
        ``y1_d(t)``, the platform outputs (for the paper's robot the end-effector's world
        ``(X, Y)`` [m]).
    nominal : DesiredTrajectory
        The designer's wish for ``y2_d(t)`` (the naive reference; it may be singular).
    t_final : float
        Horizon [s].
    lower, upper : numpy.ndarray
        Bounds on ``y2_d`` (output units), one per arm output.
    guess : numpy.ndarray
        A regular, reachable constant ``y2`` to start the optimiser from (it fixes the side
        of every singular set the plan stays on).
    naive_q0 : numpy.ndarray or None
        The start of the naive run, when it is not on ``y_d(0)`` (e.g. the paper's).
    """

    name: str
    world: DesiredTrajectory
    nominal: DesiredTrajectory
    t_final: float
    lower: np.ndarray
    upper: np.ndarray
    guess: np.ndarray
    naive_q0: np.ndarray | None = None

    def naive(self) -> DesiredTrajectory:
        """``(y1_d, nominal)``: the reference a designer would try without the optimiser."""
        return full_trajectory(self.world, self.nominal.expr, self.nominal.t, f"{self.name}_naive")


def full_trajectory(world: DesiredTrajectory, y2_expr: ca.SX, t: ca.SX, name: str) -> DesiredTrajectory:
    """The desired trajectory of all outputs: ``world`` stacked on ``y2_expr`` (SX of ``t``)."""
    return DesiredTrajectory(t, ca.vertcat(ca.substitute(world.expr, world.t, t), y2_expr), name)


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned reference and start, with the planned motion at the NLP's nodes.

    Attributes
    ----------
    outputs : OutputMap
        The output map it was planned for.
    trajectory : DesiredTrajectory
        ``(y1_d, y2_d)``: the task and the planned free outputs (a C² spline).
    q0, z0 : numpy.ndarray
        The start: ``y(q0) = y_d(0)``, ``z0 = Φ(q0)⁻¹ ẏ_d(0)`` (no initial error).
    t, q, u : numpy.ndarray
        Nodes [s], planned configurations (N, nq) and inputs (N, nz) under perfect tracking.
    margins : numpy.ndarray
        ``(N, k)`` margins of :func:`~mm_casadi.optimize.tracking.regularity_margins` at the
        nodes; ``margin_names`` their names; ``epsilon`` their bound.
    cost : float
        The objective at the optimum; ``costs`` of every branch tried (``inf`` if it failed).
    coefficients : numpy.ndarray
        Spline coefficients of ``y2_d`` (n × p).
    """

    outputs: OutputMap
    trajectory: DesiredTrajectory
    q0: np.ndarray
    z0: np.ndarray
    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    margins: np.ndarray
    margin_names: tuple
    epsilon: np.ndarray
    cost: float
    costs: tuple
    coefficients: np.ndarray


def _per_margin(name, value, k):
    value = np.broadcast_to(np.asarray(value, float), (k,)).copy()
    if not np.all(np.isfinite(value)) or np.any(value <= 0):
        raise ValueError(f"{name} must be > 0 and finite per margin, got {value}")
    return value


def plan_free_outputs(outputs: OutputMap, task: Task, epsilon, u_max=None, joint_limits=None,
                      nodes: int = 40, knots: int = 16, substeps: int = 3,
                      w_nominal: float = 1.0, w_motion: float = 1e-2, w_torque: float = 0.0,
                      max_rate: float | None = 1.0, fixed: dict | None = None,
                      start_guess: dict | None = None, progress: bool = False) -> Plan:
    """Choose ``y2_d(t)`` and the start so that perfect tracking stays regular and within limits.

    Consistent multiple shooting (:meth:`PerfectTracking.shoot`) of the perfect-tracking motion ``q̇ = G_f Φ⁻¹ ẏ_d(t)``
    (:class:`PerfectTracking`; its unobserved part is the heading's zero dynamics) on
    ``nodes`` intervals, ``substeps`` RK4 steps each; ``y2_d`` is a cubic B-spline with
    ``knots`` intervals. Constraints at every node: ``sign · margin ≥ GUARD · ε`` (the sign of
    the guess; also after every RK4 substep), ``lower ≤ y2_d ≤ upper``, joint limits, ``|u| ≤ u_max`` with ``u`` the inverse
    dynamics along the plan, and the zero dynamics' local rate ``λ ≤ max_rate`` (an unstable
    heading amplifies any deviation by ``exp ∫λ dt``: a plan along it cannot be followed);
    the start satisfies ``y(q0) = y_d(0)``. Cost (time averages):
    ``w_nominal ‖y2_d − nominal‖² + w_motion ‖ÿ2_d‖² + w_torque ‖u / u_max‖²``. Every
    inverse-kinematics branch of the guess is tried; the cheapest plan is returned.

    Parameters
    ----------
    outputs : OutputMap
    task : Task
    epsilon : float or array_like
        Lower bound on each margin's magnitude (units of the margins).
    u_max : array_like (nz), optional
        Per-actuator limits [N m, N] (``inf``: unlimited).
    joint_limits : (array_like, array_like), optional
        Lower and upper bounds of the arm joints (nan for none).
    max_rate : float or None
        Bound on the zero dynamics' rate λ [1/s] (``None``: unbounded).
    fixed : dict, optional
        Start coordinates pinned by name (e.g. ``{"theta": 0.0}``); by default the heading is
        chosen by the optimiser.
    start_guess : dict, optional
        Initial guesses of free start coordinates, by name (default heading 0).
    progress : bool
        Count the IPOPT iterations of each branch on a progress bar on stderr.

    Returns
    -------
    Plan

    Raises
    ------
    OptimizationError
        IPOPT failed on every branch (e.g. an infeasible task); ``status`` is the last one's.
    UnreachableStartError
        ``task.guess`` is out of reach.
    """
    robot = outputs.robot
    m, ny = outputs.n_platform_outputs, outputs.ny
    p = ny - m
    T = as_positive("t_final", task.t_final)
    tracking = PerfectTracking(outputs)
    k_margins = len(tracking.margin_names)
    epsilon = _per_margin("epsilon", epsilon, k_margins)
    spline = CubicSpline(T, knots)
    t_nodes = np.linspace(0.0, T, nodes + 1)
    h = T / nodes
    t_stages = (t_nodes[:-1, None] + h * np.arange(2 * substeps + 1)[None, :] / (2 * substeps)).ravel()
    B, dB, ddB = spline.matrices(t_nodes)
    dB_stages = spline.matrices(t_stages)[1]
    w_nodes, w_dot, w_ddot = task.world(t_nodes)
    w_dot_stages = task.world(t_stages)[1]
    nominal = task.nominal(t_nodes)[0]
    lower, upper = np.asarray(task.lower, float), np.asarray(task.upper, float)  # ±inf: unbounded
    inputs, margins = tracking.inputs.map(nodes + 1), tracking.margins.map(nodes + 1)
    rates, kept = tracking.rates.map(nodes + 1), list(tracking.kept)
    quad = np.full(nodes + 1, h / T)
    quad[[0, -1]] /= 2  # trapezoidal time average

    guess_traj = full_trajectory(task.world, ca.DM(task.guess) + 0 * spline.t, spline.t, "guess")
    y0_guess = guess_traj(0.0)[0]
    start = {tracking.internal: 0.0} | (start_guess or {})
    starts = start_configurations(outputs, y0_guess, {k: v for k, v in start.items()
                                                      if k not in (fixed or {})} | (fixed or {}))
    # one NLP for every branch (only the margins' signs and the guess differ): CasADi builds
    # its expanded derivatives once, not once per branch
    opti = ca.Opti()
    signs = opti.parameter(k_margins)
    C = opti.variable(spline.size, p)
    X = opti.variable(len(kept), nodes + 1)
    Q = tracking.embed(X)
    y2, y2_dot, y2_ddot = ca.mtimes(B, C), ca.mtimes(dB, C), ca.mtimes(ddB, C)
    Y_dot = ca.vertcat(ca.DM(w_dot.T), y2_dot.T)
    Y_dot_stages = ca.vertcat(ca.DM(w_dot_stages.T), ca.mtimes(dB_stages, C).T)
    X_mid = tracking.shoot(opti, X, ca.vertcat(ca.DM(w_nodes.T), y2.T), np.full(nodes, h),
                           Y_dot_stages, substeps)
    for name in (fixed or {}):
        opti.subject_to(Q[robot.q_names.index(name), 0] == fixed[name])
    M = margins(Q)
    M_mid = tracking.margins.map(nodes * substeps)(tracking.embed(X_mid))  # between nodes too
    if max_rate is not None:
        opti.subject_to(ca.vec(rates(Q, Y_dot)[1]) <= max_rate)
    bound = opti.parameter(k_margins)
    for values in (M, M_mid):
        opti.subject_to(ca.vec(signs * values - bound) >= 0)  # columns broadcast
    box = np.flatnonzero(np.repeat(np.isfinite(lower) & np.isfinite(upper), nodes + 1))  # finite ones only
    if box.size:  # (a scenario's task has none)
        opti.subject_to(opti.bounded(ca.vec(ca.repmat(ca.DM(lower).T, nodes + 1, 1))[box], ca.vec(y2)[box],
                                     ca.vec(ca.repmat(ca.DM(upper).T, nodes + 1, 1))[box]))
    if joint_limits is not None:
        lo, hi = (np.asarray(v, float) for v in joint_limits)
        for j, i in enumerate(range(robot.n_platform, robot.nq)):
            if np.isfinite(lo[j]):
                opti.subject_to(Q[i, :] >= lo[j])
            if np.isfinite(hi[j]):
                opti.subject_to(Q[i, :] <= hi[j])
    U = inputs(Q, Y_dot, ca.vertcat(ca.DM(w_ddot.T), y2_ddot.T))[2]
    limited = np.zeros(robot.nz, bool) if u_max is None else np.isfinite(np.asarray(u_max, float))
    scale = np.where(limited, np.asarray(u_max if u_max is not None else 1.0, float), 1.0)
    if limited.any():  # unlimited actuators (inf) are left free
        rows = np.flatnonzero(np.tile(limited, nodes + 1))
        limit = ca.vec(ca.repmat(ca.DM(scale), 1, nodes + 1))[rows]
        opti.subject_to(opti.bounded(-limit, ca.vec(U)[rows], limit))
    cost = (w_nominal * ca.dot(ca.DM(quad), ca.sum2((y2 - ca.DM(nominal)) ** 2))
            + w_motion * ca.dot(ca.DM(quad), ca.sum2(y2_ddot ** 2))
            + w_torque * ca.dot(ca.DM(quad), ca.sum1((U / ca.DM(scale)) ** 2).T))
    opti.minimize(cost)
    best, costs, last_error = None, [], None
    for branch, q_start in enumerate(starts, 1):
        label = f"plan {task.name}, branch {branch}/{len(starts)}" if progress else None
        Q_guess = tracking.integrate(guess_traj, q_start, t_nodes, substeps)
        branch_signs = np.sign(np.asarray(tracking.margins(q_start)).ravel())
        opti.set_value(signs, branch_signs)
        opti.set_value(bound, GUARD * epsilon)
        opti.set_initial(C, spline.fit(t_nodes, np.tile(task.guess, (nodes + 1, 1))))
        opti.set_initial(X, Q_guess[:, kept].T)
        opti.set_initial(opti.lam_g, 0.0)  # no warm start from the previous branch
        try:
            sol = solve(opti, "plan", robot.name, progress=label)
            for _ in range(REFINEMENTS):  # verify on a fine grid; tighten where the spline dips
                q0 = tracking.embed(np.asarray(sol.value(X))[:, :1].T)[0]
                worst = _worst_margins(tracking, task, spline, sol.value(C), q0, branch_signs, T) / epsilon
                if np.all(worst >= 1):
                    break
                opti.set_value(bound, sol.value(bound) / np.minimum(worst, 1) * 1.01)
                opti.set_initial(sol.value_variables())
                sol = solve(opti, "plan", robot.name, progress=label and f"{label}, refined")
            else:
                raise OptimizationError("plan", "Verification_Failed", f"margins/ε on a 10 ms grid: "
                                        f"{np.round(worst, 4).tolist()}", robot.name)
        except OptimizationError as exc:
            costs.append(np.inf)
            last_error = exc
            continue
        costs.append(float(sol.value(cost)))
        if best is None or costs[-1] < best[0]:
            best = (costs[-1], sol.value(C).reshape(spline.size, p), tracking.embed(sol.value(X).reshape(len(kept), -1).T),
                    np.asarray(sol.value(U)).reshape(robot.nz, -1).T,
                    np.asarray(sol.value(M)).reshape(k_margins, -1).T)
    if best is None:
        raise last_error
    cost, coefficients, Q_opt, U_opt, M_opt = best
    trajectory = full_trajectory(task.world, spline.expression(coefficients, spline.t), spline.t,
                                 f"{task.name}_plan")
    q0 = polish_start(outputs, trajectory(0.0)[0], Q_opt[0])
    Q_opt = tracking.integrate(trajectory, q0, t_nodes, 4 * substeps)  # with the wheel angles
    yd_dot0 = trajectory(0.0)[1]
    z0 = np.asarray(tracking.inputs(Q_opt[0], yd_dot0, trajectory(0.0)[2])[0]).ravel()
    return Plan(outputs=outputs, trajectory=trajectory, q0=Q_opt[0], z0=z0, t=t_nodes, q=Q_opt, u=U_opt,
                margins=M_opt, margin_names=tracking.margin_names, epsilon=epsilon, cost=cost,
                costs=tuple(costs), coefficients=coefficients)
