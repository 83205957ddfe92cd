"""Section 3 as a general tool: Lie derivatives, relative degrees (11), the linearising law (13),
and the structure of an output choice (which input reaches which output at which order)."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["AffineSystem", "lie_derivative", "relative_degrees", "decoupling_matrix",
           "linearising_law", "mobile_manipulator_system", "inner_loop_system", "input_orders",
           "Decouplability", "decouplability", "generic_states"]


@dataclass(frozen=True, eq=False)
class AffineSystem:
    """``ẋ = f(x) + g(x) u``, ``y = h(x)`` as CasADi SX expressions (eqs. 9–10).

    Attributes
    ----------
    x : casadi.SX
        State symbol (n).
    f : casadi.SX
        Drift (n).
    g : casadi.SX
        Input matrix (n × m), column i is the field ``g_i``.
    h : casadi.SX
        Outputs (p).
    """

    x: ca.SX
    f: ca.SX
    g: ca.SX
    h: ca.SX

    def __post_init__(self):
        n = self.x.numel()
        if self.f.shape != (n, 1) or self.g.size1() != n or self.h.size2() != 1:
            raise ValueError(f"need f ({n}×1), g ({n}×m), h (p×1); got {self.f.shape}, "
                             f"{self.g.shape}, {self.h.shape}")


def lie_derivative(h: ca.SX, field: ca.SX, x: ca.SX) -> ca.SX:
    """``L_field h = (∂h/∂x) field``; with an n×m ``field`` the result is p×m (row i: L_g h_i)."""
    return ca.mtimes(ca.jacobian(h, x), field)


def _vanishes(expr: ca.SX, x: ca.SX, samples, tol: float) -> bool:
    """True when ``expr`` is structurally zero, or numerically below ``tol`` at every sample."""
    if expr.nnz() == 0 or all(expr[k].is_zero() for k in range(expr.numel())):
        return True
    if samples is None:
        return False
    f = ca.Function("probe", [x], [ca.densify(expr)])
    return all(np.abs(np.asarray(f(s))).max() <= tol for s in samples)


def relative_degrees(system: AffineSystem, samples=None, max_order: int = 10, tol: float = 1e-10):
    """The integers ρ_i of conditions (11), in the paper's notation.

    ``ρ_i`` is the smallest k with ``L_g L_f^k h_i ≢ 0``, so output i's (ρ_i + 1)-th
    derivative is the first that depends on u (the usual relative degree is ρ_i + 1).

    Parameters
    ----------
    samples : sequence of array_like, optional
        States at which an expression that is not structurally zero is tested numerically
        (|value| ≤ tol everywhere counts as ≡ 0).

    Raises
    ------
    ValueError
        If some output is unaffected by u up to ``max_order`` (no finite ρ_i).
    """
    rho = []
    for i in range(system.h.numel()):
        Lf_h = system.h[i]
        for k in range(max_order + 1):
            if not _vanishes(lie_derivative(Lf_h, system.g, system.x), system.x, samples, tol):
                rho.append(k)
                break
            Lf_h = lie_derivative(Lf_h, system.f, system.x)
        else:
            raise ValueError(f"output {i}: L_g L_f^k h vanishes for every k <= {max_order}")
    return rho


def _lie_powers(system: AffineSystem, rho):
    """Per output: ``L_f^{ρ_i} h_i`` and ``L_f^{ρ_i+1} h_i``."""
    rows, drifts = [], []
    for i, r in enumerate(rho):
        Lf_h = system.h[i]
        for _ in range(r):
            Lf_h = lie_derivative(Lf_h, system.f, system.x)
        rows.append(Lf_h)
        drifts.append(lie_derivative(Lf_h, system.f, system.x))
    return ca.vertcat(*rows), ca.vertcat(*drifts)


def decoupling_matrix(system: AffineSystem, rho) -> ca.SX:
    """The matrix with rows ``L_g L_f^{ρ_i} h_i`` (m × m); (13) exists where it is invertible."""
    rows, _ = _lie_powers(system, rho)
    return lie_derivative(rows, system.g, system.x)


def linearising_law(system: AffineSystem, rho, zeta: ca.SX) -> ca.SX:
    """Law (13): ``u = (L_g L_f^ρ h)⁻¹ [−L_f^{ρ+1} h + ζ]``, giving ``y_i^{(ρ_i+1)} = ζ_i``."""
    rows, drifts = _lie_powers(system, rho)
    return ca.solve(lie_derivative(rows, system.g, system.x), zeta - drifts)


def mobile_manipulator_system(outputs) -> AffineSystem:
    """The robot of ``outputs`` as an affine system in ``x = (q, z)``.

    ``f = (G_f z, −Q*⁻¹(C* z + D*))``, ``g = (0, Q*⁻¹ B*)``, ``h = y(q)``.
    """
    robot, d = outputs.robot, outputs.robot.expr
    x = ca.vertcat(robot.q, robot.z)
    f = ca.vertcat(ca.mtimes(robot.G_f, robot.z),
                   -ca.solve(d.Q_star, ca.mtimes(d.C_star, robot.z) + d.D_star))
    g = ca.vertcat(ca.SX.zeros(robot.nq, robot.nz), ca.solve(d.Q_star, d.B_star))
    return AffineSystem(x, f, g, outputs.y)


def inner_loop_system(outputs) -> AffineSystem:
    """The robot of ``outputs`` after the inner loop (14) as an affine system in ``x = (q, z)``:
    ``q̇ = G_f z``, ``ż = w``, ``y = y(q)`` (``f = (G_f z, 0)``, ``g = (0, I)``).

    On this system the structure of an output choice is read off without the inertia: the raw
    torques couple e.g. a platform's speed and steering rate through the steering assembly,
    the accelerations ``w`` do not.
    """
    robot = outputs.robot
    x = ca.vertcat(robot.q, robot.z)
    f = ca.vertcat(ca.mtimes(robot.G_f, robot.z), ca.SX.zeros(robot.nz))
    g = ca.vertcat(ca.SX.zeros(robot.nq, robot.nz), ca.SX.eye(robot.nz))
    return AffineSystem(x, f, g, outputs.y)


def input_orders(system: AffineSystem, samples=None, max_order: int = 4, tol: float = 1e-10):
    """For every output i and input j, the order k of the first derivative ``y_i^{(k)}`` that
    depends on ``u_j``: the smallest k with ``L_{g_j} L_f^{k−1} h_i ≢ 0`` (so ``k = ρ + 1`` in
    the notation of (11)); ``None`` when it does not happen up to ``max_order``.

    Parameters
    ----------
    samples : sequence of array_like, optional
        States at which an expression that is not structurally zero is tested (as in
        :func:`relative_degrees`).

    Returns
    -------
    tuple of tuple of (int or None)
        ``orders[i][j]``.
    """
    m = system.g.size2()
    orders = []
    for i in range(system.h.numel()):
        row, Lf_h = [None] * m, system.h[i]
        for k in range(1, max_order + 1):
            Lg = lie_derivative(Lf_h, system.g, system.x)
            for j in range(m):
                if row[j] is None and not _vanishes(Lg[j], system.x, samples, tol):
                    row[j] = k
            if all(o is not None for o in row) or k == max_order:
                break
            Lf_h = lie_derivative(Lf_h, system.f, system.x)
        orders.append(tuple(row))
    return tuple(orders)


def generic_states(robot, n: int = 8, seed: int = 0) -> list:
    """``n`` random states ``x = (q, z)`` for generic (almost-everywhere) properties:
    ``q`` uniform on [−1, 1] (rad or m), ``z`` standard normal. An analytic expression that
    vanishes on all of them vanishes identically with probability one; the box keeps clear of
    the poles of platform kinematics such as ``tan β`` at ``β = ±π/2``."""
    rng = np.random.default_rng(seed)
    return [np.r_[rng.uniform(-1.0, 1.0, robot.nq), rng.normal(size=robot.nz)] for _ in range(n)]


@dataclass(frozen=True, eq=False)
class Decouplability:
    """Structure of an output choice on the system after the inner loop, ``q̇ = G_f z, ż = w``.

    Attributes
    ----------
    model, outputs : str
        Names of the robot and of the output choice.
    output_labels : tuple of str
        One per output (``OutputMap.labels``).
    input_labels : tuple of str
        One per input of ``w = ż``: ``<z name>_dot`` (e.g. ``dbeta_dot``, the steering
        acceleration).
    torque_names : tuple of str
        The robot's torques ``u`` (``robot.u_names``), which the inner loop (14) maps onto ``w``.
    orders : tuple of tuple of (int or None)
        ``orders[i][j]``: order of the first derivative of output i that input j reaches
        (:func:`input_orders`), ``None`` if none up to ``max_order``.
    relative_degrees : tuple of (int or None)
        Per output, the smallest of its orders.
    matrix : casadi.Function
        ``(q, z) -> A``: the decoupling matrix, row i ``L_g L_f^{r_i − 1} h_i`` at the relative
        degree ``r_i`` (Φ when every relative degree is 2).
    rank, size : int
        Generic rank of ``matrix`` (largest over random states) and its number of rows.
    max_order : int
    """

    model: str
    outputs: str
    output_labels: tuple
    input_labels: tuple
    torque_names: tuple
    orders: tuple
    relative_degrees: tuple
    matrix: ca.Function
    rank: int
    size: int
    max_order: int

    @property
    def decouplable(self) -> bool:
        """True when a static law exists: as many outputs as inputs, each reached at some
        order, and a generically invertible decoupling matrix."""
        return (len(self.output_labels) == len(self.input_labels) and self.rank == self.size
                and None not in self.relative_degrees)

    @property
    def unseen(self) -> tuple:
        """Inputs that enter no row of the decoupling matrix (they reach every output later
        than that output's relative degree, or never)."""
        return tuple(u for j, u in enumerate(self.input_labels)
                     if all(row[j] is None or row[j] != r for row, r in zip(self.orders, self.relative_degrees)))

    def first_orders(self) -> dict:
        """``{input: (order, outputs reached at it)}``: where each input first shows up."""
        result = {}
        for j, u in enumerate(self.input_labels):
            seen = [row[j] for row in self.orders if row[j] is not None]
            k = min(seen) if seen else None
            result[u] = (k, tuple(y for y, row in zip(self.output_labels, self.orders) if k and row[j] == k))
        return result

    def report(self) -> str:
        """A readable account: orders per input, the decoupling matrix's rank, the verdict."""
        lines = [f"{self.model}, outputs {self.outputs!r} ({', '.join(self.output_labels)}), after the "
                 f"inner loop (14): q̇ = G_f z, ż = w with w = ({', '.join(self.input_labels)}) "
                 f"set through the torques ({', '.join(self.torque_names)})"]
        by_order = {}
        for u, (k, ys) in self.first_orders().items():
            by_order.setdefault((k, ys), []).append(u)
        for (k, ys), us in sorted(by_order.items(), key=lambda item: (item[0][0] is None, item[0][0] or 0)):
            verb = "reaches" if len(us) == 1 else "reach"
            lines.append(f"  {', '.join(us)} {verb} " + (f"{', '.join(ys)} first at order {k}" if k else
                                                          f"no output up to order {self.max_order}"))
        degrees = ", ".join("—" if r is None else str(r) for r in self.relative_degrees)
        lines.append(f"  decoupling matrix at the relative degrees ({degrees}): generic rank "
                     f"{self.rank} of {self.size}")
        if self.decouplable:
            lines.append("  static input-output decoupling exists (away from the singular set)")
        else:
            why = f"; {', '.join(self.unseen)} enter{'s' if len(self.unseen) == 1 else ''} none of its rows" \
                if self.unseen else ""
            lines.append(f"  no static decoupling law exists for this output choice{why}")
        return "\n".join(lines)

    __str__ = report


def decouplability(outputs, samples: int = 8, max_order: int = 4, seed: int = 0,
                   tol: float = 1e-10) -> Decouplability:
    """Which input of ``w = ż`` reaches which output at which order, and whether Φ is invertible.

    Works on :func:`inner_loop_system` with the Lie derivatives of this module; entries that
    are not structurally zero are tested at ``samples`` random states
    (:func:`generic_states`), and the generic rank is the largest rank there.

    Parameters
    ----------
    outputs : OutputMap
    samples : int
        Number of random states.
    max_order : int
        Highest derivative order searched.
    seed : int
        Seed of the random states.
    tol : float
        Magnitude below which a sampled value counts as zero.

    Returns
    -------
    Decouplability
        Its :meth:`~Decouplability.report` says e.g. for a car-like platform with the paper's
        outputs that the steering acceleration reaches ``(X, Y)`` only at order 3.
    """
    for name, value in (("samples", samples), ("max_order", max_order)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    robot = outputs.robot
    system = inner_loop_system(outputs)
    states = generic_states(robot, samples, seed)
    orders = input_orders(system, states, max_order, tol)
    degrees = tuple(min((o for o in row if o is not None), default=None) for row in orders)
    rows = []
    for i, r in enumerate(degrees):
        if r is None:
            rows.append(ca.SX.zeros(1, robot.nz))
            continue
        Lf_h = system.h[i]
        for _ in range(r - 1):
            Lf_h = lie_derivative(Lf_h, system.f, system.x)
        rows.append(lie_derivative(Lf_h, system.g, system.x))
    matrix = ca.Function(f"{robot.name}_decoupling_matrix", [robot.q, robot.z], [ca.densify(ca.vertcat(*rows))],
                         ["q", "z"], ["A"])
    rank = 0
    for x in states:
        A = np.asarray(matrix(x[:robot.nq], x[robot.nq:]), dtype=float)
        s = np.linalg.svd(A, compute_uv=False)
        rank = max(rank, int(np.count_nonzero(s > 1e-9 * max(1.0, s.max(initial=0.0)))))
    return Decouplability(model=robot.name, outputs=outputs.name, output_labels=tuple(outputs.labels),
                          input_labels=tuple(f"{z}_dot" for z in robot.z_names),
                          torque_names=tuple(robot.u_names), orders=orders, relative_degrees=degrees,
                          matrix=matrix, rank=rank, size=len(degrees), max_order=max_order)
