"""CasADi's integrators as backends: CVODES (variable step) and RK4 (fixed step), continuous or sampled loops."""
from __future__ import annotations

import casadi as ca
import numpy as np
from tqdm import tqdm

from .backends import register_backend
from .loops import Sampled, closed_loop, rk4_step
from .results import result_from_states
from .sampled import simulate_sampled
from .stops import StopRules, failure_event

__all__ = ["CasadiBackend", "PROGRESS_STEPS"]

#: A fixed step is unresolved when it misses the Euler prediction by this many Euler increments.
_UNRESOLVED = 100.0
#: Runs of at least this many samples draw a progress bar on stderr (the paper's 10 s at 1 ms:
#: 10,000, none; RK4 at 10 µs: 1,000,000).
PROGRESS_STEPS = 100_000


def _advance_cvodes(ode, dt, k, rtol, atol):
    """``(x0, t0, noise nx × k) -> X (nx × k)`` on the grid ``t0 + dt·(1..k)`` with CVODES;
    the noise is held piecewise constant between grid points."""
    nx = ode.size1_in(1)
    t, x, t0, n = ca.SX.sym("t"), ca.SX.sym("x", nx), ca.SX.sym("t0"), ca.SX.sym("noise", nx)
    dae = {"t": t, "x": x, "p": t0, "u": n, "ode": ode(t + t0, x, n)[0]}
    F = ca.integrator("closed_loop_cvodes", "cvodes", dae, 0.0, dt * np.arange(1, k + 1),
                      {"abstol": atol, "reltol": rtol, "max_num_steps": 20000,
                       "disable_internal_warnings": True})  # failures become events instead
    return lambda x0, t_start, noise: np.asarray(F(x0=x0, p=t_start, u=noise)["xf"])


def _advance_rk4(ode, dt, k):
    step = rk4_step(ode, dt, "closed_loop_rk4_step")
    F = step.mapaccum("closed_loop_rk4", k)
    return lambda x0, t_start, noise: np.asarray(F(x0, t_start + dt * np.arange(k)[None, :], noise))


class CasadiBackend:
    """CasADi's ``"cvodes"`` (tolerances ``rtol``/``atol``, output every ``dt``) or ``"rk4"``
    (step ``dt``) on the closed loop's SX graph; a :class:`~mm_casadi.loops.Sampled` loop by
    :func:`~mm_casadi.sampled.simulate_sampled`. Runs the modes of hybrid laws (continuous loops)."""

    hybrid = True

    def __init__(self, integrator: str):
        self.integrator = integrator

    def simulate(self, run):
        if isinstance(run.loop, Sampled):
            return simulate_sampled(run, self.integrator)
        return simulate_continuous(run, self.integrator)


