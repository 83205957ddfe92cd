"""Sampled-data control: the law computed once per period from a sampled state, held, possibly delayed or predicted."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .errors import SingularConfigurationError
from .results import SingularityEvent
from .simulate import result_from_states, rk4_step
from .validation import as_gains, as_positive, as_vector

__all__ = ["PREDICTORS", "simulate_sampled", "sampling_grid", "error_transition",
           "spectral_radius", "largest_stable_period"]

#: Where a predictor evaluates the law: the fraction of the hold interval it predicts to.
PREDICTORS = {None: 0.0, "mid": 0.5, "end": 1.0}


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
    for name, value, ratio in (("control_period", period, substeps), ("dt", dt, decimation)):
        if abs(ratio * h - value) > 1e-9 * value:
            raise ValueError(f"dt ({dt}) and control_period ({period}) must be whole multiples of one another")
    n_periods = round(t_final / period)
    if n_periods < 1 or abs(n_periods * period - t_final) > 1e-9 * t_final \
            or (n_periods * substeps) % decimation:
        raise ValueError(f"t_final ({t_final}) must be a positive multiple of control_period ({period}) "
                         f"and of dt ({dt})")
    return n_periods, substeps, h, decimation


def _alpha(predictor) -> float:
    if predictor not in PREDICTORS:
        raise ValueError(f"predictor must be None, 'mid' or 'end', got {predictor!r}")
    return PREDICTORS[predictor]


def _delay(delay) -> int:
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise ValueError(f"delay must be a whole number of samples >= 0, got {delay!r}")
    return int(delay)


def _prediction_steps(substeps: int, alpha: float) -> int:
    """RK4 steps over the fraction ``alpha`` of a period (at most the period's own step)."""
    return math.ceil(alpha * substeps - 1e-9)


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


def _law(controller):
    """``(q, z, yd, yd_dot, yd_ddot) -> (u, margins)`` with the controller's gains; margins a column."""
    gains = (ca.DM(controller.Kp), ca.DM(controller.Kd))

    def law(q, z, yd, yd_dot, yd_ddot):
        out = controller.law_with_gains(q, z, yd, yd_dot, yd_ddot, *gains)
        return out[0], ca.vertcat(*out[1:])
    return law


def _policy(controller) -> tuple:
    """``(condition names, thresholds)`` of the controller's regularity check."""
    names = ("det_Phi_m", "det_Phi_r")
    return names, np.full(len(names), controller.singularity_threshold)


def _period_function(plant, controller, trajectory, period, substeps, h, delay, alpha, u_max,
                     method, rtol, atol) -> ca.Function:
    """One control period ``(x, B, t, noise) -> (x_next, B_next, X, u, margins)``.

    ``B`` (nz × max(delay, 1)) holds the inputs already computed: with a delay, those that
    act on the next ``delay`` periods (first column first); without, the previous input.
    ``X`` (nx × substeps) are the plant states at the start of each step of the period, ``u``
    the input applied over it, ``margins`` those of the state the law was evaluated at.
    """
    nq, nz = plant.nq, plant.nz
    nx = nq + nz
    x, t, noise = ca.MX.sym("x", nx), ca.MX.sym("t"), ca.MX.sym("noise", nx)
    B = ca.MX.sym("B", nz, max(delay, 1))
    x_eval, t_eval = x + noise, t
    if alpha:  # the model's prediction of the state where the new input starts acting
        model, full = controller.robot, _held_flow(controller.robot, h, substeps)
        for j in range(delay):
            x_eval = full(x_eval, B[:, j])[:, -1]
        n = _prediction_steps(substeps, alpha)
        part = _held_flow(model, alpha * period / n, n)
        x_eval = part(x_eval, B[:, -1])[:, -1]
        t_eval = t + (delay + alpha) * period
    u_new, margins = _law(controller)(x_eval[:nq], x_eval[nq:], *trajectory.function(t_eval))
    if u_max is not None:
        u_new = ca.fmin(ca.fmax(u_new, -ca.DM(u_max)), ca.DM(u_max))
    applied = u_new if delay == 0 else B[:, 0]
    X = _held_flow(plant, h, substeps, method, rtol, atol)(x, applied)
    B_next = u_new if delay == 0 else ca.horzcat(B[:, 1:], u_new)
    return ca.Function("sampled_period", [x, B, t, noise],
                       [X[:, -1], B_next, ca.horzcat(x, X[:, :-1]), applied, margins],
                       ["x", "B", "t", "noise"], ["x_next", "B_next", "X", "u", "margins"])


def simulate_sampled(plant, controller, trajectory, t_final, q0, z0, control_period, delay=0,
                     predictor=None, method="rk4", dt=1e-3, rtol=1e-12, atol=1e-12, chunk=250,
                     u_max=None, noise_std=None, seed=0):
    """Sampled-data closed loop: the law once per ``control_period``, held (zero-order hold).

    Called by :func:`mm_casadi.simulate` when it gets ``control_period``; the arguments not
    described here are as there. At each sample ``t_k = k T_s`` the controller measures the
    state (plus noise, drawn once per sample), evaluates the law with ``y_d(t_k)`` and the
    input starts acting ``delay`` periods later; until the first computed input arrives, the
    law at the initial state is held. The plant is integrated between samples in steps
    ``h = min(dt, T_s)`` (RK4, or CVODES reporting every ``h``); outputs every ``dt``.

    Parameters
    ----------
    control_period : float
        ``T_s`` [s]; ``dt`` and ``T_s`` must be whole multiples of one another.
    delay : int
        Computation delay in samples (0: the input acts from its own sample on).
    predictor : {None, "mid", "end"}
        Evaluate the law at the controller's model's prediction of the state, and at
        ``y_d``, of the middle or end of the hold interval the new input acts on; the
        prediction integrates the model (RK4) with the inputs already computed (for the part
        of that interval, the latest one).

    Returns
    -------
    SimulationResult
        ``method`` is ``"sampled_<method>"``; ``u`` the input held at each output sample.
        Stops (``event`` set, arrays ending at the last regular sample) at the first sample
        whose law evaluation or output state is singular or non-finite: a run that diverges
        ends this way, a result rather than an exception.
    """
    alpha, delay = _alpha(predictor), _delay(delay)
    n_periods, substeps, h, decimation = sampling_grid(t_final, dt, control_period)
    period = substeps * h
    if method not in ("cvodes", "rk4"):
        raise ValueError(f"method must be 'cvodes' or 'rk4', got {method!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    rtol, atol = as_positive("rtol", rtol), as_positive("atol", atol)
    if trajectory.ny != controller.outputs.ny:
        raise ValueError(f"trajectory has {trajectory.ny} outputs, controller expects {controller.outputs.ny}")
    if (plant.nq, plant.nz) != (controller.robot.nq, controller.robot.nz):
        raise ValueError("plant and controller model have different state sizes")
    nq, nz = plant.nq, plant.nz
    nx = nq + nz
    x0 = np.concatenate([as_vector("q0", q0, nq), as_vector("z0", z0, nz)])
    u_max = None if u_max is None else as_gains("u_max", u_max, nz)
    sigma = np.zeros(nx) if noise_std is None else (
        np.broadcast_to(np.asarray(noise_std, dtype=float), (nx,)) if np.ndim(noise_std) == 0
        else as_vector("noise_std", noise_std, nx))
    if not np.all(np.isfinite(sigma)) or np.any(sigma < 0):
        raise ValueError(f"noise_std must be finite and >= 0, got {noise_std!r}")
    noise = np.random.default_rng(seed).normal(size=(n_periods + 1, nx)) * sigma
    n_steps = n_periods * substeps
    names, thresholds = _policy(controller)
    margins_fn = controller.outputs.functions["dets"]
    step = _period_function(plant, controller, trajectory, period, substeps, h, delay, alpha, u_max,
                            method, rtol, atol)

    def first_bad(values, finite):
        """Index and event of the first column that is non-finite or below a threshold."""
        low = ~(np.abs(values) >= thresholds[:, None]) & finite
        hits = [(int(np.argmin(finite)), None)] if not finite.all() else []
        hits += [(int(np.argmax(low[i])), i) for i in range(len(names)) if low[i].any()]
        return min(hits, key=lambda hit: hit[0]) if hits else None

    # Start: a singular initial state is refused, as in the continuous simulation.
    m0 = np.asarray(ca.vertcat(*margins_fn(x0[:nq]))).ravel()
    for name, value, threshold in zip(names, m0, thresholds):
        if not abs(value) >= threshold:
            raise SingularConfigurationError(name, float(value), float(threshold), 0.0, plant.name)
    u0, _ = _law(controller)(x0[:nq] + noise[0, :nq], x0[nq:] + noise[0, nq:], *trajectory(0.0))
    B = np.tile(np.asarray(u0, dtype=float), (1, max(delay, 1)))
    if u_max is not None:
        B = np.clip(B, -u_max[:, None], u_max[:, None])
    x, done, event = x0, 0, None
    states, inputs, chunks = [], [], {}
    total = n_periods + 1  # the last period only contributes its first state, at t_final
    while done < total and event is None:
        k = min(chunk, total - done)
        if k not in chunks:
            chunks[k] = step.mapaccum(f"sampled_chunk_{k}", k, 2)
        times = period * np.arange(done, done + k)
        try:
            out = chunks[k](x, B, times[None, :], noise[done:done + k].T)
        except RuntimeError as exc:  # CVODES failed somewhere in this chunk: redo it period by period
            out, event = None, exc
        if out is None:
            if k > 1:
                chunk = 1
                event = None
                continue
            event = SingularityEvent("integrator_failure", float(times[0] + period), float("nan"),
                                     f"{plant.name}: integrator failed after t = {times[0]:.6g} s: "
                                     f"{str(event).splitlines()[0]}")
            break
        x_next, B_next, X, U, M = (np.asarray(v, dtype=float) for v in out)
        limit = n_steps + 1 - done * substeps  # steps beyond t_final (of the last period) go
        X = X.reshape(nx, k * substeps)[:, :limit]
        U = np.repeat(U.reshape(nz, k), substeps, axis=1)[:, :limit]
        # the law's own check at each sample, and the true states' margins at each step
        law_hit = first_bad(M.reshape(len(names), k), np.all(np.isfinite(U[:, ::substeps]), axis=0))
        finite = np.all(np.isfinite(X), axis=0)
        state_m = np.asarray(ca.vertcat(*margins_fn.map(X.shape[1])(np.where(finite, X, 0.0)[:nq]))).reshape(len(names), -1)
        state_hit = first_bad(state_m, finite)
        stop = None
        if law_hit:
            stop = (law_hit[0] * substeps, law_hit[1], "law", M.reshape(len(names), k)[:, law_hit[0]])
        if state_hit and (stop is None or state_hit[0] < stop[0]):
            stop = (state_hit[0], state_hit[1], "state", state_m[:, state_hit[0]])
        if stop is not None:
            i, which, _, values = stop
            t_stop = h * (done * substeps + i)
            if which is None:
                event = SingularityEvent("integrator_failure", float(t_stop), float("nan"),
                                         f"{plant.name}: non-finite state or input at t = {t_stop:.6g} s")
            else:
                event = SingularityEvent.singular(names[which], t_stop, values[which], thresholds[which],
                                                  plant.name)
            X, U = X[:, :i], U[:, :i]
        states.append(X)
        inputs.append(U)
        x, B = x_next[:, -1], B_next[:, -B.shape[1]:]
        done += k
    X, U = np.hstack(states).T, np.hstack(inputs).T
    keep = np.arange(0, X.shape[0], decimation)
    t = h * keep
    return result_from_states(plant, controller, trajectory, t, X[keep], f"sampled_{method}", event, U[keep])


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
