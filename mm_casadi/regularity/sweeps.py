"""Margin sweeps over joint grids and platform-frame grids of end-effector positions."""
from __future__ import annotations

import hashlib
from concurrent.futures import Executor
from pathlib import Path
from typing import Callable

import numpy as np

from ..margins import RegularityPolicy
from ..outputs import OutputMap
from .chunks import DEFAULT_CHUNK_SIZE, _ChunkStore, _run_chunks, _scatter
from .ik import solve_arm_outputs
from .results import MARGINS, SweepResult

__all__ = ["sweep_joint_space", "sweep_platform_frame"]

# Why the platform pose in every Q below is zero: det Φ_m and det Φ_r depend on θ1 and θ3 only
# (Section 5), and σ_min(Φ) does not depend on (x, y, θ) either. For a world-frame point y1 of
# the platform or arm, y1 = (x, y) + R(θ) p(q_r), so Φ = diag(R(θ), I) Φ|_{x=y=θ=0}: a rotation
# multiplies Φ's first block row from the left and leaves all singular values unchanged
# (tests/test_regularity.py checks this). Nor do θ2 and the wheel angles enter Φ.


def sweep_joint_space(outputs: OutputMap, axes: dict, fixed: dict | None = None,
                      policy: RegularityPolicy | None = None, executor: Executor | None = None,
                      chunk_size: int = DEFAULT_CHUNK_SIZE, progress: bool = False, checkpoint=None,
                      margins: Callable | None = None) -> SweepResult:
    """Regularity margins on a grid of any chosen arm joints.

    Parameters
    ----------
    outputs : OutputMap
        Output choice (e.g. :func:`~mm_casadi.outputs.mazur_outputs`) on any robot.
    axes : dict of str to array_like
        Grid axes by joint name, e.g. ``{"theta1": ..., "theta3": ...}`` [rad or m]; grid points
        outside a joint's limits are not evaluated (``reachable = False``).
    fixed : dict of str to float, optional
        Values of the other joints (default 0, or the middle of finite limits).
    policy : RegularityPolicy, optional
        Thresholds of the margins (default: each condition's own).
    executor : concurrent.futures.Executor, optional
        Runs the chunks. Default: a ``ThreadPoolExecutor`` with one thread per CPU of this
        machine. To spread over a cluster pass a ``dask.distributed`` client's executor,
        ``Client(...).get_executor()``; chunks are then pickled (the default evaluator,
        :attr:`OutputMap.margins_evaluator`, is a few kB).
    chunk_size : int
        Configurations per task and per checkpoint file.
    progress : bool
        Draw a progress bar (``tqdm``) on stderr.
    checkpoint : str or os.PathLike, optional
        Directory in which every finished chunk is stored, under a sub-directory named by a
        hash of the sweep definition (grid, chunk size and the output map's compiled margin
        Functions). Rerunning the same sweep with the same ``checkpoint`` loads finished
        chunks instead of recomputing them, so an interrupted sweep resumes where it stopped.
    margins : callable, optional
        ``Q (N, nq) -> dict`` with at least ``det_Phi_m``, ``det_Phi_r``, ``sigma_min`` and
        the output map's condition names, of shape (N,); default
        :attr:`OutputMap.margins_evaluator`. A plugged-in (e.g. compiled) evaluator must
        compute the same margins: it is not part of the checkpoint key. It must pickle for
        executors that pickle tasks (processes, dask); the default does.

    Returns
    -------
    SweepResult
        Axes in the given order; grid shape ``tuple(len(axis) for axis in axes)``.
    """
    arm = outputs.robot.arm
    names = list(arm.joint_names)
    if not isinstance(axes, dict) or not axes:
        raise ValueError("axes must be a non-empty dict {joint name: grid}")
    unknown = [n for n in list(axes) + list(fixed or {}) if n not in names]
    if unknown:
        raise ValueError(f"unknown joint(s) {unknown}; joints of this arm: {names}")
    grid = {n: _axis(n, v) for n, v in axes.items()}
    limits = arm.joint_limits
    base = np.array([(fixed or {}).get(n, _middle(limits[k])) for k, n in enumerate(names)], dtype=float)
    if not np.all(np.isfinite(base)):
        raise ValueError(f"fixed joint values must be finite, got {fixed!r}")
    mesh = np.meshgrid(*grid.values(), indexing="ij")
    joints = np.broadcast_to(base, mesh[0].shape + (len(names),)).copy()
    for axis_name, values in zip(grid, mesh):
        joints[..., names.index(axis_name)] = values
    outside = np.any((joints < limits[:, 0]) | (joints > limits[:, 1]), axis=-1)
    joints[outside] = np.nan
    return _sweep(outputs, grid, joints, policy, executor, chunk_size, progress, checkpoint, margins)


