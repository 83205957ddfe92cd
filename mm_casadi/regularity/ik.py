"""Inverse kinematics of the arm outputs y2(q_r) = y2_d for any arm: damped Newton on the SX graph, batched, tracked or from several seeds."""
from __future__ import annotations

import weakref

import casadi as ca
import numpy as np

from ..errors import InverseKinematicsError, SingularConfigurationError, UnreachableTargetError
from ..outputs import OutputMap

__all__ = ["solve_arm_outputs", "track_arm_outputs", "closed_form_available", "start_on_task", "arm_start",
           "seeds_within_limits"]

_TOLERANCE = 1e-9  # residual |y2(q_r) − y2_d| [m or rad] below which a solution counts
_STATIONARY = 1e-4  # |Jᵀ r| / (|J| |r|) below which an iterate that misses is a local minimum of |r|
_STALL = 20  # iterations over which a miss that improves by less than 1e-6 (relative) has stalled
_SINGULAR = 1e-6  # σ_min of the scaled Φ_r [m] below which a solution is on a singular set
_CACHE = weakref.WeakKeyDictionary()


def _equations(outputs: OutputMap, tool: bool = False) -> ca.Function:
    """``(q_r, yd_r, e_r) -> (r, J)``: the residual ``r = err_2(q_r; yd) − e_r`` of the arm outputs
    (``err_2 = y2 − y2_d``, or ``e = Log(R_dᵀ R)`` for an orientation error) and ``J = ∂r/∂q_r``;
    with ``tool``: ``r = tool point (x_p, y_p, z_p) − yd_r``."""
    cached = _CACHE.get(outputs, {})
    if tool in cached:
        return cached[tool]
    robot, k = outputs.robot, outputs.n_platform_outputs
    p = robot.nq - robot.n_platform
    q_r = ca.SX.sym("q_r", p)
    q = ca.vertcat(ca.SX.zeros(robot.n_platform), q_r)
    if tool:
        yd = ca.SX.sym("yd", 3)
        err = robot.end_effector_local() - yd
    else:
        yd = ca.SX.sym("yd", outputs.ny - k)
        full = ca.vertcat(ca.SX.zeros(k), yd)
        err = outputs.error_terms(full, ca.SX.zeros(outputs.ny), ca.SX.zeros(outputs.ny))[0][k:]
    err = ca.substitute(err, robot.q, q)
    e = ca.SX.sym("e", err.numel())
    r = err - e
    f = ca.Function(f"{robot.name}_ik_{'tool' if tool else 'y2'}", [q_r, yd, e], [r, ca.jacobian(r, q_r)],
                    ["q_r", "yd", "e"], ["r", "J"], {"cse": True})
    _CACHE.setdefault(outputs, {})[tool] = f
    return f


def _limits(outputs) -> np.ndarray:
    return outputs.robot.arm.joint_limits


def _solve(f, q, yd, e, limits, max_iter: int = 60) -> tuple:
    """Damped (Levenberg–Marquardt) Newton from the rows of ``q`` (N, p) on the rows of ``yd``,
    ``e``, inside the joint ``limits``; NumPy only, so no solver prints anything.

    Returns ``(q, converged, residual, stationary, sigma_min)`` per row: the last iterate, whether
    ``|r|∞`` is below the tolerance, ``|r|∞``, whether the iterate is a local minimum of ``|r|``
    that misses (``Jᵀ r ≈ 0``: the target is beyond what the arm reaches from there), and the
    smallest singular value of ``J`` there.
    """
    q = np.array(q, dtype=float)
    n = q.shape[0]
    lo, hi = limits[:, 0], limits[:, 1]
    fm = f.map(n) if n > 1 else f
    scale = 1.0 + np.abs(yd).max(axis=1) + np.abs(e).max(axis=1)

    def evaluate(x):
        r, J = fm(x.T, yd.T, e.T)
        r = np.asarray(r, float).T.reshape(n, -1)
        J = np.asarray(J, float)
        J = J.reshape(-1, n, x.shape[1]).transpose(1, 0, 2) if n > 1 else J[None]
        return r, J

    lam = np.full(n, 1e-3)
    with np.errstate(all="ignore"):
        r, J = evaluate(q)
        cost = np.where(np.isfinite(r).all(axis=1), np.sum(r * r, axis=1), np.inf)
        history = []
        for _ in range(max_iter):
            history.append(cost.copy())
            done = np.abs(r).max(axis=1) <= _TOLERANCE * scale
            if done.all():
                break
            JT = J.transpose(0, 2, 1)
            A = JT @ J + lam[:, None, None] * np.eye(q.shape[1])
            g = (JT @ r[:, :, None])[:, :, 0]
            step = np.linalg.solve(np.where(np.isfinite(A), A, np.eye(q.shape[1])), -np.nan_to_num(g)[:, :, None])[:, :, 0]
            trial = np.clip(q + np.where(done[:, None], 0.0, step), lo, hi)
            r_new, J_new = evaluate(trial)
            cost_new = np.where(np.isfinite(r_new).all(axis=1), np.sum(r_new * r_new, axis=1), np.inf)
            better = (cost_new < cost) & ~done
            q[better], r[better], J[better], cost[better] = trial[better], r_new[better], J_new[better], cost_new[better]
            lam = np.where(better, np.maximum(lam / 3, 1e-12), np.minimum(lam * 4, 1e12))
        residual = np.abs(r).max(axis=1)
        converged = np.isfinite(residual) & (residual <= _TOLERANCE * scale)
        s = np.linalg.svd(np.nan_to_num(J), compute_uv=False)
        sigma_min = s[:, -1]
        g = (J.transpose(0, 2, 1) @ r[:, :, None])[:, :, 0]
        # the part of the gradient the limits let act: a closest point on a joint limit counts
        g = np.linalg.norm(np.where((q <= lo) & (g > 0) | (q >= hi) & (g < 0), 0.0, g), axis=1)
        earlier = history[-_STALL] if len(history) >= _STALL else np.full(n, np.inf)
        stalled = (earlier - cost) <= 1e-6 * cost  # the last iterations gained (almost) nothing
        stationary = ~converged & ((g <= _STATIONARY * np.maximum(s[:, 0], 1e-300) * np.linalg.norm(r, axis=1))
                                   | stalled | (lam >= 1e12))
    return q, converged, residual, stationary, sigma_min


