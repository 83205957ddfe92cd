"""Workspace regularity: margin sweeps on joint and platform-frame grids, trajectory pre-flight, zero dynamics."""
from __future__ import annotations

import hashlib
import json
import os
import sys
from concurrent.futures import Executor, ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, NamedTuple

import casadi as ca
import numpy as np

from .control import DEFAULT_SINGULARITY_THRESHOLD
from .errors import SingularConfigurationError, UnreachableTargetError
from .outputs import OutputMap
from .trajectories import DesiredTrajectory
from .validation import as_positive, as_vector

__all__ = ["SweepResult", "sweep_joint_space", "sweep_platform_frame", "PreflightReport",
           "Violation", "preflight", "ZeroDynamics", "zero_dynamics",
           "mirrored_trajectory", "MARGINS", "DEFAULT_CHUNK_SIZE"]

#: The margins a sweep records; a ``margins=`` callable must return at least these keys.
MARGINS = ("det_Phi_m", "det_Phi_r", "sigma_min")

#: Configurations per chunk (one executor task, one checkpoint file).
DEFAULT_CHUNK_SIZE = 4096

# Why the platform pose in every Q below is zero: det Φ_m and det Φ_r depend on θ1 and θ3 only
# (Section 5), and σ_min(Φ) does not depend on (x, y, θ) either. For a world-frame point y1 of
# the platform or arm, y1 = (x, y) + R(θ) p(q_r), so Φ = diag(R(θ), I) Φ|_{x=y=θ=0}: a rotation
# multiplies Φ's first block row from the left and leaves all singular values unchanged
# (tests/test_regularity.py checks this). Nor do θ2 and the wheel angles enter Φ.


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Regularity margins on a grid (from :func:`sweep_joint_space` or :func:`sweep_platform_frame`).

    Attributes
    ----------
    axes : dict of str to numpy.ndarray
        The grid's 1-D axes in array-axis order: ``theta1``, ``theta3`` [rad] for a joint
        sweep; ``branch`` (−1, +1: sign of θ3), ``x_p``, ``y_p``, ``z_p`` [m] for a
        platform-frame sweep.
    joints : numpy.ndarray, shape grid + (3,)
        Arm joints ``(θ1 [rad], θ2 [m], θ3 [rad])`` at every grid point (NaN where unreachable).
    reachable : numpy.ndarray of bool, shape grid
        Points with a joint solution; only these are evaluated.
    det_Phi_m, det_Phi_r : numpy.ndarray, shape grid
        Determinants of Φ's diagonal blocks (NaN where unreachable); ``det Φ_m`` is in
        1/m for the paper's outputs (``−(2/b)·x_p``), ``det Φ_r`` in m².
    sigma_min : numpy.ndarray, shape grid
        Smallest singular value of Φ (mixed units: Φ maps ``z`` [m/s, m/s, rad/s, m/s,
        rad/s] to output rates [m/s]).
    threshold : float
        Regularity threshold on ``|det Φ_m|`` and ``|det Φ_r|``.
    outputs, model : str
        Names of the output choice and of the robot model.
    """

    axes: dict
    joints: np.ndarray
    reachable: np.ndarray
    det_Phi_m: np.ndarray
    det_Phi_r: np.ndarray
    sigma_min: np.ndarray
    threshold: float
    outputs: str = ""
    model: str = ""

    @property
    def shape(self) -> tuple:
        return self.reachable.shape

    @property
    def regular(self) -> np.ndarray:
        """Boolean grid: reachable with ``|det Φ_m| ≥ threshold`` and ``|det Φ_r| ≥ threshold``."""
        with np.errstate(invalid="ignore"):
            return (self.reachable & (np.abs(self.det_Phi_m) >= self.threshold)
                    & (np.abs(self.det_Phi_r) >= self.threshold))

    @property
    def fraction_regular(self) -> float:
        """Fraction of the evaluated (reachable) points that are regular (NaN if none is)."""
        n = np.count_nonzero(self.reachable)
        return np.count_nonzero(self.regular) / n if n else float("nan")

    def to_arrays(self, prefix: str = "") -> dict:
        """Plain named arrays: every axis by its name, ``joints``, ``reachable``, the margins,
        ``threshold``, ``axes`` (the axis names), ``outputs`` and ``model``, each key prefixed.

        Several sweeps share one file with distinct prefixes:
        ``np.savez(path, **joint.to_arrays(), **platform.to_arrays("platform_"))``.
        """
        arrays = dict(self.axes, axes=np.array(list(self.axes)), joints=self.joints,
                      reachable=self.reachable, threshold=np.array(self.threshold),
                      outputs=np.array(self.outputs), model=np.array(self.model),
                      **{k: getattr(self, k) for k in MARGINS})
        return {prefix + k: np.asarray(v) for k, v in arrays.items()}

    @classmethod
    def from_arrays(cls, arrays, prefix: str = "") -> "SweepResult":
        """Inverse of :meth:`to_arrays` (``arrays``: a mapping such as an opened ``.npz``)."""
        get = lambda key: np.asarray(arrays[prefix + key])  # noqa: E731
        return cls(axes={str(n): get(str(n)) for n in get("axes")}, joints=get("joints"),
                   reachable=get("reachable").astype(bool), threshold=float(get("threshold")),
                   outputs=str(get("outputs")), model=str(get("model")),
                   **{k: get(k) for k in MARGINS})

    def save(self, path, prefix: str = "") -> None:
        """Write :meth:`to_arrays` to the ``.npz`` file ``path`` (compressed, no pickles)."""
        np.savez_compressed(path, **self.to_arrays(prefix))

    @classmethod
    def load(cls, path, prefix: str = "") -> "SweepResult":
        """Read a sweep written by :meth:`save` (or one of several in a file, by ``prefix``)."""
        with np.load(path, allow_pickle=False) as data:
            return cls.from_arrays(data, prefix)


def sweep_joint_space(outputs: OutputMap, theta1, theta3, theta2: float = 0.0,
                      threshold: float = DEFAULT_SINGULARITY_THRESHOLD,
                      executor: Executor | None = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
                      progress: bool = False, checkpoint=None,
                      margins: Callable | None = None) -> SweepResult:
    """Regularity margins on the grid ``theta1 × theta3`` of arm joints.

    Parameters
    ----------
    outputs : OutputMap
        Output choice (e.g. :func:`~mm_casadi.outputs.mazur_outputs`), RTR arm.
    theta1, theta3 : array_like, 1-D
        Joint axes [rad].
    theta2 : float
        Prismatic joint [m], held fixed (it does not enter Φ).
    threshold : float
        Regularity threshold on ``|det Φ_m|`` and ``|det Φ_r|``.
    executor : concurrent.futures.Executor, optional
        Runs the chunks. Default: a ``ThreadPoolExecutor`` with one thread per CPU of this
        machine. To spread over a cluster pass a ``dask.distributed`` client's executor,
        ``Client(...).get_executor()``; chunks are then pickled (the default evaluator,
        :attr:`OutputMap.margins_evaluator`, is a few kB).
    chunk_size : int
        Configurations per task and per checkpoint file.
    progress : bool
        Draw a text progress bar on stderr.
    checkpoint : str or os.PathLike, optional
        Directory in which every finished chunk is stored, under a sub-directory named by a
        hash of the sweep definition (grid, chunk size and the output map's compiled margin
        Function). Rerunning the same sweep with the same ``checkpoint`` loads finished
        chunks instead of recomputing them, so an interrupted sweep resumes where it stopped.
    margins : callable, optional
        ``Q (N, nq) -> dict`` with at least ``det_Phi_m``, ``det_Phi_r``, ``sigma_min`` of
        shape (N,); default :meth:`OutputMap.margins`. A plugged-in (e.g. compiled)
        evaluator must compute the same margins: it is not part of the checkpoint key. It
        must pickle for executors that pickle tasks (processes, dask); the default does.

    Returns
    -------
    SweepResult
        Axes ``theta1``, ``theta3``; grid shape ``(len(theta1), len(theta3))``.
    """
    axes = {"theta1": _axis("theta1", theta1), "theta3": _axis("theta3", theta3)}
    if _axis("theta2", theta2).size != 1:
        raise ValueError(f"theta2 must be one finite value [m], got {theta2!r}")
    T1, T3 = np.meshgrid(axes["theta1"], axes["theta3"], indexing="ij")
    joints = np.stack([T1, np.full_like(T1, float(np.squeeze(theta2))), T3], axis=-1)
    return _sweep(outputs, axes, joints, threshold, executor, chunk_size, progress, checkpoint,
                  margins)


def sweep_platform_frame(outputs: OutputMap, x_p, y_p, z_p=0.0,
                         threshold: float = DEFAULT_SINGULARITY_THRESHOLD,
                         executor: Executor | None = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
                         progress: bool = False, checkpoint=None,
                         margins: Callable | None = None) -> SweepResult:
    """Regularity margins over end-effector positions in the platform frame, both θ3 branches.

    Each point ``(x_p, y_p, z_p)`` is solved by the arm's inverse kinematics on the branch
    ``θ3 ≤ 0`` and on ``θ3 ≥ 0`` (with ``l2 + l3 cos θ3 ≥ 0``); points out of reach get NaN
    margins and ``reachable = False``. For the paper's outputs ``det Φ_m = −(2/b)·x_p``:
    the wheel axis ``x_p = 0`` splits the workspace into a front and a back half.

    Parameters
    ----------
    x_p, y_p, z_p : array_like, 1-D or scalar
        Grid axes in the platform frame [m].
    outputs, threshold, executor, chunk_size, progress, checkpoint, margins
        As :func:`sweep_joint_space`.

    Returns
    -------
    SweepResult
        Axes ``branch`` (−1, +1), ``x_p``, ``y_p``, ``z_p``; grid shape
        ``(2, len(x_p), len(y_p), len(z_p))``.
    """
    axes = {"branch": np.array([-1, 1]), "x_p": _axis("x_p", x_p), "y_p": _axis("y_p", y_p),
            "z_p": _axis("z_p", z_p)}
    points = np.stack(np.meshgrid(axes["x_p"], axes["y_p"], axes["z_p"], indexing="ij"), -1)
    arm = outputs.robot.arm
    joints = np.stack([arm.inverse_kinematics(points.reshape(-1, 3), branch=int(b))[0]
                       for b in axes["branch"]]).reshape((2,) + points.shape)
    return _sweep(outputs, axes, joints, threshold, executor, chunk_size, progress, checkpoint,
                  margins)


class Violation(NamedTuple):
    """First place where a trajectory is not regular: ``condition`` (``"unreachable"``,
    ``"det_Phi_m"`` or ``"det_Phi_r"``), ``time`` [s] and the determinant ``value`` there
    (0 for a sign change between two samples, NaN when unreachable)."""

    condition: str
    time: float
    value: float


@dataclass(frozen=True, eq=False)
class PreflightReport:
    """Regularity margins along a desired trajectory, sampled at times ``t`` (N samples).

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times [s].
    targets : numpy.ndarray, shape (N, 3)
        Desired ``y2d(t)`` (platform-frame end-effector [m], or joints for Yamamoto–Yun).
    joints : numpy.ndarray, shape (N, 3)
        Arm joints solving ``y2(q_r) = y2d`` on the chosen branch (NaN where unreachable).
    reachable : numpy.ndarray of bool, shape (N,)
    det_Phi_m, det_Phi_r, sigma_min : numpy.ndarray, shape (N,)
        Margins along the solution (NaN where unreachable).
    threshold : float
        Regularity threshold on ``|det Φ_m|`` and ``|det Φ_r|``.
    branch : int
        Sign of θ3 of the inverse-kinematics solution.
    model : str
        Name of the robot model.
    """

    t: np.ndarray
    targets: np.ndarray
    joints: np.ndarray
    reachable: np.ndarray
    det_Phi_m: np.ndarray
    det_Phi_r: np.ndarray
    sigma_min: np.ndarray
    threshold: float
    branch: int
    model: str = ""

    @property
    def minima(self) -> dict:
        """``{"det_Phi_m": (min |det Φ_m|, time), "det_Phi_r": (...), "sigma_min": (...)}``
        over the reachable samples; ``(nan, nan)`` if none is reachable."""
        result = {}
        for name in MARGINS:
            magnitude = np.abs(getattr(self, name))
            if np.all(np.isnan(magnitude)):
                result[name] = (float("nan"), float("nan"))
            else:
                i = int(np.nanargmin(magnitude))
                result[name] = (float(magnitude[i]), float(self.t[i]))
        return result

    @property
    def violation(self) -> Violation | None:
        """The earliest :class:`Violation`, or ``None`` when the whole trajectory is regular.

        A determinant is singular at a sample where its magnitude is below
        :attr:`threshold`, and between two samples where it changes sign (it vanishes in
        between; the time is then interpolated linearly), so a coarse ``dt`` cannot step
        over a singular set. A determinant that only touches zero between two samples is
        caught only if a sample comes within :attr:`threshold`: on one θ3 branch ``det Φ_r``
        keeps its sign, and leaving the reach passes the singular reach boundary
        (θ3 = 0 or π), usually reported as ``det_Phi_r`` just before ``unreachable``.
        """
        found = []
        if not self.reachable.all():
            found.append(Violation("unreachable", float(self.t[np.argmin(self.reachable)]), np.nan))
        for name in ("det_Phi_m", "det_Phi_r"):
            d = getattr(self, name)
            with np.errstate(invalid="ignore"):
                low = np.abs(d) < self.threshold
                flip = np.sign(d[:-1]) * np.sign(d[1:]) < 0
            if low.any():
                i = int(np.argmax(low))
                found.append(Violation(name, float(self.t[i]), float(d[i])))
            if flip.any():
                k = int(np.argmax(flip))
                crossing = self.t[k] + (self.t[k + 1] - self.t[k]) * d[k] / (d[k] - d[k + 1])
                found.append(Violation(name, float(crossing), 0.0))
        return min(found, key=lambda v: v.time) if found else None

    @property
    def regular(self) -> bool:
        return self.violation is None

    def raise_if_singular(self) -> None:
        """Raise on the earliest :attr:`violation`, if any.

        Raises
        ------
        UnreachableTargetError
            The target leaves the arm's reach (``condition = "unreachable"``).
        SingularConfigurationError
            ``|det Φ_m|`` or ``|det Φ_r|`` falls below :attr:`threshold` or changes sign.
        """
        v = self.violation
        if v is None:
            return
        if v.condition == "unreachable":
            raise UnreachableTargetError(v.time, self.targets[np.argmin(self.reachable)], self.model)
        raise SingularConfigurationError(v.condition, v.value, self.threshold, v.time, self.model)


def preflight(outputs: OutputMap, trajectory: DesiredTrajectory, t_final: float,
              dt: float = 1e-2, threshold: float = DEFAULT_SINGULARITY_THRESHOLD,
              branch: int = -1, raise_on_singular: bool = False,
              margins: Callable | None = None) -> PreflightReport:
    """Check before simulating that a desired trajectory stays reachable and regular.

    The arm joints are solved from ``y2d(t)`` (outputs 3–5 of ``trajectory``): by the arm's
    inverse kinematics on ``branch`` when ``y2`` is the platform-frame end-effector
    ``(x_p, y_p, z_p)`` (the paper's outputs), directly when ``y2`` are the joints
    (Yamamoto–Yun). The platform pose does not enter the margins (see the module comment),
    so it is set to zero.

    Parameters
    ----------
    outputs : OutputMap
    trajectory : DesiredTrajectory
        Desired outputs, in the order of ``outputs.labels``.
    t_final : float
        Horizon [s].
    dt : float
        Largest sample time [s]: ``ceil(t_final/dt) + 1`` equally spaced samples on
        ``[0, t_final]``.
    threshold : float
        Regularity threshold on ``|det Φ_m|`` and ``|det Φ_r|``.
    branch : {-1, +1}
        Sign of θ3 (the paper's start ``θ3 = −π/2`` is on −1).
    raise_on_singular : bool
        Raise on the earliest violation instead of only reporting it.
    margins : callable, optional
        As in :func:`sweep_joint_space`.

    Returns
    -------
    PreflightReport

    Raises
    ------
    SingularConfigurationError
        With ``raise_on_singular``: a determinant (named by ``condition``) vanishes or falls
        below ``threshold``; ``time`` is when it first does.
    UnreachableTargetError
        With ``raise_on_singular``: the target leaves the reach (a ``ValueError``,
        ``condition = "unreachable"``).
    ValueError
        Bad arguments, or an output choice whose ``y2`` is neither.
    """
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    threshold = as_positive("threshold", threshold)
    if trajectory.ny != outputs.ny:
        raise ValueError(f"trajectory has {trajectory.ny} outputs, {outputs.name!r} has {outputs.ny}")
    robot, k = outputs.robot, outputs.n_platform_outputs
    t = _sample_times(t_final, dt)
    targets = trajectory(t)[0][:, k:]
    if outputs.labels[k:] == ("x_p", "y_p", "z_p"):
        joints, reachable = robot.arm.inverse_kinematics(targets, branch=branch)
    elif outputs.labels[k:] == tuple(robot.arm.joint_names):
        joints, reachable = targets.copy(), np.ones(len(t), dtype=bool)
    else:
        raise ValueError(f"preflight needs y2 = (x_p, y_p, z_p) or the arm joints, "
                         f"got {outputs.labels[k:]}")
    Q = _configurations(robot, joints[reachable])
    values = _chunk_margins(margins or outputs.margins_evaluator, Q)
    report = PreflightReport(t=t, targets=targets, joints=joints, reachable=reachable,
                             threshold=threshold, branch=branch, model=robot.name,
                             **_scatter(values, reachable))
    if raise_on_singular:
        report.raise_if_singular()
    return report


@dataclass(frozen=True, eq=False)
class ZeroDynamics:
    """The heading under perfect output tracking.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Times [s].
    theta : numpy.ndarray, shape (N,)
        Platform heading θ(t) [rad].
    dtheta_dot_dtheta : numpy.ndarray, shape (N,)
        ``∂θ̇/∂θ`` along θ(t) [1/s]: negative where nearby headings converge (locally
        stable), positive where they diverge.
    """

    t: np.ndarray
    theta: np.ndarray
    dtheta_dot_dtheta: np.ndarray


def zero_dynamics(trajectory: DesiredTrajectory, t_final: float, theta0: float = 0.0,
                  dt: float = 1e-2, rtol: float = 1e-10, atol: float = 1e-10) -> ZeroDynamics:
    """Integrate the heading's internal dynamics when the outputs track ``trajectory`` exactly.

    With ``y = (X, Y, x_p, y_p, z_p)`` held on ``y_d(t)``, the no-slip constraint leaves
    ``θ̇ = (−sin θ Ẋ_d + cos θ Ẏ_d − ẏ_pd) / x_pd``, integrated by CVODES on the SX
    expression of the trajectory. ``∂θ̇/∂θ = −(cos θ Ẋ_d + sin θ Ẏ_d)/x_pd``: stable when the
    end-effector leads the wheel axis in the direction of travel.

    Parameters
    ----------
    trajectory : DesiredTrajectory
        Five desired outputs in the paper's order.
    t_final : float
        Horizon [s].
    theta0 : float
        θ(0) [rad].
    dt : float
        Largest output sample time [s] (samples as in :func:`preflight`).
    rtol, atol : float
        CVODES tolerances.

    Returns
    -------
    ZeroDynamics

    Raises
    ------
    ValueError
        ``x_pd`` vanishes or changes sign on the samples (θ̇ is undefined on the wheel axis).
    """
    if trajectory.ny != 5:
        raise ValueError(f"zero_dynamics needs outputs (X, Y, x_p, y_p, z_p), got {trajectory.ny}")
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    theta0 = float(as_vector("theta0", [theta0], 1)[0])
    t = _sample_times(t_final, dt)
    x_pd = trajectory(t)[0][:, 2]
    if np.any(x_pd == 0) or np.any(np.sign(x_pd) != np.sign(x_pd[0])):
        i = int(np.argmax((x_pd == 0) | (np.sign(x_pd) != np.sign(x_pd[0]))))
        raise ValueError(f"x_pd reaches the wheel axis (x_p = 0) by t = {t[i]:.6g} s: "
                         "the zero dynamics are undefined there")
    ts, theta = trajectory.t, ca.SX.sym("theta")
    yd, yd_dot, _ = trajectory.function(ts)
    theta_dot = (-ca.sin(theta) * yd_dot[0] + ca.cos(theta) * yd_dot[1] - yd_dot[3]) / yd[2]
    jac = ca.Function("zero_dynamics_jacobian", [ts, theta], [ca.jacobian(theta_dot, theta)])
    F = ca.integrator(f"{trajectory.name}_zero_dynamics", "cvodes",
                      {"t": ts, "x": theta, "ode": theta_dot}, 0.0, t[1:],
                      {"abstol": atol, "reltol": rtol, "max_num_steps": 100000})
    theta_t = np.r_[float(theta0), np.asarray(F(x0=float(theta0))["xf"]).ravel()]
    rate = np.asarray(jac.map(t.size)(t[None, :], theta_t[None, :])).ravel()
    return ZeroDynamics(t=t, theta=theta_t, dtheta_dot_dtheta=rate)


def mirrored_trajectory(trajectory: DesiredTrajectory) -> DesiredTrajectory:
    """The same task with the end-effector mirrored across the wheel axis: ``x_pd → −x_pd``.

    The world path ``(X_d, Y_d)`` and ``y_pd``, ``z_pd`` are kept, so the end-effector now
    trails the axle in the direction of travel and the zero dynamics change sign: the
    heading equilibrium that was stable becomes unstable. (Mirroring ``X_d`` as well would
    reverse the travel and make it lead again.) With base offset ``a``, the mirrored task is
    reachable by the mirrored robot ``paper_robot(a=-a)``; ``det Φ_m`` changes sign.
    """
    if trajectory.ny != 5:
        raise ValueError(f"mirrored_trajectory needs outputs (X, Y, x_p, y_p, z_p), got {trajectory.ny}")
    mirror = ca.DM([1, 1, -1, 1, 1])
    return DesiredTrajectory(trajectory.t, mirror * trajectory.expr, f"{trajectory.name}_mirrored")


# --- the chunked evaluation engine ------------------------------------------------------

def _sample_times(t_final: float, dt: float) -> np.ndarray:
    """``ceil(t_final/dt) + 1`` equally spaced times on ``[0, t_final]`` (steps ≤ dt)."""
    return np.linspace(0.0, t_final, int(np.ceil(t_final / dt - 1e-9)) + 1)


def _configurations(robot, joints: np.ndarray) -> np.ndarray:
    """Rows ``q`` with the given arm joints and the platform pose zero (see the module comment)."""
    Q = np.zeros((len(joints), robot.nq))
    Q[:, robot.n_platform:] = joints
    return Q


def _axis(name: str, values) -> np.ndarray:
    axis = np.atleast_1d(np.asarray(values, dtype=float))
    if axis.ndim != 1 or axis.size == 0 or not np.all(np.isfinite(axis)):
        raise ValueError(f"{name} must be a non-empty finite 1-D grid, got shape {axis.shape}")
    return axis


def _sweep(outputs, axes, joints, threshold, executor, chunk_size, progress, checkpoint,
           margins) -> SweepResult:
    """Evaluate the margins at every reachable grid point of ``joints`` and assemble the grids."""
    threshold = as_positive("threshold", threshold)
    if not isinstance(chunk_size, (int, np.integer)) or isinstance(chunk_size, bool) \
            or chunk_size < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    robot = outputs.robot
    reachable = np.all(np.isfinite(joints), axis=-1)
    Q = _configurations(robot, joints[reachable])
    store = None
    if checkpoint is not None:
        digest = hashlib.sha256(outputs.functions["margins"].serialize().encode())
        digest.update(repr((Q.shape, int(chunk_size))).encode())
        digest.update(np.ascontiguousarray(Q).tobytes())
        name = f"{robot.name}_{outputs.name}_{digest.hexdigest()[:16]}"
        store = _ChunkStore(Path(checkpoint) / name)
        store.describe(outputs=outputs.name, model=robot.name, points=len(Q),
                       chunk_size=int(chunk_size),
                       axes={k: [float(v[0]), float(v[-1]), len(v)] for k, v in axes.items()})
    fn = margins or outputs.margins_evaluator
    values = _run_chunks(fn, Q, int(chunk_size), executor, store, progress)
    return SweepResult(axes=axes, joints=joints, reachable=reachable, threshold=threshold,
                       outputs=outputs.name, model=robot.name, **_scatter(values, reachable))


def _scatter(values: dict, mask: np.ndarray) -> dict:
    """Margins of the masked points back onto the full grid, NaN elsewhere."""
    grids = {}
    for name in MARGINS:
        grids[name] = np.full(mask.shape, np.nan)
        grids[name][mask] = values[name]
    return grids


def _chunk_margins(margins: Callable, Q: np.ndarray) -> dict:
    """One task: the margins of the rows of ``Q`` as float arrays of shape (len(Q),)."""
    if len(Q) == 0:
        return {name: np.empty(0) for name in MARGINS}
    result = margins(Q)
    out = {name: np.asarray(result[name], dtype=float).reshape(-1) for name in MARGINS}
    for name, value in out.items():
        if value.shape != (len(Q),):
            raise ValueError(f"margins callable returned {name} of {value.size} values for {len(Q)} rows")
    return out


def _run_chunks(fn, Q, chunk_size, executor, store, progress) -> dict:
    """Evaluate ``fn`` on consecutive chunks of ``Q`` on ``executor``, resuming from ``store``.

    Finished chunks are stored as they arrive in this process (so a cluster's workers need
    no shared disk). If a chunk fails, the pending ones are cancelled, every chunk that
    still finishes is stored, and the first error is raised.
    """
    if len(Q) == 0:
        return _chunk_margins(fn, Q)
    chunks = [Q[start:start + chunk_size] for start in range(0, len(Q), chunk_size)]
    done = {}
    for i, chunk in enumerate(chunks):
        stored = store.load(i, len(chunk)) if store else None
        if stored is not None:
            done[i] = stored
    bar = _ProgressBar(len(chunks), len(done)) if progress else None
    own = executor is None
    executor = executor or ThreadPoolExecutor(max_workers=os.cpu_count())
    futures = {executor.submit(_chunk_margins, fn, chunk): i
               for i, chunk in enumerate(chunks) if i not in done}
    errors, seen = [], set()

    def collect(future):
        if future in seen or future.cancelled():
            return
        seen.add(future)
        i = futures[future]
        if future.exception() is not None:
            errors.append(future.exception())
            for f in futures:
                f.cancel()
            return
        done[i] = future.result()
        if store:
            store.save(i, done[i])
        if bar:
            bar.update()

    try:
        for future in as_completed(futures):
            collect(future)
    finally:  # also on KeyboardInterrupt: keep what has finished
        for future in futures:
            future.cancel()
        if own:
            executor.shutdown(wait=True)
        for future in futures:
            if future.done():
                collect(future)
        if bar:
            bar.close()
    if errors:
        raise errors[0]
    return {name: np.concatenate([done[i][name] for i in range(len(chunks))]) for name in MARGINS}


class _ChunkStore:
    """A directory of per-chunk ``.npz`` files, written atomically (rename)."""

    def __init__(self, directory: Path):
        self.directory = directory
        directory.mkdir(parents=True, exist_ok=True)

    def describe(self, **info) -> None:
        (self.directory / "sweep.json").write_text(json.dumps(info, indent=1))

    def _path(self, i: int) -> Path:
        return self.directory / f"chunk_{i:06d}.npz"

    def load(self, i: int, rows: int) -> dict | None:
        """Chunk ``i`` if stored and complete (``rows`` values per margin), else ``None``."""
        try:
            with np.load(self._path(i), allow_pickle=False) as data:
                chunk = {name: data[name] for name in MARGINS}
        except (OSError, KeyError, ValueError):
            return None
        return chunk if all(v.shape == (rows,) for v in chunk.values()) else None

    def save(self, i: int, chunk: dict) -> None:
        tmp = self.directory / f".chunk_{i:06d}.{os.getpid()}.tmp"
        with open(tmp, "wb") as fh:
            np.savez(fh, **chunk)
        os.replace(tmp, self._path(i))


class _ProgressBar:
    """``sweep [#####.....] 12/40 chunks`` on stderr, redrawn in place."""

    def __init__(self, total: int, done: int = 0, width: int = 30, stream=None):
        self.total, self.done, self.width, self.stream = total, done, width, stream or sys.stderr
        self._draw()

    def update(self) -> None:
        self.done += 1
        self._draw()

    def _draw(self) -> None:
        filled = self.width * self.done // max(self.total, 1)
        self.stream.write(f"\rsweep [{'#' * filled}{'.' * (self.width - filled)}] "
                          f"{self.done}/{self.total} chunks")
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\n")
        self.stream.flush()
