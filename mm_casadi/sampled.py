"""Sampled-data control: the law computed once per period from a sampled state, held, possibly delayed or predicted."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .loops import PREDICTORS, _alpha, _delay, rk4_step, sampling_grid
from .margins import first_singular
from .results import SingularityEvent, result_from_states
from .stops import StopRules, failure_event
from .validation import as_positive

__all__ = ["PREDICTORS", "simulate_sampled", "sampling_grid", "error_transition",
           "spectral_radius", "largest_stable_period"]


def _held_flow(robot, h: float, steps: int, method: str = "rk4", rtol=1e-12, atol=1e-12) -> ca.Function:
    """``(x, u) -> X`` (nx × steps): states after each of ``steps`` steps of ``h`` with ``u`` held."""
    nq, nx = robot.nq, robot.nq + robot.nz
    x, u, t = ca.SX.sym("x", nx), ca.SX.sym("u", robot.nz), ca.SX.sym("t")
    xdot = ca.vertcat(*robot.dynamics.forward(x[:nq], x[nq:], u))
    if method == "cvodes":
        F = ca.integrator(f"{robot.name}_held_cvodes", "cvodes", {"x": x, "p": u, "ode": xdot}, 0.0,
                          h * np.arange(1, steps + 1), {"abstol": atol, "reltol": rtol,
                                                        "max_num_steps": 20000,
                                                        "disable_internal_warnings": True})
        xm, um = ca.MX.sym("x", nx), ca.MX.sym("u", robot.nz)
        return ca.Function(f"{robot.name}_held_flow", [xm, um], [F(x0=xm, p=um)["xf"]], ["x", "u"], ["X"])
    ode = ca.Function(f"{robot.name}_held", [t, x, u], [xdot], ["t", "x", "u"], ["xdot"], {"cse": True})
    step = rk4_step(ode, h, f"{robot.name}_held_step", symbolic=ca.SX)  # (x, t, u) -> x(t + h)
    steps_f = step.mapaccum(f"{robot.name}_held_steps", steps)
    xm, um = ca.MX.sym("x", nx), ca.MX.sym("u", robot.nz)
    return ca.Function(f"{robot.name}_held_flow", [xm, um], [steps_f(xm, ca.MX.zeros(1, steps), ca.repmat(um, 1, steps))],
                       ["x", "u"], ["X"])


def _law_at(controller, trajectory, q, z, c, t):
    """``(u, margins, ċ)`` of the controller at a sample: its law, the margins it checks, and the
    rate of its own state (empty for a controller without one)."""
    u, c_dot, margins = controller.feedback(q, z, c, t, trajectory)
    return u, margins, c_dot


def _period_function(plant, controller, trajectory, period, substeps, h, delay, alpha, u_max,
                     method, rtol, atol) -> ca.Function:
    """One control period ``(x, B, t, noise) -> (x_next, B_next, X, u, margins)``.

    ``x = (q, z, c)``: the plant's state, then the controller's own (updated once per period,
    ``c ← c + T_s ċ``, and held in between). ``B`` (nz × max(delay, 1)) holds the inputs
    already computed: with a delay, those that act on the next ``delay`` periods (first column
    first); without, the previous input. ``X`` are the states at the start of each of the
    ``substeps`` steps of the period, ``u`` the input applied over it, ``margins`` those of the
    state the law was evaluated at.
    """
    nq, nz = plant.nq, plant.nz
    nx, nc = nq + nz, controller.n_state
    x, t, noise = ca.MX.sym("x", nx + nc), ca.MX.sym("t"), ca.MX.sym("noise", nx + nc)
    B = ca.MX.sym("B", nz, max(delay, 1))
    x_eval, t_eval = x[:nx] + noise[:nx], t
    if alpha:  # the model's prediction of the state where the new input starts acting
        full = _held_flow(controller.robot, h, substeps)
        for j in range(delay):
            x_eval = full(x_eval, B[:, j])[:, -1]
        n = math.ceil(alpha * substeps - 1e-9)  # RK4 steps over the fraction alpha of a period
        part = _held_flow(controller.robot, alpha * period / n, n)
        x_eval = part(x_eval, B[:, -1])[:, -1]
        t_eval = t + (delay + alpha) * period
    u_new, margins, c_dot = _law_at(controller, trajectory, x_eval[:nq], x_eval[nq:], x[nx:], t_eval)
    if u_max is not None:
        u_new = ca.fmin(ca.fmax(u_new, -ca.DM(u_max)), ca.DM(u_max))
    applied = u_new if delay == 0 else B[:, 0]
    X = _held_flow(plant, h, substeps, method, rtol, atol)(x[:nx], applied)
    c = ca.repmat(x[nx:], 1, substeps)
    x_next = ca.vertcat(X[:, -1], x[nx:] + period * c_dot)
    B_next = u_new if delay == 0 else ca.horzcat(B[:, 1:], u_new)
    return ca.Function("sampled_period", [x, B, t, noise],
                       [x_next, B_next, ca.vertcat(ca.horzcat(x[:nx], X[:, :-1]), c), applied, margins],
                       ["x", "B", "t", "noise"], ["x_next", "B_next", "X", "u", "margins"])


def simulate_sampled(run, integrator: str = "rk4"):
    """Sampled-data closed loop of ``run`` (its loop a :class:`~mm_casadi.loops.Sampled`): the law
    once per ``control_period``, held (zero-order hold).

    Reached through :func:`mm_casadi.simulate` with ``control_period`` (or
    ``loop=Sampled(...)``). At each sample ``t_k = k T_s`` the controller measures the
    state (plus noise, drawn once per sample), evaluates the law with ``y_d(t_k)`` and the
    input starts acting ``delay`` periods later; until the first computed input arrives, the
    law at the initial state is held. The plant is integrated between samples in steps
    ``h = min(dt, T_s)`` (``integrator``: RK4, or CVODES reporting every ``h``); outputs every
    ``dt``. A law with a state of its own (``n_state``, e.g. the integrators of an
    :class:`ExtendedController`, starting from ``state0``) updates it once per period,
    ``c ← c + T_s ċ``, as a digital controller does. With a predictor the law is evaluated at
    the controller's model's prediction of the state, and at ``y_d``, of the middle or end of
    the hold interval the new input acts on; the prediction integrates the model (RK4) with
    the inputs already computed (for the part of that interval, the latest one).

    Returns
    -------
    SimulationResult
        ``method`` is ``"sampled_<integrator>"``; ``u`` the input held at each output sample.
        Stops (``event`` set, arrays ending at the last regular sample) at the first sample
        whose law the regularity policy refuses, the first step whose state is singular,
        non-finite or has crossed a singular set (a margin changed sign), or the first held
        input beyond a torque limit the policy refuses: a run that diverges ends this way, a
        result rather than an exception.
    """
    plant, controller, trajectory, loop = run.plant, run.law, run.trajectory, run.loop
    alpha, delay, chunk = loop.alpha, loop.delay, run.chunk
    n_periods, substeps, h, _ = sampling_grid(run.t_final, run.dt, loop.period)
    decimation = run.decimation  # steps per kept sample (dt, or output_dt)
    period, n_steps = substeps * h, n_periods * substeps
    nq, nz, nc = plant.nq, plant.nz, controller.n_state
    nx, x0 = nq + nz, run.x0
    rules = StopRules(plant, controller)
    u_max = rules.input_bounds(run.u_max)
    noise = run.noise(n_periods + 1)
    start = rules.check_start(x0)
    if run.preflight:  # as the continuous simulation; its RK4-step check concerns the continuous loop only
        rules.preflight(trajectory, run.t_final, x0, "sampled", h)
    step = _period_function(plant, controller, trajectory, period, substeps, h, delay, alpha, u_max,
                            integrator, run.rtol, run.atol)

    def first_stop(X, U, M_law, first_step, previous):
        """``(index, event)`` of the first step (columns of X, U) that ends the run, or None: the
        margins the law saw at its samples, then :class:`StopRules` on the plant's states."""
        times = h * (first_step + np.arange(X.shape[1]))
        stops = [rules.first(X, times, previous, U)]
        hit = first_singular(M_law, rules.thresholds)
        if hit is not None:
            i, c = np.arange(0, X.shape[1], substeps)[hit[0]], hit[1]  # the samples among these steps
            stops.append((i, SingularityEvent.from_error(controller.singular_error(c, M_law[hit[0], c], times[i]))))
        stops = [stop for stop in stops if stop]
        return min(stops, key=lambda stop: stop[0]) if stops else None

    measured = x0[:nx] + noise[0, :nx]
    u0 = _law_at(controller, trajectory, measured[:nq], measured[nq:], x0[nx:], 0.0)[0]
    B = np.tile(np.asarray(u0, dtype=float), (1, max(delay, 1)))
    if u_max is not None:
        B = np.clip(B, -u_max[:, None], u_max[:, None])
    x, done, event, previous = x0, 0, None, start
    states, inputs, kept, chunks = [], [], [], {}
    total = n_periods + 1  # the last period only contributes its first state, at t_final
    while done < total and event is None:
        k = min(chunk, total - done)
        if k not in chunks:
            chunks[k] = step.mapaccum(f"sampled_chunk_{k}", k, 2)
        try:
            out = chunks[k](x, B, period * np.arange(done, done + k)[None, :], noise[done:done + k].T)
        except RuntimeError as exc:  # CVODES failed in this chunk: find the period, one by one
            if k > 1:
                chunk = 1
                continue
            event = failure_event(controller, plant, period * (done + 1), rules.margins(x[:, None])[0], exc)
            break
        x_next, B_next, X, U, M_law = (np.asarray(v, dtype=float) for v in out)
        limit = n_steps + 1 - done * substeps  # steps beyond t_final (of the last period) go
        X = X.reshape(nx + nc, k * substeps)[:, :limit]
        U = np.repeat(U.reshape(nz, k), substeps, axis=1)[:, :limit]
        M_law = M_law.reshape(-1, k).T[:len(range(0, X.shape[1], substeps))]
        stop = first_stop(X, U, M_law, done * substeps, previous)
        if stop is not None:
            i, event = stop
            i = max(i, 1) if done == 0 else i  # the start is kept: it was checked regular
            X, U = X[:, :i], U[:, :i]
        if X.shape[1]:
            previous = rules.margins(X[:, -1:])[0]
        steps = done * substeps + np.arange(X.shape[1])
        keep = steps % decimation == 0
        if event is not None and keep.size:  # a run that stops ends at its last regular sample
            keep[-1] = True
        states.append(X[:, keep])
        inputs.append(U[:, keep])
        kept.append(steps[keep])
        x, B = x_next[:, -1], B_next[:, -B.shape[1]:]
        done += k
    X, U, kept = np.hstack(states).T, np.hstack(inputs).T, np.concatenate(kept)
    return result_from_states(plant, controller, trajectory, h * kept, X, f"sampled_{integrator}", event, U)