def closed_form_available(outputs: OutputMap) -> bool:
    """True when the arm has a closed-form solver for these outputs (the RTR's, for y2 = tool x_p, y_p, z_p)."""
    k = outputs.n_platform_outputs
    return hasattr(outputs.robot.arm, "inverse_kinematics") and outputs.labels[k:] == ("x_p", "y_p", "z_p")


def _targets(outputs, targets, errors, tool):
    targets = np.atleast_2d(np.asarray(targets, dtype=float))
    errors = np.zeros_like(targets) if errors is None else np.atleast_2d(np.asarray(errors, dtype=float))
    return targets, np.broadcast_to(errors, targets.shape).copy()


def solve_arm_outputs(outputs: OutputMap, targets, seed, tool: bool = False, errors=None) -> tuple:
    """Joints reaching ``targets`` (N, p) from ``seed`` ((p,) or (N, p)), all at once (``tool``:
    targets are tool points ``(x_p, y_p, z_p)``, for an arm of three joints).

    ``targets`` are the desired ``y2_d`` (for an orientation error, its rows ``r_d``); ``errors``
    (N, p), default 0, the output errors to solve for: ``y2 − y2_d = errors``.

    Returns
    -------
    joints : numpy.ndarray (N, p)
        NaN where the solve did not converge or the solution violates the joint limits.
    reachable : numpy.ndarray of bool (N,)
    """
    targets, errors = _targets(outputs, targets, errors, tool)
    n, p = len(targets), outputs.robot.nq - outputs.robot.n_platform
    if n == 0:
        return np.empty((0, targets.shape[1])), np.zeros(0, dtype=bool)
    seeds = np.broadcast_to(np.asarray(seed, dtype=float), (n, p))
    limits = _limits(outputs)
    joints, ok, *_ = _solve(_equations(outputs, tool), np.clip(seeds, limits[:, 0], limits[:, 1]), targets,
                            errors, limits)
    joints[~ok] = np.nan
    return joints, ok


def track_arm_outputs(outputs: OutputMap, targets, q_r0, continuation: int = 50, errors=None,
                      stop_at_unreachable: bool = False) -> tuple:
    """Joints following ``targets`` (N, p) sample by sample, each solve started from the
    previous solution and the first from ``q_r0``: the branch of ``q_r0`` is kept.

    Returns ``(joints (N, p), reachable (N,))``; after an unreachable sample the next solve
    starts again from the last reachable solution, or, with ``stop_at_unreachable``, the
    samples after it are left unsolved (unreachable, NaN): all that a check which stops at the
    earliest violation needs (each unreachable sample costs a full damped-Newton solve). When
    ``q_r0`` does not solve the first target (the run starts off the trajectory), the first
    solve follows the straight line between ``q_r0``'s own errors and the first target's in
    ``continuation`` steps, so that it stays on ``q_r0``'s branch. ``errors`` as in
    :func:`solve_arm_outputs`.
    """
    targets, errors = _targets(outputs, targets, errors, False)
    f, limits = _equations(outputs), _limits(outputs)
    joints = np.full(targets.shape, np.nan)
    current = np.clip(np.asarray(q_r0, dtype=float).ravel(), limits[:, 0], limits[:, 1])
    start = np.asarray(f(current, targets[0], np.zeros(targets.shape[1]))[0], float).ravel()  # q_r0's own error
    for s in np.linspace(0.0, 1.0, continuation + 1)[1:]:
        step, ok, *_ = _solve(f, current[None], targets[:1], ((1 - s) * start + s * errors[0])[None], limits)
        if ok[0]:
            current = step[0]
    ok = np.zeros(len(targets), dtype=bool)
    for i in range(len(targets)):
        candidate, converged, *_ = _solve(f, current[None], targets[i:i + 1], errors[i:i + 1], limits)
        ok[i] = converged[0]
        if ok[i]:
            joints[i] = current = candidate[0]
        elif stop_at_unreachable:
            break
    return joints, ok


