"""Desired output trajectories y_d(t) as SX expressions of time, differentiated automatically."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = ["DesiredTrajectory", "paper_trajectory"]


@dataclass(frozen=True, eq=False)
class DesiredTrajectory:
    """A desired output ``y_d(t)`` with ``ẏ_d``, ``ÿ_d`` by automatic differentiation.

    Parameters
    ----------
    t : casadi.SX
        Scalar time symbol [s].
    expr : casadi.SX
        Column expression of ``t`` (one entry per output).
    name : str
        Label, used in generated code (``<model>_desired``).

    Attributes
    ----------
    function : casadi.Function
        ``t -> (yd, yd_dot, yd_ddot)``.
    """

    t: ca.SX
    expr: ca.SX
    name: str = "desired"
    function: ca.Function = field(init=False, repr=False)

    def __post_init__(self):
        if not (isinstance(self.t, ca.SX) and self.t.is_symbolic() and self.t.numel() == 1):
            raise ValueError("t must be a scalar casadi.SX symbol")
        expr = ca.SX(self.expr)
        if expr.size2() != 1:
            raise ValueError(f"expr must be a column expression of t, got shape {expr.shape}")
        free = [s for s in ca.symvar(expr) if not ca.is_equal(s, self.t)]
        if free:
            raise ValueError(f"expr depends on symbols other than t: {[str(s) for s in free]}")
        expr = ca.densify(expr)  # dense outputs: generated C fills plain arrays
        d1 = ca.densify(ca.jacobian(expr, self.t))
        d2 = ca.densify(ca.jacobian(d1, self.t))
        object.__setattr__(self, "expr", expr)
        object.__setattr__(self, "function", ca.Function(
            self.name, [self.t], [expr, d1, d2], ["t"], ["yd", "yd_dot", "yd_ddot"]))

    @property
    def ny(self) -> int:
        return self.expr.numel()

    def __call__(self, t):
        """``(yd, yd_dot, yd_ddot)`` at times ``t``: arrays of shape (ny,) or (N, ny)."""
        times = np.atleast_1d(np.asarray(t, dtype=float))
        if times.ndim != 1 or not np.all(np.isfinite(times)):
            raise ValueError(f"t must be finite scalar or 1-D times, got {t!r}")
        values = self.function.map(times.size)(times[None, :])
        values = tuple(np.asarray(v, dtype=float).T for v in values)
        return tuple(v[0] for v in values) if np.ndim(t) == 0 else values


def paper_trajectory() -> DesiredTrajectory:
    """The paper's desired outputs ``y_d(t) = (2t, 0, 0.5, −0.3 cos 2t, 0)`` [m]."""
    t = ca.SX.sym("t")
    return DesiredTrajectory(t, ca.vertcat(2 * t, 0, 0.5, -0.3 * ca.cos(2 * t), 0), "paper_desired")
