"""The decoupling law as a compiled shared library, called through ctypes."""
from __future__ import annotations

import ctypes
import tempfile
import threading

import numpy as np

from . import codegen
from .c_api import STATUS
from .errors import LibraryError, NonFiniteResultError, SingularConfigurationError
from .margins import singular
from .results import SimulationResult, SingularityEvent
from .trajectories import paper_trajectory
from .validation import as_batch, as_vector

__all__ = ["CompiledController", "compile_controller"]

_CODE_NAMES = {v: k for k, v in STATUS.items()}
_SINGULAR = (STATUS["SINGULAR_PHI_M"], STATUS["SINGULAR_PHI_R"], STATUS["SINGULAR_OTHER"])


def _ptr(array: np.ndarray):
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class CompiledController:
    """A :class:`DecouplingController` compiled to C; same law, same arguments, no Python in the loop.

    Build it with :func:`compile_controller`. Every method validates its arguments (shapes,
    dtypes, finiteness) before any pointer reaches C, and turns the C status codes into
    :class:`SingularConfigurationError` or :class:`LibraryError`. Calls are reentrant: one
    instance may be used from many threads at once (ctypes releases the GIL during the call).

    Attributes
    ----------
    controller : DecouplingController
    trajectory : DesiredTrajectory
        The trajectory compiled into :meth:`simulate`.
    library : codegen.Library
        The loaded library and its manifest.
    """

    def __init__(self, controller, trajectory, library: codegen.Library):
        self.controller, self.trajectory, self.library = controller, trajectory, library
        self._f = library.functions
        self._Kp = np.ascontiguousarray(controller.Kp, dtype=float)
        self._Kd = np.ascontiguousarray(controller.Kd, dtype=float)
        self._gains = np.concatenate([self._Kp, self._Kd])
        self._gains_address = self._gains.ctypes.data
        self._local = threading.local()  # per-thread buffers of the fast path
        self._thresholds = np.ascontiguousarray(controller.thresholds, dtype=float)
        self._thresholds_address = self._thresholds.ctypes.data
        self.nq, self.nz, self.ny = controller.robot.nq, controller.robot.nz, controller.outputs.ny
        self.nc = len(self._thresholds)
        self.traj_steps, self.dt = int(library.manifest["traj_steps"]), float(library.manifest["dt"])

    @property
    def name(self) -> str:
        return self.library.name

    def _singular(self, margins, time=None) -> SingularConfigurationError:
        """The error of the first condition of ``margins`` below its threshold (as Python decides)."""
        index = int(np.argmax(singular(margins, self._thresholds)))
        return self.controller.singular_error(index, float(margins[index]), time)

    def _raise(self, status: int, margins, row=None, time=None):
        where = "" if row is None else f" (row {row})"
        if status in _SINGULAR:
            error = self._singular(margins, time)
            error.row = row
            error.args = (error.args[0] + where,)
            raise error
        if status == STATUS["NONFINITE_INPUT"]:
            raise ValueError(f"{self.name}: non-finite input{where}")
        if status == STATUS["NONFINITE_OUTPUT"]:
            raise NonFiniteResultError(f"{self.name}: the law gave a non-finite torque from finite "
                                       f"inputs (values too large?){where}")
        raise LibraryError(f"{self.name}: C call failed with status {status} "
                           f"({_CODE_NAMES.get(status, 'unknown')}){where}")

    def _buffers(self):
        try:
            return self._local.buffers
        except AttributeError:
            packed, out = np.empty(self.nq + self.nz + 3 * self.ny), np.empty(self.nz + self.nc)
            self._local.buffers = (packed, out, packed.ctypes.data, out.ctypes.data)
            return self._local.buffers

    def torque(self, q, z, yd, yd_dot, yd_ddot) -> np.ndarray:
        """``u`` (nz,) for one state, as :meth:`DecouplingController.torque`.

        The fast path packs 1-D inputs of the right lengths into a per-thread buffer for one C
        call, which checks finiteness and regularity itself; anything else, and any non-OK
        status, goes through the fully validated path for a precise error.
        """
        packed, out, packed_address, out_address = self._buffers()
        try:
            if (len(q) != self.nq or len(z) != self.nz or len(yd) != self.ny
                    or len(yd_dot) != self.ny or len(yd_ddot) != self.ny):
                raise ValueError
            np.concatenate((q, z, yd, yd_dot, yd_ddot), out=packed)
        except (TypeError, ValueError):
            return self._torque_checked(q, z, yd, yd_dot, yd_ddot)
        if self._f["control_packed"](packed_address, self._gains_address, self._thresholds_address, out_address):
            return self._torque_checked(q, z, yd, yd_dot, yd_ddot)
        return out[:self.nz].copy()

    def _torque_checked(self, q, z, yd, yd_dot, yd_ddot) -> np.ndarray:
        args = [as_vector("q", q, self.nq), as_vector("z", z, self.nz), as_vector("yd", yd, self.ny),
                as_vector("yd_dot", yd_dot, self.ny), as_vector("yd_ddot", yd_ddot, self.ny)]
        u, margins = np.empty(self.nz), np.empty(self.nc)
        status = self._f["control"](*(_ptr(a) for a in args), _ptr(self._Kp), _ptr(self._Kd),
                                    _ptr(self._thresholds), _ptr(u), _ptr(margins))
        if status != STATUS["OK"]:
            self._raise(status, margins)
        return u

    def torque_batch(self, Q, Z, YD, YD_DOT, YD_DDOT) -> np.ndarray:
        """``U`` (N, nz) for N states in one C call; inputs are arrays with N rows.

        Raises
        ------
        SingularConfigurationError
            For the first singular row (its index in ``.row``).
        """
        named = (("Q", Q, self.nq), ("Z", Z, self.nz), ("YD", YD, self.ny), ("YD_DOT", YD_DOT, self.ny),
                 ("YD_DDOT", YD_DDOT, self.ny))
        n = as_batch("Q", Q, self.nq, check_finite=False).shape[0]
        # finiteness is checked row by row in C; the precise message comes from Python on failure
        Q, Z, *desired = (as_batch(k, v, c, n, check_finite=False) for k, v, c in named)
        U, margins, status = np.empty((n, self.nz)), np.empty((n, self.nc)), np.empty(n, dtype=np.intc)
        failed = self._f["law_batch"](n, _ptr(Q), _ptr(Z), *(_ptr(d) for d in desired), _ptr(self._Kp),
                                      _ptr(self._Kd), _ptr(self._thresholds), _ptr(U), _ptr(margins),
                                      status.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        if failed < 0:
            raise LibraryError(f"{self.name}: law_batch refused its arguments (status {-failed})")
        if failed:
            row = int(np.flatnonzero(status)[0])
            if status[row] == STATUS["NONFINITE_INPUT"]:
                for k, v, c in named:
                    as_batch(k, v, c, n)  # raises, naming the argument, row and column
            self._raise(int(status[row]), margins[row], row=row)
        return U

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
            ``det_Phi_m``, ``det_Phi_r`` (N,), and as asked ``sigma_min`` (N,), ``Phi`` (N, ny, ny).
        """
        given = Q
        Q = as_batch("Q", Q, self.nq, check_finite=False)  # C checks every row
        n = Q.shape[0]
        det_m, det_r = np.empty(n), np.empty(n)

        def failed(status):
            if status == STATUS["NONFINITE_INPUT"]:
                as_batch("Q", given, self.nq)  # raises, naming the row and column
            self._raise(status, np.full(self.nc, np.nan))
        conditions = np.empty((n, self.nc))
        status = self._f["conditions_batch"](n, _ptr(Q), _ptr(np.zeros((n, self.nz))), _ptr(conditions))
        if status != STATUS["OK"]:
            failed(status)
        named = {c: conditions[:, i] for i, c in enumerate(self.controller.outputs.condition_names)}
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

    def simulate(self, q0, z0, t0: float = 0.0):
        """The compiled RK4 closed loop from ``(q0, z0)`` at ``t0`` (``traj_steps`` steps of ``dt``).

        Returns
        -------
        SimulationResult
            ``method == "compiled_rk4"``; stops at the first singular or non-finite step with
            ``event`` set, like :func:`mm_casadi.simulate`.

        Raises
        ------
        SingularConfigurationError
            The initial state is already singular.
        """
        x0 = np.concatenate([as_vector("q0", q0, self.nq), as_vector("z0", z0, self.nz)])
        t0 = float(as_vector("t0", [t0], 1)[0])
        nx = self.nq + self.nz
        start = np.empty((1, self.nc))
        status = self._f["conditions_batch"](1, _ptr(x0[None, :self.nq].copy()), _ptr(x0[None, self.nq:].copy()), _ptr(start))
        if status != STATUS["OK"]:
            self._raise(status, np.full(self.nc, np.nan))
        self.controller.check_regular(start[0], time=t0)
        XT, M = np.empty((self.traj_steps, nx + 1)), np.empty((self.traj_steps, self.nc))
        n_valid = ctypes.c_long(0)
        status = self._f["simulate"](_ptr(x0), t0, _ptr(self._thresholds), _ptr(XT), _ptr(M),
                                     ctypes.byref(n_valid))
        k = n_valid.value
        event = None
        if status in _SINGULAR:
            event = SingularityEvent.from_error(self._singular(M[k], float(XT[k, nx])))
        elif status == STATUS["NONFINITE_OUTPUT"]:
            event = SingularityEvent("integrator_failure", float(t0 + (k + 1) * self.dt), float("nan"),
                                     f"{self.name}: non-finite state after t = {t0 + k * self.dt:.6g} s")
        elif status != STATUS["OK"]:
            self._raise(status, np.full(self.nc, np.nan))
        X = np.vstack([x0, XT[:k, :nx]])
        t = np.r_[t0, XT[:k, nx]]
        return self._result(t, X, event)

    def _result(self, t, X, event):
        """The :class:`SimulationResult` of sampled states, every quantity evaluated in C."""
        n, Q, Z = t.size, np.ascontiguousarray(X[:, :self.nq]), np.ascontiguousarray(X[:, self.nq:])
        Y, desired = np.empty((n, self.ny)), [np.empty((n, self.ny)) for _ in range(3)]
        for status in (self._f["outputs_batch"](n, _ptr(Q), _ptr(Y)),
                       self._f["desired_batch"](n, _ptr(np.ascontiguousarray(t)), *(_ptr(d) for d in desired))):
            if status != STATUS["OK"]:
                self._raise(status, np.full(self.nc, np.nan))
        margins = self.margins_batch(Q, sigma_min=False, with_Phi=True)
        U = self.torque_batch(Q, Z, *desired)  # every kept state is regular
        y_dot = np.einsum("nij,nj->ni", margins["Phi"], Z)
        return SimulationResult.assemble(self.controller.robot, t, X, Y, y_dot, desired[0], desired[1], U,
                                         margins["det_Phi_m"], margins["det_Phi_r"], "compiled_rk4", event,
                                         controller=self.controller)


def compile_controller(controller, trajectory=None, build_dir=None, t_final: float = 10.0,
                       dt: float = 1e-3, cc: str = "cc", flags=codegen.DEFAULT_FLAGS) -> CompiledController:
    """Generate, build (or reuse by content hash) and load ``controller`` as C.

    Parameters
    ----------
    controller : DecouplingController
    trajectory : DesiredTrajectory, optional
        Compiled into :meth:`CompiledController.simulate`; the paper's by default.
    build_dir : path, optional
        Root of the keyed builds; :func:`codegen.default_build_dir` by default.
    t_final, dt : float
        Horizon and RK4 step of the compiled trajectory [s].

    Raises
    ------
    LibraryError
        The compiler failed, or the build cannot be verified.
    """
    trajectory = trajectory or paper_trajectory()
    with tempfile.TemporaryDirectory(prefix="mm_casadi_gen_") as tmp:
        generated = codegen.generate(controller, trajectory, tmp, t_final=t_final, dt=dt)
        key = codegen.build_key(generated, cc, flags)
        directory = codegen.build(generated, build_dir, cc, flags)
    library = codegen.load(directory, expected_key=key, expected_name=controller.robot.name)
    return CompiledController(controller, trajectory, library)
