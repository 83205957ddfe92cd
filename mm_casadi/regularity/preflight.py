"""Pre-flight check: a desired trajectory's reach and regularity margins before it is simulated."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from ..control import DEFAULT_SINGULARITY_THRESHOLD
from ..errors import SingularConfigurationError, UnreachableTargetError
from ..outputs import OutputMap
from ..trajectories import DesiredTrajectory
from ..validation import as_positive
from .chunks import _chunk_margins, _scatter
from .results import MARGINS
from .sweeps import _configurations, _sample_times

__all__ = ["PreflightReport", "Violation", "preflight"]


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
