"""Desired output trajectories y_d(t) as SX expressions of time, differentiated automatically."""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .so3 import matrix_to_quaternion, quaternion_log, quaternion_to_matrix, vee

__all__ = ["DesiredTrajectory", "paper_trajectory"]


def _column(expr) -> ca.SX:
    """``expr`` (an SX/DM vector, a number, or a list, tuple or array of SX and numbers) as an
    SX column; ``TypeError`` for anything else."""
    if isinstance(expr, (ca.SX, ca.DM)) or np.isscalar(expr) and not isinstance(expr, str):
        column = ca.SX(expr)
    elif isinstance(expr, (list, tuple, np.ndarray)):
        entries = list(expr.ravel()) if isinstance(expr, np.ndarray) else list(expr)
        if not entries or not all(isinstance(v, (ca.SX, ca.DM)) and v.numel() == 1
                                  or np.isscalar(v) and not isinstance(v, str) for v in entries):
            raise TypeError(f"a list of outputs needs scalar casadi.SX expressions or numbers, got {expr!r}")
        column = ca.vertcat(*(ca.SX(v) for v in entries))
    else:
        raise TypeError(f"expr must be a casadi.SX column or a list of SX expressions of t, got "
                        f"{type(expr).__name__}")
    column = column.T if column.size1() == 1 and column.size2() > 1 else column
    constants = [float(ca.DM(column[i])) for i in range(column.numel()) if column[i].is_constant()]
    if not np.all(np.isfinite(constants)):  # e.g. math.cos(t), which gives NaN for a symbol
        raise TypeError(f"the outputs contain a non-finite constant: {column}")
    return column


