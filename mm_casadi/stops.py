"""Why a closed-loop run stops: the regularity policy applied to sampled states, for every loop.

One rule for the continuous (:mod:`~mm_casadi.simulate`) and the sampled-data
(:mod:`~mm_casadi.sampled`) simulations: the start is checked, the task pre-flown, and a run
ends at the first sample with a margin below its threshold, a margin that changed sign since the
previous sample (a singular set crossed between samples, however fast), a non-finite state or
input, a torque beyond a limit the policy refuses, or an actuated joint beyond its speed limit
or an arm joint beyond its position limits (the robot's own, from a URDF's ``velocity``,
``lower``/``upper``).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .errors import JointLimitError, TorqueLimitError
from .margins import first_singular
from .results import SingularityEvent

__all__ = ["StopRules", "failure_event", "first_torque_over"]

def failure_event(controller, plant, t_fail, margins, exc) -> SingularityEvent:
    """An integrator failure, attributed to the condition nearest its threshold when one is
    within 10× of it (the motion approached that singular set), with the solver's whole message."""
    ratio = np.abs(margins) / controller.thresholds
    c = int(np.nanargmin(ratio)) if np.any(np.isfinite(ratio)) else None
    detail = str(exc).strip()
    if c is not None and ratio[c] < 10:
        error = controller.singular_error(c, float(margins[c]), float(t_fail))
        unit = f" {error.unit}" if error.unit else ""
        return SingularityEvent(error.condition, float(t_fail), float(margins[c]),
                                f"{plant.name}: the motion approached the {error.condition} singularity at "
                                f"t = {t_fail:.6g} s: its margin was {margins[c]:.3g}{unit} (threshold "
                                f"{error.threshold:g}{unit}) at the last regular sample ({error.meaning}); "
                                f"the integrator failed there: {detail}")
    shown = ", ".join(f"{n} {m:.3g}" for n, m in zip(controller.outputs.condition_names, margins))
    return SingularityEvent("integrator_failure", float(t_fail), float("nan"),
                            f"{plant.name}: integrator failed before t = {t_fail:.6g} s (last margins "
                            f"{shown}): {detail}")


