"""Start configurations: every inverse-kinematics branch of y(q0) = y_d(0), and the best start by a criterion."""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import OptimizationError, UnreachableStartError
from ..outputs import OutputMap
from ..trajectories import DesiredTrajectory
from ..validation import as_positive, as_vector
from .solver import solve
from .tracking import PerfectTracking

__all__ = ["start_configurations", "polish_start", "StartChoice", "choose_start"]

_SEEDS = (-0.75 * np.pi, -0.25 * np.pi, 0.25 * np.pi, 0.75 * np.pi)


def _periodic(outputs: OutputMap, i: int) -> bool:
    """Whether ``y(q)`` is 2π-periodic in coordinate ``i`` (a revolute joint or a heading)."""
    q = outputs.robot.q
    shifted = ca.substitute(outputs.y, q[i], q[i] + 2 * np.pi)
    probe = np.random.default_rng(i).uniform(-2.0, 2.0, (outputs.robot.nq, 3))
    diff = ca.Function("period", [q], [outputs.y - shifted]).map(3)(probe)
    return bool(np.abs(np.asarray(diff)).max() < 1e-9)


def _free_and_fixed(outputs: OutputMap, fixed: dict):
    """Indices solved for and pinned values: coordinates ``y`` does not depend on default to 0."""
    robot = outputs.robot
    names = robot.q_names
    unknown = set(fixed) - set(names)
    if unknown:
        raise ValueError(f"fixed names unknown coordinates {sorted(unknown)}; the robot has {names}")
    values = {names.index(k): float(v) for k, v in fixed.items()}
    for i in range(robot.nq):
        if i not in values and not ca.depends_on(outputs.y, robot.q[i]):
            values[i] = 0.0
    free = [i for i in range(robot.nq) if i not in values]
    if len(free) != outputs.ny:
        raise ValueError(f"y(q0) = y_d(0) fixes {outputs.ny} coordinates; with "
                         f"{[names[i] for i in free]} free it is not square: fix "
                         f"{len(free) - outputs.ny} more (e.g. fixed={{'theta': 0.0}})")
    return free, values


def _nearest_reachable(outputs: OutputMap, target: np.ndarray, seeds) -> np.ndarray:
    """Least-squares closest value of the arm outputs ``y2(q_r)`` to ``target``."""
    robot, k = outputs.robot, outputs.n_platform_outputs
    y2 = ca.Function("y2", [robot.q_r], [ca.substitute(outputs.y[k:], robot.q_m, ca.DM.zeros(robot.n_platform))])
    best = None
    for seed in seeds:
        opti = ca.Opti()
        x = opti.variable(len(robot.arm.joint_names))
        opti.minimize(ca.sumsqr(y2(x) - target))
        opti.set_initial(x, seed)
        try:
            value = np.asarray(solve(opti, "nearest reachable", robot.name).value(y2(x))).ravel()
        except Exception:  # noqa: BLE001  a failed seed just does not count
            continue
        if best is None or np.linalg.norm(value - target) < np.linalg.norm(best - target):
            best = value
    return best