@dataclass(frozen=True, eq=False)
class DesiredTrajectory:
    """A desired output ``y_d(t)`` with ``ẏ_d``, ``ÿ_d`` by automatic differentiation.

    Build one from a Python function of time with :meth:`from_function` (the easiest way)::

        traj = DesiredTrajectory.from_function(lambda t: [2 * t, 0, 0.5, -0.3 * np.cos(2 * t), 0])

    or from a time symbol and its expression::

        t = casadi.SX.sym("t")
        traj = DesiredTrajectory(t, [2 * t, 0, 0.5, -0.3 * casadi.cos(2 * t), 0])

    The expression must be smooth enough to be differentiated twice (it is, once per output,
    by CasADi) and is compiled into the generated C code as it is.

    Parameters
    ----------
    t : casadi.SX
        Scalar time symbol [s].
    expr : casadi.SX or list of casadi.SX
        Expression of ``t``, one entry per output (a column, a row, or a list of SX
        expressions and numbers), in the output map's units [m, rad].
    name : str
        Label, used in generated code (``<model>_desired``).
    orientation : casadi.SX, optional
        A desired orientation ``R_d(t)`` for an orientation-error output
        (:class:`~mm_casadi.outputs.ToolOrientation` with ``representation="error"``): a 3×3
        rotation matrix or a quaternion ``(w, x, y, z)`` (any non-zero scale) as SX of ``t``.
        Its three rows, inserted into the outputs at ``orientation_row`` (default: after
        ``expr``), carry ``r_d`` (``R_d = Exp(r_d)``) [rad], ``ω_d`` [rad/s] and ``ω̇_d``
        [rad/s²] (body axes of ``R_d``: ``Ṙ_d = R_d [ω_d]×``) in place of ``y_d``, ``ẏ_d``,
        ``ÿ_d``; ``ω_d`` and ``ω̇_d`` by automatic differentiation. This is also how the
        generated C takes a desired orientation.
    orientation_row : int, optional
        Index of the orientation's first row among the outputs.

    Attributes
    ----------
    function : casadi.Function
        ``t -> (yd, yd_dot, yd_ddot)``.
    """

    t: ca.SX
    expr: ca.SX
    name: str = "desired"
    orientation: object = None
    orientation_row: int | None = None
    function: ca.Function = field(init=False, repr=False)

    def __post_init__(self):
        if not (isinstance(self.t, ca.SX) and self.t.is_symbolic() and self.t.numel() == 1):
            raise ValueError("t must be a scalar casadi.SX symbol")
        try:
            expr = _column(self.expr)
        except TypeError as exc:
            raise ValueError(str(exc)) from None
        if expr.size2() != 1:
            raise ValueError(f"expr must be a column expression of t, got shape {expr.shape}")
        free = [s for s in ca.symvar(expr) if not ca.is_equal(s, self.t)]
        if free:
            raise ValueError(f"expr depends on symbols other than t: {[str(s) for s in free]}")
        expr = ca.densify(expr)  # dense outputs: generated C fills plain arrays
        d1 = ca.densify(ca.jacobian(expr, self.t))
        d2 = ca.densify(ca.jacobian(d1, self.t))
        if self.orientation is not None:
            expr, d1, d2 = self._with_orientation(expr, d1, d2)
        object.__setattr__(self, "expr", expr)
        object.__setattr__(self, "function", ca.Function(
            self.name, [self.t], [expr, d1, d2], ["t"], ["yd", "yd_dot", "yd_ddot"]))

    def _with_orientation(self, expr, d1, d2):
        """``expr``, ``ẋ``, ``ẍ`` with the rows ``r_d``, ``ω_d``, ``ω̇_d`` of :attr:`orientation` inserted."""
        try:
            o = ca.SX(self.orientation)
        except (NotImplementedError, TypeError, RuntimeError):
            o = ca.SX(ca.vertcat(*[ca.horzcat(*row) for row in self.orientation]))
        if o.shape == (1, 4):
            o = o.T
        if o.shape == (4, 1):
            q = ca.if_else(o[0] < 0, -o, o) / ca.norm_2(o)
            R, r = quaternion_to_matrix(q), quaternion_log(q)
        elif o.shape == (3, 3):
            R, r = o, quaternion_log(matrix_to_quaternion(o))
        else:
            raise ValueError(f"orientation must be a 3×3 rotation matrix or a quaternion (w, x, y, z) of t, "
                             f"got shape {o.shape}")
        free = [s for s in ca.symvar(o) if not ca.is_equal(s, self.t)]
        if free:
            raise ValueError(f"orientation depends on symbols other than t: {[str(s) for s in free]}")
        R_dot = ca.reshape(ca.jacobian(ca.vec(R), self.t), 3, 3)
        omega = vee(ca.mtimes(R.T, R_dot))
        omega_dot = ca.jacobian(omega, self.t)
        k = expr.numel() if self.orientation_row is None else int(self.orientation_row)
        if not 0 <= k <= expr.numel():
            raise ValueError(f"orientation_row must be in [0, {expr.numel()}], got {self.orientation_row!r}")
        object.__setattr__(self, "orientation_row", k)
        n = expr.numel()
        insert = lambda x, rows: ca.densify(ca.vertcat(*[x[i] for i in range(k)], rows,  # noqa: E731
                                                       *[x[i] for i in range(k, n)]))
        return insert(expr, r), insert(d1, omega), insert(d2, omega_dot)

    @classmethod
    def from_function(cls, function, name: str = "desired", orientation=None,
                      orientation_row: int | None = None) -> "DesiredTrajectory":
        """The trajectory ``y_d(t) = function(t)``.

        Parameters
        ----------
        function : callable
            ``function(t)`` of one time argument, returning one value per output (a list,
            tuple or array, or an SX vector). It is called once, with a ``casadi.SX`` symbol:
            build it from arithmetic, ``casadi`` functions (``ca.cos``, ``ca.if_else``, …) or
            the NumPy ufuncs that accept SX (``np.cos``, ``np.exp``, ``np.sqrt``, …);
            ``math.*`` needs plain floats and fails.
        name : str
            Label, used in generated code.
        orientation : callable, optional
            ``orientation(t)``: the desired orientation ``R_d(t)`` (3×3) or quaternion
            ``(w, x, y, z)`` of an orientation-error output, as in the class; its three rows
            go after ``function``'s (or at ``orientation_row``).
        orientation_row : int, optional

        Raises
        ------
        ValueError
            ``function`` is not callable or does not return an expression of ``t``.
        """
        if not callable(function):
            raise ValueError(f"function must be a callable of t, got {type(function).__name__}")
        t = ca.SX.sym("t")
        try:
            with warnings.catch_warnings():  # CasADi's notice on NumPy ufuncs applied to SX
                warnings.filterwarnings("ignore", category=FutureWarning, module="casadi")
                expr = _column(function(t))
                if orientation is not None and not callable(orientation):
                    raise TypeError(f"orientation must be a callable of t, got {type(orientation).__name__}")
                R = orientation(t) if orientation is not None else None
        except (TypeError, NotImplementedError, RuntimeError) as exc:
            raise ValueError(f"function(t) must return one expression of t per output, built from "
                             f"casadi or NumPy operations (not math.*): {str(exc).splitlines()[0]}") from None
        return cls(t, expr, name, R, orientation_row)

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
