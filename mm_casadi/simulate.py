"""Closed-loop simulation on the same SX graphs: CasADi's variable-step CVODES or fixed-step RK4."""
from __future__ import annotations

import casadi as ca
import numpy as np

from .results import SimulationResult
from .stops import StopRules, failure_event
from .validation import as_gains, as_positive, as_steps, as_vector

__all__ = ["simulate", "closed_loop", "rk4_step", "result_from_states"]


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


def _noise_std(noise_std, nx):
    if noise_std is None:
        return np.zeros(nx)
    sigma = np.broadcast_to(np.asarray(noise_std, dtype=float), (nx,)) if np.ndim(noise_std) == 0 \
        else as_vector("noise_std", noise_std, nx)
    if not np.all(np.isfinite(sigma)) or np.any(sigma < 0):
        raise ValueError(f"noise_std must be finite and >= 0, got {noise_std!r}")
    return sigma


def simulate(plant, controller, trajectory, t_final, q0, z0, method: str = "cvodes",
             dt: float = 1e-3, rtol: float = 1e-12, atol: float = 1e-12,
             chunk: int = 250, u_max=None, noise_std=None, seed=0,
             preflight: bool = True, state0=None, control_period=None, delay: int = 0,
             predictor=None) -> SimulationResult:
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
    method : {"cvodes", "rk4", "dop853"}
        Variable-step BDF (tolerances ``rtol``/``atol``), fixed-step RK4 (step ``dt``), or
        the controller compiled to C (:func:`~mm_casadi.compiled.compiled_for`, reused by
        content hash) and integrated there by DOP853 (``rtol``/``atol``, dense output every
        ``dt``; :meth:`CompiledController.simulate`): the plant must be the controller's model,
        without noise, saturation, controller state or pre-flight.
    dt : float
        Output sample time [s] (and the RK4 step); noise is sampled and held at this rate.
    chunk : int
        Samples integrated per call between regularity checks.
    u_max : float or array_like (nz), optional
        Actuator limits: the applied input is clipped to ``±u_max`` [N m, N].
    noise_std : float or array_like (nq + nz), optional
        Standard deviation of Gaussian measurement noise on ``(q, z)`` seen by the controller
        (drawn once per sample, held in between; SI units of each coordinate). A sampled
        signal: needs ``method="rk4"`` (CVODES stalls on its jumps at tight tolerances).
    seed : int
        Seed of the noise generator (results are reproducible).
    preflight : bool
        First check that the desired trajectory stays reachable and regular from the start's
        arm configuration (:func:`mm_casadi.regularity.preflight`, or the controller's own
        ``preflight(trajectory, t_final, q0)`` when it has one), and refuse it if not.
    state0 : array_like, optional
        Initial state of a controller that has one (``controller.n_state``); default zeros.
    control_period, delay, predictor : optional
        Sampled-data control: the law once per ``control_period`` [s], held, acting
        ``delay`` samples late, optionally at a predicted state
        (:func:`mm_casadi.sampled.simulate_sampled`). Without it the law is continuous.

    Returns
    -------
    SimulationResult
        ``u`` is the input actually applied (after noise and saturation, or the policy's
        torque limits). Stops early, with ``event`` set, at the first sample where a margin of
        the controller's regularity policy falls below its threshold or changes sign (a
        singular set crossed between samples), where the integrator fails (attributed to the
        condition it ran into), or where a torque exceeds a limit the policy refuses; the
        arrays end at the last regular sample, and no NaN/Inf reaches the result.

    Raises
    ------
    SingularConfigurationError, UnreachableTargetError
        A singular start, or (with ``preflight``) a desired trajectory that leaves the reach or
        the regular set; the condition and time are named.
    """
    if control_period is not None:
        from .sampled import simulate_sampled
        return simulate_sampled(plant, controller, trajectory, t_final, q0, z0, control_period, delay,
                                predictor, method, dt, rtol, atol, chunk, u_max, noise_std, seed, preflight,
                                state0)
    if delay or predictor is not None:
        raise ValueError("delay and predictor need a control_period")
    if method == "dop853":
        return _simulate_compiled(plant, controller, trajectory, t_final, q0, z0, dt, rtol, atol,
                                  u_max=u_max, noise_std=noise_std, state0=state0)
    t_final, dt, n_steps = as_steps(t_final, dt)
    rtol, atol = as_positive("rtol", rtol), as_positive("atol", atol)
    if method not in ("cvodes", "rk4"):
        raise ValueError(f"method must be 'cvodes', 'rk4' or 'dop853', got {method!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    if controller.hybrid:
        raise ValueError(f"{type(controller).__name__} is a hybrid law (modes {', '.join(controller.modes)}): "
                         "its mode switches are not simulated yet")
    nc = controller.n_state
    x0 = np.concatenate([as_vector("q0", q0, plant.nq), as_vector("z0", z0, plant.nz),
                         controller.initial_state(state0)])
    u_max = None if u_max is None else as_gains("u_max", u_max, plant.nz)
    if noise_std is not None and method != "rk4":
        raise ValueError("noise_std needs method='rk4': the noise is a sampled, piecewise-constant signal")
    nx = plant.nq + plant.nz + nc
    noise = np.random.default_rng(seed).normal(size=(n_steps + 1, nx))
    noise *= np.r_[_noise_std(noise_std, plant.nq + plant.nz), np.zeros(nc)]
    rules = StopRules(plant, controller)
    loop = closed_loop(plant, controller, trajectory, rules.input_bounds(u_max))
    loop = loop.expand() if controller.is_sx else loop  # a solver stage stays a call
    advancers = {}

    def advance(k):
        if k not in advancers:
            advancers[k] = (_advance_cvodes(loop, dt, k, rtol, atol) if method == "cvodes"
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
        or, with RK4, of a fixed step that did not resolve the motion."""
        stops = [stop for stop in (rules.first(X, times, previous),
                                   unresolved_step(X, times, x_previous) if method == "rk4" else None) if stop]
        return min(stops, key=lambda stop: stop[0]) if stops else None

    def integrate(k):
        """The next ``k`` samples; on an integrator failure, the samples before it and the event."""
        x_start, t_start = states[-1][:, -1], dt * done
        try:
            return advance(k)(x_start, t_start, noise[done:done + k].T), None
        except RuntimeError as exc:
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
            return X, failure_event(controller, plant, dt * (done + X.shape[1] + 1),
                                    rules.margins((X[:, -1] if X.shape[1] else x_start)[:, None])[0], exc)

    start = rules.check_start(x0)
    if preflight:
        rules.preflight(trajectory, t_final, x0, method, dt)
    states, event, done, previous = [x0[:, None]], None, 0, start
    while done < n_steps and event is None:
        k = min(chunk, n_steps - done)
        X, event = integrate(k)
        hit = first_event(X, dt * np.arange(done + 1, done + X.shape[1] + 1), previous,
                          states[-1][:, -1]) if X.shape[1] else None
        if hit:
            i, event = hit
            X = X[:, :i]
        states.append(X)
        done += X.shape[1]
        if X.shape[1]:
            previous = rules.margins(X[:, -1:])[0]
    X = np.hstack(states).T
    t = dt * np.arange(X.shape[0])
    u = np.asarray(loop.map(t.size)(t[None, :], X.T, noise[:t.size].T)[1]).T
    torque = rules.first_torque(u.T, t)
    if torque is not None:
        i, event = torque
        X, t, u = X[:max(i, 1)], t[:max(i, 1)], u[:max(i, 1)]
    return result_from_states(plant, controller, trajectory, t, X, method, event, u)