class StopRules:
    """The policy of ``controller`` on states of ``plant`` (columns ``(q, z, controller state)``)."""

    def __init__(self, plant, controller):
        self.plant, self.controller = plant, controller
        self.nq, self.nx = plant.nq, plant.nq + plant.nz
        self.conditions = controller.outputs.functions["conditions"]
        self.thresholds = controller.thresholds
        limits = controller.policy.limits(plant.nz)
        self.refused_torque = limits if controller.policy.on_torque_limit == "refuse" else None
        self._joint_limits(plant)

    def _joint_limits(self, plant) -> None:
        """The actuated joints' speed limits and the arm's position limits, where finite."""
        self.speed_limits = np.asarray(plant.velocity_limits, dtype=float)
        self.speeds = None
        if np.isfinite(self.speed_limits).any():  # actuator speeds B_fᵀ q̇, q̇ = G_f z (power-conjugate to u)
            B = plant.dynamics.B(plant.q)
            self.speeds = ca.Function(f"{plant.name}_actuator_speeds", [plant.q, plant.z],
                                      [ca.mtimes(B.T, ca.mtimes(plant.G_f, plant.z))])
            B0 = np.abs(np.asarray(plant.dynamics.B(np.zeros(plant.nq))))
            self.speed_names = tuple(plant.q_names[int(np.argmax(B0[:, i]))] for i in range(plant.nz))
            kinds = ("revolute",) * (plant.nz - len(plant.arm.joint_types)) + tuple(plant.arm.joint_types)
            self.speed_units = tuple("rad/s" if k == "revolute" else "m/s" for k in kinds)
        self.position_limits = np.asarray(plant.arm.joint_limits, dtype=float)
        self.position_units = tuple("rad" if k == "revolute" else "m" for k in plant.arm.joint_types)

    def joint_limit(self, X, times):
        """``(index, event)`` of the first column of ``X`` with an actuated joint beyond its speed
        limit or an arm joint beyond its position limits, or None.

        Raises
        ------
        JointLimitError
            When it is the start (``times[0] == 0``): the run is refused.
        """
        plant, n, nq = self.plant, self.plant.n_platform, self.nq
        hits = []
        q_r = X[n:nq]
        lower, upper = self.position_limits[:, :1], self.position_limits[:, 1:]
        with np.errstate(invalid="ignore"):
            out = (q_r < lower - 1e-12) | (q_r > upper + 1e-12)
        if out.any():
            i = int(np.argmax(out.any(axis=0)))
            k = int(np.argmax(out[:, i]))
            hits.append((i, JointLimitError("position_limit", plant.arm.joint_names[k], float(q_r[k, i]),
                                            tuple(self.position_limits[k]), self.position_units[k],
                                            float(times[i]), plant.name)))
        if self.speeds is not None:
            finite = np.all(np.isfinite(X[:self.nx]), axis=0)
            Xf = np.where(finite, X[:self.nx], 0.0)
            V = np.asarray(self.speeds.map(X.shape[1])(Xf[:nq], Xf[nq:self.nx])).reshape(plant.nz, -1)
            over = np.abs(V) > self.speed_limits[:, None]
            if over.any():
                i = int(np.argmax(over.any(axis=0)))
                a = int(np.argmax(over[:, i]))
                hits.append((i, JointLimitError("velocity_limit", self.speed_names[a], float(V[a, i]),
                                                float(self.speed_limits[a]), self.speed_units[a],
                                                float(times[i]), plant.name)))
        if not hits:
            return None
        i, error = min(hits, key=lambda hit: hit[0])
        if times[i] == 0:
            raise error
        return i, SingularityEvent(error.condition, float(times[i]), float(error.value), str(error))

    def input_bounds(self, u_max):
        """The clipping bounds of the applied input: ``u_max`` and the policy's limits when it saturates."""
        limits = self.controller.policy.limits(self.plant.nz)
        if limits is None or self.controller.policy.on_torque_limit != "saturate":
            return u_max
        return limits if u_max is None else np.minimum(u_max, limits)

    def margins(self, X) -> np.ndarray:
        """Margins (N, n_c) of the controller's model at states ``X`` (nx, N), NaN where not finite."""
        finite = np.all(np.isfinite(X), axis=0)
        Xf = np.where(finite, X, 0.0)
        M = np.asarray(self.conditions.map(X.shape[1])(Xf[:self.nq], Xf[self.nq:self.nx]))
        M = M.T.reshape(X.shape[1], -1)
        M[~finite] = np.nan
        return M

    def check_start(self, x0) -> np.ndarray:
        """The start's margins; :class:`SingularConfigurationError` (at t = 0) when singular,
        :class:`JointLimitError` when a joint starts beyond its limits."""
        start = self.margins(np.asarray(x0, dtype=float)[:, None])[0]
        self.joint_limit(np.asarray(x0, dtype=float)[:, None], [0.0])  # JointLimitError at the start
        hit = first_singular(start, self.thresholds)
        if hit is not None:
            raise self.controller.singular_error(hit[1], start[hit[1]], 0.0)
        return start

    def preflight(self, trajectory, t_final, x0, method: str, dt: float) -> None:
        """The law's pre-flight (:meth:`~mm_casadi.laws.ControlLaw.preflight`) from the start
        ``x0`` (typed errors, nothing returned)."""
        self.controller.preflight(trajectory, t_final, x0[:self.nq], x0[self.nq:self.nx], method, dt)

    def first(self, X, times, previous, U=None):
        """``(index, event)`` of the first column of ``X`` (and ``U``, inputs per column) that ends
        the run, or None; ``previous`` are the margins of the sample before ``X``."""
        controller, plant = self.controller, self.plant
        M = self.margins(X)
        finite = np.all(np.isfinite(X), axis=0) & (True if U is None else np.all(np.isfinite(U), axis=0))
        stops = []
        if not finite.all():
            i = int(np.argmin(finite))
            stops.append((i, SingularityEvent("integrator_failure", float(times[i]), float("nan"),
                                              f"{plant.name}: non-finite state or input at t = {times[i]:.6g} s")))
        hit = first_singular(np.where(finite[:, None], M, np.inf), self.thresholds)  # non-finite: above
        if hit is not None:
            i, c = hit
            stops.append((i, SingularityEvent.from_error(controller.singular_error(c, M[i, c], float(times[i])))))
        with np.errstate(invalid="ignore"):
            flips = (np.sign(np.vstack([previous[None, :], M[:-1]])) * np.sign(M) < 0) & finite[:, None]
        if flips.any():
            i = int(np.argmax(flips.any(axis=1)))
            c = int(np.argmax(flips[i]))
            stops.append((i, SingularityEvent.from_error(controller.singular_error(c, 0.0, float(times[i])))))
        joints = self.joint_limit(X, times)
        if joints is not None:
            stops.append(joints)
        if U is not None and self.refused_torque is not None:
            torque = self.first_torque(U, times)
            if torque is not None:
                stops.append(torque)
        return min(stops, key=lambda stop: stop[0]) if stops else None  # ties: the first found

    def first_torque(self, U, times):
        """``(index, event)`` of the first column of ``U`` (nz, N) beyond a refused torque limit, or None.

        Raises
        ------
        TorqueLimitError
            When it is the start (``times[0] == 0``): the run is refused, as a singular start is.
        """
        if self.refused_torque is None:
            return None
        return first_torque_over(U, times, self.refused_torque, self.plant.u_names, self.plant.u_units,
                                 self.plant.name)


def first_torque_over(U, times, limits, names, units, model: str = ""):
    """``(index, event)`` of the first column of ``U`` (nz, N) with an actuator beyond its refused
    limit (``limits``, nz, in N m or N), or None; the one check of ``on_torque_limit="refuse"`` at
    the samples of a run, in Python and after a compiled one.

    Raises
    ------
    TorqueLimitError
        When it is the start (``times[0] == 0``): the run is refused, as a singular start is.
    """
    over = np.abs(U) > np.asarray(limits, dtype=float)[:, None]
    if not over.any():
        return None
    i = int(np.argmax(over.any(axis=0)))
    a = int(np.argmax(over[:, i]))
    error = TorqueLimitError(names[a], float(U[a, i]), float(limits[a]), float(times[i]), model, units[a])
    if times[i] == 0:
        raise error
    return i, SingularityEvent("torque_limit", float(times[i]), float(U[a, i]), str(error))
