"""Design choice: the parameter (e.g. the arm mount offset a) that maximises a soft-min of the margins over a task."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from ..outputs import OutputMap
from .solver import solve
from .tracking import PerfectTracking, margins_of_Phi

__all__ = ["DesignChoice", "soft_min", "choose_design"]


def soft_min(values, sharpness: float):
    """Smooth lower bound of ``min(values)``: ``−log(Σ exp(−κ v))/κ`` (within ``log(n)/κ``)."""
    v = ca.vec(values)
    low = ca.mmin(v)  # shifted for range; the value and its derivatives are unchanged
    return low - ca.log(ca.sum1(ca.exp(-sharpness * (v - low)))) / sharpness


@dataclass(frozen=True, eq=False)
class DesignChoice:
    """The chosen design value and how sensitive the regularity measure is to it.

    Attributes
    ----------
    value : float
        Optimal parameter (e.g. ``a`` [m]).
    objective : float
        Soft-min of the scaled margins over the task there.
    worst : float
        The hard minimum of the scaled margins there.
    gradient, curvature : float
        ``dJ/dp`` and ``d²J/dp²`` of the soft-min ``J`` at the optimum (exact, through the
        inverse kinematics by the implicit function theorem).
    tolerance : float
        Half-width of the interval about the optimum in which ``J`` stays within 10 % of its
        optimum, by the quadratic model (``inf`` at a bound with zero curvature).
    measure : callable
        ``p -> J(p)`` (float, NaN where a target is out of reach), for plots.
    """

    value: float
    objective: float
    worst: float
    gradient: float
    curvature: float
    tolerance: float
    measure: Callable


def _affine_in_design(factory, outputs, p0, dp):
    """``y(q; p)`` and ``Φ(q; p)`` as SX of ``(q, p)`` from the graphs of two designs: exact when
    the design enters them affinely (a mount offset or a tool point translates the outputs),
    which is checked at a third value."""
    q, p = ca.SX.sym("q", outputs.robot.nq), ca.SX.sym("p")
    maps = [outputs.rebuild(factory(v)) for v in (p0, p0 + dp, p0 - 0.7 * dp)]
    y = [o.functions["y"](q) for o in maps]
    Phi = [o.functions["Phi"](q) for o in maps]
    s = (p - p0) / dp
    y_p, Phi_p = y[0] + s * (y[1] - y[0]), Phi[0] + s * (Phi[1] - Phi[0])
    check = ca.Function("affine", [q], [ca.vertcat(ca.vec(ca.substitute(y_p, p, p0 - 0.7 * dp) - y[2]),
                                                   ca.vec(ca.substitute(Phi_p, p, p0 - 0.7 * dp) - Phi[2]))])
    probe = np.random.default_rng(0).uniform(-2, 2, (outputs.robot.nq, 4))
    if np.abs(np.asarray(check.map(4)(probe))).max() > 1e-9:
        raise ValueError("the design parameter does not enter y and Φ affinely (a mount offset, "
                         "a tool point or a link length does; e.g. the half track b does not): "
                         "choose_design does not cover it")
    return q, p, y_p, Phi_p


def choose_design(factory: Callable, outputs: OutputMap, bounds, targets, scale=1.0,
                  sharpness: float = 20.0, branch: int = 0, internal: str | None = None) -> DesignChoice:
    """The design value in ``bounds`` that maximises a soft-min of the margins over ``targets``.

    The NLP (IPOPT) has the design and the arm joints at every target as variables, with
    ``y2(q_k; p) = target_k``; its sensitivity comes from the same graphs with the joints
    eliminated by a Newton rootfinder.

    Parameters
    ----------
    factory : callable
        ``value -> MobileManipulator`` (e.g. ``lambda a: paper_robot(a=a)``); the parameter must
        enter the outputs affinely (mount offset, tool point), which is checked.
    outputs : OutputMap
        The output choice (rebuilt on every design by ``outputs.rebuild``).
    bounds : (float, float)
        Design range.
    targets : array_like, shape (K, p)
        The task: arm outputs ``y2`` to reach (e.g. platform-frame end-effector points).
    scale : float or array_like
        Margins are divided by it (e.g. their bounds ε) before the soft-min.
    sharpness : float
        κ of :func:`soft_min` (in scaled units).
    branch : int
        Inverse-kinematics branch (row of ``start_configurations``) at the first target.
    internal : str, optional
        The coordinate left free by ``y(q) = y_d`` (pinned to 0 here: no margin depends on it);
        by default the platform's heading.

    Raises
    ------
    OptimizationError
        IPOPT failed (e.g. a target out of reach over the whole range).
    """
    from .start import start_configurations  # noqa: PLC0415

    lo, hi = (float(v) for v in bounds)
    targets = np.atleast_2d(np.asarray(targets, float))
    robot, k = outputs.robot, outputs.n_platform_outputs
    n0, nr = robot.n_platform, len(robot.arm.joint_names)
    p0 = 0.5 * (lo + hi)
    q, p, y_p, Phi_p = _affine_in_design(factory, outputs, p0, 0.5 * (hi - lo))
    qr = ca.SX.sym("qr", nr)
    at_rest = ca.vertcat(ca.SX.zeros(n0), qr)  # margins do not depend on the platform pose
    y2 = ca.Function("y2", [qr, p], [ca.substitute(y_p[k:], q, at_rest)])
    margins = ca.Function("margins", [qr, p], [ca.substitute(margins_of_Phi(outputs, Phi_p), q, at_rest)
                                               / ca.DM(np.broadcast_to(scale, (2,)))])
    # inverse kinematics along the task at p0 by continuation from the chosen branch
    start_outputs = outputs.rebuild(factory(p0))
    first = start_configurations(start_outputs, np.r_[np.zeros(k), targets[0]],
                                 {internal or PerfectTracking(outputs).internal: 0.0})[branch]
    target = ca.SX.sym("target", targets.shape[1])
    residual = ca.Function("residual", [qr, ca.vertcat(p, target)], [y2(qr, p) - target])
    newton = ca.rootfinder("ik", "newton", residual, {"abstol": 1e-12, "error_on_fail": False,
                                                      "max_iter": 50})  # a continuation step needs a few
    guess = [first[n0:]]
    for tk in targets[1:]:
        guess.append(np.asarray(newton(guess[-1], np.r_[p0, tk])).ravel())
    guess = np.array(guess)
    signs = np.sign(np.asarray(margins(guess[0], p0)).ravel())

    opti = ca.Opti()
    P, Qr = opti.variable(), opti.variable(nr, len(targets))
    values = ca.horzcat(*[ca.DM(signs) * margins(Qr[:, j], P) for j in range(len(targets))])
    for j, tk in enumerate(targets):
        opti.subject_to(y2(Qr[:, j], P) == ca.DM(tk))
    opti.subject_to(opti.bounded(lo, P, hi))
    opti.subject_to(ca.vec(values) >= 0)  # stay on the guess's side of every singular set
    opti.minimize(-soft_min(values, sharpness))
    opti.set_initial(P, p0)
    opti.set_initial(Qr, guess.T)
    sol = solve(opti, "design", robot.name)
    best, joints = float(sol.value(P)), np.asarray(sol.value(Qr)).reshape(nr, -1)

    # J(p) with the joints eliminated: q_k(p) by Newton, derivatives by the implicit function theorem
    pm = ca.MX.sym("p")
    qs = [newton(ca.DM(joints[:, j]), ca.vertcat(pm, ca.DM(tk))) for j, tk in enumerate(targets)]
    J = soft_min(ca.horzcat(*[ca.DM(signs) * margins(qj, pm) for qj in qs]), sharpness)
    grad = ca.jacobian(J, pm)
    derivatives = ca.Function("J", [pm], [J, grad, ca.jacobian(grad, pm)])
    value, g, H = (float(v) for v in derivatives(best))
    hard = float(np.min(np.asarray(sol.value(values))))
    tolerance = float(np.sqrt(0.2 * abs(value) / abs(H))) if H != 0 else float("inf")

    Qm = ca.MX.sym("Q", nr, len(targets))
    J_of = ca.Function("J_of", [Qm, pm], [soft_min(ca.horzcat(*[
        ca.DM(signs) * margins(Qm[:, j], pm) for j in range(len(targets))]), sharpness)])

    newton_all, y2_all = newton.map(len(targets)), y2.map(len(targets))  # every target in one call

    def measure(v):
        """J at design ``v`` by continuation of the joints from the optimum (stays on the branch)."""
        Q = joints.copy()
        for pv in np.linspace(best, float(v), 2 + int(abs(float(v) - best) / (0.01 * (hi - lo)))):
            Q = np.asarray(newton_all(Q, np.vstack([np.full((1, len(targets)), pv), targets.T])))
        miss = np.abs(np.asarray(y2_all(Q, float(v))) - targets.T).max()
        return float(J_of(Q, v)) if np.isfinite(miss) and miss < 1e-9 else float("nan")

    return DesignChoice(value=best, objective=value, worst=hard, gradient=g, curvature=H,
                        tolerance=tolerance, measure=measure)

