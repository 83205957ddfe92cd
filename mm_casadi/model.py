"""The mobile manipulator: Lagrange–d'Alembert dynamics (4–5), reduced model (6–7), Properties 1–2."""
from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import casadi as ca
import numpy as np

from .arms import Arm
from .bodies import kinetic_energy, potential_energy
from .errors import ModelError
from .parameters import RobotParameters
from .platforms import Platform

__all__ = ["MobileManipulator", "Dynamics", "build_model",
           "coriolis_matrix", "correction_C_K", "random_states", "preliminary_feedback", "time_derivative",
           "spd_solve"]


def time_derivative(matrix: ca.SX, q: ca.SX, qdot) -> ca.SX:
    """``d/dt matrix(q)`` along ``q̇ = qdot`` (directional derivative, same shape)."""
    rows, cols = matrix.shape
    return ca.reshape(ca.jtimes(ca.vec(matrix), q, qdot), rows, cols)


def spd_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """``A⁻¹ b`` for a symmetric positive definite SX matrix by LDLᵀ without pivoting.

    Stable for SPD matrices (Property 1: ``Q*`` is one), exploits structural zeros and needs
    no square roots: far fewer operations than a symbolic QR ``solve``.
    """
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    D, inv_D = [None] * n, [None] * n
    dot = lambda i, j, upto: sum((L[i][k] * L[j][k] * D[k] for k in range(upto)), ca.SX(0))  # noqa: E731
    for j in range(n):
        D[j] = A[j, j] - dot(j, j, j)
        inv_D[j] = 1 / D[j]
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - dot(i, j, j)) * inv_D[j]
    y = [None] * n
    for i in range(n):  # L y = b
        y[i] = b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
    x = [None] * n
    for i in reversed(range(n)):  # D Lᵀ x = y
        x[i] = y[i] * inv_D[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
    return ca.vertcat(*x)


def coriolis_matrix(M: ca.SX, q: ca.SX, qdot: ca.SX, factorisation: str = "christoffel") -> ca.SX:
    """A matrix ``C(q, q̇)`` with ``C q̇`` the Coriolis/centrifugal vector of inertia ``M(q)``.

    Parameters
    ----------
    factorisation : {"christoffel", "jacobian"}
        ``"christoffel"`` (the package's choice): ``C = ½(Ṁ + J − Jᵀ)`` with
        ``J = ∂(M q̇)/∂q``, for which ``Ṁ − 2C`` is skew-symmetric. ``"jacobian"``:
        ``C = Ṁ − ½ Jᵀ``, the same vector ``C q̇`` but no skew-symmetry; it exists to show
        that Property 2 depends on the factorisation.
    """
    M_dot = time_derivative(M, q, qdot)
    J = ca.jacobian(ca.mtimes(M, qdot), q)
    if factorisation == "christoffel":
        return 0.5 * (M_dot + J - J.T)
    if factorisation == "jacobian":
        return M_dot - 0.5 * J.T
    raise ValueError(f"factorisation must be 'christoffel' or 'jacobian', got {factorisation!r}")


def correction_C_K(Q_star: ca.SX, C_star: ca.SX, q: ca.SX, qdot) -> ca.SX:
    """Property 2's correction: ``C_K = ½ dQ*/dt − ½ (C* + C*ᵀ)``, so that (8) holds.

    With it ``(C* + C_K) + (C* + C_K)ᵀ = dQ*/dt`` for any factorisation ``C*``; for the
    Christoffel factorisation it is zero.
    """
    return 0.5 * time_derivative(Q_star, q, qdot) - 0.5 * (C_star + C_star.T)


def preliminary_feedback(B_star, C_K, z, v):
    """Property 2's preliminary feedback ``u = −(B*)⁻¹ C_K z + v``.

    Substituted into (7) it gives ``Q* ż + (C* + C_K) z + D* = B* v``: a model in the new
    input ``v`` whose Coriolis matrix ``C* + C_K`` satisfies (8).
    """
    return v - ca.solve(B_star, ca.mtimes(C_K, z))


@dataclass(frozen=True, eq=False)
class Dynamics:
    """CasADi Functions of the model (names ``<model>_<key>``).

    ``A(q)`` 3×n constraint matrix on q̇, ``G(q)`` n×nz with ``q̇ = G z``, ``M(q)``, ``C(q, qdot)``
    (Christoffel), ``D(q)``, ``B(q)`` of the full model (4–5); ``Q_star(q)``, ``C_star(q, z)``,
    ``D_star(q)``, ``B_star(q)``, ``C_K(q, z)`` of the reduced model (7);
    ``preliminary_feedback(q, z, v) -> u`` of Property 2; ``forward(q, z, u) ->
    (qdot, zdot)``; ``energy(q, z)`` [J]; ``inverse(q, z, zdot) -> u``, the torques that
    produce ``zdot``, from the Lagrangian without forming ``M`` (the fast form).
    """

    A: ca.Function
    G: ca.Function
    M: ca.Function
    C: ca.Function
    D: ca.Function
    B: ca.Function
    Q_star: ca.Function
    C_star: ca.Function
    D_star: ca.Function
    B_star: ca.Function
    C_K: ca.Function
    preliminary_feedback: ca.Function
    forward: ca.Function
    energy: ca.Function
    inverse: ca.Function


@dataclass(frozen=True, eq=False)
class MobileManipulator:
    """A nonholonomic mobile manipulator as SX graphs; build it with :func:`build_model`.

    Attributes
    ----------
    name : str
        Model name, prefix of every generated symbol and file.
    params : RobotParameters or None
        The paper's parameter record it was built from (``None`` for any other robot).
    gravity : float
        Gravitational acceleration [m/s^2] the model was built with.
    platform, arm : Platform, Arm
        The two subsystems.
    q, z, u : casadi.SX
        Symbols: generalised coordinates (nq), auxiliary velocities ``z = (η, q̇_r)`` (nz),
        inputs (nz).
    G_f : casadi.SX
        ``diag(G(q_m), I)`` as an expression of ``q``: ``q̇ = G_f z``.
    expr : SimpleNamespace
        The SX expressions behind :attr:`dynamics` (``M``, ``Q_star``, ``C_star``, ...).
    dynamics : Dynamics
        CasADi Functions of the model.
    """

    name: str
    params: RobotParameters | None
    gravity: float
    platform: Platform
    arm: Arm
    q: ca.SX
    z: ca.SX
    u: ca.SX
    G_f: ca.SX
    expr: SimpleNamespace = field(repr=False)
    dynamics: Dynamics = field(repr=False)

    @property
    def nq(self) -> int:
        return self.q.numel()

    @property
    def nz(self) -> int:
        return self.z.numel()

    @property
    def n_platform(self) -> int:
        """Number of platform coordinates n (q_m = q[:n])."""
        return len(self.platform.coordinate_names)

    @property
    def q_names(self) -> tuple:
        return tuple(self.platform.coordinate_names) + tuple(self.arm.joint_names)

    @property
    def z_names(self) -> tuple:
        return tuple(self.platform.auxiliary_names) + tuple("d" + n for n in self.arm.joint_names)

    @property
    def u_names(self) -> tuple:
        return tuple(self.platform.input_names) + tuple(self.arm.input_names)

    @property
    def q_m(self) -> ca.SX:
        return self.q[: self.n_platform]

    @property
    def q_r(self) -> ca.SX:
        return self.q[self.n_platform:]

    def end_effector_local(self) -> ca.SX:
        """End-effector ``(x_p, y_p, z_p)`` in the platform frame [m], an SX of ``q``."""
        return self.arm.end_effector_local(self.q_r)

    def end_effector_world(self) -> ca.SX:
        """End-effector ``(X, Y, Z)`` in the world frame [m], an SX of ``q``."""
        return self.arm.end_effector_world(self.q_r, *self.platform.frame(self.q_m))


def random_states(arm, n_platform: int, nz: int, count: int, seed: int = 0):
    """``count`` random ``(q, z, ż)``: angles on [−π, π], prismatic joints within their limits
    (±0.3 m when unlimited), velocities ~ N(0, 1)."""
    rng = np.random.default_rng(seed)
    limits = np.where(np.isfinite(arm.joint_limits), arm.joint_limits, [[-np.pi, np.pi]])
    for k, kind in enumerate(arm.joint_types):
        if kind == "prismatic" and not np.all(np.isfinite(arm.joint_limits[k])):
            limits[k] = (-0.3, 0.3)
    for _ in range(count):
        q = np.r_[rng.uniform(-np.pi, np.pi, n_platform), rng.uniform(limits[:, 0], limits[:, 1])]
        yield q, rng.normal(size=nz), rng.normal(size=nz)


def _verify_reduced_model(name, platform, arm, q, z, zdot, Q_star, u_inverse) -> None:
    """Refuse a model whose inertia is singular, or whose platform declares an invariant
    coordinate that the reduced dynamics do depend on (checked at random states).

    Raises
    ------
    ModelError
        Naming the auxiliary velocity without inertia, or the coordinate that is not invariant.
    """
    n = len(platform.coordinate_names)
    terms = ca.Function("reduced_terms", [q, z, zdot], [Q_star, u_inverse])
    z_names = tuple(platform.auxiliary_names) + tuple("d" + j for j in arm.joint_names)
    rng = np.random.default_rng(1)
    for q0, z0, w0 in random_states(arm, n, z.numel(), 3):
        Q0, u0 = (np.asarray(v, dtype=float) for v in terms(q0, z0, w0))
        eigenvalues, vectors = np.linalg.eigh(0.5 * (Q0 + Q0.T))
        if not eigenvalues[0] > 1e-9 * max(eigenvalues[-1], 1e-300):
            weakest = z_names[int(np.argmax(np.abs(vectors[:, 0])))]
            raise ModelError(f"{name}: the inertia matrix Q* is singular (smallest eigenvalue "
                             f"{eigenvalues[0]:.3g}): no mass or inertia moves with {weakest!r}; "
                             "give the links it moves a mass or an inertia about its axis")
        for i in platform.invariant_coordinates:
            q1 = q0.copy()
            q1[i] = rng.uniform(-np.pi, np.pi)
            Q1, u1 = (np.asarray(v, dtype=float) for v in terms(q1, z0, w0))
            scale = 1e-9 * (1 + np.abs(Q0).max() + np.abs(u0).max())
            if np.abs(Q1 - Q0).max() > scale or np.abs(u1 - u0).max() > scale:
                raise ModelError(f"{name}: the platform declares {platform.coordinate_names[i]!r} "
                                 "invariant, but the reduced dynamics depend on it; remove it from "
                                 "invariant_coordinates")


def build_model(name: str, platform: Platform, arm: Arm, gravity: float,
                params: RobotParameters | None = None, parameters=()) -> MobileManipulator:
    """Derive the full and reduced dynamics of ``arm`` on ``platform`` from the Lagrangian.

    ``M = ∂²T/∂q̇²``, ``C`` Christoffel, ``D = ∂V/∂q``; the reduced model (7) is
    ``Q* = G_fᵀ M G_f``, ``C* = G_fᵀ (C G_f + M Ġ_f)``, ``D* = G_fᵀ D``, ``B* = G_fᵀ B`` with
    ``G_f = diag(G, I)``. This keeps the term ``Q21 Ġ η`` that eq. (6) as printed drops.

    Parameters
    ----------
    name : str
        A C identifier; generated code is prefixed with it.
    gravity : float
        Gravitational acceleration [m/s^2].
    parameters : sequence of (casadi.SX, float)
        Symbols the bodies hold instead of numbers (runtime parameters, e.g. a payload mass)
        with nominal values: the model is verified at those, and its Functions keep the
        symbols free (bind them, e.g. by ``ca.substitute``, before evaluating numerically).

    Raises
    ------
    ModelError
        The inertia matrix is singular (a joint moves no mass), or the platform declares an
        invariant coordinate that the reduced dynamics depend on.
    """
    if not name.isidentifier():
        raise ValueError(f"model name must be a C identifier, got {name!r}")
    if isinstance(gravity, bool) or not isinstance(gravity, (int, float, np.floating)) \
            or not (np.isfinite(gravity) and gravity >= 0):
        raise ValueError(f"{name}: gravity must be a finite number >= 0 [m/s^2], got {gravity!r}")
    n, p = len(platform.coordinate_names), len(arm.joint_names)
    m = len(platform.auxiliary_names)
    q = ca.SX.sym("q", n + p)
    qdot = ca.SX.sym("qdot", n + p)
    qddot = ca.SX.sym("qddot", n + p)
    z = ca.SX.sym("z", m + p)
    zdot = ca.SX.sym("zdot", m + p)
    u = ca.SX.sym("u", m + p)
    q_m, q_r = q[:n], q[n:]

    A = ca.horzcat(platform.constraint_matrix(q_m), ca.SX.zeros(n - m, p))
    G_f = ca.diagcat(platform.kinematics_matrix(q_m), ca.SX.eye(p))
    B = ca.diagcat(platform.input_matrix(q_m), ca.SX.eye(p))

    bodies = platform.bodies(q_m) + arm.bodies(q_r, *platform.frame(q_m))
    T = kinetic_energy(bodies, q, qdot)
    V = potential_energy(bodies, gravity)
    M = ca.hessian(T, qdot)[0]
    C = coriolis_matrix(M, q, qdot)
    D = ca.gradient(V, q)

    qdot_z = ca.mtimes(G_f, z)
    G_f_dot = time_derivative(G_f, q, qdot_z)
    T_z = ca.substitute(T, qdot, qdot_z)
    Q_star = ca.hessian(T_z, z)[0]  # = G_fᵀ M G_f, without forming M
    C_star = ca.mtimes(G_f.T, ca.mtimes(ca.substitute(C, qdot, qdot_z), G_f) + ca.mtimes(M, G_f_dot))
    D_star = ca.mtimes(G_f.T, D)
    B_star = ca.mtimes(G_f.T, B)
    C_K = correction_C_K(Q_star, C_star, q, qdot_z)
    energy = T_z + V

    # Inverse dynamics τ = d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q by AD, then u = (B*)⁻¹ G_fᵀ τ.
    dT_dqdot = ca.gradient(T, qdot)
    tau = (ca.jtimes(dT_dqdot, q, qdot) + ca.jtimes(dT_dqdot, qdot, qddot)
           - ca.gradient(T, q) + D)
    qddot_z = ca.mtimes(G_f, zdot) + ca.mtimes(G_f_dot, z)
    tau_z = ca.substitute(ca.substitute(tau, qddot, qddot_z), qdot, qdot_z)
    u_inverse = ca.solve(B_star, ca.mtimes(G_f.T, tau_z))

    # The reduced model does not depend on the platform's invariant coordinates: evaluate it
    # there at 0, which folds their sin/cos away (tests compare with the full model at random q).
    nominal = ca.substitute([Q_star, u_inverse], [s for s, _ in parameters], [ca.SX(v) for _, v in parameters]) \
        if parameters else [Q_star, u_inverse]
    _verify_reduced_model(name, platform, arm, q, z, zdot, *nominal)
    invariant = [q[i] for i in platform.invariant_coordinates]
    if invariant:
        Q_star, C_star, D_star, B_star, C_K, u_inverse = ca.substitute(
            [Q_star, C_star, D_star, B_star, C_K, u_inverse], invariant, [ca.SX(0)] * len(invariant))
    # Forward dynamics: the bias C* z + D* is B* u_inverse(q, z, ż = 0), by the same AD.
    bias = ca.mtimes(B_star, ca.substitute(u_inverse, zdot, ca.SX.zeros(zdot.shape)))
    zdot_forward = spd_solve(Q_star, ca.mtimes(B_star, u) - bias)

    options = {"cse": True, "allow_free": bool(parameters)}  # free symbols only for symbolic parameters

    def fn(key, inputs, outputs, in_names, out_names):
        return ca.Function(f"{name}_{key}", inputs, outputs, in_names, out_names, options)

    dynamics = Dynamics(
        A=fn("A", [q], [A], ["q"], ["A"]),
        G=fn("G", [q], [G_f], ["q"], ["G"]),
        M=fn("M", [q], [M], ["q"], ["M"]),
        C=fn("C", [q, qdot], [C], ["q", "qdot"], ["C"]),
        D=fn("D", [q], [D], ["q"], ["D"]),
        B=fn("B", [q], [B], ["q"], ["B"]),
        Q_star=fn("Q_star", [q], [Q_star], ["q"], ["Q_star"]),
        C_star=fn("C_star", [q, z], [C_star], ["q", "z"], ["C_star"]),
        D_star=fn("D_star", [q], [D_star], ["q"], ["D_star"]),
        B_star=fn("B_star", [q], [B_star], ["q"], ["B_star"]),
        C_K=fn("C_K", [q, z], [C_K], ["q", "z"], ["C_K"]),
        preliminary_feedback=fn("preliminary_feedback", [q, z, u], [preliminary_feedback(B_star, C_K, z, u)],
                                ["q", "z", "v"], ["u"]),
        forward=fn("forward", [q, z, u], [qdot_z, zdot_forward], ["q", "z", "u"], ["qdot", "zdot"]),
        energy=fn("energy", [q, z], [energy], ["q", "z"], ["energy"]),
        inverse=fn("inverse", [q, z, zdot], [u_inverse], ["q", "z", "zdot"], ["u"]),
    )
    expr = SimpleNamespace(qdot=qdot, A=A, B=B, M=M, C=C, D=D, T=T, V=V, Q_star=Q_star,
                           C_star=C_star, D_star=D_star, B_star=B_star, C_K=C_K,
                           zdot_forward=zdot_forward, G_f_dot=G_f_dot, energy=energy)
    return MobileManipulator(name=name, params=params, gravity=float(gravity), platform=platform, arm=arm, q=q, z=z,
                             u=u, G_f=G_f, expr=expr, dynamics=dynamics)
