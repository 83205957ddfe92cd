"""Gain selection: fastest settling with no overshoot, torque limits and margins along the closed-form transient."""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..outputs import OutputMap
from ..trajectories import DesiredTrajectory
from ..validation import as_positive, as_vector
from .solver import solve
from .tracking import PerfectTracking

__all__ = ["GainChoice", "error_response", "settling_conditions", "choose_gains"]

#: The torque limits hold at the nodes with this factor, so that they hold between them too.
TORQUE_GUARD = 0.95
#: Initial errors (and rates) below this fraction of the settling band count as zero.
ROUNDING = 1e-9


def error_response(e0, e_dot0, lam1, lam2, t, rates: bool = False):
    """``e(t)`` of ``ë + K_d ė + K_p e = 0`` with real roots ``−λ1 ≥ −λ2`` (SX or numbers).

    ``e = e0 e^{−λ2 t} + (ė0 + λ2 e0) g``, ``g = t e^{−λ1 t} φ((λ2 − λ1) t)``,
    ``φ(x) = (1 − e^{−x})/x``, which is the usual ``c1 e^{s1 t} + c2 e^{s2 t}`` and stays smooth
    at critical damping ``λ1 = λ2`` (``K_p = λ1 λ2``, ``K_d = λ1 + λ2``). With ``rates``, the
    tuple ``(e, ė, ë)`` [output unit, /s, /s²] in closed form, from the same two terms
    (``ġ = e^{−λ2 t} − λ1 g``): no derivative of φ, a fraction of the symbolic ``d/dt``'s graph.
    """
    x = (lam2 - lam1) * t
    # φ's Taylor series below |x| = 0.05 (terms to x⁸: truncation < 1e-18): the quotient's
    # derivatives cancel like eps/|x|^(k+1), and near critical damping IPOPT's Hessian would be noise
    series = 1.0 / math.factorial(9)
    for k in range(7, -1, -1):  # Horner: Σ_{k ≤ 8} (−x)^k / (k + 1)!
        series = 1.0 / math.factorial(k + 1) - x * series
    phi = ca.if_else(ca.fabs(x) < 0.05, series, (1 - ca.exp(-x)) / ca.if_else(ca.fabs(x) < 0.05, 1, x))
    a, g, b = ca.exp(-lam2 * t), t * ca.exp(-lam1 * t) * phi, e_dot0 + lam2 * e0
    e = e0 * a + b * g
    if not rates:
        return e
    return e, -lam2 * e0 * a + b * (a - lam1 * g), lam2**2 * e0 * a - b * ((lam1 + lam2) * a - lam1**2 * g)


def settling_conditions(e_T, e_dot_T, e0: float, e_dot0: float, tol: float):
    """``(band, past_peak)``: the two ``(lhs, rhs)`` pairs, ``lhs ≤ rhs`` each, under which an error
    of the closed form (no overshoot) is settled for good at ``T``: ``|e(T)| ≤ tol`` and ``|e|`` no
    longer growing, ``e(T) ė(T) ≤ 0``; for an output that starts on target (``e0 = 0``) with a
    rate error ``ė0``, past the peak of ``|e|``: ``ė0 ė(T) ≤ 0``. The band alone holds at
    ``T = 0`` whenever ``|e0| ≤ tol``, also for an error that first leaves the band.

    Both are in units of the band, ``((e/tol)², 1)`` and ``(e ė/tol², 0)`` (``(sign(ė0) ė/tol, 0)``
    for ``e0 = 0``) [1, 1/s], so that an NLP sees them of order one. As ``e² ≤ tol²`` (values
    ``~tol² = 1e-6``) IPOPT's absolute tolerance (1e-8) let ``|e(T)|`` exceed ``tol`` by 0.5 %, and
    its multipliers reached 6e4 on the paper's start: :func:`choose_gains` crawled (605 iterations).

    Parameters
    ----------
    e_T, e_dot_T : casadi.SX or float
        ``e(T)`` [output unit] and ``ė(T)`` [output unit/s].
    e0, e_dot0 : float
        The initial error and its rate.
    tol : float
        Half-width of the settling band [output unit].
    """
    band = ((e_T / tol) ** 2, 1)
    return band, ((e_T / tol * e_dot_T / tol, 0) if e0 != 0 else (np.sign(e_dot0) * e_dot_T / tol, 0))


@dataclass(frozen=True, eq=False)
class GainChoice:
    """Per-output gains with the transient they were chosen on.

    Attributes
    ----------
    Kp, Kd : numpy.ndarray
        Gains of (19) [1/s², 1/s]; ``lam1, lam2`` the error dynamics' root magnitudes
        (``K_p = λ1 λ2``, ``K_d = λ1 + λ2``, ``λ1 ≤ λ2``).
    settling_time : float
        Planned time [s] after which every ``|e_i| ≤ tol``.
    t, u : numpy.ndarray
        Nodes and the planned inputs there under the exact model.
    """

    Kp: np.ndarray
    Kd: np.ndarray
    lam1: np.ndarray
    lam2: np.ndarray
    settling_time: float
    t: np.ndarray
    u: np.ndarray


