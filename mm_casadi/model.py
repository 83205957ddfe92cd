"""The mobile manipulator: Lagrange–d'Alembert dynamics (4–5), reduced model (6–7), Properties 1–2."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .arms import Arm
from .bodies import kinetic_energy, potential_energy
from .errors import ModelError
from .linalg import solve_block
from .parameters import RobotParameters
from .platforms import Platform

__all__ = ["MobileManipulator", "Dynamics", "Expressions", "build_model", "ROUTES",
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


_DYNAMICS_KEYS = ("A", "G", "M", "C", "D", "B", "Q_star", "C_star", "D_star", "B_star", "C_K",
                  "preliminary_feedback", "forward", "energy", "inverse")


class _Lazy:
    """Attributes built on first access from ``builders`` (``{key: () -> value}``), then kept."""

    _keys: tuple = ()

    def __init__(self, builders: dict):
        missing = set(self._keys) - set(builders)
        if missing:
            raise ValueError(f"{type(self).__name__}: no builder for {sorted(missing)}")
        object.__setattr__(self, "_builders", dict(builders))

    def __getattr__(self, key):
        builders = self.__dict__.get("_builders", {})
        if key not in builders:
            raise AttributeError(key)
        value = builders[key]()
        object.__setattr__(self, key, value)
        return value

    def __setattr__(self, key, value):
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self._builders))

    def keys(self) -> tuple:
        return tuple(self._builders)

    def mapped(self, function) -> "_Lazy":
        """The same kind of object whose every attribute is ``function(attribute of this one)``,
        each still built on first access."""
        return type(self)({k: (lambda k=k: function(getattr(self, k))) for k in self._builders})


class Dynamics(_Lazy):
    """CasADi Functions of the model (names ``<model>_<key>``), each built on first access.

    ``A(q)`` 3×n constraint matrix on q̇, ``G(q)`` n×nz with ``q̇ = G z``, ``M(q)``, ``C(q, qdot)``
    (Christoffel), ``D(q)``, ``B(q)`` of the full model (4–5); ``Q_star(q)``, ``C_star(q, z)``,
    ``D_star(q)``, ``B_star(q)``, ``C_K(q, z)`` of the reduced model (7);
    ``preliminary_feedback(q, z, v) -> u`` of Property 2; ``forward(q, z, u) ->
    (qdot, zdot)``; ``energy(q, z)`` [J]; ``inverse(q, z, zdot) -> u``, the torques that
    produce ``zdot``, without forming ``M`` (the fast form; by the model's :attr:`route`).
    On the recursive route ``M``, ``C``, ``C_star`` and ``C_K`` (analysis only) come from the
    Lagrangian when first asked for, so building the model does not pay for them.
    """

    _keys = _DYNAMICS_KEYS


class Expressions(_Lazy):
    """The SX expressions behind :class:`Dynamics` (``M``, ``Q_star``, ``C_star``, ...), built on
    first access like the Functions."""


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
    expr : Expressions
        The SX expressions behind :attr:`dynamics` (``M``, ``Q_star``, ``C_star``, ...).
    dynamics : Dynamics
        CasADi Functions of the model.
    route : {"lagrangian", "recursive"}
        How the inverse dynamics, ``Q*`` and the plant's forward dynamics were built: by AD of
        the Lagrangian, or by Newton–Euler recursions (:mod:`mm_casadi.recursive`).
    route_sizes : dict
        The choice's record: SX operations of the inverse dynamics by each route that was
        built (``None`` when not built) and the reason for the choice.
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
    expr: Expressions = field(repr=False)
    dynamics: Dynamics = field(repr=False)
    route: str = "lagrangian"
    route_sizes: dict = field(default_factory=dict, repr=False)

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
    def q_units(self) -> tuple:
        """Unit of each coordinate: ``"m"`` for a position of the platform frame or a prismatic
        joint, ``"rad"`` otherwise."""
        origin, _ = self.platform.frame(self.q_m)
        return tuple("m" if ca.depends_on(origin, self.q[i]) else "rad" for i in range(self.n_platform)) + \
            tuple("m" if t == "prismatic" else "rad" for t in self.arm.joint_types)

    @property
    def z_units(self) -> tuple:
        """Unit of each auxiliary velocity: ``"m/s"`` when it moves a platform position
        (``q̇ = G z``), else ``"rad/s"``; an arm joint's rate in its joint's unit per second."""
        n, q_units = self.n_platform, self.q_units
        G = np.array(self.dynamics.G(np.random.default_rng(1).uniform(-1, 1, self.nq)))
        m = len(self.platform.auxiliary_names)
        return tuple("m/s" if any(G[j, i] != 0 and q_units[j] == "m" for j in range(n)) else "rad/s"
                     for i in range(m)) + tuple(f"{u}/s" for u in q_units[n:])

    @property
    def u_units(self) -> tuple:
        """Unit of each input: ``"N m"`` for a torque on an angle (a wheel, a revolute joint),
        ``"N"`` for a force on a position (a prismatic joint)."""
        q_units, B = self.q_units, np.array(self.dynamics.B(np.zeros(self.nq)))
        return tuple("N m" if q_units[int(np.flatnonzero(B[:, i])[0])] == "rad" else "N" for i in range(self.nz))

    @property
    def actuator_limits(self) -> np.ndarray:
        """``(nz,)`` limits ``|u_i|`` of every actuator in :attr:`u_names` order [N m or N]:
        the platform's, then the arm's (a URDF's ``effort``); inf where unlimited."""
        return np.r_[np.asarray(self.platform.effort_limits, dtype=float), self.arm.effort_limits]

    @property
    def velocity_limits(self) -> np.ndarray:
        """``(nz,)`` speed limits of the actuated joints, in :attr:`u_names` order [rad/s or m/s]
        (a URDF's ``velocity``); inf where unlimited."""
        return np.r_[np.asarray(self.platform.velocity_limits, dtype=float), self.arm.velocity_limits]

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


ROUTES = ("auto", "lagrangian", "recursive")


def _size(expressions, inputs) -> int:
    """SX operations of ``expressions`` after common-subexpression elimination."""
    return int(ca.Function("size", inputs, expressions, {"cse": True, "allow_free": True}).n_instructions())


def build_model(name: str, platform: Platform, arm: Arm, gravity: float,
                params: RobotParameters | None = None, parameters=(), route: str = "auto") -> MobileManipulator:
    """Derive the full and reduced dynamics of ``arm`` on ``platform``.

    ``M = ∂²T/∂q̇²``, ``C`` Christoffel, ``D = ∂V/∂q``; the reduced model (7) is
    ``Q* = G_fᵀ M G_f``, ``C* = G_fᵀ (C G_f + M Ġ_f)``, ``D* = G_fᵀ D``, ``B* = G_fᵀ B`` with
    ``G_f = diag(G, I)``. This keeps the term ``Q21 Ġ η`` that eq. (6) as printed drops.
    The inverse dynamics ``u = B*⁻¹ G_fᵀ τ(q, G_f z, G_f ż + Ġ_f z)`` (what the law compiles)
    and the plant's ``ż = Q*⁻¹(B* u − C* z − D*)`` come by one of two routes:

    - ``"lagrangian"``: ``τ`` by AD of the Lagrangian, ``Q*`` as the Hessian of ``T(q, G_f z)``;
    - ``"recursive"``: ``τ`` by Newton–Euler on the moving platform
      (:func:`mm_casadi.recursive.inverse_dynamics`), ``Q*`` by composite rigid bodies
      (:func:`mm_casadi.recursive.mass_matrix`), solved by LDLᵀ; ``M``, ``C``, ``C*``, ``C_K`` (analysis) built when first asked for.
    - ``"auto"`` (default): the recursive route for a :class:`~mm_casadi.arms.SerialArm` when
      its graph is the smaller, else the Lagrangian one. The Lagrangian graph is built to
      compare only while its kinetic energy alone is smaller than the whole recursive graph
      (its AD contains every operation of ``T``'s partials, so it cannot be smaller then).
      The record is :attr:`MobileManipulator.route_sizes`.

    Parameters
    ----------
    name : str
        A C identifier; generated code is prefixed with it.
    platform : Platform
        The nonholonomic platform (its coordinates come first in ``q``).
    arm : Arm
        The onboard arm (its joints follow).
    gravity : float
        Gravitational acceleration [m/s^2].
    parameters : sequence of (casadi.SX, float)
        Symbols the bodies hold instead of numbers (runtime parameters, e.g. a payload mass)
        with nominal values: the model is verified at those, and its Functions keep the
        symbols free (bind them, e.g. by ``ca.substitute``, before evaluating numerically).
        Either route takes them (the recursive one for link masses and payloads of a
        :class:`~mm_casadi.arms.SerialArm`).
    params : RobotParameters, optional
        The paper's parameter set, kept on the model for reports (None for other robots).
    route : {"auto", "lagrangian", "recursive"}
        The route of the inverse dynamics, as above.

    Raises
    ------
    ModelError
        The inertia matrix is singular (a joint moves no mass), the platform declares an
        invariant coordinate that the reduced dynamics depend on, or ``route="recursive"`` for
        an arm the recursion cannot walk.
    """
    from . import recursive as rc

    if not name.isidentifier():
        raise ValueError(f"model name must be a C identifier, got {name!r}")
    if isinstance(gravity, bool) or not isinstance(gravity, (int, float, np.floating)) \
            or not (np.isfinite(gravity) and gravity >= 0):
        raise ValueError(f"{name}: gravity must be a finite number >= 0 [m/s^2], got {gravity!r}")
    if route not in ROUTES:
        raise ValueError(f"route must be one of {ROUTES}, got {route!r}")
    walkable = rc.supports(arm)
    if route == "recursive" and not walkable:
        raise ModelError(f"{name}: the recursive route needs a SerialArm (with or without a payload), got "
                         f"{type(arm).__name__}")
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
    qdot_z = ca.mtimes(G_f, z)
    G_f_dot = time_derivative(G_f, q, qdot_z)
    qddot_z = ca.mtimes(G_f, zdot) + ca.mtimes(G_f_dot, z)
    B_star = ca.mtimes(G_f.T, B)
    bodies = platform.bodies(q_m) + arm.bodies(q_r, *platform.frame(q_m))
    V = potential_energy(bodies, gravity)
    D = ca.gradient(V, q)
    D_star = ca.mtimes(G_f.T, D)
    invariant = [q[i] for i in platform.invariant_coordinates]

    def fold(exprs):
        """The reduced terms at 0 in the platform's invariant coordinates (folds their sin/cos;
        invariance is verified below, and tests compare with the full model at random q)."""
        return ca.substitute(exprs, invariant, [ca.SX(0)] * len(invariant)) if invariant else exprs

    def kinetic():
        return kinetic_energy(bodies, q, qdot)

    def lagrangian_inverse(T):
        """``(u_inverse, Q*)`` by AD of the Lagrangian: ``τ = d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q``."""
        dT_dqdot = ca.gradient(T, qdot)
        tau = (ca.jtimes(dT_dqdot, q, qdot) + ca.jtimes(dT_dqdot, qdot, qddot) - ca.gradient(T, q) + D)
        tau_z = ca.substitute(ca.substitute(tau, qddot, qddot_z), qdot, qdot_z)
        Q_star = ca.hessian(ca.substitute(T, qdot, qdot_z), z)[0]  # = G_fᵀ M G_f, without forming M
        return ca.solve(B_star, ca.mtimes(G_f.T, tau_z)), Q_star

    sizes = {"lagrangian": None, "recursive": None, "reason": ""}
    if walkable and route != "lagrangian":
        tau_rec = rc.inverse_dynamics(platform, arm, gravity, q, qdot_z, qddot_z)
        u_rec = _solve_input(B_star, ca.mtimes(G_f.T, tau_rec), m)
        sizes["recursive"] = _size(fold([u_rec]), [q, z, zdot])
    T_cache = []
    if route == "auto" and walkable:
        T_cache.append(kinetic())
        T_size = _size(fold([T_cache[0]]), [q, qdot])
        if T_size >= sizes["recursive"]:
            chosen = "recursive"
            sizes["reason"] = (f"the kinetic energy alone ({T_size} operations) is larger than the whole "
                               f"recursive inverse dynamics ({sizes['recursive']}): Lagrangian not built")
        else:
            u_lag, Q_lag = lagrangian_inverse(T_cache[0])
            sizes["lagrangian"] = _size(fold([u_lag]), [q, z, zdot])
            chosen = "recursive" if sizes["recursive"] < sizes["lagrangian"] else "lagrangian"
            sizes["reason"] = f"the smaller inverse-dynamics graph ({chosen})"
    else:
        chosen = "recursive" if route == "recursive" else "lagrangian"
        sizes["reason"] = (f"route={route!r}" if route != "auto"
                           else f"{type(arm).__name__}: the recursion needs a SerialArm")

    if chosen == "recursive":
        u_inverse = u_rec
        Q_star = rc.mass_matrix(platform, arm, q, G_f)
    elif sizes["lagrangian"] is not None:
        u_inverse, Q_star = u_lag, Q_lag
    else:
        u_inverse, Q_star = lagrangian_inverse(T_cache[0] if T_cache else kinetic())
        if not parameters:
            sizes["lagrangian"] = _size(fold([u_inverse]), [q, z, zdot])

    nominal = ca.substitute([Q_star, u_inverse], [s for s, _ in parameters], [ca.SX(v) for _, v in parameters]) \
        if parameters else [Q_star, u_inverse]
    _verify_reduced_model(name, platform, arm, q, z, zdot, *nominal)
    Q_star_full = Q_star
    Q_star, D_star_f, B_star_f, u_inverse = fold([Q_star, D_star, B_star, u_inverse])
    # Forward dynamics: the bias C* z + D* is B* u_inverse(q, z, ż = 0), by the same route.
    bias = ca.mtimes(B_star_f, ca.substitute(u_inverse, zdot, ca.SX.zeros(zdot.shape)))
    zdot_forward = spd_solve(Q_star, ca.mtimes(B_star_f, u) - bias)

    options = {"cse": True, "allow_free": bool(parameters)}  # free symbols only for symbolic parameters

    def fn(key, inputs, outputs, in_names, out_names):
        return ca.Function(f"{name}_{key}", inputs, outputs, in_names, out_names, options)

    cache = {}

    def analysis():
        """The Lagrangian's matrices (M, C, C*, C_K, energy): eager on its route, lazy on the other."""
        if not cache:
            T = T_cache[0] if T_cache else kinetic()
            T_cache[:] = [T]
            M = ca.hessian(T, qdot)[0]
            C = coriolis_matrix(M, q, qdot)
            C_star = ca.mtimes(G_f.T, ca.mtimes(ca.substitute(C, qdot, qdot_z), G_f) + ca.mtimes(M, G_f_dot))
            C_K = correction_C_K(Q_star_full, C_star, q, qdot_z)
            C_star, C_K = fold([C_star, C_K])
            cache.update(M=M, C=C, T=T, C_star=C_star, C_K=C_K, energy=ca.substitute(T, qdot, qdot_z) + V)
        return cache

    exprs = {"qdot": lambda: qdot, "A": lambda: A, "B": lambda: B, "D": lambda: D, "V": lambda: V,
             "Q_star": lambda: Q_star, "D_star": lambda: D_star_f, "B_star": lambda: B_star_f,
             "zdot_forward": lambda: zdot_forward, "G_f_dot": lambda: G_f_dot}
    exprs.update({k: (lambda k=k: analysis()[k]) for k in ("M", "C", "T", "C_star", "C_K", "energy")})
    expr = Expressions(exprs)
    functions = {
        "A": lambda: fn("A", [q], [A], ["q"], ["A"]),
        "G": lambda: fn("G", [q], [G_f], ["q"], ["G"]),
        "M": lambda: fn("M", [q], [expr.M], ["q"], ["M"]),
        "C": lambda: fn("C", [q, qdot], [expr.C], ["q", "qdot"], ["C"]),
        "D": lambda: fn("D", [q], [D], ["q"], ["D"]),
        "B": lambda: fn("B", [q], [B], ["q"], ["B"]),
        "Q_star": lambda: fn("Q_star", [q], [Q_star], ["q"], ["Q_star"]),
        "C_star": lambda: fn("C_star", [q, z], [expr.C_star], ["q", "z"], ["C_star"]),
        "D_star": lambda: fn("D_star", [q], [D_star_f], ["q"], ["D_star"]),
        "B_star": lambda: fn("B_star", [q], [B_star_f], ["q"], ["B_star"]),
        "C_K": lambda: fn("C_K", [q, z], [expr.C_K], ["q", "z"], ["C_K"]),
        "preliminary_feedback": lambda: fn("preliminary_feedback", [q, z, u],
                                           [preliminary_feedback(B_star_f, expr.C_K, z, u)],
                                           ["q", "z", "v"], ["u"]),
        "forward": lambda: fn("forward", [q, z, u], [qdot_z, zdot_forward], ["q", "z", "u"], ["qdot", "zdot"]),
        "energy": lambda: fn("energy", [q, z], [expr.energy], ["q", "z"], ["energy"]),
        "inverse": lambda: fn("inverse", [q, z, zdot], [u_inverse], ["q", "z", "zdot"], ["u"]),
    }
    dynamics = Dynamics(functions)
    if chosen == "lagrangian":  # its route builds everything at once, as before
        analysis()
    return MobileManipulator(name=name, params=params, gravity=float(gravity), platform=platform, arm=arm,
                             q=q, z=z, u=u, G_f=G_f, expr=expr, dynamics=dynamics, route=chosen,
                             route_sizes=sizes)


def _solve_input(B_star: ca.SX, rhs: ca.SX, m: int) -> ca.SX:
    """``(B*)⁻¹ rhs`` for ``B* = G_fᵀ B = diag(Gᵀ B_m, I)``: the platform block by cofactors."""
    x_m = solve_block(B_star[:m, :m], rhs[:m])[0] if m <= 3 else ca.solve(B_star[:m, :m], rhs[:m])
    return ca.vertcat(x_m, rhs[m:])
