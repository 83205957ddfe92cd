"""The closed loop integrated in C (RK4, DOP853, sampled-data): the compiled simulation backend."""
from __future__ import annotations

import ctypes
import os

import numpy as np

from . import codegen
from .c_api import STATUS
from .compiled_status import _ptr
from .margins import first_singular
from .results import SimulationResult, SingularityEvent
from .stops import first_torque_over
from .loops import _alpha, _delay, sampling_grid
from .validation import as_positive, as_steps, as_vector

__all__ = ["CompiledSimulation"]


def _available_memory() -> int:
    """Bytes of physical memory available now (half of it when unknown)."""
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 1 << 30


class CompiledSimulation:
    """``simulate`` of a compiled library and the assembly of its result from C evaluations (a
    part of :class:`~mm_casadi.compiled.CompiledController`: it needs the sizes, ``p``,
    ``parameters``, the bound functions ``_f``, :class:`CompiledMargins` and :class:`StatusMapping`)."""


    def simulate(self, q0, z0, t_final: float = 10.0, dt: float = 1e-3, t0: float = 0.0,
                 control_period=None, delay: int = 0, predictor=None, output_dt=None,
                 max_output_bytes=None, method: str = "rk4", rtol: float = 1e-8, atol: float = 1e-8,
                 max_steps: int = 1_000_000, stats: dict | None = None, state0=None) -> SimulationResult:
        """The closed loop along the compiled trajectory, integrated in C (a loop, no Python).

        Parameters
        ----------
        t_final, dt : float
            Duration and step [s] (with ``method="dop853"``: the output sample time); horizon,
            step and :attr:`p` are runtime arguments of the C loop, whose memory is that of the
            requested output only.
        method : {"rk4", "dop853"}
            Classical RK4 with the fixed step ``dt``, or the error-controlled Dormand–Prince
            8(5,3) (``<model>_simulate_adaptive``: per-state error scale ``atol + rtol |x|``,
            RMS norm, as ``scipy.integrate.DOP853``), its dense output sampled every ``dt``;
            the continuous law only.
        rtol, atol : float
            Tolerances of ``"dop853"``.
        max_steps : int
            Steps ``"dop853"`` may take before it stops with an ``integrator_failure`` event.
        stats : dict, optional
            Filled with ``rhs_evaluations``, ``steps`` and ``rejected_steps`` (``"dop853"``), or
            ``rhs_evaluations`` (``"rk4"``: four per step).
        control_period, delay, predictor : optional
            Sampled-data control as in :func:`mm_casadi.simulate` (then the RK4 step is
            ``min(dt, control_period)``); by default the law is evaluated at every RK4 stage.
        output_dt : float, optional
            Output sample time [s], a multiple of ``dt`` (default ``dt``).
        state0 : array_like, optional
            Initial state of a law with a state of its own (``controller.initial_state``;
            zeros without a controller).
        max_output_bytes : int, optional
            Refuse a request whose output (and its post-processing) needs more memory than
            this; default: half the memory available now.

        Returns
        -------
        SimulationResult
            ``method`` ``"compiled_rk4"``, ``"compiled_dop853"`` or ``"compiled_sampled_rk4"``; stops at the first
            singular or non-finite step with ``event`` set, like :func:`mm_casadi.simulate`.

        Raises
        ------
        SingularConfigurationError
            The initial state is already singular.
        ValueError
            Bad arguments, or an output that would not fit in ``max_output_bytes``.
        """
        self._f["simulate"]  # LibraryError when compiled without a trajectory
        nx = self.nq + self.nz + self.n_state
        xi0 = self.controller.initial_state(state0) if self.controller is not None else \
            (np.zeros(self.n_state) if state0 is None else as_vector("state0", state0, self.n_state))
        x0 = np.concatenate([as_vector("q0", q0, self.nq), as_vector("z0", z0, self.nz), xi0])
        t0 = float(as_vector("t0", [t0], 1)[0])
        if method not in ("rk4", "dop853"):
            raise ValueError(f"method must be 'rk4' or 'dop853', got {method!r}")
        adaptive = method == "dop853"
        if adaptive:
            rtol, atol = as_positive("rtol", rtol), as_positive("atol", atol)
            if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
                raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
            if control_period is not None:
                raise ValueError("method='dop853' integrates the continuous law: no control_period")
        if control_period is None:
            if delay or predictor is not None:
                raise ValueError("delay and predictor need a control_period")
            t_final, h, n_steps = as_steps(t_final, dt)
            substeps, decimation, alpha, delay = 0, 1, 0.0, 0
        else:
            alpha, delay = _alpha(predictor), _delay(delay)
            if delay > codegen.MAX_DELAY:
                raise ValueError(f"delay must be <= {codegen.MAX_DELAY} samples, got {delay}")
            n_periods, substeps, h, decimation = sampling_grid(t_final, dt, control_period)
            n_steps = n_periods * substeps
        if output_dt is not None:
            factor = as_positive("output_dt", output_dt) / (h * decimation)
            if abs(factor - round(factor)) > 1e-9 * factor or round(factor) < 1:
                raise ValueError(f"output_dt ({output_dt}) must be a whole multiple of dt ({h * decimation})")
            decimation *= round(factor)
        rows = n_steps // decimation + 1
        per_row = 8 * (2 * (nx + 1 + self.nz + self.ncond) + 3 * nx + 10 * self.ny + self.ny ** 2 + 8)
        limit = _available_memory() // 2 if max_output_bytes is None else int(max_output_bytes)
        if rows * per_row > limit:
            raise ValueError(f"{self.name}: the requested output has {rows:,} rows, about "
                             f"{rows * per_row / 2**30:.3g} GiB with its post-processing, more than the "
                             f"{limit / 2**30:.3g} GiB allowed: pass output_dt to keep fewer rows")
        if self._clipped and self._on_limit != "refuse":
            raise ValueError(f"{self.name}: the compiled closed loop applies torque limits with "
                             f"on_torque_limit='qp' or 'refuse' (not {self._on_limit!r}); simulate this "
                             "controller with mm_casadi.simulate")
        start = self.conditions_batch(x0[None, :])[0]  # the law's first check, at (q0, z0)
        thresholds = self._p[self.parameters.thresholds]
        hit = first_singular(start, thresholds)
        if hit is not None:
            raise self._singular_error(hit[1], start[hit[1]], thresholds[hit[1]], t0)
        XT, U, M = np.empty((rows, nx + 1)), np.empty((rows, self.nz)), np.empty((rows, self.ncond))
        n_rows, t_stop, stop_margins = ctypes.c_long(0), ctypes.c_double(0.0), np.full(self.ncond, np.nan)
        if adaptive:
            counts = (ctypes.c_long * 3)()
            status = self._f["simulate_adaptive"](_ptr(x0), t0, h * decimation, rows - 1, rtol, atol, max_steps,
                                                  _ptr(self._p), rows, _ptr(XT), _ptr(U), _ptr(M),
                                                  ctypes.byref(n_rows), ctypes.byref(t_stop), _ptr(stop_margins),
                                                  counts)
            counts = {"rhs_evaluations": counts[0], "steps": counts[1], "rejected_steps": counts[2]}
        else:
            status = self._f["simulate"](_ptr(x0), t0, h, n_steps, substeps, delay, alpha, decimation,
                                         _ptr(self._p), rows, _ptr(XT), _ptr(U), _ptr(M), ctypes.byref(n_rows),
                                         ctypes.byref(t_stop), _ptr(stop_margins))
            counts = {"rhs_evaluations": 4 * round((t_stop.value - t0) / h)}
        counts["limits_active"] = status == STATUS["LIMITED"]  # the torque QP's limits at a row
        status = STATUS["OK"] if status == STATUS["LIMITED"] else status
        if stats is not None:
            stats.update(counts)
        k, t_event, event = n_rows.value, t_stop.value, None
        if status == STATUS["SINGULAR"]:
            event = SingularityEvent.from_error(self._singular(status, stop_margins, self._p, time=t_event))
        elif status == STATUS["NONFINITE_OUTPUT"]:
            event = SingularityEvent("integrator_failure", t_event, float("nan"),
                                     f"{self.name}: non-finite state or input at t = {t_event:.6g} s")
        elif status == STATUS["INTEGRATION_FAILED"]:
            event = SingularityEvent("integrator_failure", t_event, float("nan"),
                                     f"{self.name}: DOP853 stopped at t = {t_event:.6g} s after {counts['steps']:,} "
                                     f"steps (step below 10 ulp of t, or max_steps = {max_steps:,} reached)")
        elif status != STATUS["OK"]:
            self._raise(status, stop_margins)
        if self._clipped:  # "refuse": checked at the kept rows, as the Python loops check theirs
            torque = first_torque_over(U[:k].T, XT[:k, nx], self._limits, self.u_names, self.u_units, self.name)
            if torque is not None:
                k, event = max(torque[0], 1), torque[1]
        method = f"compiled_{method}" if control_period is None else "compiled_sampled_rk4"
        return self._result(XT[:k, nx], XT[:k, :nx], U[:k], method, event)

    def _result(self, t, X, U, method, event):
        """The :class:`SimulationResult` of sampled states, every quantity evaluated in C except a
        law with a state's determinants (of its own ``Φ_ext``, which depend on ``z``): from the
        controller when one is attached, else the static Φ's of the C margins."""
        n, Q = t.size, np.ascontiguousarray(X[:, :self.nq])
        Z = np.ascontiguousarray(X[:, self.nq:self.nq + self.nz])
        Y, desired = np.empty((n, self.ny)), [np.empty((n, self.ny)) for _ in range(3)]
        for status in (self._f["outputs_batch"](n, _ptr(Q), _ptr(Y)),
                       self._f["desired_batch"](n, _ptr(np.ascontiguousarray(t)), *(_ptr(d) for d in desired))):
            if status != STATUS["OK"]:
                self._raise(status, (np.nan,) * self.ncond)
        margins = self.margins_batch(Q, sigma_min=False, with_Phi=True)
        y_dot = np.einsum("nij,nj->ni", margins["Phi"], Z)  # ẏ = Φ z: the outputs' Jacobian, for any law
        det_m, det_r = margins["det_Phi_m"], margins["det_Phi_r"]
        if self.n_state and self.controller is not None:  # a law with a state: its own determinants (of Φ_ext)
            det_m, det_r = self.controller.determinants(Q, Z)
        rows = [r + i for r in self.interface["signals"]["y"].get("orientation_rows", []) for i in range(3)]
        if rows and self.controller is not None:  # orientation errors: e, ė (desired 0), as in Python
            e, e_dot, _ = (np.asarray(v).T for v in self.controller.outputs.functions["error"].map(n)(
                Q.T, Z.T, desired[0].T, desired[1].T))
            Y[:, rows], y_dot[:, rows], desired[0][:, rows], desired[1][:, rows] = e[:, rows], e_dot[:, rows], 0.0, 0.0
        P = self.parameters
        signals = self.interface["signals"]
        Kp, Kd = (np.array(self._p[P.kp]), np.array(self._p[P.kd])) if P.gains == ("Kp", "Kd") else (None, None)
        return SimulationResult(t=t, q=Q, z=Z, y=Y, yd=desired[0], e=Y - desired[0], y_dot=y_dot, yd_dot=desired[1],
                                e_dot=y_dot - desired[1], u=U, det_Phi_m=det_m, det_Phi_r=det_r, q_names=tuple(signals["q"]["names"]),
                                z_names=tuple(signals["z"]["names"]), method=method, event=event,
                                controller_state=X[:, self.nq + self.nz:] if self.n_state else None, Kp=Kp, Kd=Kd,
                                y_labels=tuple(signals["y"]["names"]), u_labels=tuple(signals["u"]["names"]),
                                y_units=tuple(u.strip("-") for u in signals["y"]["units"]),
                                u_units=tuple(signals["u"]["units"]))
