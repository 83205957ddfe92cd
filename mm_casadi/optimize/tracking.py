"""Motion under perfect output tracking: q̇ = G_f Φ⁻¹ ẏ, the inputs it takes, and the margins ε bounds."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..outputs import OutputMap

__all__ = ["PerfectTracking", "regularity_margins", "margins_of_Phi"]


def regularity_margins(outputs: OutputMap) -> tuple:
    """The margins the optimisers keep away from zero: ``(names, Function q -> (k,))``.

    The regularity policy's margins of ``outputs`` (:attr:`OutputMap.conditions`, in physical
    units: for the paper's robot the end-effector's distance from the wheel axle and the arm's
    geometric-mean lever arm, both in m), signed and at rest (``z = 0``). A continuous regular
    motion cannot change their signs, so ``sign · margin ≥ ε`` is a smooth constraint. This is
    the one place that says what ε bounds.
    """
    robot = outputs.robot
    conditions = outputs.functions["conditions"]
    return (outputs.condition_names,
            ca.Function(f"{robot.name}_opt_margins", [robot.q],
                        [conditions(robot.q, ca.DM.zeros(robot.nz))], ["q"], ["margins"]))


def margins_of_Phi(outputs: OutputMap, Phi):
    """The margins of :func:`regularity_margins` for another ``Φ`` (SX/MX), e.g. one that
    depends on a design parameter: the platform's and the arm's own ``regularity_margin`` of its
    diagonal blocks, in the form (world point or not, position outputs or not) that reproduces
    ``outputs``' margins.

    Raises
    ------
    ValueError
        ``outputs`` has conditions beyond the platform's and the arm's (angle outputs).
    """
    robot, m = outputs.robot, outputs.n_platform_outputs
    if outputs.condition_names != ("platform", "arm"):
        raise ValueError(f"margins_of_Phi covers the platform and arm conditions, not {outputs.condition_names}")

    def form(Phi_, world_point, positions):
        det_m, det_r = ca.det(Phi_[:m, :m]), ca.det(Phi_[m:, m:])
        return ca.vertcat(robot.platform.regularity_margin(det_m, world_point)[0],
                          robot.arm.regularity_margin(Phi_[m:, m:], det_r, positions)[0])

    probe = np.random.default_rng(1).uniform(-2, 2, (robot.nq, 3))
    reference = np.asarray(regularity_margins(outputs)[1].map(3)(probe))
    for flags in ((True, True), (True, False), (False, True), (False, False)):
        trial = ca.Function("trial", [robot.q], [form(outputs.Phi, *flags)]).map(3)(probe)
        if np.allclose(np.asarray(trial), reference, rtol=1e-9, atol=1e-12):
            return form(Phi, *flags)
    raise ValueError(f"{robot.name}: no form of the platform's and arm's margins reproduces {outputs.name!r}")


@dataclass(frozen=True, eq=False)
class PerfectTracking:
    """The robot's motion when its outputs follow ``y(t)`` exactly, on the model's SX graphs.

    With ``ẏ = Φ(q) z`` and ``q̇ = G_f(q) z``, tracking ``y(t)`` exactly means
    ``z = Φ⁻¹ ẏ``, so ``q̇ = G_f Φ⁻¹ ẏ(t)``: an ODE whose solution from ``y(q0) = y(0)`` keeps
    ``y(q(t)) = y(t)``. Its part outside the outputs is the zero dynamics (for the paper's
    robot, the heading θ). Then ``ż = Φ⁻¹(ÿ − Φ̇ z)`` and the inputs are the inverse dynamics
    ``u(q, z, ż)`` — what the decoupling controller applies on an exact model.

    With one internal coordinate ξ left once ``y(q) = y(t)`` fixes the rest (``internal``,
    the heading θ for the paper's robot), the zero dynamics' local rate is
    ``λ = ∂ξ̇/∂ξ`` at fixed ``y``, i.e. ``(∂q̇_ξ/∂q) n`` with ``(∂y/∂q) n = 0``, ``n_ξ = 1``:
    positive where nearby headings diverge (the end-effector trails the axle in the
    direction of travel).

    Parameters
    ----------
    outputs : OutputMap
    internal : str, optional
        Name of the internal coordinate ξ; by default the platform's heading.

    Attributes
    ----------
    rates : casadi.Function
        ``(q, y_dot) -> (q_dot, rate)``, ``rate`` the zero dynamics' λ [1/s].
    inputs : casadi.Function
        ``(q, y_dot, y_ddot) -> (z, z_dot, u)``.
    margins : casadi.Function
        ``q -> margins`` (see :func:`regularity_margins`); ``margin_names`` their names.
    kept : tuple of int
        Coordinates any of these depend on; the others (wheel angles) are left out of NLPs.
    """

    outputs: OutputMap
    internal: str | None = None
    rates: ca.Function = field(init=False, repr=False)
    inputs: ca.Function = field(init=False, repr=False)
    margins: ca.Function = field(init=False, repr=False)
    margin_names: tuple = field(init=False)
    kept: tuple = field(init=False)

    def __post_init__(self):
        out, robot = self.outputs, self.outputs.robot
        if self.internal is None and robot.platform.heading_index is not None:
            object.__setattr__(self, "internal", robot.q_names[robot.platform.heading_index])
        q, z = robot.q, robot.z
        y_dot, y_ddot = ca.SX.sym("y_dot", out.ny), ca.SX.sym("y_ddot", out.ny)
        z_of = out.solve_Phi(y_dot)
        z_dot = out.solve_Phi(y_ddot - ca.substitute(out.Phi_dot_z, z, z_of))
        u = robot.dynamics.inverse(q, z_of, z_dot)
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        name = robot.name
        q_dot = ca.mtimes(robot.G_f, z_of)
        names, margins = regularity_margins(out)
        used = ca.vertcat(q_dot, u, margins(q), out.y)
        kept = tuple(i for i in range(robot.nq) if ca.depends_on(used, q[i]))
        if self.internal not in robot.q_names or len(kept) != out.ny + 1:
            raise ValueError(f"{robot.name}: perfect tracking leaves {len(kept) - out.ny} internal "
                             f"coordinates; need exactly one, named by internal={self.internal!r}")
        xi = robot.q_names.index(self.internal)
        rest = [i for i in kept if i != xi]
        C = ca.jacobian(out.y, q)
        n_rest = ca.solve(C[:, rest], -C[:, xi])
        rate = ca.mtimes(ca.jacobian(q_dot[xi], q)[:, rest], n_rest) + ca.jacobian(q_dot[xi], q[xi])
        set_("rates", ca.Function(f"{name}_tracking_rates", [q, y_dot], [q_dot, rate],
                                  ["q", "y_dot"], ["q_dot", "rate"], {"cse": True}))
        set_("inputs", ca.Function(f"{name}_tracking_inputs", [q, y_dot, y_ddot], [z_of, z_dot, u],
                                   ["q", "y_dot", "y_ddot"], ["z", "z_dot", "u"], {"cse": True}))
        set_("margins", margins)
        set_("margin_names", names)
        set_("kept", kept)

    @property
    def robot(self):
        return self.outputs.robot

    def embed(self, x):
        """Full configurations from the kept coordinates ``x`` (SX/MX column, or rows (N, k)):
        the left-out ones are 0."""
        if isinstance(x, (ca.SX, ca.MX)):
            q = type(x).zeros(self.robot.nq, x.shape[1])
            for j, i in enumerate(self.kept):
                q[i, :] = x[j, :]
            return q
        x = np.atleast_2d(x)
        q = np.zeros((x.shape[0], self.robot.nq))
        q[:, list(self.kept)] = x
        return q

    def rk4(self, substeps: int = 1, kept_only: bool = False) -> ca.Function:
        """``(q, h, Y_dot) -> (q_next, q_steps)``: ``substeps`` RK4 steps of length ``h/substeps``
        (``q_steps``, n × substeps, the state after each of them).

        ``Y_dot`` (ny × (2·substeps + 1)) holds ``ẏ`` at the step's times
        ``t0 + j h / (2 substeps)``, j = 0 … 2·substeps: the stage values RK4 needs. With
        ``kept_only`` the state is ``q`` restricted to :attr:`kept`.
        """
        ny = self.outputs.ny
        n = len(self.kept) if kept_only else self.robot.nq
        q, h = ca.SX.sym("q", n), ca.SX.sym("h")
        Y = ca.SX.sym("Y_dot", ny, 2 * substeps + 1)
        select = list(self.kept) if kept_only else list(range(self.robot.nq))
        f = lambda x, y_dot: self.rates(self.embed(x) if kept_only else x, y_dot)[0][select]  # noqa: E731
        x, dt, states = q, h / substeps, []
        for s in range(substeps):
            a, m, b = Y[:, 2 * s], Y[:, 2 * s + 1], Y[:, 2 * s + 2]
            k1 = f(x, a)
            k2 = f(x + dt / 2 * k1, m)
            k3 = f(x + dt / 2 * k2, m)
            k4 = f(x + dt * k3, b)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            states.append(x)
        return ca.Function(f"{self.robot.name}_tracking_rk4", [q, h, Y], [x, ca.horzcat(*states)],
                           ["q", "h", "Y_dot"], ["q_next", "q_steps"], {"cse": True})

    def shoot(self, opti: ca.Opti, X, Y, h, Y_dot_stages, substeps: int):
        """Constrain ``X`` (kept coordinates × (N + 1) nodes) to the motion along outputs ``Y``.

        Consistent multiple shooting: ``y(q_k) = Y_k`` at every node (the outputs, exactly)
        and one RK4 interval of ``substeps`` steps for the internal coordinate ξ,
        ``ξ_{k+1} = RK4(q_k)_ξ`` (the zero dynamics), so integration errors never reach the
        arm's configuration. ``h`` (N) are the interval lengths and ``Y_dot_stages``
        (ny × N(2·substeps + 1)) holds ``ẏ`` at each interval's RK4 stage times.

        Returns
        -------
        casadi.MX
            The states after every RK4 substep (kept × N·substeps), for path constraints
            between the nodes.
        """
        n = X.shape[1] - 1
        xi = self.kept.index(self.robot.q_names.index(self.internal))
        x_next, x_steps = self.rk4(substeps, kept_only=True).map(n)(X[:, :-1], ca.DM(h).T, Y_dot_stages)
        opti.subject_to(X[xi, 1:] == x_next[xi, :])
        opti.subject_to(ca.vec(self.outputs.functions["y"].map(n + 1)(self.embed(X)) - Y) == 0)
        return x_steps

    def integrate(self, trajectory, q0, times, substeps: int = 4) -> np.ndarray:
        """Configurations ``q(t_k)`` (N, nq) along ``trajectory`` from ``q0`` by RK4 (numeric).

        ``trajectory`` is a :class:`~mm_casadi.DesiredTrajectory` of all ``ny`` outputs.
        """
        times = np.asarray(times, float)
        step = self.rk4(substeps)
        Q = [np.asarray(q0, float)]
        for t0, t1 in zip(times[:-1], times[1:]):
            stages = np.linspace(t0, t1, 2 * substeps + 1)
            Q.append(np.asarray(step(Q[-1], t1 - t0, trajectory(stages)[1].T)[0]).ravel())
        return np.array(Q)
