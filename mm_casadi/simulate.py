"""Closed-loop simulation on the same SX graphs: CasADi's variable-step CVODES or fixed-step RK4."""
from __future__ import annotations

import csv
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .control import closed_form_error
from .errors import SingularConfigurationError
from .validation import as_positive, as_vector

__all__ = ["SimulationResult", "SingularityEvent", "simulate", "closed_loop", "rk4_step",
           "result_from_states"]


@dataclass(frozen=True)
class SingularityEvent:
    """Why a simulation stopped early.

    Attributes
    ----------
    condition : str
        ``"det_Phi_m"``, ``"det_Phi_r"`` or ``"integrator_failure"``.
    time : float
        First output time at which it was detected [s].
    margin : float
        The determinant there (NaN for an integrator failure).
    message : str
        Human-readable explanation.
    """

    condition: str
    time: float
    margin: float
    message: str


@dataclass(frozen=True)
class SimulationResult:
    """A closed-loop response sampled on ``t`` (N samples), python-control style.

    Attributes
    ----------
    t : (N,) times [s]; q : (N, nq); z : (N, nz); y, yd, e = y − yd, y_dot, yd_dot,
    e_dot : (N, ny); u : (N, nz) inputs the controller applied; det_Phi_m, det_Phi_r : (N,)
    margins of the controller's model. ``event`` is ``None`` when the run reached
    ``t_final``, else the :class:`SingularityEvent` that stopped it (the arrays then end at
    the last regular sample).
    """

    t: np.ndarray
    q: np.ndarray
    z: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    e: np.ndarray
    y_dot: np.ndarray
    yd_dot: np.ndarray
    e_dot: np.ndarray
    u: np.ndarray
    det_Phi_m: np.ndarray
    det_Phi_r: np.ndarray
    q_names: tuple
    z_names: tuple
    method: str
    event: SingularityEvent | None = None

    @property
    def completed(self) -> bool:
        return self.event is None

    def closed_form(self, Kp, Kd) -> np.ndarray:
        """The errors an exact model must show: ``ë + K_d ė + K_p e = 0`` from ``e(0)``, ``ė(0)``."""
        return closed_form_error(self.e[0], self.e_dot[0], Kp, Kd, self.t - self.t[0])

    def summary(self, Kp, Kd) -> dict:
        """Plain-number digest: final and peak errors, deviation from the closed form, margins."""
        theta = self.q[:, self.q_names.index("theta")] if "theta" in self.q_names else None
        return {
            "method": self.method,
            "t_final": float(self.t[-1]),
            "completed": self.completed,
            "event": None if self.event is None else self.event.__dict__,
            "final_abs_error": np.abs(self.e[-1]).tolist(),
            "max_abs_error": np.abs(self.e).max(axis=0).tolist(),
            "max_deviation_from_closed_form": float(np.abs(self.e - self.closed_form(Kp, Kd)).max()),
            "min_abs_det_Phi_m": float(np.abs(self.det_Phi_m).min()),
            "min_abs_det_Phi_r": float(np.abs(self.det_Phi_r).min()),
            "heading_range": None if theta is None else [float(theta.min()), float(theta.max())],
            "max_abs_u": np.abs(self.u).max(axis=0).tolist(),
        }

    def csv_header(self) -> list:
        ny = self.y.shape[1]
        return (["t", *self.q_names, *self.z_names] + [f"y{i + 1}" for i in range(ny)]
                + [f"yd{i + 1}" for i in range(ny)] + [f"e{i + 1}" for i in range(ny)]
                + [f"u{i + 1}" for i in range(self.u.shape[1])] + ["det_Phi_m", "det_Phi_r"])

    def to_csv(self, path) -> None:
        """Write one row per sample, columns as :meth:`csv_header` (SI units)."""
        table = np.column_stack([self.t, self.q, self.z, self.y, self.yd, self.e, self.u,
                                 self.det_Phi_m, self.det_Phi_r])
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(self.csv_header())
            writer.writerows(table.tolist())