def simulate_continuous(run, integrator: str):
    """The continuous closed loop of ``run`` with ``integrator`` (``"cvodes"`` or ``"rk4"``):
    chunks of ``run.chunk`` samples between the stop rules (:class:`~mm_casadi.stops.StopRules`)."""
    plant, controller, trajectory, dt, n_steps = run.plant, run.law, run.trajectory, run.dt, run.n_steps
    if run.noise_std is not None and integrator != "rk4":
        raise ValueError("noise_std needs method='rk4': the noise is a sampled, piecewise-constant signal")
    x0, nx, t0 = run.x0, run.x0.size, run.t0
    noise = run.noise(n_steps + 1)
    rules = StopRules(plant, controller)
    loop = closed_loop(plant, controller, trajectory, rules.input_bounds(run.u_max))
    loop = loop.expand() if controller.is_sx else loop  # a solver stage stays a call
    advancers = {}

    def advance(k):
        if k not in advancers:
            advancers[k] = (_advance_cvodes(loop, dt, k, run.rtol, run.atol) if integrator == "cvodes"
                            else _advance_rk4(loop, dt, k))
        return advancers[k]

    def unresolved_step(X, times, x_previous):
        """Index and event of the first fixed step that did not resolve the motion, if any.

        A step ``x_k`` that differs from the explicit Euler prediction ``x_{k−1} + dt ẋ_{k−1}`` by
        more than 100 Euler increments: a resolved step stays within a few (at most 1.2 for a
        normal linear mode, however fast; ~4 measured for the paper's robot at K_p = 10⁶,
        K_d = 2000, |λ| dt = 1), so it flags a step that jumped across a singular set (RK4 has no
        error control; e.g. θ3 leaping 7.6 rad in 1 ms and landing on a regular value: 2,760)."""
        start = np.column_stack([x_previous, X[:, :-1]])
        rates = np.asarray(loop.map(X.shape[1])(times[None, :] - dt, start, noise[done:done + X.shape[1]].T)[0])
        n = plant.nq + plant.nz
        step = dt * np.abs(rates[:n]).max(axis=0)
        with np.errstate(invalid="ignore", over="ignore"):
            miss = np.abs(X[:n] - start[:n] - dt * rates[:n]).max(axis=0)
            bad = ~(miss <= _UNRESOLVED * step + 1e-12 * (1 + np.abs(start[:n]).max(axis=0)))
        if not bad.any():
            return None
        i = int(np.argmax(bad))
        why = RuntimeError(f"the fixed step dt = {dt:g} s did not resolve the motion at t = {times[i]:.6g} s "
                           f"(|x − (x_prev + dt ẋ)| = {miss[i]:.3g} > {_UNRESOLVED:g} dt |ẋ| = {_UNRESOLVED * step[i]:.3g})")
        return i, failure_event(controller, plant, float(times[i]), rules.margins(start[:, i:i + 1])[0], why)

    def first_event(X, times, previous, x_previous):
        """Index and event of the first sample of ``X`` that ends the run (:class:`StopRules`),
        or, with RK4, of a fixed step that did not resolve the motion, or past the sample where
        a hybrid law's guard is met (the switching sample is kept)."""
        stops = [stop for stop in (rules.first(X, times, previous),
                                   unresolved_step(X, times, x_previous) if integrator == "rk4" else None,
                                   run.guard(X, times) if run.guard else None) if stop]
        return min(stops, key=lambda stop: stop[0]) if stops else None

    def integrate(k):
        """The next ``k`` samples; on an integrator failure, the samples before it and the event."""
        x_start, t_start = x_last, t0 + dt * done
        try:
            return advance(k)(x_start, t_start, noise[done:done + k].T), None
        except RuntimeError:
            if k > 1:  # find the failing sample: integrate this chunk one sample at a time
                samples = []
                for j in range(k):
                    try:
                        x_start = advance(1)(x_start, t_start + j * dt, noise[done + j:done + j + 1].T)[:, 0]
                    except RuntimeError as exc_j:
                        exc, k = exc_j, j
                        break
                    samples.append(x_start)
                X = np.array(samples).T.reshape(nx, -1)
            else:
                X = np.empty((nx, 0))
            return X, failure_event(controller, plant, t0 + dt * (done + X.shape[1] + 1),
                                    rules.margins((X[:, -1] if X.shape[1] else x_start)[:, None])[0], exc)

    start = rules.check_start(x0)
    if run.preflight:
        rules.preflight(trajectory, run.t_final, x0, integrator, dt)
    # every step is checked; every run.decimation-th (output_dt) is kept, and the last regular one
    states, kept, event, done, previous, x_last = [x0[:, None]], [np.zeros(1, int)], None, 0, start, x0
    bar = tqdm(total=n_steps, desc=f"simulate ({integrator}, dt = {dt:g} s)", unit="step", unit_scale=True,
               disable=n_steps < PROGRESS_STEPS, leave=False)
    while done < n_steps and event is None:
        bar.update(done - bar.n)
        k = min(run.chunk, n_steps - done)
        X, event = integrate(k)
        hit = first_event(X, t0 + dt * np.arange(done + 1, done + X.shape[1] + 1), previous,
                          x_last) if X.shape[1] else None
        if hit:
            i, event = hit
            X = X[:, :i]
        if X.shape[1]:
            steps = np.arange(done + 1, done + X.shape[1] + 1)
            keep = steps % run.decimation == 0
            keep[-1] |= event is not None  # a run that stops ends at its last regular sample
            states.append(X[:, keep])
            kept.append(steps[keep])
            previous, x_last = rules.margins(X[:, -1:])[0], X[:, -1]
        done += X.shape[1]
    bar.close()
    X, kept = np.hstack(states).T, np.concatenate(kept)
    t = t0 + dt * kept
    u = np.asarray(loop.map(t.size)(t[None, :], X.T, noise[kept].T)[1]).T
    torque = rules.first_torque(u.T, t)
    if torque is not None:
        i, event = torque
        X, t, u = X[:max(i, 1)], t[:max(i, 1)], u[:max(i, 1)]
    return result_from_states(plant, controller, trajectory, t, X, integrator, event, u)


register_backend("cvodes", CasadiBackend("cvodes"))
register_backend("rk4", CasadiBackend("rk4"))
