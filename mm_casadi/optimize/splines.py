"""Uniform cubic B-splines in SX: smooth (C²) free outputs y2_d(t), linear in their coefficients."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = ["CubicSpline"]


def _cardinal_cubic(u: ca.SX) -> ca.SX:
    """The cardinal cubic B-spline on [0, 4] (zero outside), as SX of ``u``."""
    u = ca.fmin(ca.fmax(u, 0), 4)  # clipping keeps the cancelling powers small
    weights = (1, -4, 6, -4, 1)
    return sum(w * ca.fmax(u - k, 0) ** 3 for k, w in enumerate(weights)) / 6


@dataclass(frozen=True, eq=False)
class CubicSpline:
    """Uniform cubic B-spline basis on ``[0, t_final]`` with ``intervals`` knot intervals.

    A curve is ``c(t) = Cᵀ b(t)`` with coefficients ``C`` (n × p), ``n = intervals + 3``; it is
    C² (its second derivative, which the decoupling law feeds forward, is continuous).

    Attributes
    ----------
    t : casadi.SX
        Time symbol of :attr:`basis`.
    basis : casadi.SX
        ``b(t)``, n × 1.
    """

    t_final: float
    intervals: int
    t: ca.SX = field(init=False, repr=False)
    basis: ca.SX = field(init=False, repr=False)
    _derivatives: ca.Function = field(init=False, repr=False)

    def __post_init__(self):
        if self.intervals < 1 or not self.t_final > 0:
            raise ValueError(f"need intervals >= 1 and t_final > 0, got {self.intervals}, {self.t_final}")
        t = ca.SX.sym("t")
        h = self.t_final / self.intervals
        b = ca.vertcat(*[_cardinal_cubic(t / h - j + 3) for j in range(self.intervals + 3)])
        d1 = ca.jacobian(b, t)
        d2 = ca.jacobian(d1, t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "basis", b)
        object.__setattr__(self, "_derivatives", ca.Function("spline_basis", [t], [b, d1, d2]))

    @property
    def size(self) -> int:
        return self.intervals + 3

    def matrices(self, times) -> tuple:
        """``(B, B', B'')``, each (len(times), n): ``c(t_k) = (B C)_k`` and its derivatives."""
        times = np.atleast_1d(np.asarray(times, float))
        return tuple(np.asarray(v).T for v in self._derivatives.map(times.size)(times[None, :]))

    def fit(self, times, values) -> np.ndarray:
        """Least-squares coefficients (n × p) of a curve through ``values`` (N × p) at ``times``."""
        B = self.matrices(times)[0]
        return np.linalg.lstsq(B, np.asarray(values, float).reshape(len(B), -1), rcond=None)[0]

    def expression(self, coefficients, t: ca.SX) -> ca.SX:
        """``Cᵀ b(t)`` as an SX column of the caller's time symbol ``t``."""
        C = ca.DM(np.asarray(coefficients, float))
        return ca.mtimes(C.T, ca.substitute(self.basis, self.t, t))