def closed_loop(plant, controller, trajectory) -> ca.Function:
    """``(t, x) -> ẋ`` of ``plant`` under ``controller`` tracking ``trajectory``, ``x = (q, z)``.

    An MX Function that *calls* the controller's law, the plant's forward dynamics and the
    desired trajectory, so generated C holds each of them once; ``.expand()`` inlines them into
    one SX graph for fast evaluation in Python.
    """
    if trajectory.ny != controller.outputs.ny:
        raise ValueError(f"trajectory has {trajectory.ny} outputs, controller expects "
                         f"{controller.outputs.ny}")
    if (plant.nq, plant.nz) != (controller.robot.nq, controller.robot.nz):
        raise ValueError("plant and controller model have different state sizes")
    t = ca.MX.sym("t")
    x = ca.MX.sym("x", plant.nq + plant.nz)
    q, z = x[:plant.nq], x[plant.nq:]
    gains = (ca.DM(controller.Kp), ca.DM(controller.Kd))
    u = controller.law_with_gains(q, z, *trajectory.function(t), *gains)[0]
    qdot, zdot = plant.dynamics.forward(q, z, u)
    return ca.Function(f"{plant.name}_closed_loop", [t, x], [ca.vertcat(qdot, zdot)], ["t", "x"], ["xdot"])


def rk4_step(ode: ca.Function, dt: float, name: str) -> ca.Function:
    """One classical RK4 step ``(x, t) -> x(t + dt)`` of ``ode(t, x)`` (SX or MX like ``ode``)."""
    sym = ca.MX.sym if ode.is_a("MXFunction") else ca.SX.sym
    t, x = sym("t"), sym("x", ode.size1_in(1))
    k1 = ode(t, x)
    k2 = ode(t + dt / 2, x + dt / 2 * k1)
    k3 = ode(t + dt / 2, x + dt / 2 * k2)
    k4 = ode(t + dt, x + dt * k3)
    return ca.Function(name, [x, t], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)], ["x", "t"], ["x_next"])


def _advance_cvodes(ode, dt, k, rtol, atol):
    """``(x0, t0) -> X (nx × k)`` on the grid ``t0 + dt·(1..k)`` with CVODES."""
    t, x, t0 = ca.SX.sym("t"), ca.SX.sym("x", ode.size1_in(1)), ca.SX.sym("t0")
    dae = {"t": t, "x": x, "p": t0, "ode": ode(t + t0, x)}
    F = ca.integrator("closed_loop_cvodes", "cvodes", dae, 0.0, dt * np.arange(1, k + 1),
                      {"abstol": atol, "reltol": rtol, "max_num_steps": 100000})
    return lambda x0, t_start: np.asarray(F(x0=x0, p=t_start)["xf"])


def _advance_rk4(ode, dt, k):
    step = rk4_step(ode, dt, "closed_loop_rk4_step")
    F = step.mapaccum("closed_loop_rk4", k)
    return lambda x0, t_start: np.asarray(F(x0, t_start + dt * np.arange(k)[None, :]))