def sweep_platform_frame(outputs: OutputMap, x_p, y_p, z_p=0.0, policy: RegularityPolicy | None = None,
                         executor: Executor | None = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
                         progress: bool = False, checkpoint=None, margins: Callable | None = None,
                         seeds=None) -> SweepResult:
    """Regularity margins over tool positions ``(x_p, y_p, z_p)`` in the platform frame.

    For an arm of three joints (whatever ``y2`` is). Each point is solved for the arm joints on every inverse-kinematics branch: the RTR's two
    closed-form branches (``θ3 ≤ 0``, ``θ3 ≥ 0``), or, for any other arm, Newton from each of
    ``seeds``; points out of reach (or only reachable outside the joint limits) get NaN margins
    and ``reachable = False``. For the paper's outputs ``det Φ_m = −(2/b)·x_p``: the wheel axis
    ``x_p = 0`` splits the workspace into a front and a back half.

    Parameters
    ----------
    x_p, y_p, z_p : array_like, 1-D or scalar
        Grid axes in the platform frame [m].
    seeds : array_like (B, p), optional
        Newton starts, one branch each, for arms without a closed form (default: two, the
        middle of the joint ranges and its mirror).
    outputs, policy, executor, chunk_size, progress, checkpoint, margins
        As :func:`sweep_joint_space`.

    Returns
    -------
    SweepResult
        Axes ``branch``, ``x_p``, ``y_p``, ``z_p``; grid shape
        ``(branches, len(x_p), len(y_p), len(z_p))``.
    """
    arm = outputs.robot.arm
    if len(arm.joint_names) != 3:
        raise ValueError(f"a platform-frame sweep solves the tool point (3 equations) for the joints: "
                         f"needs an arm of 3 joints, this one has {len(arm.joint_names)}; use sweep_joint_space")
    grid = {"x_p": _axis("x_p", x_p), "y_p": _axis("y_p", y_p), "z_p": _axis("z_p", z_p)}
    points = np.stack(np.meshgrid(*grid.values(), indexing="ij"), -1).reshape(-1, 3)
    if hasattr(arm, "inverse_kinematics") and seeds is None:
        branches = np.array([-1, 1])
        solutions = [arm.inverse_kinematics(points, branch=int(b))[0] for b in branches]
    else:
        middle = np.array([_middle(lim) for lim in arm.joint_limits])
        seeds = np.atleast_2d(seeds if seeds is not None else [middle + 0.5, -(middle + 0.5)])
        branches = np.arange(len(seeds))
        solutions = [solve_arm_outputs(outputs, points, seed, tool=True)[0] for seed in seeds]
    shape = (len(branches),) + tuple(len(v) for v in grid.values()) + (len(arm.joint_names),)
    joints = np.stack(solutions).reshape(shape)
    return _sweep(outputs, {"branch": branches, **grid}, joints, policy, executor, chunk_size,
                  progress, checkpoint, margins)


def _middle(limits) -> float:
    lower, upper = limits
    return 0.5 * (lower + upper) if np.isfinite(lower) and np.isfinite(upper) else 0.0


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


def _sweep(outputs, axes, joints, policy, executor, chunk_size, progress, checkpoint,
           margins) -> SweepResult:
    """Evaluate the margins at every reachable grid point of ``joints`` and assemble the grids."""
    policy = policy or RegularityPolicy()
    thresholds = dict(zip(outputs.condition_names, policy.thresholds(outputs.conditions)))
    keys = MARGINS + outputs.condition_names
    if not isinstance(chunk_size, (int, np.integer)) or isinstance(chunk_size, bool) \
            or chunk_size < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    robot = outputs.robot
    reachable = np.all(np.isfinite(joints), axis=-1)
    Q = _configurations(robot, joints[reachable])
    store = None
    if checkpoint is not None:
        digest = hashlib.sha256(outputs.functions["margins"].serialize().encode()
                                + outputs.functions["conditions"].serialize().encode())
        digest.update(repr((Q.shape, int(chunk_size))).encode())
        digest.update(np.ascontiguousarray(Q).tobytes())
        name = f"{robot.name}_{outputs.name}_{digest.hexdigest()[:16]}"
        store = _ChunkStore(Path(checkpoint) / name)
        store.describe(outputs=outputs.name, model=robot.name, points=len(Q),
                       chunk_size=int(chunk_size),
                       axes={k: [float(v[0]), float(v[-1]), len(v)] for k, v in axes.items()})
    fn = margins or outputs.margins_evaluator
    values = _scatter(_run_chunks(fn, Q, int(chunk_size), executor, store, progress, keys), reachable)
    return SweepResult(axes=axes, joints=joints, reachable=reachable,
                       margins={n: values[n] for n in outputs.condition_names}, thresholds=thresholds,
                       outputs=outputs.name, model=robot.name, **{k: values[k] for k in MARGINS})
