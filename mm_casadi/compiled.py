"""A control law compiled to a shared library and called through ctypes: the compiled law itself.

Its other parts are modules of their own: :mod:`~mm_casadi.compiled_status` (C status codes to
typed errors), :mod:`~mm_casadi.compiled_margins` (regularity margins in batches) and
:mod:`~mm_casadi.compiled_simulation` (the closed loops in C, a simulation backend).
"""
from __future__ import annotations

import ctypes
import tempfile
import threading
import weakref

import numpy as np

from . import codegen, fastcall
from .backends import register_backend
from .c_api import STATUS, SUCCESS, status_name
from .compiled_margins import CompiledMargins
from .compiled_simulation import CompiledSimulation
from .compiled_status import StatusMapping, _ptr
from .errors import LibraryError, TorqueLimitError
from .loops import Sampled
from .runtime import RuntimeParameters, model_parameters
from .validation import as_batch, as_vector

__all__ = ["CompiledController", "compile_controller", "compiled_for"]



class _Closed(dict):
    """The functions of a closed library: every lookup raises."""

    def __init__(self, name: str):
        super().__init__()
        self.name = name

    def __missing__(self, key):
        raise LibraryError(f"{self.name}: the library was closed")


class CompiledController(StatusMapping, CompiledMargins, CompiledSimulation):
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
        self.u_names = tuple(signals["u"]["names"])
        self.u_units = tuple(signals["u"]["units"])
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

    def _apply_limits(self, U: np.ndarray) -> np.ndarray:
        """``U`` (nz,) or (N, nz) within the manifest's torque limits: clipped, or TorqueLimitError."""
        if not self._clipped:
            return U
        over = np.abs(U) > self._limits
        if over.any() and self._on_limit == "refuse":
            index = np.argwhere(over)[0]
            a = int(index[-1])
            raise TorqueLimitError(self.u_names[a], float(U[tuple(index)]), float(self._limits[a]),
                                   None, self.name, self.u_units[a])
        return np.clip(U, -self._limits, self._limits)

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
        if control(packed_address, self._p.ctypes.data, out_address) not in SUCCESS:
            return self._torque_checked(q, z, yd, yd_dot, yd_ddot)
        return self._apply_limits(out[:self.nz].copy())

    def _torque_checked(self, q, z, yd, yd_dot, yd_ddot) -> np.ndarray:
        return self.torque_with_status(q, z, yd, yd_dot, yd_ddot)[0]

    def torque_with_status(self, q, z, yd, yd_dot, yd_ddot) -> tuple:
        """``(u, status)`` for one state: :meth:`torque` and the C status's name, ``"OK"``, or
        ``"LIMITED"`` where the torque QP's limits are active at ``u`` (``on_torque_limit="qp"``).

        Raises
        ------
        As :meth:`torque` for the other statuses.
        """
        if self.n_state:
            raise LibraryError(f"{self.name}: a law with a state of its own: torque(q, z, xi, *terms)")
        args = [as_vector("q", q, self.nq), as_vector("z", z, self.nz), as_vector("yd", yd, self.ny),
                as_vector("yd_dot", yd_dot, self.ny), as_vector("yd_ddot", yd_ddot, self.ny)]
        u, margins = np.empty(self.nz), np.empty(self.ncond)
        status = self._f["control"](*(_ptr(a) for a in args), _ptr(self._p), _ptr(u), _ptr(margins))
        if status not in SUCCESS:
            self._raise(status, margins)
        return self._apply_limits(u), status_name(status)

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
        if status not in SUCCESS:
            self._raise(status, margins)
        return self._apply_limits(u), xi_dot[:self.n_state]

    def torque_batch(self, Q, Z, YD, YD_DOT, YD_DDOT, P=None, return_limited: bool = False):
        """``U`` (N, nz) for N states in one C call; inputs are arrays with N rows.

        Parameters
        ----------
        P : array_like, optional
            Runtime parameters: one vector (np,) for all rows, or one row per state (N, np)
            (e.g. a Monte Carlo study of payloads through one library). :attr:`p` by default.
        return_limited : bool
            Also return ``limited`` (N,) bool: the rows whose C status is LIMITED (the torque
            QP's limits active at that row's ``u``).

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
            row = int(np.flatnonzero(~np.isin(status, SUCCESS))[0])
            if status[row] == STATUS["NONFINITE_INPUT"]:
                for k, v, c in named:
                    as_batch(k, v, c, n)  # raises, naming the argument, row and column
            self._raise(int(status[row]), margins[row], P[row] if stride else P, row=row)
        U = self._apply_limits(U)
        return (U, status == STATUS["LIMITED"]) if return_limited else U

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
    cc : str
        The C compiler command (default ``"cc"``).
    flags : sequence of str
        Compiler flags (default :data:`codegen.DEFAULT_FLAGS`); part of the build's key.

    Returns
    -------
    CompiledController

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
    (:func:`compiled_for`) and its closed loop integrated there (:meth:`CompiledController.simulate`).
    Hybrid laws are refused (the C API has no modes): :class:`~mm_casadi.errors.HybridLawError`."""

    hybrid = False

    def __init__(self, method: str):
        self.method = method

    def simulate(self, run):
        law, name = run.law, ("dop853" if self.method == "dop853" else "compiled_rk4")
        given = [k for k, v in (("u_max", run.u_max), ("noise_std", run.noise_std)) if v is not None]
        if given or run.plant is not law.robot:
            why = ", ".join(given) or "a plant other than the controller's model"
            raise ValueError(f"method={name!r} runs the compiled closed loop of the controller's model: {why} "
                             "not supported (use 'cvodes' or 'rk4')")
        loop = run.loop
        sampled = dict(control_period=loop.period, delay=loop.delay, predictor=loop.predictor) \
            if isinstance(loop, Sampled) else {}
        nq = run.plant.nq
        return compiled_for(law, run.trajectory).simulate(run.x0[:nq], run.x0[nq:run.nx], run.t_final, run.dt,
                                                          method=self.method, rtol=run.rtol, atol=run.atol,
                                                          state0=run.x0[run.nx:] if law.n_state else None,
                                                          output_dt=run.output_dt, **sampled)


register_backend("dop853", _CompiledBackend("dop853"))
register_backend("compiled_rk4", _CompiledBackend("rk4"))