# --------------------------------------------------------------------------- linear analysis

def error_transition(Kp: float, Kd: float, control_period: float, delay: int = 0,
                     predictor=None) -> np.ndarray:
    """One period of the sampled error dynamics of one output, with an exact model.

    Between samples the held law gives ``ë = a`` with ``a`` the commanded
    ``−K_p ê − K_d ê̇`` (to first order in the period: the held torque, not the held
    acceleration, is what the plant gets), ``(ê, ê̇)`` the error at the sample or its
    prediction. The state is ``(e, ė, pending inputs)``; the returned matrix maps it over one
    period, with the same buffer and prediction rules as :func:`simulate_sampled`.
    """
    T = as_positive("control_period", control_period)
    Kp, Kd = as_positive("Kp", Kp), as_positive("Kd", Kd)
    alpha, delay = _alpha(predictor), _delay(delay)
    n_buffer = max(delay, 1)

    def flow(s, a, tau):
        return np.array([s[0] + tau * s[1] + tau ** 2 / 2 * a, s[1] + tau * a])

    def one_period(state):
        s, B = state[:2], list(state[2:])
        s_eval = s
        if alpha:
            for j in range(delay):
                s_eval = flow(s_eval, B[j], T)
            s_eval = flow(s_eval, B[-1], alpha * T)
        a_new = -Kp * s_eval[0] - Kd * s_eval[1]
        applied = a_new if delay == 0 else B[0]
        B_next = [a_new] if delay == 0 else B[1:] + [a_new]
        return np.r_[flow(s, applied, T), B_next]

    n = 2 + n_buffer
    return np.column_stack([one_period(e) for e in np.eye(n)])


def spectral_radius(Kp: float, Kd: float, control_period: float, delay: int = 0, predictor=None) -> float:
    """Largest eigenvalue magnitude of :func:`error_transition`; the loop is stable below 1."""
    return float(np.abs(np.linalg.eigvals(error_transition(Kp, Kd, control_period, delay, predictor))).max())


def largest_stable_period(Kp: float, Kd: float, delay: int = 0, predictor=None,
                          t_min: float = 1e-6, t_max: float = 1.0) -> float:
    """The first period [s] at which the sampled error dynamics lose stability (spectral radius 1).

    Scans ``[t_min, t_max]`` on a logarithmic grid and bisects the first crossing; ``inf``
    when it is stable over the whole range.
    """
    grid = np.geomspace(t_min, t_max, 400)
    stable = [spectral_radius(Kp, Kd, T, delay, predictor) < 1 for T in grid]
    if all(stable):
        return float("inf")
    i = stable.index(False)
    if i == 0:
        return 0.0
    lo, hi = grid[i - 1], grid[i]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if spectral_radius(Kp, Kd, mid, delay, predictor) < 1 else (lo, mid)
    return float(lo)