def start_configurations(outputs: OutputMap, y0, fixed: dict | None = None,
                         tol: float = 1e-9) -> np.ndarray:
    """Every configuration ``q0`` with ``y(q0) = y0``: one row per inverse-kinematics branch.

    The coordinates named in ``fixed`` (e.g. the heading ``{"theta": 0.3}``) are pinned, as
    are those ``y`` does not depend on (wheel angles, set to 0); the rest solve
    ``y(q) = y0`` by Newton's method on the SX graph from a grid of seeds over the
    coordinates in which ``y`` is periodic. Distinct solutions (periodic coordinates wrapped
    to (−π, π]) are the branches.

    Returns
    -------
    numpy.ndarray, shape (n_branches, nq)

    Raises
    ------
    UnreachableStartError
        No configuration reaches ``y0``; names the arm outputs and the nearest reachable value.
    """
    robot = outputs.robot
    y0 = as_vector("y0", y0, outputs.ny)
    free, values = _free_and_fixed(outputs, fixed or {})
    periodic = [i for i in free if _periodic(outputs, i)]
    x = ca.SX.sym("x", len(free))
    q = ca.SX.zeros(robot.nq)
    for i, v in values.items():
        q[i] = v
    for j, i in enumerate(free):
        q[i] = x[j]
    residual = ca.Function("residual", [x], [ca.substitute(outputs.y, robot.q, q) - y0])
    newton = ca.rootfinder("ik", "newton", residual, {"abstol": 1e-13, "max_iter": 60,
                                                       "error_on_fail": False})
    found = []
    grid = itertools.product(*[_SEEDS if i in periodic else (0.1,) for i in free])
    for seed in grid:
        try:
            sol = np.asarray(newton(np.array(seed))).ravel()
        except RuntimeError:
            continue
        if not (np.all(np.isfinite(sol)) and np.abs(np.asarray(residual(sol))).max() < tol):
            continue
        for j, i in enumerate(free):
            if i in periodic:
                sol[j] = np.pi - np.mod(np.pi - sol[j], 2 * np.pi)  # wrap to (−π, π]
        if not any(np.allclose(sol, other, atol=1e-6) for other in found):
            found.append(sol)
    if not found:
        k = outputs.n_platform_outputs
        arm_seeds = list(itertools.product(*[_SEEDS if robot.n_platform + j in periodic else (0.1,)
                                             for j in range(len(robot.arm.joint_names))]))
        closest = _nearest_reachable(outputs, y0[k:], arm_seeds)
        raise UnreachableStartError(outputs.labels[k:], y0[k:], closest if closest is not None
                                    else np.full(outputs.ny - k, np.nan), robot.name)
    Q = np.zeros((len(found), robot.nq))
    for i, v in values.items():
        Q[:, i] = v
    Q[:, free] = np.array(found)
    return Q[np.lexsort(Q.T[::-1])]


def polish_start(outputs: OutputMap, y0, q_approx, internal: str | None = None) -> np.ndarray:
    """The configuration on ``y(q) = y0`` nearest ``q_approx`` (an IPOPT solution) at its
    internal coordinate (default the heading), solved to machine precision by
    :func:`start_configurations`."""
    q_approx = np.asarray(q_approx, float)
    internal = internal or PerfectTracking(outputs).internal
    xi = outputs.robot.q_names.index(internal)
    theta = np.pi - np.mod(np.pi - q_approx[xi], 2 * np.pi)
    candidates = start_configurations(outputs, y0, {internal: theta})
    wrap = lambda d: np.abs(np.pi - np.mod(np.pi - d, 2 * np.pi))  # noqa: E731
    return candidates[np.argmin(wrap(candidates - q_approx).sum(axis=1))]


@dataclass(frozen=True, eq=False)
class StartChoice:
    """The chosen start on ``y_d(0)`` and every alternative the optimiser tried.

    Attributes
    ----------
    q0, z0 : numpy.ndarray
        Start configuration and auxiliary velocities (``z0 = Φ(q0)⁻¹ ẏ_d(0)``: no initial error).
    branch : int
        Row of :func:`start_configurations` the start was grown from.
    peak : float
        The criterion at the optimum: ``max_t max_j |u_j(t)| / u_max_j`` under perfect tracking
        (``j`` over the selected actuators).
    tried : list of (int, float, float)
        ``(branch, θ0 guess, peak)`` of every local solve (``inf`` when IPOPT failed).
    """

    q0: np.ndarray
    z0: np.ndarray
    branch: int
    peak: float
    tried: list


