"""Desired outputs from a table: an interpolating quintic spline as a piecewise-polynomial SX of ``t``."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..trajectories import DesiredTrajectory

__all__ = ["spline_trajectory"]


def spline_trajectory(times, values, name: str = "table_desired", degree: int = 5) -> DesiredTrajectory:
    """A :class:`DesiredTrajectory` through sampled outputs, smooth enough for the laws.

    The interpolating B-spline of ``degree`` (SciPy's ``make_interp_spline``, not-a-knot ends)
    is ``C^(degree−1)``: the quintic default is C⁴, so ``ÿ_d`` of the static law and the jerk
    ``y⃛_d`` of the extended (third-order) law are continuous. It is rewritten on each interval
    ``[t_i, t_{i+1}]`` as a polynomial of ``t − t_i`` (Horner form) and the pieces are chained
    with ``casadi.if_else``, so CasADi differentiates it exactly and generates C for it; each
    evaluation costs O(samples). Beyond the table the end pieces extrapolate.

    Parameters
    ----------
    times : array_like (N,)
        Strictly increasing sample times [s]; ``N ≥ degree + 1``.
    values : array_like (N, ny)
        Desired outputs at those times (SI units of each output).
    name : str
        The trajectory's name.
    degree : int
        Odd spline degree (3 gives C², enough for the static law only).

    Raises
    ------
    ValueError
        Shapes, non-finite entries, times not increasing, too few samples, a bad degree.
    """
    from scipy.interpolate import make_interp_spline

    t_data = np.asarray(times, dtype=float)
    y_data = np.asarray(values, dtype=float)
    if y_data.ndim == 1:
        y_data = y_data[:, None]
    if isinstance(degree, bool) or degree not in (1, 3, 5, 7):
        raise ValueError(f"degree must be 1, 3, 5 or 7, got {degree!r}")
    if t_data.ndim != 1 or y_data.ndim != 2 or y_data.shape[0] != t_data.size:
        raise ValueError(f"times (N,) and values (N, ny) must agree, got {t_data.shape} and {y_data.shape}")
    if t_data.size < degree + 1:
        raise ValueError(f"a degree-{degree} spline needs at least {degree + 1} samples, got {t_data.size}")
    if not (np.all(np.isfinite(t_data)) and np.all(np.isfinite(y_data))):
        raise ValueError("times and values must be finite")
    if np.any(np.diff(t_data) <= 0):
        raise ValueError("times must be strictly increasing")
    spline = make_interp_spline(t_data, y_data, k=degree, axis=0)
    # Taylor coefficients of each piece at its left end (knots are a subset of the samples)
    coefficients = np.stack([spline(t_data[:-1], nu=j) / math.factorial(j) for j in range(degree + 1)])
    t = ca.SX.sym("t")

    def piece(i):
        s = t - t_data[i]
        value = ca.DM(coefficients[degree, i])
        for j in range(degree - 1, -1, -1):
            value = value * s + ca.DM(coefficients[j, i])
        return value

    expr = piece(t_data.size - 2)
    for i in range(t_data.size - 3, -1, -1):
        expr = ca.if_else(t < t_data[i + 1], piece(i), expr)
    return DesiredTrajectory(t, expr, name)
