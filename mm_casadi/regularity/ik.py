"""Inverse kinematics of the arm outputs y2(q_r) = y2_d for any arm: Newton on the SX graph, batched or tracked."""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import UnreachableTargetError
from ..outputs import OutputMap

__all__ = ["solve_arm_outputs", "track_arm_outputs", "closed_form_available", "start_on_task"]

_TOLERANCE = 1e-9  # residual |y2(q_r) − y2_d| [m or rad] below which a Newton solution counts


def _newton(outputs: OutputMap, tool: bool = False) -> tuple:
    """``(rootfinder, y2 Function)`` of ``y2(q_r) − y2_d = 0`` in ``q_r`` with parameter ``y2_d``
    (with ``tool``: the tool point ``(x_p, y_p, z_p)`` instead of ``y2``)."""
    robot, k = outputs.robot, outputs.n_platform_outputs
    expr = robot.end_effector_local() if tool else outputs.y[k:]
    q_r, target = ca.SX.sym("q_r", robot.nq - robot.n_platform), ca.SX.sym("y2d", expr.numel())
    y2 = ca.substitute(expr, robot.q, ca.vertcat(ca.SX.zeros(robot.n_platform), q_r))
    solver = ca.rootfinder(f"{robot.name}_ik", "newton", {"x": q_r, "p": target, "g": y2 - target},
                           {"error_on_fail": False, "abstol": 1e-13, "max_iter": 40})
    return solver, ca.Function(f"{robot.name}_y2", [q_r], [y2])


def _accept(outputs, joints, targets, y2) -> np.ndarray:
    """Solutions that converged (small residual) and respect the joint limits."""
    limits = outputs.robot.arm.joint_limits
    residual = np.abs(np.asarray(y2.map(len(joints))(np.nan_to_num(joints).T)).T - targets).max(axis=1)
    inside = np.all((joints >= limits[:, 0] - 1e-12) & (joints <= limits[:, 1] + 1e-12), axis=1)
    return np.isfinite(joints).all(axis=1) & (residual <= _TOLERANCE * (1 + np.abs(targets).max(axis=1))) & inside


def closed_form_available(outputs: OutputMap) -> bool:
    """True when the arm has a closed-form solver for these outputs (the RTR's, for y2 = tool x_p, y_p, z_p)."""
    k = outputs.n_platform_outputs
    return hasattr(outputs.robot.arm, "inverse_kinematics") and outputs.labels[k:] == ("x_p", "y_p", "z_p")


def solve_arm_outputs(outputs: OutputMap, targets, seed, tool: bool = False) -> tuple:
    """Joints reaching ``targets`` (N, p) by Newton from ``seed`` ((p,) or (N, p)), all at once
    (``tool``: targets are tool points ``(x_p, y_p, z_p)``, for an arm of three joints).

    Returns
    -------
    joints : numpy.ndarray (N, p)
        NaN where Newton did not converge or the solution violates the joint limits.
    reachable : numpy.ndarray of bool (N,)
    """
    targets = np.atleast_2d(np.asarray(targets, dtype=float))
    solver, y2 = _newton(outputs, tool)
    n = len(targets)
    if n == 0:
        return np.empty((0, targets.shape[1])), np.zeros(0, dtype=bool)
    seeds = np.broadcast_to(np.asarray(seed, dtype=float), (n, outputs.robot.nq - outputs.robot.n_platform))
    joints = np.asarray(solver.map(n)(seeds.T, targets.T)).T.copy()
    ok = _accept(outputs, joints, targets, y2)
    joints[~ok] = np.nan
    return joints, ok


def track_arm_outputs(outputs: OutputMap, targets, q_r0, continuation: int = 50) -> tuple:
    """Joints following ``targets`` (N, p) sample by sample, each Newton solve started from the
    previous solution and the first from ``q_r0``: the branch of ``q_r0`` is kept.

    Returns ``(joints (N, p), reachable (N,))``; after an unreachable sample the next solve
    starts again from the last reachable solution. When ``y2(q_r0)`` is not the first target
    (the run starts off the trajectory), the first solve follows the straight line between
    them in ``continuation`` steps, so that it stays on ``q_r0``'s branch.
    """
    targets = np.atleast_2d(np.asarray(targets, dtype=float))
    solver, y2 = _newton(outputs)
    joints = np.full(targets.shape, np.nan)
    current = np.asarray(q_r0, dtype=float).ravel()
    start = np.asarray(y2(current), dtype=float).ravel()
    for s in np.linspace(0.0, 1.0, continuation + 1)[1:]:
        step = np.asarray(solver(current, (1 - s) * start + s * targets[0])).ravel()
        if np.all(np.isfinite(step)):
            current = step
    ok = np.zeros(len(targets), dtype=bool)
    for i, target in enumerate(targets):
        candidate = np.asarray(solver(current, target)).ravel()
        ok[i] = _accept(outputs, candidate[None, :], target[None, :], y2)[0]
        if ok[i]:
            joints[i] = current = candidate
    return joints, ok


def start_on_task(outputs, trajectory, pose, seed) -> np.ndarray:
    """``q0``: the platform at ``pose`` (x, y, θ; wheels at 0) and the arm on ``y2_d(0)``
    (Newton from ``seed``), so the run starts with the position error of ``pose`` only.

    Raises
    ------
    UnreachableTargetError
        ``y2_d(0)`` has no solution from ``seed`` within the joint limits.
    """
    robot, k = outputs.robot, outputs.n_platform_outputs
    joints, ok = solve_arm_outputs(outputs, trajectory(0.0)[0][k:], seed)
    if not ok[0]:
        raise UnreachableTargetError(0.0, trajectory(0.0)[0][k:], robot.name)
    q0 = np.zeros(robot.nq)
    q0[:3] = pose
    q0[robot.n_platform:] = joints[0]
    return q0