def simulate(plant, controller, trajectory, t_final, q0, z0, method: str = "cvodes",
             dt: float = 1e-3, rtol: float = 1e-12, atol: float = 1e-12,
             chunk: int = 250) -> SimulationResult:
    """Simulate ``plant`` under ``controller`` tracking ``trajectory`` from ``(q0, z0)``.

    Parameters
    ----------
    plant : MobileManipulator
        The simulated robot; may have other parameters than ``controller.robot``.
    controller : DecouplingController
    trajectory : DesiredTrajectory
    t_final : float
        Duration [s], > 0.
    q0, z0 : array_like
        Initial configuration (nq) and auxiliary velocities (nz).
    method : {"cvodes", "rk4"}
        Variable-step BDF (tolerances ``rtol``/``atol``) or fixed-step RK4 (step ``dt``).
    dt : float
        Output sample time [s] (and the RK4 step).
    chunk : int
        Samples integrated per call between regularity checks.

    Returns
    -------
    SimulationResult
        Stops early, with ``event`` set, at the first sample where ``|det Φ_m|`` or
        ``|det Φ_r|`` of the controller's model falls below its threshold, or where the
        integrator fails; no NaN/Inf reaches the result.
    """
    t_final = as_positive("t_final", t_final)
    dt = as_positive("dt", dt)
    if method not in ("cvodes", "rk4"):
        raise ValueError(f"method must be 'cvodes' or 'rk4', got {method!r}")
    x0 = np.concatenate([as_vector("q0", q0, plant.nq), as_vector("z0", z0, plant.nz)])
    n_steps = int(round(t_final / dt))
    if n_steps < 1 or abs(n_steps * dt - t_final) > 1e-9 * max(1.0, t_final):
        raise ValueError(f"t_final ({t_final}) must be a positive multiple of dt ({dt})")
    ode = closed_loop(plant, controller, trajectory).expand()
    margins = controller.outputs.functions["margins"]
    advancers = {}

    def advance(k):
        if k not in advancers:
            advancers[k] = (_advance_cvodes(ode, dt, k, rtol, atol) if method == "cvodes"
                            else _advance_rk4(ode, dt, k))
        return advancers[k]

    def first_singular(X, times):
        det_m, det_r, _ = margins.map(X.shape[1])(X[:plant.nq, :])
        for name, d in (("det_Phi_m", np.asarray(det_m).ravel()), ("det_Phi_r", np.asarray(det_r).ravel())):
            bad = ~(np.abs(d) >= controller.singularity_threshold) | ~np.all(np.isfinite(X), axis=0)
            if bad.any():
                i = int(np.argmax(bad))
                yield i, SingularityEvent(name, float(times[i]), float(d[i]), str(
                    SingularConfigurationError(name, float(d[i]), controller.singularity_threshold,
                                               float(times[i]), plant.name)))

    states, event, done = [x0[:, None]], None, 0
    try:
        controller.check_regular(*(float(v) for v in margins(x0[:plant.nq])[:2]), time=0.0)
    except SingularConfigurationError as exc:
        raise SingularConfigurationError(exc.condition, exc.value, exc.threshold, 0.0,
                                         plant.name) from None
    while done < n_steps and event is None:
        k = min(chunk, n_steps - done)
        times = dt * np.arange(done + 1, done + k + 1)
        try:
            X = advance(k)(states[-1][:, -1], dt * done)
        except RuntimeError as exc:
            event = SingularityEvent("integrator_failure", float(times[0]), float("nan"),
                                     f"{plant.name}: integrator failed after t = {dt * done:.6g} s: "
                                     f"{str(exc).splitlines()[0]}")
            break
        hits = sorted(first_singular(X, times), key=lambda hit: hit[0])
        if hits:
            i, event = hits[0]
            X = X[:, :i]
        states.append(X)
        done += k
    X = np.hstack(states).T
    return result_from_states(plant, controller, trajectory, dt * np.arange(X.shape[0]), X, method, event)


def result_from_states(plant, controller, trajectory, t, X, method, event=None) -> SimulationResult:
    """Evaluate outputs, errors, inputs and margins along sampled states ``X`` (N, nq + nz)."""
    n = X.shape[0]
    q, z = X[:, :plant.nq], X[:, plant.nq:]
    outputs = controller.outputs
    plant_outputs = outputs if plant is controller.robot else outputs.rebuild(plant)
    yd, yd_dot, yd_ddot = trajectory(t)
    y = np.asarray(plant_outputs.functions["y"].map(n)(q.T)).T
    Phi = np.asarray(plant_outputs.functions["Phi"].map(n)(q.T))
    y_dot = np.einsum("inj,jn->ni", Phi.reshape(outputs.ny, n, plant.nz), z.T)
    u = np.asarray(controller.law.map(n)(q.T, z.T, yd.T, yd_dot.T, yd_ddot.T)).T
    det_m, det_r, _ = outputs.functions["margins"].map(n)(q.T)
    return SimulationResult(t=t, q=q, z=z, y=y, yd=yd, e=y - yd, y_dot=y_dot, yd_dot=yd_dot,
                            e_dot=y_dot - yd_dot, u=u, det_Phi_m=np.asarray(det_m).ravel(),
                            det_Phi_r=np.asarray(det_r).ravel(), q_names=plant.q_names,
                            z_names=plant.z_names, method=method, event=event)