def seeds_within_limits(outputs: OutputMap, count: int = 16, near=None, seed: int = 0) -> np.ndarray:
    """``count`` starting joints (count, p): ``near`` (or the middle of the joint ranges) first,
    then points spread over the ranges (revolute joints without limits on [−π, π], prismatic
    ones on ±0.3 m), reproducibly."""
    limits = _limits(outputs)
    types = outputs.robot.arm.joint_types
    lo = np.where(np.isfinite(limits[:, 0]), limits[:, 0], [-np.pi if t == "revolute" else -0.3 for t in types])
    hi = np.where(np.isfinite(limits[:, 1]), limits[:, 1], [np.pi if t == "revolute" else 0.3 for t in types])
    middle = (lo + hi) / 2
    first = middle if near is None else np.clip(np.asarray(near, float).ravel(), limits[:, 0], limits[:, 1])
    rng = np.random.default_rng(seed)
    spread = lo + (hi - lo) * rng.uniform(0.05, 0.95, (max(count - 1, 0), len(lo)))
    return np.vstack([first, spread])


def arm_start(outputs: OutputMap, target, near=None, errors=None, seeds: int = 16, time: float = 0.0,
              max_iter: int = 200) -> np.ndarray:
    """The arm joints that put ``y2`` on ``target`` (p,), from several seeds within the joint
    limits: of the solutions found, the one nearest ``near`` (default: the middle of the ranges).

    Raises
    ------
    SingularConfigurationError
        Solutions exist but every one is on a singular set of this output choice (``"arm"``;
        the message gives σ_min of Φ_r there).
    UnreachableTargetError
        No seed reaches ``target`` and some end at a closest configuration (a local minimum of
        the miss within the joint limits, or a miss that no longer improves): the target is
        beyond the reach, as far as these seeds tell (the smallest such miss is named).
    InverseKinematicsError
        No seed converged and every miss was still improving (a harder problem: give ``near``
        closer to a solution, or more ``seeds`` or ``max_iter``).
    """
    robot, k = outputs.robot, outputs.n_platform_outputs
    target = np.asarray(target, dtype=float).ravel()
    starts = seeds_within_limits(outputs, seeds, near)
    n = len(starts)
    errors = np.zeros(len(target)) if errors is None else np.asarray(errors, float).ravel()
    q, ok, residual, stationary, sigma = _solve(_equations(outputs), starts, np.tile(target, (n, 1)),
                                                np.tile(errors, (n, 1)), _limits(outputs), max_iter)
    labels, units = outputs.labels[k:], outputs.units[k:] if outputs.units else ("",) * len(target)
    reference = starts[0]
    if ok.any():
        regular = ok & (sigma > _SINGULAR)
        pool = regular if regular.any() else ok
        best = np.flatnonzero(pool)[np.argmin(np.linalg.norm(q[pool] - reference, axis=1))]
        if not regular.any():
            raise SingularConfigurationError(
                "arm", float(sigma[best]), _SINGULAR, time, robot.name,
                f"this output choice is singular here (σ_min of Φ_r = {sigma[best]:.3g} at every solution found, "
                f"e.g. joints {np.round(q[best], 4).tolist()}): {', '.join(labels)} cannot all be "
                "controlled independently at this target", "")
        return q[best]
    miss = np.where(np.isfinite(residual), residual, np.inf)
    if stationary.any():  # solves that end at a local minimum of the miss: beyond the reach
        closest = int(np.argmin(np.where(stationary, miss, np.inf)))
        raise UnreachableTargetError(time, target, robot.name, labels=labels, units=units,
                                     miss=float(residual[closest]), closest=q[closest])
    closest = int(np.argmin(miss))
    raise InverseKinematicsError(time, target, robot.name, labels, units, n, float(residual[closest]), q[closest])


def start_on_task(outputs, trajectory, pose, seed) -> np.ndarray:
    """``q0``: the platform at ``pose`` (x, y, θ; wheels at 0) and the arm on ``y2_d(0)``
    (the solution nearest ``seed`` of :func:`arm_start`), so the run starts with the position
    error of ``pose`` only.

    Raises
    ------
    UnreachableTargetError, SingularConfigurationError, InverseKinematicsError
        As :func:`arm_start`.
    """
    robot, k = outputs.robot, outputs.n_platform_outputs
    q0 = np.zeros(robot.nq)
    q0[:3] = pose
    q0[robot.n_platform:] = arm_start(outputs, trajectory(0.0)[0][k:], near=seed)
    return q0
