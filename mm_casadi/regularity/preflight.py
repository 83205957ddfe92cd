"""Pre-flight check: a desired trajectory's reach and regularity margins before it is simulated."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from ..error_dynamics import closed_form_error, error_poles
from ..errors import JointLimitError, NonFiniteResultError, SingularConfigurationError, UnreachableTargetError
from ..margins import RegularityPolicy, singular
from ..outputs import OutputMap
from ..trajectories import DesiredTrajectory
from ..validation import as_positive, as_vector
from .chunks import _chunk_margins, _scatter
from .ik import _equations, _solve, arm_start, closed_form_available, track_arm_outputs
from .results import MARGINS
from .sweeps import _configurations, _middle, _sample_times

__all__ = ["PreflightReport", "Violation", "preflight", "preflight_transient"]


class Violation(NamedTuple):
    """First place where a trajectory is not regular: ``condition`` (``"unreachable"``,
    ``"velocity_limit"`` or a regularity condition such as ``"platform"``, ``"arm"``), ``time``
    [s] and the margin ``value`` there (0 for a sign change between two samples, NaN when
    unreachable, the joint's rate [rad/s or m/s] beyond its speed limit)."""

    condition: str
    time: float
    value: float


def first_crossing(t, values, threshold, valid=None):
    """``(time, value)`` where ``values`` first goes singular — a sample with ``|value|`` below
    ``threshold`` (or NaN), or a sign change between two samples (the time interpolated
    linearly, the value 0) — or ``None``. Samples outside ``valid`` (e.g. unreachable) count
    as neither."""
    found = []
    if valid is not None:
        values = np.where(valid, values, np.nan)
    low = np.flatnonzero(singular(values, threshold) & (True if valid is None else valid))
    if low.size:
        found.append((float(t[low[0]]), float(values[low[0]])))
    with np.errstate(invalid="ignore"):
        flip = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    if flip.size:
        k = flip[0]
        found.append((float(t[k] + (t[k + 1] - t[k]) * values[k] / (values[k] - values[k + 1])), 0.0))
    return min(found) if found else None


@dataclass(frozen=True, eq=False)
class PreflightReport:
    """Regularity margins along a desired trajectory, sampled at times ``t`` (N samples).

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times [s].
    targets : numpy.ndarray, shape (N, p)
        Desired ``y2d(t)`` (plus the transient's errors; for an orientation error its rows
        carry ``r_d``, and the errors are in :attr:`errors`).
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
    errors : numpy.ndarray, shape (N, p), optional
        The arm outputs' errors the joints solve for (``y2 = y2_d + errors``; for an
        orientation error ``e = errors``): the closed-form transient, or zero.
    outputs : OutputMap, optional
        The output map checked (to diagnose an unreachable sample, and for the joints' limits).
    joint_rates : numpy.ndarray, shape (N, p), optional
        ``q̇_r`` along the solution [rad/s or m/s]: second-order finite differences of
        :attr:`joints` on the samples ``t`` (NaN next to an unreachable sample), checked against
        the arm's speed limits (a URDF's ``velocity``).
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
    errors: np.ndarray | None = None
    outputs: OutputMap | None = None
    joint_rates: np.ndarray | None = None

    def __repr__(self):
        v = self.violation
        verdict = "regular" if v is None else f"first violation: {v.condition} at t = {v.time:.4g} s"
        units = {c.name: c.unit for c in self.conditions}
        lows = ", ".join(f"{name} {value:.3g} {units.get(name, '')}".rstrip() + f" at {t:.3g} s"
                         for name, (value, t) in self.minima.items() if name in self.margins)
        return (f"PreflightReport({self.model!r}: {self.t.size} samples on [{self.t[0]:.4g}, {self.t[-1]:.4g}] s, "
                f"{verdict}; min |margin|: {lows})")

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
        speeding = self._speeding()
        if speeding is not None:
            i, k = speeding
            found.append(Violation("velocity_limit", float(self.t[i]), float(self.joint_rates[i, k])))
        for name, d in self.margins.items():
            crossing = first_crossing(self.t, d, self.thresholds[name], self.reachable)
            if crossing is not None:
                found.append(Violation(name, *crossing))
        return min(found, key=lambda v: v.time) if found else None

    @property
    def regular(self) -> bool:
        return self.violation is None

    def _speeding(self):
        """``(sample, joint)`` of the first joint rate beyond the arm's speed limit, or None."""
        if self.joint_rates is None or self.outputs is None:
            return None
        limits = np.asarray(self.outputs.robot.arm.velocity_limits, dtype=float)
        with np.errstate(invalid="ignore"):
            over = np.abs(self.joint_rates) > limits
        if not over.any():
            return None
        i = int(np.argmax(over.any(axis=1)))
        return i, int(np.argmax(np.where(over[i], np.abs(self.joint_rates[i]) / limits, -1.0)))

    def _joint_limit_error(self, condition: str, k: int, value: float, time: float) -> JointLimitError:
        arm = self.outputs.robot.arm
        unit = "rad" if arm.joint_types[k] == "revolute" else "m"
        if condition == "velocity_limit":
            return JointLimitError(condition, arm.joint_names[k], value, float(arm.velocity_limits[k]),
                                   f"{unit}/s", time, self.model)
        return JointLimitError(condition, arm.joint_names[k], value, tuple(float(v) for v in arm.joint_limits[k]),
                               unit, time, self.model)

    def _check_position_limits(self, i: int, near) -> None:
        """At the first unreachable sample ``i``: solve the arm outputs again without the joint
        limits (from ``near``, else the middle of the ranges); a solution beyond a limit means
        the limit, not the reach, ends the task.

        Raises
        ------
        JointLimitError
            ``"position_limit"``, naming the joint (the one furthest beyond its range), the
            value it would need and the time.
        """
        arm = self.outputs.robot.arm
        limits = np.asarray(arm.joint_limits, dtype=float)
        seed = np.array([_middle(lim) for lim in limits]) if near is None else np.asarray(near, dtype=float)
        free = np.tile([-np.inf, np.inf], (len(seed), 1))
        errors = np.zeros_like(self.targets[i:i + 1]) if self.errors is None else self.errors[i:i + 1]
        q, converged, *_ = _solve(_equations(self.outputs), seed[None], self.targets[i:i + 1], errors, free)
        if not converged[0]:
            return
        width = np.where(np.isfinite(limits[:, 1] - limits[:, 0]), limits[:, 1] - limits[:, 0], 1.0)
        beyond = np.maximum(limits[:, 0] - q[0], q[0] - limits[:, 1]) / np.maximum(width, 1e-300)
        k = int(np.argmax(beyond))
        if beyond[k] > 0:
            raise self._joint_limit_error("position_limit", k, float(q[0, k]), float(self.t[i]))

    def raise_if_singular(self) -> None:
        """Raise on the earliest :attr:`violation`, if any.

        Raises
        ------
        JointLimitError
            An arm joint would leave its position limits (``"position_limit"``: the outputs are
            reachable beyond them) or exceed its speed limit (``"velocity_limit"``), naming the
            joint, the value and the time.
        UnreachableTargetError
            The target leaves the arm's reach (``condition = "unreachable"``).
        SingularConfigurationError
            A margin falls below its threshold or changes sign (the condition is named).
        """
        v = self.violation
        if v is None:
            return
        if v.condition == "velocity_limit":
            i, k = self._speeding()
            raise self._joint_limit_error("velocity_limit", k, float(self.joint_rates[i, k]), v.time)
        if v.condition == "unreachable":
            i = int(np.argmin(self.reachable))
            if self.outputs is not None:  # why: a joint limit, out of reach, a singular output choice, or no convergence
                before = np.flatnonzero(self.reachable[:i])
                near = self.joints[before[-1]] if before.size else None
                self._check_position_limits(i, near)
                arm_start(self.outputs, self.targets[i], near=near, time=float(self.t[i]),
                          errors=None if self.errors is None else self.errors[i])
            raise UnreachableTargetError(v.time, self.targets[i], self.model)
        raise self.singular_error(v)

    def singular_error(self, v: Violation) -> SingularConfigurationError:
        """The typed error of a condition's :class:`Violation` (with its meaning and unit)."""
        c = next(c for c in self.conditions if c.name == v.condition)
        return SingularConfigurationError(v.condition, v.value, self.thresholds[v.condition], v.time,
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
    else by Newton from the middle of the joint ranges. Joint limits count as the reach (a target
    reachable only beyond them is raised as the joint's ``position_limit``), and the joints'
    rates along the solution (finite differences on the samples) are checked against the arm's
    speed limits (``velocity_limit``; the wheels' speeds depend on the platform's motion, which
    the pre-flight does not solve: the simulation stops on them). The platform pose does not
    enter the margins of world-point outputs (verified per output map), so it is set to zero.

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
    JointLimitError
        With ``raise_on_singular``: an arm joint beyond its position or speed limit (named).
    UnreachableTargetError
        With ``raise_on_singular``: the target leaves the reach (a ``ValueError``,
        ``condition = "unreachable"``).
    """
    t_final, dt = as_positive("t_final", t_final), as_positive("dt", dt)
    if trajectory.ny != outputs.ny:
        raise ValueError(f"trajectory has {trajectory.ny} outputs, {outputs.name!r} has {outputs.ny}")
    t = _sample_times(t_final, dt)
    yd = trajectory(t)
    _check_finite_trajectory(outputs.labels, t, yd)
    return _check_targets(outputs, t, yd[0], policy, q_r0, branch, raise_on_singular, margins)


def _check_finite_trajectory(labels, t, terms) -> None:
    """Refuse desired outputs (or their derivatives) that are not finite at a sample time.

    Parameters
    ----------
    labels : sequence of str
        Output names, one per column.
    t : numpy.ndarray (N,)
        Sample times [s].
    terms : sequence of numpy.ndarray (N, ny)
        ``y_d``, ``ẏ_d``, ``ÿ_d`` (…) at those times.

    Raises
    ------
    NonFiniteResultError
        Naming the output, the derivative and the first time where it is NaN or infinite.
    """
    for order, values in enumerate(terms):
        bad = ~np.isfinite(np.asarray(values, dtype=float))
        if bad.any():
            i, j = np.argwhere(bad)[0]
            what = ("y_d", "ẏ_d", "ÿ_d", "y⃛_d")[order] if order < 4 else f"d^{order} y_d/dt^{order}"
            raise NonFiniteResultError(f"the desired trajectory is not finite: {what} of output {j} "
                                       f"({labels[j]}) is {values[i, j]} at t = {t[i]:.6g} s")


def preflight_transient(controller, trajectory: DesiredTrajectory, t_final: float, q0, z0,
                        dt: float = 1e-2, raise_on_singular: bool = False) -> PreflightReport:
    """Pre-flight of the outputs a run will really follow: ``y_d(t) + e(t)`` with ``e(t)`` the
    closed-form solution of ``ë + K_d ė + K_p e = 0`` from the start's ``e(0)``, ``ė(0)``.

    With an exact model this is what the outputs do, so a transient that overshoots out of the
    arm's reach or across a singular set (too weakly damped gains) is refused before
    simulating. Sampled on the ``dt`` grid and, for the fast transient, on 400 times spaced
    geometrically from a fiftieth of the fastest error time constant.

    Raises
    ------
    SingularConfigurationError, JointLimitError, UnreachableTargetError
        With ``raise_on_singular``, as :func:`preflight`.
    """
    outputs, robot = controller.outputs, controller.robot
    q0, z0 = as_vector("q0", q0, robot.nq), as_vector("z0", z0, robot.nz)
    fastest = float(np.abs(error_poles(controller.Kp, controller.Kd)).max())
    if not np.isfinite(fastest):
        raise ValueError("the gains are so large that the error poles overflow")
    t_final = as_positive("t_final", t_final)
    t = _sample_times(t_final, as_positive("dt", dt))
    if 0.02 / fastest < t_final:
        fast = np.geomspace(0.02 / fastest, t_final, 400)
        # not within dt/1000 of a grid sample: the joint rates are differences of the solved joints
        i = np.clip(np.searchsorted(t, fast), 1, t.size - 1)
        fast = fast[np.minimum(np.abs(fast - t[i - 1]), np.abs(fast - t[i])) > 1e-3 * (t[1] - t[0])]
        t = np.union1d(t, fast)
    yd, yd_dot, yd_ddot = trajectory(t)
    _check_finite_trajectory(outputs.labels, t, (yd, yd_dot, yd_ddot))
    e0, e_dot0, _ = (np.asarray(v, float).ravel() for v in outputs.functions["error"](q0, z0, yd[0], yd_dot[0]))
    with np.errstate(over="ignore", invalid="ignore"):
        errors = closed_form_error(e0, e_dot0, controller.Kp, controller.Kd, t)
    return _check_targets(outputs, t, yd, controller.policy, q0[robot.n_platform:], -1,
                          raise_on_singular, None, errors)


def _check_targets(outputs, t, targets, policy, q_r0, branch, raise_on_singular, margins,
                   errors=None) -> PreflightReport:
    """Reach and margins along sampled output targets (N, ny) at times ``t``: the joints solve
    ``y − y_d = errors`` (default 0; for an orientation error ``e = errors``)."""
    robot, k = outputs.robot, outputs.n_platform_outputs
    policy = policy or RegularityPolicy()
    errors = np.zeros_like(targets) if errors is None else errors
    plain = not outputs.references  # the arm's own solvers take the output values themselves
    values_r, targets, errors = (targets + errors)[:, k:], targets[:, k:], errors[:, k:]
    if plain:  # the targets are the output values the arm follows
        targets, errors = values_r, np.zeros_like(values_r)
    if not (np.all(np.isfinite(targets)) and np.all(np.isfinite(errors))):
        raise ValueError("the output targets are not finite (gains so large that the transient overflows?)")
    if q_r0 is not None:
        joints, reachable = track_arm_outputs(outputs, targets, as_vector("q_r0", q_r0, len(robot.arm.joint_names)),
                                              errors=errors, stop_at_unreachable=raise_on_singular)
    elif plain and closed_form_available(outputs):
        joints, reachable = robot.arm.inverse_kinematics(values_r, branch=branch)
    elif plain and outputs.labels[k:] == tuple(robot.arm.joint_names):
        joints, reachable = values_r.copy(), np.ones(len(t), dtype=bool)
    else:  # several seeds for the first sample (nearest the middle of the ranges), then tracked
        middle = np.array([_middle(lim) for lim in robot.arm.joint_limits])
        try:
            start = arm_start(outputs, targets[0], near=middle, errors=errors[0], time=float(t[0]))
        except ValueError:
            start = middle
        joints, reachable = track_arm_outputs(outputs, targets, start, errors=errors,
                                              stop_at_unreachable=raise_on_singular)
    limits = robot.arm.joint_limits
    reachable = reachable & np.all((joints >= limits[:, 0]) & (joints <= limits[:, 1]), axis=1)
    joints = np.where(reachable[:, None], joints, np.nan)
    keys = MARGINS + outputs.condition_names
    values = _scatter(_chunk_margins(margins or outputs.margins_evaluator,
                                     _configurations(robot, joints[reachable]), keys), reachable)
    names, conditions = outputs.condition_names, outputs.conditions
    margin_values = {n: values[n] for n in names}
    thresholds = dict(zip(names, policy.thresholds(conditions)))
    if outputs.references:  # π − |e| of each orientation error along the (closed-form) errors
        rows = [slice(r - k, r - k + 3) for r, _ in outputs.references]
        margin_values["orientation"] = np.min([np.pi - np.linalg.norm(errors[:, r], axis=1) for r in rows], axis=0)
        conditions = conditions + outputs.reference_conditions
        thresholds["orientation"] = float(policy.thresholds(outputs.reference_conditions)[0])
    rates = np.gradient(joints, t, axis=0, edge_order=2 if t.size > 2 else 1) if t.size > 1 else None
    report = PreflightReport(t=t, targets=targets, joints=joints, reachable=reachable, margins=margin_values,
                             thresholds=thresholds, conditions=conditions, model=robot.name, errors=errors,
                             outputs=outputs, joint_rates=rates, **{name: values[name] for name in MARGINS})
    if raise_on_singular:
        report.raise_if_singular()
    return report