def choose_start(outputs: OutputMap, trajectory: DesiredTrajectory, t_final: float, u_max,
                 actuators=None, epsilon=1e-3, internal: str | None = None,
                 guesses=(0.0, np.pi), nodes: int = 40, substeps: int = 2) -> StartChoice:
    """The start on ``y_d(0)`` (branch and internal coordinate θ0) of least peak torque.

    ``y(q0) = y_d(0)`` fixes ``q0`` up to the inverse-kinematics branches and θ0; the margins
    do not depend on θ0, the torques do (through the heading's zero dynamics). For each
    branch and each θ0 in ``guesses`` IPOPT minimises ``s`` subject to ``|u_k| ≤ s u_max``
    at the nodes of the perfect-tracking motion (multiple shooting, as in
    :func:`~mm_casadi.optimize.plan_free_outputs`), the margins ``≥ ε`` keeping the branch;
    the best local optimum is returned. ``actuators`` (indices, default all) restricts the
    criterion, e.g. to the wheels when the arm's gravity load dominates every start alike.

    Raises
    ------
    UnreachableStartError
        ``y_d(0)`` is out of reach (names the outputs and the nearest reachable value).
    OptimizationError
        IPOPT failed from every guess.
    """
    robot = outputs.robot
    T = as_positive("t_final", t_final)
    u_max = as_vector("u_max", u_max, robot.nz)
    tracking = PerfectTracking(outputs, internal)
    internal = tracking.internal
    kept = list(tracking.kept)
    selected = list(range(robot.nz)) if actuators is None else [int(j) for j in actuators]
    yd0 = trajectory(0.0)
    branches = start_configurations(outputs, yd0[0], {internal: 0.0})
    t_nodes = np.linspace(0.0, T, nodes + 1)
    h = T / nodes
    t_stages = (t_nodes[:-1, None] + h * np.arange(2 * substeps + 1)[None, :] / (2 * substeps)).ravel()
    Y, Y_dot, Y_ddot = trajectory(t_nodes)
    Y_dot_stages = trajectory(t_stages)[1]
    inputs, margins = tracking.inputs.map(nodes + 1), tracking.margins.map(nodes + 1)
    # one NLP for every branch and heading guess (only the margins' signs and the guess differ):
    # IPOPT's expanded derivatives are built once
    opti = ca.Opti()
    X = opti.variable(len(kept), nodes + 1)
    s = opti.variable()
    signs = opti.parameter(len(tracking.margin_names))
    Q = tracking.embed(X)
    tracking.shoot(opti, X, ca.DM(Y.T), np.full(nodes, h), ca.DM(Y_dot_stages.T), substeps)
    opti.subject_to(ca.vec(signs * margins(Q) - epsilon) >= 0)
    U = (inputs(Q, ca.DM(Y_dot.T), ca.DM(Y_ddot.T))[2] / ca.DM(u_max))[selected, :]
    opti.subject_to(opti.bounded(-s, ca.vec(U), s))
    opti.minimize(s)
    best, tried, last_error = None, [], None
    for b, q_branch in enumerate(branches):
        opti.set_value(signs, np.sign(np.asarray(tracking.margins(q_branch)).ravel()))
        for theta_guess in guesses:
            q_guess = start_configurations(outputs, yd0[0], {internal: theta_guess})
            q_guess = q_guess[np.argmin(np.abs(q_guess[:, robot.n_platform:] - q_branch[robot.n_platform:]).sum(1))]
            Q_guess = tracking.integrate(trajectory, q_guess, t_nodes, substeps)
            opti.set_initial(X, Q_guess[:, kept].T)
            opti.set_initial(opti.lam_g, 0.0)  # no warm start from the previous guess
            U_guess = np.asarray(inputs(Q_guess.T, Y_dot.T, Y_ddot.T)[2]) / u_max[:, None]
            opti.set_initial(s, float(np.abs(U_guess[selected]).max()))
            try:
                sol = solve(opti, "start", robot.name)
            except OptimizationError as exc:
                tried.append((b, float(theta_guess), np.inf))
                last_error = exc
                continue
            tried.append((b, float(theta_guess), float(sol.value(s))))
            if best is None or tried[-1][2] < best[2]:
                best = (b, tracking.embed(np.asarray(sol.value(X))[:, 0][None, :])[0], tried[-1][2])
    if best is None:
        raise last_error
    b, q0, peak = best
    q0 = polish_start(outputs, yd0[0], q0, internal)
    z0 = np.asarray(tracking.inputs(q0, yd0[1], yd0[2])[0]).ravel()
    return StartChoice(q0=q0, z0=z0, branch=b, peak=peak, tried=tried)
