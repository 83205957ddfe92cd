"""Margin sweeps over joint grids and platform-frame grids of end-effector positions."""
from __future__ import annotations

import hashlib
from concurrent.futures import Executor
from pathlib import Path
from typing import Callable

import numpy as np

from ..control import DEFAULT_SINGULARITY_THRESHOLD
from ..outputs import OutputMap
from ..validation import as_positive
from .chunks import DEFAULT_CHUNK_SIZE, _ChunkStore, _run_chunks, _scatter
from .results import SweepResult

__all__ = ["sweep_joint_space", "sweep_platform_frame"]

# Why the platform pose in every Q below is zero: det Φ_m and det Φ_r depend on θ1 and θ3 only
# (Section 5), and σ_min(Φ) does not depend on (x, y, θ) either. For a world-frame point y1 of
# the platform or arm, y1 = (x, y) + R(θ) p(q_r), so Φ = diag(R(θ), I) Φ|_{x=y=θ=0}: a rotation
# multiplies Φ's first block row from the left and leaves all singular values unchanged
# (tests/test_regularity.py checks this). Nor do θ2 and the wheel angles enter Φ.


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
