"""The decoupling law as a compiled shared library, called through ctypes."""
from __future__ import annotations

import ctypes
import os
import tempfile
import threading
import weakref
from types import SimpleNamespace

import numpy as np

from . import codegen, fastcall
from .backends import register_backend
from .c_api import STATUS, status_name
from .errors import LibraryError, NonFiniteResultError, SingularConfigurationError, TorqueLimitError
from .margins import first_singular
from .results import SimulationResult, SingularityEvent
from .loops import Sampled, _alpha, _delay, sampling_grid
from .runtime import RuntimeParameters, model_parameters
from .validation import as_batch, as_positive, as_steps, as_vector

__all__ = ["CompiledController", "compile_controller", "compiled_for"]



def _ptr(array: np.ndarray):
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class _Closed(dict):
    """The functions of a closed library: every lookup raises."""

    def __init__(self, name: str):
        super().__init__()
        self.name = name

    def __missing__(self, key):
        raise LibraryError(f"{self.name}: the library was closed")


def _available_memory() -> int:
    """Bytes of physical memory available now (half of it when unknown)."""
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 1 << 30


class CompiledController:
    """A :class:`DecouplingController` compiled to C; same law, same arguments, no Python in the loop.

    Build it with :func:`compile_controller`, or load a build with :meth:`from_build`. Every
    method validates its arguments (shapes, dtypes, finiteness) before any pointer reaches
    C, and turns the C status codes into :class:`SingularConfigurationError`,
    ``ValueError`` or :class:`LibraryError`. Calls are reentrant: one instance may be used
    from many threads at once (ctypes releases the GIL during the call).

    Parameters
    ----------
    controller : DecouplingController or None
        Checked against the library (model name, signal names and sizes, and the law at the
        manifest's probe state with this controller's gains): a mismatch raises
        :class:`LibraryError`. Its gains and thresholds (and, for a parametric library, its
        link masses and payload) become :attr:`p`.
    trajectory : DesiredTrajectory or None
        The trajectory compiled into the library, for reference.
    library : codegen.Library

    Attributes
    ----------
    extension : bool
        Call :meth:`torque` through the ``_mm_fastcall`` CPython extension (built beside the
        library where Python's headers exist, :mod:`mm_casadi.fastcall`); ctypes otherwise.

    Attributes
    ----------
    p : numpy.ndarray
        The runtime parameter vector every call uses (read-only; see :meth:`with_parameters`).
    parameters : RuntimeParameters
        Its layout: names, units, defaults, bounds.
    interface : dict
        The library's description (dimensions, signals, units, policy).
    """

    def __init__(self, controller, trajectory, library: codegen.Library, p=None, extension: bool = True):
        self.controller, self.trajectory, self.library = controller, trajectory, library
        self.interface = interface = library.interface
        self.parameters = RuntimeParameters.from_dict(interface["parameters"])
        dims = interface["dimensions"]
        self.nq, self.nz, self.ny, self.ncond = dims["nq"], dims["nz"], dims["ny"], dims["n_conditions"]
        self.n_state, self.terms = dims["n_state"], tuple(interface["law"]["terms"])
        signals, policy = interface["signals"], interface["regularity_policy"]
        self.conditions = tuple(policy["conditions"])
        limits = policy["torque_limits"]
        self._limits = None if limits is None else np.array(limits, dtype=float)
        self._on_limit = policy["on_torque_limit"]
        self._qp = {k: policy.get(k) for k in ("qp_priority", "qp_weights")}
        # with "qp" the generated law keeps its torque within the limits itself; otherwise Python applies them
        self._clipped = self._limits is not None and self._on_limit != "qp"
        self._names = SimpleNamespace(nq=self.nq, q_names=tuple(signals["q"]["names"]),
                                      z_names=tuple(signals["z"]["names"]), u_names=tuple(signals["u"]["names"]))
        if p is None:
            p = self.parameters.defaults if controller is None else self._check_controller(controller)
        self._p = np.ascontiguousarray(self.parameters.check(p))
        self._p.flags.writeable = False
        self._local = threading.local()  # per-thread buffers of the ctypes path
        # the law through the METH_FASTCALL extension (not with torque limits, which Python applies)
        self._law = fastcall.fast_law(library, self._p, self._torque_ctypes) \
            if extension and not self._clipped and not self.n_state else None
        self._fast_torque = None if self._law is None else self._law.torque
        if self._fast_torque is not None:
            self.torque = self._fast_torque  # no Python frame in between: the call costs what the law costs
        if self.n_state:
            self.torque = self._torque_state

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_build(cls, path) -> "CompiledController":
        """Load a build directory (made by :func:`compile_controller` or :func:`codegen.build`)
        without the CasADi model: sizes, names and defaults come from its manifest."""
        return cls(None, None, codegen.load(path))

    def _check_controller(self, controller) -> np.ndarray:
        """The controller's parameter vector, after checking it describes this library's model."""
        robot, interface, signals = controller.robot, self.interface, self.interface["signals"]
        mine = {"model": robot.name, "q": list(robot.q_names), "z": list(robot.z_names),
                "u": list(robot.u_names), "y": list(controller.outputs.labels)}
        theirs = {"model": interface["model"], **{k: signals[k]["names"] for k in ("q", "z", "u", "y")}}
        for key in mine:
            if mine[key] != theirs[key]:
                raise LibraryError(f"{self.library.name}: controller and library differ in {key}: "
                                   f"{mine[key]} vs {theirs[key]}")
        conditions = controller.outputs.condition_names
        if list(conditions) != list(self.conditions):
            raise LibraryError(f"{self.library.name}: controller and library have other regularity "
                               f"conditions: {list(conditions)} vs {list(self.conditions)}")
        limits = controller.policy.limits(robot.nz)
        if (limits is None) != (self._limits is None) or (limits is not None and (
                not np.array_equal(limits, self._limits) or controller.policy.on_torque_limit != self._on_limit)):
            raise LibraryError(f"{self.library.name}: controller and library have other torque limits: "
                               f"{limits} ({controller.policy.on_torque_limit}) vs {self._limits} ({self._on_limit})")
        qp = {"qp_priority": controller.policy.qp_priority,
              "qp_weights": controller.policy.qp_weights and list(controller.policy.qp_weights)}
        if self._on_limit == "qp" and qp != self._qp:
            raise LibraryError(f"{self.library.name}: controller and library have another torque QP: {qp} vs {self._qp}")
        P = self.parameters
        if tuple(controller.parameter_names) != P.gains:
            raise LibraryError(f"{self.library.name}: controller and library have other gains: "
                               f"{controller.parameter_names} vs {P.gains}")
        changes = {**controller.parameters, "thresholds": controller.thresholds}
        if P.n_model:
            declared = {p.name: p.value for p in model_parameters(robot)}
            if set(declared) != set(P.names[:P.n_model]):
                raise LibraryError(f"{self.library.name}: controller and library have other model parameters: "
                                   f"{sorted(declared)} vs {sorted(P.names[:P.n_model])}")
            changes.update(declared)
        p = P.vector(**changes)
        probe = interface["probe"]
        u, _ = codegen.probe_law(self.library, probe, p)
        args = [np.asarray(probe[k], dtype=float) for k in ("q", "z", "xi", *self.terms)]
        u_python = np.asarray(controller.symbolic_law(*args, *controller.parameter_values())[0], dtype=float).ravel()
        if not np.allclose(u, u_python, rtol=1e-9, atol=1e-12 * np.abs(u_python).max()):
            raise LibraryError(f"{self.library.name}: the library's law differs from the controller's at the "
                               f"probe state ({u.tolist()} vs {u_python.tolist()}): built for another model or "
                               "parameter set")
        return p

    def with_parameters(self, **changes) -> "CompiledController":
        """The same library with some runtime parameters changed (no code generation, no compiling).

        Keys are names of :attr:`parameters` (``payload_mass``, ``m2``, ``Kp_X``, ...) or
        ``Kp``, ``Kd`` (scalar or one per output), ``thresholds``, ``payload_position``.
        The result has no ``controller``: its law is the library's at the new ``p``.
        """
        return CompiledController(None, self.trajectory, self.library, self.parameters.vector(self._p, **changes),
                                  extension=self.uses_extension)

    @property
    def name(self) -> str:
        return self.library.name

    @property
    def p(self) -> np.ndarray:
        return self._p

    @property
    def _f(self):
        return self.library.functions if not self.library.closed else _Closed(self.name)

    def close(self) -> None:
        """Unload the library; every later call raises :class:`LibraryError`. Only call it when
        no other thread is inside one of this library's functions."""
        self.library.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------ errors

    def _parameter_error(self, p, where: str = "") -> ValueError:
        try:
            self.parameters.check(p)
        except ValueError as exc:
            return ValueError(f"{self.name}: {exc}{where}")
        return ValueError(f"{self.name}: the C API refused the parameters{where}")

    def _singular_error(self, index: int, value: float, threshold: float, time=None) -> SingularConfigurationError:
        """The error of condition ``index`` (worded as the controller's, from the manifest)."""
        margins = self.interface["signals"]["margins"]
        return SingularConfigurationError(self.conditions[index], float(value), float(threshold), time, self.name,
                                          margins["meanings"][index], margins["units"][index])

    def _singular(self, status: int, margins, p, time=None, row=None) -> SingularConfigurationError:
        """The error of a SINGULAR status: the condition the C API names (the first of ``margins``
        below its threshold)."""
        thresholds = np.asarray(p)[self.parameters.thresholds]
        margins = np.ascontiguousarray(margins, dtype=float)
        i = self._f["singular_condition"](_ptr(margins), _ptr(np.ascontiguousarray(p, dtype=float)))
        if i < 0:
            raise LibraryError(f"{self.name}: status SINGULAR with every margin above its threshold "
                               f"({margins.tolist()})")
        error = self._singular_error(i, margins[i], thresholds[i], time)
        error.row = row
        if row is not None:
            error.args = (error.args[0] + f" (row {row})",)
        return error

    def _apply_limits(self, U: np.ndarray) -> np.ndarray:
        """``U`` (nz,) or (N, nz) within the manifest's torque limits: clipped, or TorqueLimitError."""
        if not self._clipped:
            return U
        over = np.abs(U) > self._limits
        if over.any() and self._on_limit == "refuse":
            index = np.argwhere(over)[0]
            a = int(index[-1])
            raise TorqueLimitError(self._names.u_names[a], float(U[tuple(index)]), float(self._limits[a]),
                                   None, self.name)
        return np.clip(U, -self._limits, self._limits)

    def _raise(self, status: int, margins, p=None, row=None):
        p = self._p if p is None else p
        where = "" if row is None else f" (row {row})"
        if status == STATUS["SINGULAR"]:
            raise self._singular(status, margins, p, row=row)
        if status == STATUS["BAD_PARAMETER"]:
            raise self._parameter_error(p, where)
        if status == STATUS["NONFINITE_INPUT"]:
            raise ValueError(f"{self.name}: non-finite input{where}")
        if status == STATUS["NONFINITE_OUTPUT"]:
            raise NonFiniteResultError(f"{self.name}: the law gave a non-finite torque from finite "
                                       f"inputs (values too large?){where}")
        raise LibraryError(f"{self.name}: C call failed with status {status} "
                           f"({status_name(status)}){where}")

    # ------------------------------------------------------------------ the law

    def _buffers(self):
        try:
            return self._local.buffers
        except AttributeError:
            packed, out = np.empty(self.nq + self.nz + 3 * self.ny), np.empty(self.nz + self.ncond)
            self._local.buffers = (packed, out, packed.ctypes.data, out.ctypes.data)
            return self._local.buffers

    @property
    def uses_extension(self) -> bool:
        """Whether :meth:`torque` goes through the METH_FASTCALL extension (else ctypes)."""
        return self._fast_torque is not None

    def torque(self, q, z, yd, yd_dot, yd_ddot, out=None) -> np.ndarray:
        """``u`` (nz,) for one state, as :meth:`DecouplingController.torque`, with :attr:`p`.

        Contiguous float64 vectors of the right lengths go straight to C through the
        METH_FASTCALL extension (when built); anything else — lists, other dtypes, a status
        that is not OK — through ctypes and the fully validated path, for a precise error.

        Parameters
        ----------
        out : numpy.ndarray, optional
            A writeable float64 array (nz,) to write ``u`` into (and return).
        """
        fast = self._fast_torque
        if fast is not None:
            return fast(q, z, yd, yd_dot, yd_ddot, out)
        return self._torque_ctypes(q, z, yd, yd_dot, yd_ddot, out)

    def _torque_ctypes(self, q, z, yd, yd_dot, yd_ddot, out=None) -> np.ndarray:
        """:meth:`torque` through ctypes: 1-D inputs of the right lengths are packed into a
        per-thread buffer for one C call, which checks finiteness and regularity itself."""
        if out is not None:
            if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == (self.nz,)
                    and out.flags.writeable):
                raise ValueError(f"out must be a writeable float64 array of shape ({self.nz},)")
            out[...] = self._torque_ctypes(q, z, yd, yd_dot, yd_ddot)
            return out
        control = self._f["control_packed"]
        packed, out, packed_address, out_address = self._buffers()
        try:
            if (len(q) != self.nq or len(z) != self.nz or len(yd) != self.ny
                    or len(yd_dot) != self.ny or len(yd_ddot) != self.ny):
                raise ValueError
            np.concatenate((q, z, yd, yd_dot, yd_ddot), out=packed)
        except (TypeError, ValueError):
            return self._torque_checked(q, z, yd, yd_dot, yd_ddot)
        if control(packed_address, self._p.ctypes.data, out_address):
            return self._torque_checked(q, z, yd, yd_dot, yd_ddot)
        return self._apply_limits(out[:self.nz].copy())

    def _torque_checked(self, q, z, yd, yd_dot, yd_ddot) -> np.ndarray:
        args = [as_vector("q", q, self.nq), as_vector("z", z, self.nz), as_vector("yd", yd, self.ny),
                as_vector("yd_dot", yd_dot, self.ny), as_vector("yd_ddot", yd_ddot, self.ny)]
        u, margins = np.empty(self.nz), np.empty(self.ncond)
        status = self._f["control"](*(_ptr(a) for a in args), _ptr(self._p), _ptr(u), _ptr(margins))
        if status != STATUS["OK"]:
            self._raise(status, margins)
        return self._apply_limits(u)

    def _torque_state(self, q, z, xi, *terms) -> tuple:
        """``(u, ξ̇)`` of a law with a state of its own (as ``ExtendedController.torque``: the
        state ``xi`` and the trajectory terms it takes, e.g. ``yd … yd_dddot``), with :attr:`p`."""
        if len(terms) != len(self.terms):
            raise ValueError(f"{self.name}: the law takes {len(self.terms)} trajectory terms "
                             f"({', '.join(self.terms)}), got {len(terms)}")
        args = [as_vector("q", q, self.nq), as_vector("z", z, self.nz), np.r_[as_vector("xi", xi, self.n_state), 0.0],
                np.concatenate([as_vector(k, v, self.ny) for k, v in zip(self.terms, terms)])]
        u, xi_dot, margins = np.empty(self.nz), np.empty(self.n_state + 1), np.empty(self.ncond)
        status = self._f["control_state"](*(_ptr(a) for a in args), _ptr(self._p), _ptr(u), _ptr(xi_dot),
                                          _ptr(margins))
        if status != STATUS["OK"]:
            self._raise(status, margins)
        return self._apply_limits(u), xi_dot[:self.n_state]

    def torque_batch(self, Q, Z, YD, YD_DOT, YD_DDOT, P=None) -> np.ndarray:
        """``U`` (N, nz) for N states in one C call; inputs are arrays with N rows.

        Parameters
        ----------
        P : array_like, optional
            Runtime parameters: one vector (np,) for all rows, or one row per state (N, np)
            (e.g. a Monte Carlo study of payloads through one library). :attr:`p` by default.

        Raises
        ------
        SingularConfigurationError
            For the first singular row (its index in ``.row``).
        ValueError
            A bad argument, or a parameter row out of bounds (named, with its row).
        """
        named = (("Q", Q, self.nq), ("Z", Z, self.nz), ("YD", YD, self.ny), ("YD_DOT", YD_DOT, self.ny),
                 ("YD_DDOT", YD_DDOT, self.ny))
        n = as_batch("Q", Q, self.nq, check_finite=False).shape[0]
        # finiteness is checked row by row in C; the precise message comes from Python on failure
        Q, Z, *desired = (as_batch(k, v, c, n, check_finite=False) for k, v, c in named)
        if P is None:
            P, stride = self._p, 0
        elif np.ndim(P) == 1:
            P, stride = np.ascontiguousarray(self.parameters.check(P, "P")), 0
        else:
            P, stride = as_batch("P", P, self.parameters.size, n, check_finite=False), self.parameters.size
        U, margins, status = np.empty((n, self.nz)), np.empty((n, self.ncond)), np.empty(n, dtype=np.intc)
        failed = self._f["law_batch"](n, _ptr(Q), _ptr(Z), *(_ptr(d) for d in desired), _ptr(P), stride,
                                      _ptr(U), _ptr(margins), status.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        if failed < 0:
            raise LibraryError(f"{self.name}: law_batch refused its arguments (status {-failed})")
        if failed:
            row = int(np.flatnonzero(status)[0])
            if status[row] == STATUS["NONFINITE_INPUT"]:
                for k, v, c in named:
                    as_batch(k, v, c, n)  # raises, naming the argument, row and column
            self._raise(int(status[row]), margins[row], P[row] if stride else P, row=row)
        return self._apply_limits(U)

    # ------------------------------------------------------------------ margins, outputs

    def conditions_batch(self, X) -> np.ndarray:
        """The regularity margins (N, n_conditions) of N states ``X`` (N, nq + nz + n_state), as the law checks them."""
        X = as_batch("X", X, self.nq + self.nz + self.n_state)
        out = np.empty((X.shape[0], self.ncond))
        status = self._f["conditions_batch"](X.shape[0], _ptr(X), _ptr(out))
        if status != STATUS["OK"]:
            self._raise(status, (np.nan,) * self.ncond)
        return out

    def margins_batch(self, Q, sigma_min: bool = True, with_Phi: bool = False) -> dict:
        """Regularity margins of N configurations in one C call.

        Parameters
        ----------
        Q : array_like, shape (N, nq)
        sigma_min : bool
            Also σ_min(Φ), by a one-sided Jacobi SVD in C. Without it only the determinants
            are evaluated, from their cheapest graph (``<model>_dets``).
        with_Phi : bool
            Also return Φ itself.

        Returns
        -------
        dict
            ``det_Phi_m``, ``det_Phi_r``, one entry per regularity condition (at rest) (N,),
            and as asked ``sigma_min`` (N,), ``Phi`` (N, ny, ny).
        """
        given = Q
        Q = as_batch("Q", Q, self.nq, check_finite=False)  # C checks every row
        n = Q.shape[0]
        det_m, det_r = np.empty(n), np.empty(n)

        def failed(status):
            if status == STATUS["NONFINITE_INPUT"]:
                as_batch("Q", given, self.nq)  # raises, naming the row and column
            self._raise(status, (np.nan,) * self.ncond)
        conditions = np.empty((n, self.ncond))  # at rest, as OutputMap.margins
        status = self._f["conditions_at_rest_batch"](n, _ptr(Q), _ptr(conditions))
        if status != STATUS["OK"]:
            failed(status)
        named = {c: conditions[:, i] for i, c in enumerate(self.conditions)}
        if not (sigma_min or with_Phi):
            status = self._f["dets_batch"](n, _ptr(Q), _ptr(det_m), _ptr(det_r))
            if status != STATUS["OK"]:
                failed(status)
            return {"det_Phi_m": det_m, "det_Phi_r": det_r, **named}
        sigma = np.empty(n) if sigma_min else None
        Phi = np.empty((n, self.ny, self.ny)) if with_Phi else None
        status = self._f["margins_batch"](n, _ptr(Q), _ptr(det_m), _ptr(det_r),
                                          _ptr(sigma) if sigma_min else None,
                                          _ptr(Phi) if with_Phi else None)
        if status != STATUS["OK"]:
            failed(status)
        out = {"det_Phi_m": det_m, "det_Phi_r": det_r, **named}
        if sigma_min:
            out["sigma_min"] = sigma
        if with_Phi:
            out["Phi"] = Phi.transpose(0, 2, 1)  # C writes each Φ column-major
        return out

    # ------------------------------------------------------------------ closed loop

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
        if self._clipped:
            raise ValueError(f"{self.name}: the compiled closed loop applies torque limits only with "
                             f"on_torque_limit='qp' (not {self._on_limit!r}); simulate this controller with "
                             "mm_casadi.simulate")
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
        method = f"compiled_{method}" if control_period is None else "compiled_sampled_rk4"
        return self._result(XT[:k, nx], XT[:k, :nx], U[:k], method, event)

    def _result(self, t, X, U, method, event):
        """The :class:`SimulationResult` of sampled states, every quantity evaluated in C."""
        n, Q = t.size, np.ascontiguousarray(X[:, :self.nq])
        Z = np.ascontiguousarray(X[:, self.nq:self.nq + self.nz])
        Y, desired = np.empty((n, self.ny)), [np.empty((n, self.ny)) for _ in range(3)]
        for status in (self._f["outputs_batch"](n, _ptr(Q), _ptr(Y)),
                       self._f["desired_batch"](n, _ptr(np.ascontiguousarray(t)), *(_ptr(d) for d in desired))):
            if status != STATUS["OK"]:
                self._raise(status, (np.nan,) * self.ncond)
        margins = self.margins_batch(Q, sigma_min=False, with_Phi=True)
        y_dot = np.einsum("nij,nj->ni", margins["Phi"], Z)
        P = self.parameters
        state = X[:, self.nq + self.nz:] if self.n_state else None
        gains = (self._p[P.kp], self._p[P.kd]) if P.gains == ("Kp", "Kd") else None
        return SimulationResult.assemble(self._names, t, X[:, :self.nq + self.nz], Y, y_dot, desired[0], desired[1], U,
                                         margins["det_Phi_m"], margins["det_Phi_r"], method, event,
                                         controller_state=state, y_labels=self.interface["signals"]["y"]["names"],
                                         gains=gains)


_COMPILED = weakref.WeakKeyDictionary()  # controller -> {trajectory: CompiledController}


def compiled_for(controller, trajectory) -> CompiledController:
    """``compile_controller(controller, trajectory)``, kept for this process while both live."""
    per_trajectory = _COMPILED.setdefault(controller, weakref.WeakKeyDictionary())
    if trajectory not in per_trajectory:
        per_trajectory[trajectory] = compile_controller(controller, trajectory)
    return per_trajectory[trajectory]


def compile_controller(controller, trajectory=None, build_dir=None, parametric: bool = False,
                       cc: str = "cc", flags=codegen.DEFAULT_FLAGS) -> CompiledController:
    """Generate, build (or reuse by content hash) and load ``controller`` as C.

    Parameters
    ----------
    controller : DecouplingController
    trajectory : DesiredTrajectory, optional
        Compiled into :meth:`CompiledController.simulate`. Without one the library holds the
        law and the model functions only (``simulate`` then says it needs a trajectory).
    build_dir : path, optional
        Root of the keyed builds; :func:`codegen.default_build_dir` by default.
    parametric : bool
        Make the payload and link masses runtime parameters too (see :func:`codegen.generate`);
        gains and thresholds always are.

    Raises
    ------
    LibraryError
        The compiler failed, or the build cannot be verified.
    """
    with tempfile.TemporaryDirectory(prefix="mm_casadi_gen_") as tmp:
        generated = codegen.generate(controller, trajectory, tmp, parametric=parametric)
        key = codegen.build_key(generated, cc, flags)
        directory = codegen.build(generated, build_dir, cc, flags)
    library = codegen.load(directory, expected_key=key, expected_name=controller.robot.name)
    return CompiledController(controller, trajectory, library)


class _CompiledBackend:
    """``simulate(..., method="dop853" | "compiled_rk4")``: the law compiled to C
    (:func:`compiled_for`) and its closed loop integrated there (:meth:`CompiledController.simulate`)."""

    def __init__(self, method: str):
        self.method = method

    def simulate(self, run):
        law, name = run.law, ("dop853" if self.method == "dop853" else "compiled_rk4")
        given = [k for k, v in (("u_max", run.u_max), ("noise_std", run.noise_std)) if v is not None]
        if given or run.plant is not law.robot or law.n_state:
            why = ", ".join(given) or ("a plant other than the controller's model" if run.plant is not law.robot
                                       else "a controller with a state of its own")
            raise ValueError(f"method={name!r} runs the compiled closed loop of the controller's model: {why} "
                             "not supported (use 'cvodes' or 'rk4')")
        loop = run.loop
        sampled = dict(control_period=loop.period, delay=loop.delay, predictor=loop.predictor) \
            if isinstance(loop, Sampled) else {}
        nq = run.plant.nq
        return compiled_for(law, run.trajectory).simulate(run.x0[:nq], run.x0[nq:run.nx], run.t_final, run.dt,
                                                          method=self.method, rtol=run.rtol, atol=run.atol, **sampled)


register_backend("dop853", _CompiledBackend("dop853"))
register_backend("compiled_rk4", _CompiledBackend("rk4"))
