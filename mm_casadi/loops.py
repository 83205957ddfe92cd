"""How the law closes the loop, as data: :class:`Continuous` or :class:`Sampled` (period, delay, predictor)."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .validation import as_positive, as_steps

__all__ = ["Continuous", "Sampled", "PREDICTORS", "sampling_grid", "closed_loop", "rk4_step"]

#: Where a predictor evaluates the law: the fraction of the hold interval it predicts to.
PREDICTORS = {None: 0.0, "mid": 0.5, "end": 1.0}


def _alpha(predictor) -> float:
    if predictor not in PREDICTORS:
        raise ValueError(f"predictor must be None, 'mid' or 'end', got {predictor!r}")
    return PREDICTORS[predictor]


def _delay(delay) -> int:
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise ValueError(f"delay must be a whole number of samples >= 0, got {delay!r}")
    return int(delay)


def sampling_grid(t_final, dt, control_period) -> tuple:
    """``(n_periods, substeps, h, decimation)`` of a sampled run.

    The plant is integrated in steps ``h = min(dt, control_period)``: ``substeps`` per period,
    and every ``decimation``-th step is an output sample (every ``dt``). One of ``dt`` and
    ``control_period`` must be a whole multiple of the other, and ``t_final`` of both.

    Raises
    ------
    ValueError
        Naming the quantity that does not fit the grid.
    """
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    period = as_positive("control_period", control_period)
    h = min(dt, period)
    substeps, decimation = round(period / h), round(dt / h)
    if abs(substeps * h - period) > 1e-9 * period or abs(decimation * h - dt) > 1e-9 * dt:
        raise ValueError(f"dt ({dt}) and control_period ({period}) must be whole multiples of one another")
    n_periods = round(t_final / period)
    if n_periods < 1 or abs(n_periods * period - t_final) > 1e-9 * t_final \
            or (n_periods * substeps) % decimation:
        raise ValueError(f"t_final ({t_final}) must be a positive multiple of control_period ({period}) "
                         f"and of dt ({dt})")
    return n_periods, substeps, h, decimation


@dataclass(frozen=True)
class Continuous:
    """The law acts continuously: evaluated wherever the integrator evaluates the closed loop."""

    def grid(self, t_final, dt) -> tuple:
        """``(n_steps, h, decimation)``: ``t_final / dt`` steps of ``h = dt``, each an output sample."""
        _, h, n = as_steps(t_final, dt)
        return n, h, 1


@dataclass(frozen=True)
class Sampled:
    """Sampled-data control: the law once per ``period`` [s], held (zero-order hold), acting
    ``delay`` periods late, optionally at the model's prediction of the state
    (``predictor``: None, ``"mid"`` or ``"end"`` of the hold interval it acts on).

    Raises
    ------
    ValueError
        A period that is not positive and finite, a delay that is not a whole number >= 0, an
        unknown predictor.
    """

    period: float
    delay: int = 0
    predictor: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "period", as_positive("control_period", self.period))
        object.__setattr__(self, "delay", _delay(self.delay))
        _alpha(self.predictor)

    @property
    def alpha(self) -> float:
        """The fraction of the hold interval the predictor predicts to (0 without one)."""
        return PREDICTORS[self.predictor]

    def grid(self, t_final, dt) -> tuple:
        """``(n_steps, h, decimation)`` of the plant's steps (:func:`sampling_grid`)."""
        n_periods, substeps, h, decimation = sampling_grid(t_final, dt, self.period)
        return n_periods * substeps, h, decimation


def closed_loop(plant, controller, trajectory, u_max=None) -> ca.Function:
    """``(t, x, noise) -> (ẋ, u)``: ``plant`` under ``controller`` tracking ``trajectory``.

    ``x = (q, z)`` is the plant's state, followed by the law's own state ξ
    (``controller.n_state`` entries, e.g. the integrators of an :class:`ExtendedController`);
    the law is :meth:`~mm_casadi.laws.ControlLaw.feedback`; it
    sees ``(q, z) + noise`` (measurement noise) and its input is clipped to ``±u_max`` when
    given (torque saturation). An MX
    Function that *calls* the controller's law, the plant's forward dynamics and the desired
    trajectory, so generated C holds each of them once; ``.expand()`` inlines them into one SX
    graph for fast evaluation in Python.
    """
    if trajectory.ny != controller.outputs.ny:
        raise ValueError(f"trajectory has {trajectory.ny} outputs, controller expects "
                         f"{controller.outputs.ny}")
    if (plant.nq, plant.nz) != (controller.robot.nq, controller.robot.nz):
        raise ValueError("plant and controller model have different state sizes")
    nx, nc = plant.nq + plant.nz, controller.n_state
    t, x, noise = ca.MX.sym("t"), ca.MX.sym("x", nx + nc), ca.MX.sym("noise", nx + nc)
    measured = x + noise
    q, z = measured[:plant.nq], measured[plant.nq:nx]
    u, c_dot, _ = controller.feedback(q, z, x[nx:], t, trajectory)  # ξ is not measured: no noise on it
    if u_max is not None:
        u = ca.fmin(ca.fmax(u, -ca.DM(u_max)), ca.DM(u_max))
    qdot, zdot = plant.dynamics.forward(x[:plant.nq], x[plant.nq:nx], u)
    return ca.Function(f"{plant.name}_closed_loop", [t, x, noise], [ca.vertcat(qdot, zdot, c_dot), u],
                       ["t", "x", "noise"], ["xdot", "u"])


def rk4_step(ode: ca.Function, dt: float, name: str, symbolic=None) -> ca.Function:
    """One classical RK4 step ``(x, t, *held) -> x(t + dt)`` of ``ode(t, x, *held)``.

    Inputs of ``ode`` after ``(t, x)`` are held constant over the step; its first output is
    ``ẋ``. The step is built with ``symbolic`` (``ca.SX`` inlines ``ode`` four times,
    ``ca.MX`` calls it); by default the type of ``ode``.
    """
    symbolic = symbolic or (ca.MX if ode.is_a("MXFunction") else ca.SX)
    sym = symbolic.sym
    t, x = sym("t"), sym("x", ode.size1_in(1))
    held = [sym(ode.name_in(i), ode.sparsity_in(i).shape[0]) for i in range(2, ode.n_in())]
    f = lambda tk, xk: ode.call([tk, xk, *held])[0]  # noqa: E731
    k1 = f(t, x)
    k2 = f(t + dt / 2, x + dt / 2 * k1)
    k3 = f(t + dt / 2, x + dt / 2 * k2)
    k4 = f(t + dt, x + dt * k3)
    return ca.Function(name, [x, t, *held], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
                       ["x", "t"] + [ode.name_in(i) for i in range(2, ode.n_in())], ["x_next"])
