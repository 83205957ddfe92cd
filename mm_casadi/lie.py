"""Section 3 as a general tool: Lie derivatives, relative degrees (11) and the linearising law (13)."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["AffineSystem", "lie_derivative", "relative_degrees", "decoupling_matrix",
           "linearising_law", "mobile_manipulator_system"]


@dataclass(frozen=True)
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