def _simulate_compiled(plant, controller, trajectory, t_final, q0, z0, dt, rtol, atol, **unsupported):
    """``method="dop853"``: the closed loop in C (its own checks of arguments and regularity)."""
    from .compiled import compiled_for

    given = [k for k, v in unsupported.items() if v is not None]
    if given or plant is not controller.robot or controller.n_state:
        why = ", ".join(given) or ("a plant other than the controller's model" if plant is not controller.robot
                                   else "a controller with a state of its own")
        raise ValueError(f"method='dop853' runs the compiled closed loop of the controller's model: {why} "
                         "not supported (use 'cvodes' or 'rk4')")
    return compiled_for(controller, trajectory).simulate(q0, z0, t_final, dt, method="dop853", rtol=rtol, atol=atol)


#: A fixed step is unresolved when it misses the Euler prediction by this many Euler increments.
_UNRESOLVED = 100.0

def result_from_states(plant, controller, trajectory, t, X, method, event=None, u=None) -> SimulationResult:
    """Evaluate outputs, errors and margins along sampled states ``X`` (N, nq + nz, then the
    controller's own state if it has one); the inputs ``u`` (N, nz) default to the controller's
    law at the exact states (a controller with a state needs them given)."""
    n, nx, nc = X.shape[0], plant.nq + plant.nz, controller.n_state
    q, z = X[:, :plant.nq], X[:, plant.nq:nx]
    outputs = controller.outputs
    plant_outputs = outputs if plant is controller.robot else outputs.rebuild(plant)
    yd, yd_dot, yd_ddot = trajectory(t)
    y = np.asarray(plant_outputs.functions["y"].map(n)(q.T)).T
    det_m, det_r, Phi = plant_outputs.functions["margins"].map(n)(q.T)
    y_dot = np.einsum("inj,nj->ni", np.asarray(Phi).reshape(outputs.ny, n, plant.nz), z)
    if nc or plant is not controller.robot:  # the law's own determinants (of its model; may depend on z)
        det_m, det_r = controller.determinants(q, z)
    if u is None:
        u = _inputs_along(controller, trajectory, t, X[:, :nx], X[:, nx:])
    return SimulationResult.assemble(plant, t, X[:, :nx], y, y_dot, yd, yd_dot, u, det_m, det_r, method,
                                     event, controller_state=X[:, nx:] if nc else None,
                                     y_labels=outputs.labels, gains=controller.result_gains())


def _inputs_along(controller, trajectory, t, X, Xi) -> np.ndarray:
    """The law's inputs (N, nz) at the states ``X`` (N, nq + nz) and law states ``Xi`` (N, n_state)."""
    robot = controller.robot
    ts, x, xi = ca.MX.sym("t"), ca.MX.sym("x", robot.nq + robot.nz), ca.MX.sym("xi", controller.n_state)
    u = controller.feedback(x[:robot.nq], x[robot.nq:], xi, ts, trajectory)[0]
    law = ca.Function("law_along", [ts, x, xi], [u])
    law = law.expand() if controller.is_sx else law
    return np.asarray(law.map(t.size)(t[None, :], X.T, Xi.T)).T
