"""Pre-flight check: a desired trajectory's reach and regularity margins before it is simulated."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from ..errors import SingularConfigurationError, UnreachableTargetError
from ..margins import RegularityPolicy, singular
from ..outputs import OutputMap
from ..trajectories import DesiredTrajectory
from ..validation import as_positive, as_vector
from .chunks import _chunk_margins, _scatter
from .ik import closed_form_available, track_arm_outputs
from .results import MARGINS
from .sweeps import _configurations, _middle, _sample_times

__all__ = ["PreflightReport", "Violation", "preflight"]


class Violation(NamedTuple):
    """First place where a trajectory is not regular: ``condition`` (``"unreachable"`` or a
    regularity condition such as ``"platform"``, ``"arm"``), ``time`` [s] and the margin
    ``value`` there (0 for a sign change between two samples, NaN when unreachable)."""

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
    targets : numpy.ndarray, shape (N, p)
        Desired ``y2d(t)``.
    joints : numpy.ndarray, shape (N, p)
        Arm joints solving ``y2(q_r) = y2d`` (NaN where unreachable or beyond a joint limit).
    reachable : numpy.ndarray of bool, shape (N,)
    det_Phi_m, det_Phi_r, sigma_min : numpy.ndarray, shape (N,)
        Analysis margins along the solution (NaN where unreachable).
    margins : dict of str to numpy.ndarray (N,)
        The policy's margins by condition, in their units.
    thresholds : dict of str to float
        Their thresholds.
    conditions : tuple of Condition
        What each margin means (for messages).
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
    margins: dict
    thresholds: dict
    conditions: tuple
    model: str = ""

    @property
    def minima(self) -> dict:
        """``{name: (min |margin|, time)}`` for the analysis margins and every condition, over
        the reachable samples; ``(nan, nan)`` and the reason in :attr:`violation` if none is."""
        result = {}
        for name, values in {**{k: getattr(self, k) for k in MARGINS}, **self.margins}.items():
            magnitude = np.abs(values)
            if np.all(np.isnan(magnitude)):
                result[name] = (float("nan"), float("nan"))
            else:
                i = int(np.nanargmin(magnitude))
                result[name] = (float(magnitude[i]), float(self.t[i]))
        return result

    @property
    def violation(self) -> Violation | None:
        """The earliest :class:`Violation`, or ``None`` when the whole trajectory is regular.

        A margin is singular at a sample where its magnitude is below its threshold, and
        between two samples where it changes sign (it vanishes in between; the time is then
        interpolated linearly), so a coarse ``dt`` cannot step over a singular set. A margin
        that only touches zero between two samples is caught only if a sample comes within
        the threshold; leaving the reach passes the singular reach boundary, usually reported
        as ``arm`` just before ``unreachable``.
        """
        found = []
        if not self.reachable.all():
            found.append(Violation("unreachable", float(self.t[np.argmin(self.reachable)]), np.nan))
        for name, d in self.margins.items():
            low = singular(d, self.thresholds[name]) & self.reachable
            with np.errstate(invalid="ignore"):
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
            The target leaves the arm's reach or limits (``condition = "unreachable"``).
        SingularConfigurationError
            A margin falls below its threshold or changes sign (the condition is named).
        """
        v = self.violation
        if v is None:
            return
        if v.condition == "unreachable":
            raise UnreachableTargetError(v.time, self.targets[np.argmin(self.reachable)], self.model)
        c = next(c for c in self.conditions if c.name == v.condition)
        raise SingularConfigurationError(v.condition, v.value, self.thresholds[v.condition], v.time,
                                         self.model, c.meaning, c.unit)


def preflight(outputs: OutputMap, trajectory: DesiredTrajectory, t_final: float,
              dt: float = 1e-2, policy: RegularityPolicy | None = None, q_r0=None,
              branch: int = -1, raise_on_singular: bool = False,
              margins: Callable | None = None) -> PreflightReport:
    """Check before simulating that a desired trajectory stays reachable and regular.

    The arm joints are solved from ``y2d(t)`` sample by sample: by Newton on the output
    equations warm-started from ``q_r0`` (the start's arm joints, so its branch is followed)
    for any arm and any ``y2``; without ``q_r0``, by the arm's closed form on ``branch`` where
    it has one (the RTR's, for ``y2 = (x_p, y_p, z_p)``), directly when ``y2`` are the joints,
    else by Newton from the middle of the joint ranges. Joint limits count as the reach. The
    platform pose does not enter the margins of world-point outputs (verified per output map),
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
    policy : RegularityPolicy, optional
        Thresholds of the margins (default: each condition's own).
    q_r0 : array_like (p,), optional
        The arm joints at ``t = 0``.
    branch : {-1, +1}
        Sign of θ3 for the RTR's closed form without ``q_r0`` (the paper's start is on −1).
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
        With ``raise_on_singular``: a margin (named by ``condition``) vanishes or falls below
        its threshold; ``time`` is when it first does.
    UnreachableTargetError
        With ``raise_on_singular``: the target leaves the reach (a ``ValueError``,
        ``condition = "unreachable"``).
    """
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    if trajectory.ny != outputs.ny:
        raise ValueError(f"trajectory has {trajectory.ny} outputs, {outputs.name!r} has {outputs.ny}")
    robot, k = outputs.robot, outputs.n_platform_outputs
    policy = policy or RegularityPolicy()
    t = _sample_times(t_final, dt)
    targets = trajectory(t)[0][:, k:]
    if q_r0 is not None:
        joints, reachable = track_arm_outputs(outputs, targets, as_vector("q_r0", q_r0, len(robot.arm.joint_names)))
    elif closed_form_available(outputs):
        joints, reachable = robot.arm.inverse_kinematics(targets, branch=branch)
    elif outputs.labels[k:] == tuple(robot.arm.joint_names):
        joints, reachable = targets.copy(), np.ones(len(t), dtype=bool)
    else:
        middle = np.array([_middle(lim) for lim in robot.arm.joint_limits])
        joints, reachable = track_arm_outputs(outputs, targets, middle)
    limits = robot.arm.joint_limits
    reachable = reachable & np.all((joints >= limits[:, 0]) & (joints <= limits[:, 1]), axis=1)
    joints = np.where(reachable[:, None], joints, np.nan)
    keys = MARGINS + outputs.condition_names
    values = _scatter(_chunk_margins(margins or outputs.margins_evaluator,
                                     _configurations(robot, joints[reachable]), keys), reachable)
    report = PreflightReport(t=t, targets=targets, joints=joints, reachable=reachable,
                             margins={n: values[n] for n in outputs.condition_names},
                             thresholds=dict(zip(outputs.condition_names, policy.thresholds(outputs.conditions))),
                             conditions=outputs.conditions, model=robot.name,
                             **{name: values[name] for name in MARGINS})
    if raise_on_singular:
        report.raise_if_singular()
    return report
