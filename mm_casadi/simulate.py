"""The simulation engine: one entry point, one argument check, the loop as data, the integrator a registered backend."""
from __future__ import annotations

import numpy as np

from .backends import Run, available_memory, backend, backend_names
from .errors import HybridLawError
from .hybrid import simulate_hybrid
from .loops import Continuous, Sampled, closed_loop, rk4_step
from .results import SimulationResult, result_from_states
from .validation import as_gains, as_positive, as_vector

__all__ = ["simulate", "closed_loop", "rk4_step", "result_from_states", "Continuous", "Sampled"]


def simulate(plant, controller, trajectory, t_final, q0, z0, method: str = "cvodes",
             dt: float = 1e-3, rtol: float = 1e-12, atol: float = 1e-12,
             chunk: int = 250, u_max=None, noise_std=None, seed=0,
             preflight: bool = True, state0=None, control_period=None, delay: int = 0,
             predictor=None, loop=None, max_output_bytes=None, output_dt=None) -> SimulationResult:
    """Simulate ``plant`` under ``controller`` tracking ``trajectory`` from ``(q0, z0)``.

    Parameters
    ----------
    plant : MobileManipulator
        The simulated robot; may have other parameters than ``controller.robot``.
    controller : ControlLaw
        Any law of :mod:`mm_casadi.laws` (:class:`DecouplingController`, :class:`ExtendedController`, …).
    trajectory : DesiredTrajectory
    t_final : float
        Duration [s], > 0.
    q0, z0 : array_like
        Initial configuration (nq) and auxiliary velocities (nz).
    method : str
        The integrator, a registered backend (:mod:`mm_casadi.backends`): ``"cvodes"``
        (variable-step BDF, tolerances ``rtol``/``atol``), ``"rk4"`` (fixed step ``dt``), or the
        law compiled to C (:func:`~mm_casadi.compiled.compiled_for`, reused by content hash)
        and integrated there: ``"dop853"`` (``rtol``/``atol``, dense output every ``dt``) or
        ``"compiled_rk4"``; the compiled ones need the plant to be the controller's model, without
        noise, saturation or a law state.
    dt : float
        Output sample time [s] (and the RK4 step); noise is sampled and held at this rate.
    rtol, atol : float
        Relative and absolute tolerances of the variable-step integrators (``"cvodes"``,
        ``"dop853"``; default 1e-12 each, in the units of the state).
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
        First run the law's pre-flight (:meth:`~mm_casadi.laws.ControlLaw.preflight`: that the
        desired trajectory stays reachable and regular from the start, and the gains fit the
        step), and refuse the run if not.
    state0 : array_like, optional
        Initial state of a law that has one (``controller.n_state``); default zeros.
    control_period, delay, predictor : optional
        Sampled-data control, short for ``loop=Sampled(control_period, delay, predictor)``: the
        law once per ``control_period`` [s], held, acting ``delay`` samples late, optionally at
        a predicted state (:func:`mm_casadi.sampled.simulate_sampled`).
    loop : Continuous or Sampled, optional
        How the law closes the loop (default: continuous, or sampled with ``control_period``).
    max_output_bytes : int, optional
        Refuse a run whose samples need more memory than this (default: half the memory
        available now), before anything is allocated.
    output_dt : float, optional
        Keep every ``output_dt`` [s] only, a whole multiple of ``dt`` (default ``dt``): the
        integrator still steps ``dt`` and the stop rules see every step, but only the kept
        samples (and the last regular one of a run that stops) are stored, so a long run
        needs the memory of its output only.

    Returns
    -------
    SimulationResult
        A hybrid law (:attr:`~mm_casadi.laws.ControlLaw.transitions`) runs its modes in turn
        in this one call (:func:`~mm_casadi.hybrid.simulate_hybrid`): the result carries the
        mode per sample and the switch times. ``u`` is the input actually applied (after noise and saturation, or the policy's
        torque limits). Stops early, with ``event`` set, at the first sample where a margin of
        the controller's regularity policy falls below its threshold or changes sign (a
        singular set crossed between samples), where the integrator fails (attributed to the
        condition it ran into), or where a torque exceeds a limit the policy refuses; the
        arrays end at the last regular sample, and no NaN/Inf reaches the result.

    Raises
    ------
    ValueError
        A bad argument (named), or a run too long for the memory (use a longer ``dt``).
    SingularConfigurationError, UnreachableTargetError
        A singular start, or (with ``preflight``) a desired trajectory that leaves the reach or
        the regular set; the condition and time are named.
    """
    run = check_run(plant, controller, trajectory, t_final, q0, z0, method, dt, rtol, atol, chunk, u_max,
                    noise_std, seed, preflight, state0, control_period, delay, predictor, loop, max_output_bytes,
                    output_dt)
    return simulate_hybrid(run) if controller.hybrid else backend(method).simulate(run)


