"""The torque-aware static law: the output accelerations nearest the decoupled ones within the torque limits.

For a fixed state the law (14)+(18) is affine in the outer-loop command, ``u = α̃ + β̃ ζ`` with
``β̃ = B*⁻¹ Q* Φ⁻¹``, so ``ζ − ζ_des = K (u − u_des)`` with ``K = β̃⁻¹ = Φ Q*⁻¹ B*`` and
``u_des`` the decoupled torque of (14)+(18)+(19). The law applies the solution of

    min ‖W (ζ − ζ_des)‖²  s.t.  u_min ≤ u ≤ u_max,

a box QP in ``u`` with Hessian ``MᵀM``, ``M = W K`` (always feasible; clipping is the special
case ``M = I``). It is solved by a primal active-set method with least-squares steps (never
forming ``MᵀM``), written as one SX graph with a fixed number of iterations (:func:`box_qp`)
for Python, and as the same iterations with real branches in C (``mm_rt_box_qp``), called only
where the decoupled torque is beyond a limit. It starts from the clipped ``u_des`` with the clipped actuators
active, so every iterate is feasible: at the iteration cap the result is the last feasible
iterate (``converged = 0``). Where ``u_des`` is within the limits the result is ``u_des`` itself,
bit for bit. Priorities between outputs are weights: ``priority="arm"`` multiplies the platform
outputs' weights by :data:`PRIORITY_RATIO` (1e-4, so ``1e-8`` in the cost), which approaches the
lexicographic solution (arm outputs first) roughly (the arm's command deviates 1e-8 times the
platform's; the second-priority cost can be several times the strict optimum's). The strict priority
is :func:`lexicographic_qp` (two stages, Python only).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .model import spd_solve

__all__ = ["box_qp", "qp_weights", "sensitivity", "limit_torque", "lexicographic_qp", "max_iterations", "PRIORITY_RATIO"]


def _one_hot_extreme(values, eligible, largest: bool):
    """One-hot SX vector of the first eligible entry with the smallest (largest) value, and that value."""
    n = values.numel()
    best = ca.SX(-np.inf if largest else np.inf)
    hot = [ca.SX(0)] * n
    for i in range(n):
        better = eligible[i] * ((values[i] > best) if largest else (values[i] < best))
        best = ca.if_else(better, values[i], best)
        hot = [h * (1 - better) for h in hot]
        hot[i] = better
    return ca.vertcat(*hot), best


def _free_least_squares(M, free, b):
    """``d`` minimising ``‖M_F d_F − b‖`` over the free entries ``F`` (``d = 0`` elsewhere), by
    modified Gram–Schmidt on the free columns of ``M`` with ``b`` orthogonalised alongside
    (Björck: backward stable for least squares, and the condition number of ``M``, not of
    ``MᵀM``). A fixed column is the zero vector with ``r_jj = 1``, so it takes no part."""
    m, n = M.shape
    A = [M[:, j] * free[j] for j in range(n)]
    R = [[None] * n for _ in range(n)]
    c = [None] * n
    for j in range(n):
        norm = ca.sqrt(ca.sumsqr(A[j]))
        R[j][j] = ca.if_else(free[j], norm, 1)
        qj = A[j] / R[j][j]
        for k in range(j + 1, n):
            R[j][k] = ca.dot(qj, A[k])
            A[k] = A[k] - R[j][k] * qj
        c[j] = ca.dot(qj, b)
        b = b - c[j] * qj
    d = [None] * n
    for j in reversed(range(n)):
        d[j] = (c[j] - sum((R[j][k] * d[k] for k in range(j + 1, n)), ca.SX(0))) / R[j][j]
    return ca.vertcat(*d)


def box_qp(M, u_des, lower, upper, max_iter: int):
    """``argmin ½ ‖M (u − u_des)‖²`` s.t. ``lower ≤ u ≤ upper``, as SX expressions.

    A primal active-set method from ``clip(u_des)``: each iteration solves the least-squares
    problem on the free actuators (:func:`_free_least_squares`, the fixed ones at their limits),
    steps towards its solution up to the first blocking limit (which becomes active), or, at the
    solution, releases the active limit whose multiplier has the wrong sign (the largest). Iterates
    stay feasible; once optimal they stay put. ``MᵀM`` is never formed: with priority weights
    (ratio 1e-4) its condition number would be ~1e13, that of ``M`` ~1e5. The generated C runs
    the same iterations with real branches (``mm_rt_box_qp`` in ``mm_runtime.c``), only where
    ``u_des`` is beyond a limit.

    Parameters
    ----------
    M : casadi.SX, (m, n)
        Full column rank (``m ≥ n``).
    u_des : casadi.SX, (n,)
    lower, upper : array_like or casadi.SX, (n,)
        ``lower < upper``.
    max_iter : int
        Iterations unrolled (each adds or releases one limit).

    Returns
    -------
    u : casadi.SX, (n,)
        Within the limits exactly (a final clip removes rounding); ``u_des`` where it is within them.
    n_active : casadi.SX
        Number of limits active at ``u``.
    converged : casadi.SX
        1 where the KKT conditions hold at ``u`` (to rounding), 0 at the iteration cap.
    """
    lower, upper = ca.SX(ca.DM(lower)) if not isinstance(lower, ca.SX) else lower, \
        ca.SX(ca.DM(upper)) if not isinstance(upper, ca.SX) else upper
    u = ca.fmin(ca.fmax(u_des, lower), upper)
    lo, up = u_des < lower, u_des > upper
    done = ca.SX(0)
    n = u_des.numel()
    scale = ca.mmax(ca.vertcat(*(ca.sumsqr(M[:, j]) for j in range(n))))
    for _ in range(max_iter):
        free = 1 - lo - up
        d_fixed = (1 - free) * (u - u_des)
        d_free = _free_least_squares(M, free, -ca.mtimes(M, d_fixed))
        target = free * (u_des + d_free) + (1 - free) * u
        p = target - u
        ratio = ca.if_else(p > 0, (upper - u) / p, ca.if_else(p < 0, (lower - u) / p, np.inf))
        hit, alpha = _one_hot_extreme(ratio, free, largest=False)
        blocked = alpha < 1
        # blocked: step to the first limit, which becomes active (exactly at its bound)
        stepped = u + alpha * p
        stepped = hit * ca.if_else(p > 0, upper, lower) + (1 - hit) * stepped
        lo_b, up_b = lo + hit * (p < 0), up + hit * (p > 0)
        # not blocked: at the free optimum; release the worst wrong-signed multiplier
        g = ca.mtimes(M.T, ca.mtimes(M, target - u_des))  # the gradient; at an upper limit optimal needs g ≤ 0
        wrong = up * g - lo * g
        tol = 1e-12 * scale * (1 + ca.mmax(ca.fabs(target - u_des)))
        release, worst = _one_hot_extreme(wrong, lo + up, largest=True)
        optimal = worst <= tol
        lo_r, up_r = lo * (1 - release * (1 - optimal)), up * (1 - release * (1 - optimal))
        keep = done
        u = ca.if_else(keep, u, ca.if_else(blocked, stepped, target))
        lo = ca.if_else(keep, lo, ca.if_else(blocked, lo_b, lo_r))
        up = ca.if_else(keep, up, ca.if_else(blocked, up_b, up_r))
        done = ca.logic_or(done, ca.logic_and(1 - blocked, optimal))
    return ca.fmin(ca.fmax(u, lower), upper), ca.sum1(lo + up), done


def qp_weights(outputs, policy) -> np.ndarray:
    """Weights ``W`` (diagonal, one per output) of the QP's objective ``‖W (ζ − ζ_des)‖²``.

    ``policy.qp_weights`` (default ones) with ``policy.qp_priority``: ``"arm"`` multiplies the
    platform outputs' weights by :data:`PRIORITY_RATIO` (arm outputs first), ``"platform"`` the arm
    outputs' weights.
    """
    ny, k = outputs.ny, outputs.n_platform_outputs
    W = np.ones(ny) if policy.qp_weights is None else np.array(policy.qp_weights, dtype=float)
    if W.shape != (ny,):
        raise ValueError(f"qp_weights needs {ny} values (one per output {outputs.labels}), got {W.size}")
    if policy.qp_priority == "arm":
        W[:k] *= PRIORITY_RATIO
    elif policy.qp_priority == "platform":
        W[k:] *= PRIORITY_RATIO
    return W


def sensitivity(robot, outputs) -> ca.SX:
    """``K = Φ Q*⁻¹ B*`` (SX of ``robot.q``): ``ζ − ζ_des = K (u − u_des)`` at a fixed state."""
    Q, B = robot.expr.Q_star, robot.expr.B_star
    cols = [spd_solve(Q, B[:, j]) for j in range(B.shape[1])]
    return outputs.Phi @ ca.horzcat(*cols)


def limit_torque(robot, outputs, policy, u_des, max_iter: int | None = None):
    """The torque-limited law's SX expressions of ``(robot.q, u_des)``: ``(u, n_active, converged, M)``.

    ``M = W K`` with :func:`sensitivity` ``K`` and :func:`qp_weights` ``W`` (the QP's Hessian is
    ``MᵀM``); the limits are ``±policy.torque_limits``; ``max_iter`` defaults to :func:`max_iterations`.
    """
    limits = policy.limits(robot.nz)
    if limits is None:
        raise ValueError("on_torque_limit='qp' needs torque_limits in the policy")
    M = ca.diag(ca.DM(qp_weights(outputs, policy))) @ sensitivity(robot, outputs)
    max_iter = max_iterations(robot.nz) if max_iter is None else int(max_iter)
    u, n_active, converged = box_qp(M, u_des, -limits, limits, max_iter)
    return u, n_active, converged, M


def max_iterations(n: int) -> int:
    """Active-set iterations unrolled for ``n`` actuators (each adds or releases one limit): ``n + 3``.

    Measured on the paper's robot at 1,240 random states whose decoupled torque exceeds the limits
    (60, 60, 20, 20, 3): unconverged at the cap 179 with 3 iterations, 5 with 6, none with 8 (= n + 3).
    """
    return n + 3

#: Weight ratio of the outputs without priority (``qp_priority`` "arm" or "platform").
PRIORITY_RATIO = 1e-4


def lexicographic_qp(robot, outputs, policy) -> ca.Function:
    """The strict priority of ``policy.qp_priority`` solved in two stages: ``(q, u_des) -> u`` (MX).

    With ``d = u − u_des``, ``K_1`` the rows of :func:`sensitivity` of the outputs first
    (``"arm"``: the arm outputs ``y2``, ``"platform"``: ``y1``) and ``K_2`` the others:

    1. ``d_1 = argmin ‖K_1 d‖²`` s.t. ``u_min − u_des ≤ d ≤ u_max − u_des`` (the first outputs'
       command as near the decoupled one as the limits allow);
    2. ``d = argmin ‖K_2 d‖²`` s.t. the same box and ``K_1 d = K_1 d_1`` (the others as near as
       they can be without moving the first outputs off their optimum).

    Both stages are conic QPs solved by qpOASES (semidefinite Hessians; a CasADi solver
    Function, so the law is not one SX graph: Python only, integrated by RK4 or CVODES, which
    differentiates the stages; no C). Where ``u_des`` is within the limits the result is ``u_des`` itself (a branch).
    The weights ``policy.qp_weights`` scale the rows within each stage.
    """
    if policy.qp_priority not in ("arm", "platform"):
        raise ValueError("qp_solve='lexicographic' needs qp_priority 'arm' or 'platform' (which outputs first)")
    limits = ca.DM(policy.limits(robot.nz))
    n, k = robot.nz, outputs.n_platform_outputs
    W = np.ones(outputs.ny) if policy.qp_weights is None else np.array(policy.qp_weights, dtype=float)
    K = ca.Function(f"{robot.name}_qp_sensitivity", [robot.q], [ca.diag(ca.DM(W)) @ sensitivity(robot, outputs)])
    first = list(range(k, outputs.ny)) if policy.qp_priority == "arm" else list(range(k))
    second = [i for i in range(outputs.ny) if i not in first]
    options = {"printLevel": "none", "hessian_type": "semidef", "error_on_fail": False}
    q, u_des = ca.MX.sym("q", robot.nq), ca.MX.sym("u_des", n)
    Km = K(q)
    K1, K2 = Km[first, :], Km[second, :]
    lower, upper = -limits - u_des, limits - u_des
    stage1 = ca.conic(f"{robot.name}_lexicographic_1", "qpoases",
                      {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity(0, n)}, options)
    d1 = stage1(h=K1.T @ K1, g=ca.MX.zeros(n, 1), lbx=lower,
                ubx=upper)["x"]
    stage2 = ca.conic(f"{robot.name}_lexicographic_2", "qpoases",
                      {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(len(first), n)}, options)
    r1 = K1 @ d1
    # every optimum of stage 1 has this residual and gradient g1 = K_1ᵀ r1; an actuator with g1 ≠ 0 is
    # at the same limit in all of them (g1 < 0: upper, > 0: lower): pinned there in stage 2, which
    # keeps r1 to 1e-9 (the first stage's solver accuracy: stage 2 stays feasible)
    g1 = K1.T @ r1
    pin = 1e-9 * ca.sumsqr(K1) * (1 + ca.mmax(ca.fabs(d1)))  # rounding of g1 (0 where stage 1 reaches r1 = 0)
    lower2, upper2 = ca.if_else(g1 < -pin, upper, lower), ca.if_else(g1 > pin, lower, upper)
    slack = 1e-9 * (1 + ca.fabs(r1))
    d = stage2(h=K2.T @ K2, g=ca.MX.zeros(n, 1), a=K1, lba=r1 - slack, uba=r1 + slack, lbx=lower2, ubx=upper2)["x"]
    u = ca.fmin(ca.fmax(u_des + d, -limits), limits)
    beyond = ca.mmax(ca.fabs(u_des) - limits) > 0
    return ca.Function(f"{robot.name}_lexicographic_qp", [q, u_des], [ca.if_else(beyond, u, u_des, True)],
                       ["q", "u_des"], ["u"])