def choose_gains(outputs: OutputMap, trajectory: DesiredTrajectory, q0, z0, u_max,
                 epsilon=1e-3, tol: float = 1e-3, horizon: float = 4.0, lam_max: float = 200.0,
                 nodes: int = 60, substeps: int = 2, guess: float = 3.0) -> GainChoice:
    """Per-output ``K_p``, ``K_d`` of least settling time, without overshoot, within the limits.

    With an exact model each error follows its closed form (:func:`error_response`), so
    ``y(t) = y_d(t) + e(t)`` is known from the gains; the robot's motion along it (the
    heading's zero dynamics included) is collocated by multiple shooting as in
    :func:`~mm_casadi.optimize.plan_free_outputs`, and the inputs are its inverse dynamics.
    IPOPT minimises ``max_i T_i`` (plus 1 % of their sum) subject to, per output,
    ``e_i(T_i)² ≤ tol²`` past the peak of ``|e_i|`` (``e_i(T_i) ė_i(T_i) ≤ 0``, or
    ``ė0 ė_i(T_i) ≤ 0`` for an output that starts on target with a rate error ``ė0``, so that
    ``|e_i| ≤ tol`` for good after ``T_i``); no overshoot, ``e0 ė0 + λ2 e0² ≥ 0`` (the issue's
    ``−c2/c1 ≤ 1`` with ``c1 = (ė0 − s2 e0)/(s1 − s2)``, ``c2 = e0 − c1``: ``e`` does not cross
    zero iff ``c1 e0 ≥ 0``; nothing to cross for ``e0 = 0``); ``|u| ≤ TORQUE_GUARD · u_max`` and ``sign · margins ≥ ε`` at the nodes (squared time
    spacing over ``horizon``, dense where the transient is fast); ``λ1 ≤ λ2 ≤ lam_max``.
    Outputs that start on target keep the initial guess ``λ1 = λ2 = guess`` (errors and rates
    below ``ROUNDING · tol`` [output unit, output unit/s] count as zero).

    Raises
    ------
    OptimizationError
        IPOPT failed (e.g. limits that no gain meets from this start).
    """
    robot = outputs.robot
    ny = outputs.ny
    q0, z0 = as_vector("q0", q0, robot.nq), as_vector("z0", z0, robot.nz)
    u_max = as_vector("u_max", u_max, robot.nz)
    horizon = as_positive("horizon", horizon)
    tracking = PerfectTracking(outputs)
    kept = list(tracking.kept)
    yd0, yd_dot0, _ = trajectory(0.0)
    e0 = np.asarray(outputs.functions["y"](q0)).ravel() - yd0
    e_dot0 = np.asarray(outputs.functions["Phi"](q0)).dot(z0) - yd_dot0
    # rounding is no error: a start put on target by inverse kinematics leaves |e0| ~ 1e-16,
    # whose "settling" would ask for arbitrary gains
    e0, e_dot0 = (np.where(np.abs(v) <= ROUNDING * tol, 0.0, v) for v in (e0, e_dot0))
    moving = np.abs(e0) + np.abs(e_dot0) > 0
    t_nodes = horizon * np.linspace(0, 1, nodes + 1) ** 2
    t_stages = (t_nodes[:-1, None] + np.diff(t_nodes)[:, None]
                * np.arange(2 * substeps + 1)[None, :] / (2 * substeps)).ravel()

    t = ca.SX.sym("t")
    l1, l2 = ca.SX.sym("l1", ny), ca.SX.sym("l2", ny)
    e, e_dot, e_ddot = (ca.vertcat(*terms) for terms in zip(
        *[error_response(e0[i], e_dot0[i], l1[i], l2[i], t, rates=True) for i in range(ny)]))
    E = ca.Function("error", [t, l1, l2], [e, e_dot, e_ddot])
    Yd, Yd_dot, Yd_ddot = trajectory(t_nodes)
    Yd_dot_stages = trajectory(t_stages)[1]

    opti = ca.Opti()
    # decision variables for the outputs that move only: the others' λ1 = λ2 = guess are constants
    # (as variables pinned by equalities, λ1 ≤ λ2 was active beside them: degenerate multipliers)
    free = np.flatnonzero(moving)
    l1_free, l2_free, T_i = opti.variable(free.size), opti.variable(free.size), opti.variable(free.size)
    T = opti.variable()
    lam1, lam2 = (ca.vertcat(*[v[list(free).index(i)] if moving[i] else ca.MX(guess) for i in range(ny)])
                  for v in (l1_free, l2_free))
    X = opti.variable(len(kept), nodes + 1)
    Q = tracking.embed(X)
    # the transient once at every distinct time (each interval's first and last stage are nodes)
    times, where = np.unique(np.r_[t_nodes, t_stages], return_inverse=True)
    E_all = E.map(times.size)(ca.DM(times).T, lam1, lam2)
    E_n, Ed_n, Edd_n = (term[:, list(where[:nodes + 1])] for term in E_all)
    Ed_s = E_all[1][:, list(where[nodes + 1:])]
    Y_dot, Y_ddot = ca.DM(Yd_dot.T) + Ed_n, ca.DM(Yd_ddot.T) + Edd_n
    stages = ca.DM(Yd_dot_stages.T) + Ed_s
    tracking.shoot(opti, X, ca.DM(Yd.T) + E_n, np.diff(t_nodes), stages, substeps)
    # the start: its heading; y(X_0) = Y_0 = y(q0) fixes the rest (all of X_0 pinned, those five
    # equalities were redundant: no degrees of freedom left for an error-free start)
    xi = kept.index(robot.q_names.index(tracking.internal))
    opti.subject_to(X[xi, 0] == q0[kept[xi]])
    U = tracking.inputs.map(nodes + 1)(Q, Y_dot, Y_ddot)[2]
    limit = ca.vec(ca.repmat(ca.DM(TORQUE_GUARD * u_max), 1, nodes + 1))
    opti.subject_to(opti.bounded(-limit, ca.vec(U), limit))
    signs = np.sign(np.asarray(tracking.margins(q0)).ravel())
    eps = np.broadcast_to(np.asarray(epsilon, float), signs.shape)
    opti.subject_to(ca.vec(ca.DM(signs) * tracking.margins.map(nodes + 1)(Q) - ca.DM(eps)) >= 0)
    if free.size:  # (an error-free start leaves nothing to choose)
        opti.subject_to(opti.bounded(0.05, l1_free, l2_free))
        opti.subject_to(l2_free <= lam_max)
    for j, i in enumerate(free):
        e_T, e_dot_T = (term[i] for term in E(T_i[j], lam1, lam2)[:2])
        band, past_peak = settling_conditions(e_T, e_dot_T, e0[i], e_dot0[i], tol)
        opti.subject_to(band[0] <= band[1])
        if e0[i] != 0:
            opti.subject_to(e0[i] * e_dot0[i] + lam2[i] * e0[i] ** 2 >= 0)  # no overshoot
        opti.subject_to(past_peak[0] <= past_peak[1])  # settled for good, not before the peak
        opti.subject_to(opti.bounded(0, T_i[j], horizon))
    opti.subject_to(T >= (T_i if free.size else 0))
    opti.minimize(T + 0.01 * ca.sum1(T_i))
    # initial guess: critically damped at `guess`, fast enough on the outputs that need it
    lam2_guess = np.maximum(guess, np.where(moving & (e0 != 0), -e_dot0 / np.where(e0 == 0, 1, e0), 0) * 1.1)
    lam2_guess = np.where(moving, lam2_guess, guess)
    lam1_guess = np.full(ny, guess)
    opti.set_initial(l1_free, lam1_guess[free])
    opti.set_initial(l2_free, lam2_guess[free])
    # each output's settling time under the guess (the band met for good on a fine grid)
    fine = np.linspace(0, horizon, 2001)
    e_guess = np.abs(np.asarray(E.map(fine.size)(ca.DM(fine).T, lam1_guess, lam2_guess)[0]))[free]
    late = e_guess > tol
    T_guess = np.array([fine[min(np.flatnonzero(r)[-1] + 1, fine.size - 1)] if r.any() else 0.0 for r in late])
    opti.set_initial(T_i, T_guess)
    opti.set_initial(T, T_guess.max(initial=0.0))
    guess_traj = DesiredTrajectory(t, ca.substitute(trajectory.expr, trajectory.t, t)
                                   + ca.substitute(e, ca.vertcat(l1, l2), ca.DM(np.r_[lam1_guess, lam2_guess])),
                                   "gains_guess")
    opti.set_initial(X, tracking.integrate(guess_traj, q0, t_nodes, substeps)[:, kept].T)
    sol = solve(opti, "gains", robot.name)
    a, b = np.asarray(sol.value(lam1)).ravel(), np.asarray(sol.value(lam2)).ravel()
    return GainChoice(Kp=a * b, Kd=a + b, lam1=a, lam2=b, settling_time=float(sol.value(T)),
                      t=t_nodes, u=np.asarray(sol.value(U)).reshape(robot.nz, -1).T)