def check_run(plant, controller, trajectory, t_final, q0, z0, method="cvodes", dt=1e-3, rtol=1e-12, atol=1e-12,
              chunk=250, u_max=None, noise_std=None, seed=0, preflight=True, state0=None, control_period=None,
              delay=0, predictor=None, loop=None, max_output_bytes=None, output_dt=None) -> Run:
    """The arguments of :func:`simulate` checked into a :class:`~mm_casadi.backends.Run`.

    Raises
    ------
    ValueError
        Naming the argument, or the memory the run would need.
    """
    backend(method)  # an unknown method, named with the registered ones
    if loop is None:
        if control_period is None and (delay or predictor is not None):
            raise ValueError("delay and predictor need a control_period")
        loop = Continuous() if control_period is None else Sampled(control_period, delay, predictor)
    elif control_period is not None or delay or predictor is not None:
        raise ValueError("give either loop or control_period/delay/predictor, not both")
    if not isinstance(loop, (Continuous, Sampled)):
        raise ValueError(f"loop must be Continuous() or Sampled(...), got {loop!r}")
    n_steps, h, decimation = loop.grid(t_final, dt)
    if output_dt is not None:
        factor = as_positive("output_dt", output_dt) / dt
        if round(factor) < 1 or abs(factor - round(factor)) > 1e-9 * factor or n_steps % (decimation * round(factor)):
            raise ValueError(f"output_dt ({output_dt}) must be a whole multiple of dt ({dt}) that divides "
                             f"t_final ({t_final})")
        decimation *= round(factor)
    rtol, atol = as_positive("rtol", rtol), as_positive("atol", atol)
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    if trajectory.ny != controller.outputs.ny:
        raise ValueError(f"trajectory has {trajectory.ny} outputs, controller expects {controller.outputs.ny}")
    if (plant.nq, plant.nz) != (controller.robot.nq, controller.robot.nz):
        raise ValueError("plant and controller model have different state sizes")
    if controller.hybrid and not backend(method).hybrid:
        raise HybridLawError(f"{type(controller).__name__} is a hybrid law (modes {', '.join(controller.modes)}): "
                             f"method={method!r} does not switch modes (the C API has none); use one of "
                             f"{', '.join(repr(n) for n in backend_names() if backend(n).hybrid)}")
    if controller.hybrid and isinstance(loop, Sampled):
        raise HybridLawError(f"{type(controller).__name__} is a hybrid law: its modes switch in continuous "
                             "loops only (no control_period)")
    x0 = np.concatenate([as_vector("q0", q0, plant.nq), as_vector("z0", z0, plant.nz),
                         controller.initial_state(state0)])
    u_max = None if u_max is None else as_gains("u_max", u_max, plant.nz)
    nx = plant.nq + plant.nz
    if noise_std is not None:
        noise_std = np.broadcast_to(np.asarray(noise_std, dtype=float), (nx,)) if np.ndim(noise_std) == 0 \
            else as_vector("noise_std", noise_std, nx)
        if not np.all(np.isfinite(noise_std)) or np.any(noise_std < 0):
            raise ValueError(f"noise_std must be finite and >= 0, got {noise_std!r}")
    # the samples the run keeps: states (twice, while joined), inputs and the result's arrays, per
    # output sample; the noise, drawn once per step, for every step
    ny, nz, nc = controller.outputs.ny, plant.nz, controller.n_state
    rows = n_steps // decimation + 1
    per_row = 8 * (3 * (nx + nc) + 2 * nz + 10 * ny + ny * nz + 8)
    needed = rows * per_row + (8 * (n_steps + 1) * (nx + nc) if noise_std is not None else 0)
    limit = available_memory() // 2 if max_output_bytes is None else int(max_output_bytes)
    if needed > limit:
        raise ValueError(f"{plant.name}: t_final = {t_final:g} s in steps of {h:g} s keeps {rows:,} samples, about "
                         f"{needed / 2**30:.3g} GiB, more than the {limit / 2**30:.3g} GiB allowed: "
                         "take a longer dt or output_dt, or a shorter t_final")
    return Run(plant, controller, trajectory, loop, method, float(t_final), float(dt), h, n_steps, decimation, x0,
               rtol, atol, int(chunk), u_max, noise_std, seed, bool(preflight),
               output_dt=None if output_dt is None else float(output_dt))
